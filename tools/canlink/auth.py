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

Freshness synchronisation (brakeutil.secoc's sync_*): the latest request of each side
(SECOC_SYNC_REQ_VCU 0x7E0, SECOC_SYNC_REQ_NODES 0x7E8) is remembered; each answer of the other
side (SECOC_SYNC_RESP_NODES 0x7E1, SECOC_SYNC_RESP_VCU 0x7E9) is checked against it, as the
receiver that asked checks it. Verdicts of an answer:
  no-request  no request of the other side seen yet
  format      not 16 bytes
  unknown     its data_id is not a keyed message
  mac         the MAC over the latest request's nonce is wrong (another key, a forgery, an answer
              to an older request)
  stale       its FV is below the value the message's receiver last accepted
  ok          the message's receiver moves to the answered FV (the next data frame carries FV + 1),
              as the ECU's does: so a monitor started mid-run, or a sender restarted at a higher
              base, is followed from the answers on
A rejected answer changes nothing.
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
SYNC_NO_REQUEST = secoc.SYNC_REJECT_NO_REQUEST
SYNC_STALE = secoc.SYNC_REJECT_STALE
SYNC_FORMAT = "format"
SYNC_UNKNOWN = "unknown"
SYNC_VERDICTS = (OK, MAC, SYNC_NO_REQUEST, SYNC_STALE, SYNC_FORMAT, SYNC_UNKNOWN)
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
    """One SecOC receiver per keyed message, synchronised to fv_start, the verdicts above, and the
    synchronisation answers' verdicts."""

    def __init__(self, keys: dict[int, bytes], fv_start: int = 0):
        self.keys = dict(keys)
        self.nonces: dict[int, bytes] = {}      # request ID -> the nonce of the latest request seen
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

    def sync_request(self, frame_id: int, data: bytes) -> bool:
        """Remember the nonce of a request (SYNC_REQ_*) seen on the bus; False (nothing
        remembered) when it is not NONCE_BYTES long."""
        data = bytes(data)
        if len(data) != secoc.NONCE_BYTES:
            return False
        self.nonces[frame_id] = data
        return True

    def sync_answer(self, frame_id: int, data: bytes) -> tuple[str, int | None, int | None]:
        """(verdict, data_id, fv) of an answer (SYNC_RESP_*) against the latest request of the other
        side; on ok the receiver of data_id is synchronised to fv. data_id and fv are None when the
        frame has none (format)."""
        data = bytes(data)
        if len(data) != secoc.SYNC_ANSWER_BYTES:
            return SYNC_FORMAT, None, None
        data_id, fv, _ = secoc.sync_answer_fields(data)
        nonce = self.nonces.get(secoc.SYNC_REQ_OF_RESP[frame_id])
        if nonce is None:
            return SYNC_NO_REQUEST, data_id, fv
        rx = self.rx.get(data_id)
        if rx is None:
            return SYNC_UNKNOWN, data_id, fv
        new_fv, reason = secoc.sync_accept(self.keys[data_id], frame_id, data, nonce,
                                           rx.last_fv if rx.last_fv is not None else 0, rx.last_fv is not None)
        if reason is not None:
            return reason, data_id, fv
        rx.sync(new_fv)
        return OK, data_id, fv
