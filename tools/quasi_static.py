#!/usr/bin/env python3
"""Quasi-static energy reference for a constant-z stop (independent of the C code).

Command entry point; the tool is brakecal.quasi_static (tools/brakecal/quasi_static.py)."""
import sys

from brakecal.quasi_static import main

if __name__ == "__main__":
    sys.exit(main())
