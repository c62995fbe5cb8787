#!/usr/bin/env python3
"""Live decoded monitor of a CAN bus carrying dbc/brake.dbc.

Command entry point; the tool is canlink.monitor (tools/canlink/monitor.py)."""
import sys

from canlink.monitor import main

if __name__ == "__main__":
    sys.exit(main())
