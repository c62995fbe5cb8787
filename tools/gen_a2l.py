#!/usr/bin/env python3
"""Generate the A2L of an ECU image (make a2l; see README.md, calibration tools).

Command entry point; the tool is brakecal.a2l (tools/brakecal/a2l.py)."""
import sys

from brakecal.a2l import main

if __name__ == "__main__":
    sys.exit(main())
