"""Read the struct members of the interface headers (the single source of truth).

Only the simple shape the project's headers use is understood: one member per
line, `type name;` or `type name[SIZE];` with SIZE a literal or a #define.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from .errors import CalibError

# C type -> (calib_fields.h type code name, element size in bytes, min, max)
C_TYPES = {
    "uint8_t": ("CALIB_FIELD_U8", 0, 255),
    "uint16_t": ("CALIB_FIELD_U16", 0, 65535),
    "uint32_t": ("CALIB_FIELD_U32", 0, 4294967295),
    "int32_t": ("CALIB_FIELD_I32", -2147483648, 2147483647),
    "char": ("CALIB_FIELD_CHAR", None, None),
    "double": ("CALIB_FIELD_DOUBLE", None, None),
    # int is at least 16 bits in C; the host is 32-bit int, which the
    # generated _Static_assert on the field size confirms.
    "int": ("CALIB_FIELD_INT", -2147483648, 2147483647),
}

_DEFINE_RE = re.compile(r"^\s*#\s*define\s+([A-Za-z_]\w*)\s+\(?\s*(0[xX][0-9A-Fa-f]+|\d+)[uU]?\s*\)?\s*(?:/\*.*)?$")
_MEMBER_RE = re.compile(
    r"^\s*(?:const\s+)?([A-Za-z_]\w*)\s+([A-Za-z_]\w*)\s*(?:\[\s*([A-Za-z_]\w*|\d+)\s*\])?\s*;"
)


@dataclass(frozen=True)
class Field:
    name: str
    ctype: str
    count: int          # 1 for scalars, array length otherwise
    count_expr: str     # the macro or literal used in the header ("1" for scalars)
    is_array: bool


@dataclass(frozen=True)
class Struct:
    typedef: str
    header: str         # path relative to the repository root, for messages
    fields: tuple[Field, ...]
    defines: tuple[tuple[str, int], ...] = ()   # the header's numeric #defines

    def define(self, name: str) -> int:
        for k, v in self.defines:
            if k == name:
                return v
        raise CalibError(self.header, name, "#define not found in the header")

    def field(self, name: str) -> Field | None:
        for f in self.fields:
            if f.name == name:
                return f
        return None


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def parse_struct(path: Path, rel: str, typedef: str) -> Struct:
    """Return the members of `typedef struct { ... } <typedef>;` in path."""
    try:
        raw = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CalibError(rel, typedef, f"cannot read header ({exc.strerror})") from None
    defines: dict[str, int] = {}
    for line in raw.splitlines():
        m = _DEFINE_RE.match(line)
        if m:
            defines[m.group(1)] = int(m.group(2), 0)
    text = _strip_comments(raw)
    m = re.search(r"typedef\s+struct\s*(?:\w+\s*)?\{(.*?)\}\s*" + re.escape(typedef) + r"\s*;", text, flags=re.S)
    if not m:
        raise CalibError(rel, typedef, "struct typedef not found")
    fields = []
    for line in m.group(1).splitlines():
        if not line.strip():
            continue
        mm = _MEMBER_RE.match(line)
        if not mm:
            raise CalibError(rel, typedef, f"cannot parse member line: {line.strip()!r}")
        ctype, name, size = mm.group(1), mm.group(2), mm.group(3)
        if ctype not in C_TYPES:
            raise CalibError(rel, f"{typedef}.{name}", f"unsupported C type {ctype!r}")
        if size is None:
            count, expr, is_array = 1, "1", False
        elif size.isdigit():
            count, expr, is_array = int(size), size, True
        elif size in defines:
            count, expr, is_array = defines[size], size, True
        else:
            raise CalibError(rel, f"{typedef}.{name}", f"array size {size} is not a #define in this header")
        fields.append(Field(name, ctype, count, expr, is_array))
    return Struct(typedef, rel, tuple(fields), tuple(sorted(defines.items())))


def parse_defines(path: Path) -> dict[str, int]:
    out: dict[str, int] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        m = _DEFINE_RE.match(line)
        if m:
            out[m.group(1)] = int(m.group(2), 0)
    return out
