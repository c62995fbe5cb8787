#!/usr/bin/env python3
"""A cold battery against the BMS table: z 0.15 stops at battery temperatures, with a figure.

Command entry point; the tool is brakesim.bms_sweep (tools/brakesim/bms_sweep.py)."""
import sys

from brakesim.bms_sweep import main

if __name__ == "__main__":
    sys.exit(main())
