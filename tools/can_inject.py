#!/usr/bin/env python3
"""Send dbc/brake.dbc frames onto a CAN bus, correct or with a fault, for fault tests.

Command entry point; the tool is canlink.inject (tools/canlink/inject.py)."""
import sys

from canlink.inject import main

if __name__ == "__main__":
    sys.exit(main())
