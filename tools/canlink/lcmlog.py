"""lcm-logger event logs and LCM messages, without the LCM library.

Event log (LCM's documented log format): per event, big endian, a sync word 0xEDA1DA01
(uint32), the event number (int64), the timestamp in microseconds (int64), the channel length
(int32), the data length (int32), the channel (not NUL terminated) and the data.

LCM message encoding: an 8-byte fingerprint of the type, then the fields in declaration order,
big endian (int8/16/32/64, byte, boolean as int8, float, double, string as int32 length with
the NUL, then the bytes and the NUL); a nested struct is its fields without a fingerprint;
arrays are their elements in order, a variable dimension sized by an earlier member.

The fingerprint is computed from the .lcm source as lcm-gen does: a base hash of every member's
name, a primitive member's type name and its dimensions (mode and size), then the sum with the
nested types' fingerprints, rotated left by one bit (tests/tools/test_lcm_log.py compares it
with lcm-gen's C and Python output).
"""

from __future__ import annotations

import os
import re
import struct
from dataclasses import dataclass, field
from typing import Iterator

from .errors import ToolError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_LCM_TYPES = os.path.join(ROOT, "lcm", "brake_link.lcm")
if not os.path.exists(DEFAULT_LCM_TYPES):   # the installed copy (tools/canlink/pyproject.toml) carries its own
    DEFAULT_LCM_TYPES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "brake_link.lcm")
BUNDLE_TYPE = "brakelink.can_bundle_t"
CH_PLANT = "BRAKE_PLANT_TX"    # plant -> ECU (hal/linux/hal_linux.h)
CH_ECU = "BRAKE_ECU_TX"        # ECU -> plant

EVENT_SYNC = 0xEDA1DA01
EVENT_HEADER = struct.Struct(">IqqII")   # sync, event number, timestamp, channel length, data length
CHANNEL_MAX = 256                        # LCM channels are at most 63 bytes; more is a broken log

PRIMITIVES = {
    "int8_t": ">b", "int16_t": ">h", "int32_t": ">i", "int64_t": ">q",
    "byte": ">B", "boolean": ">b", "float": ">f", "double": ">d", "string": None,
}
DIM_CONST, DIM_VAR = 0, 1


# ------------------------------------------------------------------ event log

@dataclass
class Event:
    number: int
    timestamp_us: int
    channel: str
    data: bytes
    offset: int            # byte offset of the event's sync word in the file


def read_events(path: str) -> Iterator[Event]:
    """Every event of an lcm-logger log; ToolError naming the file, event index and byte offset."""
    try:
        with open(path, "rb") as f:
            blob = f.read()
    except OSError as exc:
        raise ToolError(f"{path}: cannot read ({exc.strerror})") from None
    if not blob:
        raise ToolError(f"{path}: empty file (no events)")
    pos = 0
    index = 0
    while pos < len(blob):
        where = f"{path}: event {index} at byte {pos}"
        if len(blob) - pos < EVENT_HEADER.size:
            raise ToolError(f"{where}: truncated event header ({len(blob) - pos} of {EVENT_HEADER.size} bytes)")
        sync, number, ts, clen, dlen = EVENT_HEADER.unpack_from(blob, pos)
        if sync != EVENT_SYNC:
            raise ToolError(f"{where}: no event sync word (0x{sync:08X}, expected 0x{EVENT_SYNC:08X}); "
                            f"not an lcm-logger log or corrupt")
        if clen == 0 or clen > CHANNEL_MAX:
            raise ToolError(f"{where}: channel length {clen} is not plausible (1..{CHANNEL_MAX}); corrupt")
        body = pos + EVENT_HEADER.size
        left = len(blob) - body
        if clen + dlen > left:
            raise ToolError(f"{where}: truncated event (channel {clen} + data {dlen} bytes, {left} left in the file)")
        try:
            channel = blob[body:body + clen].decode("ascii")
        except UnicodeDecodeError:
            raise ToolError(f"{where}: channel name is not ASCII; corrupt") from None
        yield Event(number, ts, channel, blob[body + clen:body + clen + dlen], pos)
        pos = body + clen + dlen
        index += 1


# ------------------------------------------------------------------ LCM types

@dataclass
class Member:
    type_name: str                      # primitive name or full struct name "pkg.name"
    name: str
    dims: list[tuple[int, str]] = field(default_factory=list)   # (DIM_CONST|DIM_VAR, size text)


@dataclass
class StructType:
    full_name: str
    members: list[Member]


_TOKEN = re.compile(r"\s*(?:([A-Za-z_][A-Za-z0-9_.]*)|(\d+)|(.))", re.S)


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r"//[^\n]*", " ", text)


def parse_lcm(path: str) -> dict[str, StructType]:
    """The structs of one .lcm file by full name (the subset lcm/ uses: package, structs whose
    members are primitives or structs with constant or variable dimensions; const lines skipped)."""
    try:
        with open(path, encoding="utf-8") as f:
            text = _strip_comments(f.read())
    except OSError as exc:
        raise ToolError(f"{path}: cannot read ({exc.strerror})") from None
    toks = [m.group(m.lastindex) for m in _TOKEN.finditer(text) if m.lastindex and m.group(m.lastindex).strip()]
    i = 0
    package = ""
    out: dict[str, StructType] = {}

    def take(expect: str | None = None) -> str:
        nonlocal i
        if i >= len(toks):
            raise ToolError(f"{path}: unexpected end of file" + (f" (expected {expect!r})" if expect else ""))
        t = toks[i]
        i += 1
        if expect is not None and t != expect:
            raise ToolError(f"{path}: expected {expect!r}, got {t!r}")
        return t

    while i < len(toks):
        t = take()
        if t == "package":
            package = take()
            take(";")
        elif t == "struct":
            name = take()
            full = f"{package}.{name}" if package else name
            take("{")
            members: list[Member] = []
            while i < len(toks) and toks[i] != "}":
                tname = take()
                if tname == "const":
                    while take() != ";":
                        pass
                    continue
                if tname not in PRIMITIVES and "." not in tname and package:
                    tname = f"{package}.{tname}"
                mname = take()
                dims = []
                while i < len(toks) and toks[i] == "[":
                    take("[")
                    size = take()
                    take("]")
                    dims.append((DIM_CONST if size.isdigit() else DIM_VAR, size))
                take(";")
                members.append(Member(tname, mname, dims))
            take("}")
            out[full] = StructType(full, members)
        else:
            raise ToolError(f"{path}: unexpected {t!r} (only package and struct are read)")
    return out


_M64 = (1 << 64) - 1


def _s64(v: int) -> int:
    v &= _M64
    return v - (1 << 64) if v >> 63 else v


def _hash_update(v: int, c: int) -> int:
    # int64 arithmetic with C's wrap-around; >> is arithmetic on the signed value; c is a C char.
    c = c - 256 if c > 127 else c
    return _s64(((v << 8) ^ (v >> 55)) + c)


def _hash_string(v: int, s: str) -> int:
    raw = s.encode("ascii")
    v = _hash_update(v, len(raw) & 0xFF)
    for b in raw:
        v = _hash_update(v, b)
    return v


def base_hash(st: StructType) -> int:
    """lcm-gen's per-struct hash (the constant in its generated code), as int64."""
    v = 0x12345678
    for m in st.members:
        v = _hash_string(v, m.name)
        if m.type_name in PRIMITIVES:
            v = _hash_string(v, m.type_name)
        v = _hash_update(v, len(m.dims))
        for mode, size in m.dims:
            v = _hash_update(v, mode)
            v = _hash_string(v, size)
    return v


def fingerprint(types: dict[str, StructType], name: str, _stack: tuple = ()) -> int:
    """The 8-byte fingerprint an encoded message of type name starts with (as uint64)."""
    if name in _stack:
        return 0          # a recursive type contributes nothing the second time, as in lcm-gen
    st = types.get(name)
    if st is None:
        raise ToolError(f"LCM type {name}: not defined")
    h = base_hash(st) & _M64
    for m in st.members:
        if m.type_name not in PRIMITIVES:
            h = (h + fingerprint(types, m.type_name, _stack + (name,))) & _M64
    return ((h << 1) & _M64) | (h >> 63)


class Decoder:
    """Decode LCM messages of the types of one .lcm file into dicts."""

    def __init__(self, types: dict[str, StructType]):
        self.types = types

    def decode(self, name: str, data: bytes) -> dict:
        want = fingerprint(self.types, name)
        if len(data) < 8:
            raise ValueError(f"{len(data)} bytes, shorter than the 8-byte fingerprint")
        got = struct.unpack_from(">Q", data, 0)[0]
        if got != want:
            raise ValueError(f"fingerprint 0x{got:016x} is not {name}'s 0x{want:016x}")
        val, pos = self._struct(name, data, 8)
        if pos != len(data):
            raise ValueError(f"{len(data) - pos} bytes after the end of {name}")
        return val

    def _struct(self, name: str, data: bytes, pos: int) -> tuple[dict, int]:
        out: dict = {}
        for m in self.types[name].members:
            sizes = []
            for mode, size in m.dims:
                n = int(size) if mode == DIM_CONST else out.get(size)
                if not isinstance(n, int) or n < 0:
                    raise ValueError(f"{name}.{m.name}: array size {size} = {n!r} is not a count")
                sizes.append(n)
            out[m.name], pos = self._array(m.type_name, sizes, data, pos, f"{name}.{m.name}")
        return out, pos

    def _array(self, tname: str, sizes: list[int], data: bytes, pos: int, where: str):
        if not sizes:
            return self._one(tname, data, pos, where)
        if tname == "byte" and len(sizes) == 1:      # a byte array as bytes
            if pos + sizes[0] > len(data):
                raise ValueError(f"{where}: truncated at byte {pos} of {len(data)}")
            return bytes(data[pos:pos + sizes[0]]), pos + sizes[0]
        items = []
        for _ in range(sizes[0]):
            item, pos = self._array(tname, sizes[1:], data, pos, where)
            items.append(item)
        return items, pos

    def _one(self, tname: str, data: bytes, pos: int, where: str):
        if tname in PRIMITIVES:
            if tname == "string":
                (n,), pos = self._unpack(">i", data, pos, where)
                if n < 1 or pos + n > len(data):
                    raise ValueError(f"{where}: string length {n} runs past the data")
                return data[pos:pos + n - 1].decode("utf-8", "replace"), pos + n
            (v,), pos = self._unpack(PRIMITIVES[tname], data, pos, where)
            return (bool(v) if tname == "boolean" else v), pos
        return self._struct(tname, data, pos)

    @staticmethod
    def _unpack(fmt: str, data: bytes, pos: int, where: str):
        size = struct.calcsize(fmt)
        if pos + size > len(data):
            raise ValueError(f"{where}: truncated at byte {pos} of {len(data)}")
        return struct.unpack_from(fmt, data, pos), pos + size


def bundle_decoder(lcm_path: str = DEFAULT_LCM_TYPES) -> Decoder:
    types = parse_lcm(lcm_path)
    if BUNDLE_TYPE not in types:
        raise ToolError(f"{lcm_path}: no struct {BUNDLE_TYPE}")
    return Decoder(types)
