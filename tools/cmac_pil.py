#!/usr/bin/env python3
"""The firmware's AES-128 CMAC on the Cortex-M4 (qemu) against Python cryptography and the host.

Command entry point; the tool is brakecheck.cmac_pil (tools/brakecheck/cmac_pil.py)."""
import sys

from brakecheck.cmac_pil import main

if __name__ == "__main__":
    sys.exit(main())
