#!/usr/bin/env python3
"""Emergency stops with ABS: full-pedal stops from 80 and 120 km/h

Command entry point; the tool is brakesim.abs_stops (tools/brakesim/abs_stops.py)."""
import sys

from brakesim.abs_stops import main

if __name__ == "__main__":
    sys.exit(main())
