#!/usr/bin/env python3
"""Mutation check of the firmware: every listed mutant (tests/mutants.toml) must be killed.

Command entry point; the tool is brakecheck.mutation (tools/brakecheck/mutation.py)."""
import sys

from brakecheck.mutation import main

if __name__ == "__main__":
    sys.exit(main())
