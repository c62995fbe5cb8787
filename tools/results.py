#!/usr/bin/env python3
"""Strategy results: every strategy and hydraulic variant of both vehicles on

Command entry point; the tool is brakesim.results (tools/brakesim/results.py)."""
import sys

from brakesim.results import main

if __name__ == "__main__":
    sys.exit(main())
