"""python-can bus options shared by tools/can_monitor.py and tools/can_inject.py."""

from __future__ import annotations

import argparse

from .errors import ToolError

DEFAULT_INTERFACE = "socketcan"
DEFAULT_CHANNEL = "vcan0"
LCM_DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"   # = canlink.pycan_lcm.DEFAULT_URL


def add_bus_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("-i", "--interface", default=DEFAULT_INTERFACE, metavar="NAME",
                    help=f"python-can interface: socketcan, virtual (in-process), lcm (the SIL's --link lcm, "
                         f"canlink.pycan_lcm; no vcan needed), ... (default {DEFAULT_INTERFACE})")
    ap.add_argument("-c", "--channel", default=None, metavar="CH",
                    help=f"python-can channel: a SocketCAN interface (default {DEFAULT_CHANNEL}), or for -i lcm "
                         f"the LCM URL given to sil --lcm-url (default {LCM_DEFAULT_URL})")


def default_channel(interface: str, channel: str | None) -> str:
    """--channel as given, else the interface's default (the LCM URL for lcm, vcan0 otherwise)."""
    if channel is not None:
        return channel
    return LCM_DEFAULT_URL if interface == "lcm" else DEFAULT_CHANNEL


def open_bus(interface: str, channel: str | None):
    """A python-can bus, open for CAN FD frames too (the authenticated frames are 16-byte CAN FD:
    a SocketCAN socket gets them only when it asks for them); ToolError naming the options when it
    cannot be opened."""
    import can
    channel = default_channel(interface, channel)
    try:
        if interface == "lcm":
            # The tools' own copy, also when the venv has no installed plugin (make canlink-plugin).
            from .pycan_lcm import LcmBus
            return LcmBus(channel=channel)
        return can.Bus(interface=interface, channel=channel, fd=True)
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ToolError(f"--interface {interface} --channel {channel}: cannot open the CAN bus ({reason})") from None
