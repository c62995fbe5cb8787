"""argparse for the CAN/LCM tools: a usage error is one line `prog: message` and exit status 2."""

from __future__ import annotations

import argparse
import sys


class OneLineParser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (the full usage stays in --help)."""

    def __init__(self, *args, tool: str, **kwargs):
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)
        self.tool = tool

    def error(self, message: str):
        print(f"{self.tool}: {message} (see --help)", file=sys.stderr)
        sys.exit(2)
