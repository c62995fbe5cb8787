#!/usr/bin/env python3
"""Link bench (make bench): lockstep ticks per second and real-time latency over the links.

Command entry point; the tool is brakesim.link_bench (tools/brakesim/link_bench.py)."""
import sys

from brakesim.link_bench import main

if __name__ == "__main__":
    sys.exit(main())
