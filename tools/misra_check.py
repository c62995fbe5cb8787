#!/usr/bin/env python3
"""MISRA C:2012 check (cppcheck + its misra addon) with a list of deviations.

Command entry point; the tool is brakecheck.misra_check (tools/brakecheck/misra_check.py)."""
import sys

from brakecheck.misra_check import main

if __name__ == "__main__":
    sys.exit(main())
