#!/usr/bin/env python3
"""Run the libFuzzer targets of tests/fuzz/ and count their executions.

Command entry point; the tool is brakecheck.fuzz_run (tools/brakecheck/fuzz_run.py)."""
import sys

from brakecheck.fuzz_run import main

if __name__ == "__main__":
    sys.exit(main())
