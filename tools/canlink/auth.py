"""Frame authentication for the CAN tools: the SecOC key file (brakeutil.secoc_keys), the secured
frames can_inject sends and the verdicts can_monitor gives (brakeutil.secoc, docs/SECURITY.md).

A secured frame is 16 data bytes in a CAN FD frame (bit rate switch on): the message's 8-byte
payload (E2E CRC and alive counter included), the freshness value's low 16 bits (big-endian) and
the first 48 bits of the AES-128 CMAC over CAN ID, payload and full 32-bit freshness value.
Freshness starts at a base F for every message (the SIL's links use 0): the first frame carries
F + 1.

Verdicts of a received frame of a keyed message, in the order they are decided:
  unsecured  not a 16-byte frame (a classic 8-byte frame, or any other length)
  freshness  the receiver has no value to rebuild from (freshness exhausted), or the frame is a
             replay: its MAC is right for the value 65 536 below the one rebuilt, one of the
             65 536 values up to the last accepted one (a frame whose value is 65 536 or more
             below the last accepted one shows as mac)
  mac        the MAC is wrong for the rebuilt value (a forgery: another key, a guessed MAC)
  ok         authentic and fresh; the receiver's last value moves to the frame's
Only ok moves the receiver, so forgeries and replays cannot desynchronise it.
"""

from __future__ import annotations

import hmac

from brakeutil import secoc
from brakeutil.secoc_keys import KeyFileError, load

from .errors import ToolError

OK = "ok"
MAC = "mac"
FRESHNESS = "freshness"
UNSECURED = "unsecured"
VERDICTS = (OK, MAC, FRESHNESS, UNSECURED)
BRS_FLAG = 0x1               # candump -L's CAN FD flags nibble: CANFD_BRS (<linux/can.h>)


def load_keys(path: str, dbc_path: str, where: str = "--key-file") -> dict[int, bytes]:
    """CAN ID -> key of the key file at path, checked strictly against the DBC; ToolError of one
    line naming the option, the file and the field otherwise."""
    try:
        return load(path, dbc_path)
    except KeyFileError as exc:
        raise ToolError(f"{where}: {exc}") from None


def check_fv_start(fv: int, key_file: str | None, frames: int = 0) -> int:
    """The freshness base --fv-start, with room for `frames` frames after it (ToolError otherwise)."""
    if key_file is None:
        if fv != 0:
            raise ToolError("--fv-start: needs --key-file")
        return fv
    if not 0 <= fv < secoc.FV_MAX:
        raise ToolError(f"--fv-start: must be 0..{secoc.FV_MAX - 1} (got {fv})")
    if fv + frames > secoc.FV_MAX:
        raise ToolError(f"--fv-start: {frames} frames after {fv} pass the last freshness value {secoc.FV_MAX}")
    return fv


def wrong_key(key: bytes) -> bytes:
    """A key that is not key: every bit of it flipped (as the SIL's forge-wrongkey does)."""
    return bytes(b ^ 0xFF for b in key)


def candump_line(t: float, channel: str, frame_id: int, data: bytes, fd: bool | None = None) -> str:
    """A `candump -L` line; a CAN FD frame (fd, by default: longer than 8 bytes) as
    `ID##<flags><data>`, BRS set."""
    fd = len(data) > secoc.PAYLOAD_BYTES if fd is None else fd
    sep = f"##{BRS_FLAG:X}" if fd else "#"
    return f"({t:.6f}) {channel} {frame_id:03X}{sep}{bytes(data).hex().upper()}"


class AuthChecker:
    """One SecOC receiver per keyed message, synchronised to fv_start, and the verdicts above."""

    def __init__(self, keys: dict[int, bytes], fv_start: int = 0):
        self.keys = dict(keys)
        self.rx = {}
        for can_id, key in self.keys.items():
            rx = secoc.Receiver(key)
            rx.sync(fv_start)
            self.rx[can_id] = rx

    def keyed(self, frame_id: int) -> bool:
        return frame_id in self.rx

    def check(self, frame_id: int, data: bytes) -> tuple[str, bytes | None]:
        """(verdict, the 8-byte payload when ok, else None) of a frame of a keyed message."""
        data = bytes(data)
        if len(data) != secoc.SECURED_BYTES:
            return UNSECURED, None
        rx = self.rx[frame_id]
        last = rx.last_fv
        if rx.verify(frame_id, data):
            return OK, data[:secoc.PAYLOAD_BYTES]
        payload = data[:secoc.PAYLOAD_BYTES]
        fv_tx = int.from_bytes(data[secoc.PAYLOAD_BYTES:secoc.PAYLOAD_BYTES + secoc.FV_TX_BITS // 8], "big")
        mac = data[secoc.PAYLOAD_BYTES + secoc.FV_TX_BITS // 8:]
        candidate = None if last is None else secoc.reconstruct(last, fv_tx)
        if candidate is None:
            return FRESHNESS, None
        older = candidate - (1 << secoc.FV_TX_BITS)
        if older >= 0 and hmac.compare_digest(mac, secoc.mac48(self.keys[frame_id], frame_id, payload, older)):
            return FRESHNESS, None
        return MAC, None
