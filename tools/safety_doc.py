#!/usr/bin/env python3
"""Safety concept tables of docs/SAFETY.md from docs/safety/failure_modes.toml and the firmware's diagnostics.

Command entry point; the tool is brakecheck.safety_doc (tools/brakecheck/safety_doc.py)."""
import sys

from brakecheck.safety_doc import main

if __name__ == "__main__":
    sys.exit(main())
