"""python-can bus options shared by tools/can_monitor.py and tools/can_inject.py."""

from __future__ import annotations

import argparse

from .errors import ToolError

DEFAULT_INTERFACE = "socketcan"
DEFAULT_CHANNEL = "vcan0"


def add_bus_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--interface", default=DEFAULT_INTERFACE, metavar="NAME",
                    help=f"python-can interface: socketcan, virtual (in-process), ... (default {DEFAULT_INTERFACE})")
    ap.add_argument("--channel", default=DEFAULT_CHANNEL, metavar="CH",
                    help=f"python-can channel, e.g. a SocketCAN interface (default {DEFAULT_CHANNEL})")


def open_bus(interface: str, channel: str):
    """A python-can bus, open for CAN FD frames too (the authenticated frames are 16-byte CAN FD:
    a SocketCAN socket gets them only when it asks for them); ToolError naming the options when it
    cannot be opened."""
    import can
    try:
        return can.Bus(interface=interface, channel=channel, fd=True)
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ToolError(f"--interface {interface} --channel {channel}: cannot open the CAN bus ({reason})") from None
