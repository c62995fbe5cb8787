#!/usr/bin/env python3
"""Budgets of the Cortex-M4 VCU image: flash, static RAM, worst-case stack, no float helpers,

Command entry point; the tool is brakecheck.target_report (tools/brakecheck/target_report.py)."""
import sys

from brakecheck.target_report import main

if __name__ == "__main__":
    sys.exit(main())
