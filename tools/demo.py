#!/usr/bin/env python3
"""The main job: reproduce the curve-I paper's Table 4 and run a UDDS cycle.

Command entry point; the tool is brakesim.demo (tools/brakesim/demo.py)."""
import sys

from brakesim.demo import main

if __name__ == "__main__":
    sys.exit(main())
