#!/usr/bin/env python3
"""Line and branch coverage of firmware/ from the Unity tests (gcc --coverage).

Command entry point; the tool is brakecheck.coverage (tools/brakecheck/coverage.py)."""
import sys

from brakecheck.coverage import main

if __name__ == "__main__":
    sys.exit(main())
