"""The calibration CRC: brake_calib_t laid out byte for byte as the firmware
lays it out (every member at its natural alignment, padding zero, little
endian: the same on x86-64 SysV and the Cortex-M4's AAPCS), and the CRC-32
(IEEE 802.3, the one zlib.crc32 computes) of every byte before the `crc32`
member, which is the last. firmware/calib_check.c computes the same over the
struct in memory; tests/firmware/test_calib_check.c checks the generated
tables against it, so a layout the two disagree on cannot go unnoticed.
"""

from __future__ import annotations

import struct as pystruct
import zlib

from .cheaders import Struct
from .errors import CalibError
from .fields import Enum, Value

CRC_FIELD = "crc32"
_FMT = {"uint8_t": "B", "uint16_t": "H", "uint32_t": "I", "int32_t": "i", "int": "i"}


def _size(ctype: str) -> int:
    return 1 if ctype == "char" else pystruct.calcsize("<" + _FMT[ctype])


def layout(calib: Struct, values: dict[str, Value]) -> bytes:
    """The bytes of brake_calib_t before its crc32 member."""
    if not calib.fields or calib.fields[-1].name != CRC_FIELD or calib.fields[-1].ctype != "uint32_t":
        raise CalibError(calib.header, f"{calib.typedef}.{CRC_FIELD}", "must be the last member, a uint32_t")
    out = bytearray()
    for f in calib.fields[:-1]:
        if f.ctype not in _FMT and f.ctype != "char":
            raise CalibError(calib.header, f"{calib.typedef}.{f.name}", f"no byte layout for {f.ctype}")
        size = _size(f.ctype)
        out += b"\0" * (-len(out) % size)
        v = values[f.name].value
        if f.ctype == "char":
            raw = v.encode("ascii")
            out += raw + b"\0" * (f.count - len(raw))
            continue
        items = v if f.is_array else [v]
        for x in items:
            out += pystruct.pack("<" + _FMT[f.ctype], x.number if isinstance(x, Enum) else x)
    out += b"\0" * (-len(out) % 4)  # crc32 is 4-aligned: the padding before it is covered too
    return bytes(out)


HEADER_FIELDS = (("magic", "CALIB_MAGIC"), ("layout_version", "CALIB_LAYOUT_VERSION"))
LENGTH_FIELD = "length_bytes"


def image_bytes(calib: Struct, values: dict[str, Value]) -> bytes:
    """The whole brake_calib_t as the firmware holds it (crc32 included)."""
    return layout(calib, values) + pystruct.pack("<I", values[CRC_FIELD].value)


def seal(calib: Struct, values: dict[str, Value]) -> None:
    """Fill the header (magic and layout version from the header's #defines,
    the struct's length) and set values['crc32'] to the CRC of the rest."""
    for field, macro in HEADER_FIELDS:
        values[field] = Value(calib.define(macro), "vehicle.name")
    values[CRC_FIELD] = Value(0, "vehicle.name")
    values[LENGTH_FIELD] = Value(0, "vehicle.name")
    values[LENGTH_FIELD] = Value(len(layout(calib, values)) + 4, "vehicle.name")
    values[CRC_FIELD] = Value(zlib.crc32(layout(calib, values)) & 0xFFFFFFFF, "vehicle.name")
