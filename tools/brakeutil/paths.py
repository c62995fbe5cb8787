"""Folders of the checkout, found from this file's place (tools/brakeutil/),
so the tools work wherever the checkout is and from any working folder."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TOOLS = ROOT / "tools"
CYCLES = ROOT / "tables" / "cycles"
BUILD = ROOT / "build"
SIL = BUILD / "host" / "sil"


def tool(name: str) -> Path:
    """The command path of a tool, e.g. tool("plot_run.py") (what the Makefile and the docs call)."""
    return TOOLS / name
