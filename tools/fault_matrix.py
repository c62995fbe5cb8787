#!/usr/bin/env python3
"""Fault matrix of the diagnostics table: every fault of

Command entry point; the tool is brakesim.fault_matrix (tools/brakesim/fault_matrix.py)."""
import sys

from brakesim.fault_matrix import main

if __name__ == "__main__":
    sys.exit(main())
