#!/usr/bin/env python3
"""Generate the calibration tables from tables/*.toml (see docs/CALIBRATION.md).

Command entry point; the tool is brakecal.gen_tables (tools/brakecal/gen_tables.py)."""
import sys

from brakecal.gen_tables import main

if __name__ == "__main__":
    sys.exit(main())
