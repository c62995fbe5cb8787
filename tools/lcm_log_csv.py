#!/usr/bin/env python3
"""Convert an lcm-logger log of the SIL's LCM link to CSV and PNG plots.

Command entry point; the tool is canlink.lcm_csv (tools/canlink/lcm_csv.py)."""
import sys

from canlink.lcm_csv import main

if __name__ == "__main__":
    sys.exit(main())
