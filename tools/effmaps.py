#!/usr/bin/env python3
"""Efficiency maps of the second paper (Yang et al. 2020) from the loss models.

Command entry point; the tool is brakecal.effmaps (tools/brakecal/effmaps.py)."""
import sys

from brakecal.effmaps import main

if __name__ == "__main__":
    sys.exit(main())
