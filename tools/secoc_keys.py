#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""SecOC key file: generate a fresh one (generate OUT [--force]) or check one (check FILE).

Command entry point; the tool is brakeutil.secoc_keys (tools/brakeutil/secoc_keys.py)."""
import sys

from brakeutil.secoc_keys import main

if __name__ == "__main__":
    sys.exit(main())
