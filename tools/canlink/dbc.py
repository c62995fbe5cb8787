"""dbc/brake.dbc for the tools: load it, encode a message from signal values with correct E2E
fields, decode a frame, and check frames the way the firmware receiver does (canlink.e2e).

Signals are physical values (cantools scaling); every signal of this DBC is an integer unit
(scale 1) except the Q15 ratios (scale 2^-15). The lockstep sync frames 0x7F0 / 0x7F1 of the
SocketCAN link (hal/linux/hal_linux.h) are outside the DBC; sync_name() and decode_sync() name
and decode them.

The DBC describes the SecOC secured CAN FD frames (docs/SECURITY.md): a secured message is 16
bytes, its 8-byte authentic payload (every signal but the trailer's, E2E fields included) then
the trailer signals secoc_freshness (bytes 8..9) and secoc_mac (bytes 10..15). A run without a
key file sends the payload alone, 8 bytes: encode() gives the payload, decode() and FrameChecker
take either the payload or the whole secured frame (the trailer is decoded, not verified: that is
canlink.auth's). The SecOC freshness synchronisation messages SECOC_SYNC_* (0x7E0, 0x7E1, 0x7E8,
0x7E9) are ordinary DBC messages, not secured (their answers carry their own MAC).
"""

from __future__ import annotations

import math
import os
import struct
from dataclasses import dataclass, field

from brakeutil.secoc import PAYLOAD_BYTES, SYNC_REQ_NODES, SYNC_REQ_VCU, SYNC_RESP_NODES, SYNC_RESP_VCU
from brakeutil.secoc_keys import TRAILER_SIGNALS, is_secured

from . import e2e
from .errors import ToolError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_DBC = os.path.join(ROOT, "dbc", "brake.dbc")
E2E_SIGNALS = ("crc8", "alive_counter")
SYNC_IDS = {0x7F0: "LINK_SYNC_PLANT", 0x7F1: "LINK_SYNC_ECU"}
SYNC_TICK_END = 0xFFFFFFFF
SYNC_TICK_READY = 0xFFFFFFFE
SECOC_SYNC_IDS = {SYNC_REQ_VCU: "SECOC_SYNC_REQ_VCU", SYNC_RESP_NODES: "SECOC_SYNC_RESP_NODES",
                  SYNC_REQ_NODES: "SECOC_SYNC_REQ_NODES", SYNC_RESP_VCU: "SECOC_SYNC_RESP_VCU"}   # docs/SECURITY.md


def load(path: str = DEFAULT_DBC):
    """The cantools database of path; ToolError naming the file if it cannot be read."""
    import cantools
    try:
        return cantools.database.load_file(path, database_format="dbc", strict=True)
    except OSError as exc:
        raise ToolError(f"{path}: cannot read DBC ({exc.strerror})") from None
    except Exception as exc:  # cantools raises several parse error types
        raise ToolError(f"{path}: not a valid DBC ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None


def is_protected(msg) -> bool:
    names = {s.name for s in msg.signals}
    return all(n in names for n in E2E_SIGNALS)


def payload_length(msg) -> int:
    """The bytes the E2E protection and an unauthenticated run cover: a secured message's payload
    (PAYLOAD_BYTES), any other message's whole length."""
    return PAYLOAD_BYTES if is_secured(msg) else msg.length


def payload_signals(msg) -> list:
    """The message's signals but the SecOC trailer's."""
    return [s for s in msg.signals if s.name not in TRAILER_SIGNALS]


def lengths(msg) -> tuple[int, ...]:
    """The data lengths a frame of msg may have: a secured message's payload alone (a run without
    a key file) or its whole secured frame; any other message's length."""
    return (PAYLOAD_BYTES, msg.length) if is_secured(msg) else (msg.length,)


def sync_name(frame_id: int) -> str | None:
    return SYNC_IDS.get(frame_id)


def decode_sync(data: bytes) -> dict:
    """Sync frame payload: tick (bytes 0-3 LE; END / READY markers) and run session (bytes 4-7)."""
    if len(data) != 8:
        return {"dlc": len(data)}
    tick, session = struct.unpack("<II", bytes(data))
    label = {SYNC_TICK_END: "end", SYNC_TICK_READY: "ready"}.get(tick)
    return {"tick": label if label else tick, "session": session}


def raw_limits(sig) -> tuple[int, int]:
    """Raw value range of a signal: its bit width."""
    if sig.is_signed:
        return -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    return 0, (1 << sig.length) - 1


def phys_limits(sig) -> tuple[float, float]:
    """The DBC's [min|max] of a signal, else what its raw width allows."""
    lo_raw, hi_raw = raw_limits(sig)
    lo = sig.minimum if sig.minimum is not None else lo_raw * sig.scale + sig.offset
    hi = sig.maximum if sig.maximum is not None else hi_raw * sig.scale + sig.offset
    return lo, hi


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


@dataclass
class Encoded:
    data: bytes
    notes: list[str] = field(default_factory=list)   # values rounded to the signal resolution


class Codec:
    """Encode and decode dbc/brake.dbc messages."""

    def __init__(self, db, path: str = DEFAULT_DBC):
        self.db = db
        self.path = path
        self.by_id = {m.frame_id: m for m in db.messages}
        self.by_name = {m.name: m for m in db.messages}

    @classmethod
    def open(cls, path: str = DEFAULT_DBC) -> "Codec":
        return cls(load(path), path)

    def message(self, name: str, where: str = "--msg"):
        msg = self.by_name.get(name)
        if msg is None:
            raise ToolError(f"{where} {name}: no such message in {self.path} "
                            f"(known: {', '.join(sorted(self.by_name))})")
        return msg

    def raw_value(self, msg, sig, value, where: str) -> tuple[int, str | None]:
        """Raw integer of a physical value (or a VAL_ choice name), range-checked."""
        if isinstance(value, str):
            text = value.strip()
            choice = None
            if sig.choices:
                for raw, named in sig.choices.items():
                    if str(named) == text:
                        choice = raw
            if choice is not None:
                value = choice * sig.scale + sig.offset
            else:
                try:
                    value = int(text, 0) if text.lower().lstrip("+-").startswith("0x") else float(text)
                except ValueError:
                    choices = f" or one of {', '.join(str(v) for v in sig.choices.values())}" if sig.choices else ""
                    raise ToolError(f"{where}: {msg.name}.{sig.name}: not a number{choices} ({value!r})") from None
        if not math.isfinite(value):
            raise ToolError(f"{where}: {msg.name}.{sig.name}: not finite ({value!r})")
        lo, hi = phys_limits(sig)
        if not (lo <= value <= hi):
            raise ToolError(f"{where}: {msg.name}.{sig.name}: {_fmt(value)} is outside the DBC range "
                            f"[{_fmt(lo)}, {_fmt(hi)}] {sig.unit or ''}".rstrip())
        exact = (value - sig.offset) / sig.scale
        raw = int(round(exact))
        lo_raw, hi_raw = raw_limits(sig)
        raw = min(max(raw, lo_raw), hi_raw)
        note = None
        if abs(exact - raw) > 1e-9 * max(1.0, abs(exact)):
            note = (f"{msg.name}.{sig.name}: {_fmt(value)} rounded to {_fmt(raw * sig.scale + sig.offset)} "
                    f"(resolution {_fmt(sig.scale)})")
        return raw, note

    def encode(self, msg, values: dict, counter: int = 0, where: str = "--set") -> Encoded:
        """The payload of msg from physical values (missing signals: 0, or the range minimum if 0 is
        outside), with the E2E fields set for a protected message: a secured message's 8 bytes
        without the trailer (canlink.auth / brakeutil.secoc adds it), any other message's frame."""
        names = {s.name for s in msg.signals}
        for name in values:
            if name not in names:
                settable = [s.name for s in payload_signals(msg) if s.name not in E2E_SIGNALS]
                raise ToolError(f"{where} {name}: {msg.name} has no such signal (signals: {', '.join(settable)})")
            if is_secured(msg) and name in TRAILER_SIGNALS:
                raise ToolError(f"{where} {name}: {msg.name}.{name} is the SecOC trailer, set by --key-file")
            if is_protected(msg) and name in E2E_SIGNALS:
                raise ToolError(f"{where} {name}: {msg.name}.{name} is set by the E2E protection "
                                f"(use --fault to corrupt it)")
        raw = {}
        notes = []
        for sig in msg.signals:
            if (sig.name in E2E_SIGNALS and is_protected(msg)) or (sig.name in TRAILER_SIGNALS and is_secured(msg)):
                raw[sig.name] = 0
                continue
            if sig.name in values:
                raw[sig.name], note = self.raw_value(msg, sig, values[sig.name], f"{where} {sig.name}")
                if note:
                    notes.append(note)
            else:
                lo, hi = phys_limits(sig)
                default = 0.0 if lo <= 0.0 <= hi else lo
                raw[sig.name] = int(round((default - sig.offset) / sig.scale))
        data = bytes(msg.encode(raw, scaling=False, strict=True))[:payload_length(msg)]
        if is_protected(msg):
            data = e2e.protect(msg.frame_id, counter, data)
        return Encoded(data, notes)

    def decode(self, msg, data: bytes) -> dict:
        """Physical values of every signal in data (E2E fields as raw integers): of a secured
        message's payload alone, its payload signals; of its whole frame, the trailer's too."""
        data = bytes(data)
        return dict(msg.decode(data, decode_choices=False, scaling=True,
                               allow_truncated=is_secured(msg) and len(data) == PAYLOAD_BYTES))


class FrameChecker:
    """Per-message frame verdicts: for a DBC message the firmware's receive checks (DLC, then CRC and
    alive counter for protected ones, over the payload); sync frames and unknown IDs are classified,
    not checked. A secured message's frame may be its payload alone or the whole secured frame
    (lengths()): the E2E check covers the payload, the trailer is left to canlink.auth."""

    SYNC = "sync"
    UNKNOWN = "unknown"

    def __init__(self, codec: Codec):
        self.codec = codec
        self.rx = {m.frame_id: e2e.RxCheck(payload_length(m)) for m in codec.db.messages if is_protected(m)}

    def reset(self) -> None:
        for rx in self.rx.values():
            rx.reset()

    def verdict(self, frame_id: int, data: bytes) -> str:
        msg = self.codec.by_id.get(frame_id)
        if msg is None:
            return self.SYNC if frame_id in SYNC_IDS else self.UNKNOWN
        if len(data) not in lengths(msg):
            return e2e.ERR_DLC
        rx = self.rx.get(frame_id)
        if rx is not None:
            return rx.check(frame_id, bytes(data)[:payload_length(msg)])
        return e2e.OK
