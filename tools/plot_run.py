#!/usr/bin/env python3
"""Plot one SIL trace like the paper's figures (Ma & Sun 2020).

Command entry point; the tool is brakesim.plot_run (tools/brakesim/plot_run.py)."""
import sys

from brakesim.plot_run import main

if __name__ == "__main__":
    sys.exit(main())
