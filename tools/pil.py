#!/usr/bin/env python3
"""Processor-in-the-loop: host build against the Cortex-M4 image under qemu, bitwise, every tick.

Command entry point; the tool is brakecheck.pil (tools/brakecheck/pil.py)."""
import sys

from brakecheck.pil import main

if __name__ == "__main__":
    sys.exit(main())
