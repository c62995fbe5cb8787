#!/usr/bin/env python3
"""Scenario sweeps (grids, Monte Carlo) of the SIL on Dask: Parquet results and a report.

Command entry point; the tool is brakesim.sweep (tools/brakesim/sweep.py)."""
import sys

from brakesim.sweep import main

if __name__ == "__main__":
    sys.exit(main())
