#!/usr/bin/env python3
"""SocketCAN link check inside a real Linux kernel: boots one virtme-ng / qemu VM with vcan.

Command entry point; the tool is brakesim.vcan_vm (tools/brakesim/vcan_vm.py)."""
import sys

from brakesim.vcan_vm import main

if __name__ == "__main__":
    sys.exit(main())
