# SPDX-License-Identifier: MIT
"""The SecOC key file (brakeutil.secoc): one AES-128 key per secured message of the DBC.

A TOML file, secret (mode 0600, never committed: .gitignore holds *.keys.toml and
secoc_keys.toml):

    # brake SecOC keys: secret, never commit this file
    format = "brake-secoc-keys"
    version = 1
    [keys]
    DRIVER_DEMAND = "<32 hex digits>"   # one line per secured DBC message, by its DBC name
    ...

The protected messages are the DBC's secured messages (those with the trailer
signals secoc_freshness and secoc_mac; not the SECOC_SYNC_* messages, whose
answers are MACed with the key of the message they answer for), read with
cantools, so the list follows the DBC. load() is strict: exactly these three fields, exactly one
key per message, 32 hex digits each, no all-zero key, no key used for two
messages. Every error is a KeyFileError of one line `FILE: FIELD: what`.

As a command (tools/secoc_keys.py): `generate OUT [--force]` writes a fresh file,
`check FILE` loads one; bad input gives one line on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
import os
import re
import secrets
import sys
import tomllib
from pathlib import Path

from .files import write_atomic
from .paths import ROOT
from .secoc import CAN_ID_MAX, FV_TX_BITS, KEY_BYTES, MAC_TX_BITS, PAYLOAD_BYTES, SECURED_BYTES

FORMAT = "brake-secoc-keys"
VERSION = 1
HEADER = "# brake SecOC keys: secret, never commit this file"
KEY_HEX_DIGITS = 2 * KEY_BYTES
FILE_MODE = 0o600
DEFAULT_DBC = ROOT / "dbc" / "brake.dbc"
TOOL = "secoc_keys"
_HEX = re.compile(r"[0-9a-fA-F]*")
_TABLE_LINE = re.compile(r"\s*\[\s*([A-Za-z0-9_.-]+)\s*\]")
_KEY_LINE = re.compile(r"\s*([A-Za-z0-9_-]+)\s*=")
FV_SIGNAL = "secoc_freshness"           # the DBC's trailer signals of a secured message
MAC_SIGNAL = "secoc_mac"
TRAILER_SIGNALS = (FV_SIGNAL, MAC_SIGNAL)


class KeyFileError(Exception):
    """What is wrong with a key file (or the DBC it is checked against), on one line."""


def is_secured(msg) -> bool:
    """Whether a cantools message of the DBC is a SecOC secured one: it carries the trailer's
    signals (TRAILER_SIGNALS); the synchronisation messages and any other do not."""
    names = {s.name for s in msg.signals}
    return all(n in names for n in TRAILER_SIGNALS)


def layout_error(msg) -> str | None:
    """What is wrong with a secured message's layout in the DBC (None if nothing): an 11-bit ID,
    SECURED_BYTES data bytes, the freshness's low FV_TX_BITS big-endian in the bytes after the
    payload, the MAC_TX_BITS of the MAC big-endian after them, every other signal inside the
    PAYLOAD_BYTES of the payload."""
    if msg.is_extended_frame or msg.frame_id > CAN_ID_MAX:
        return f"extended ID {msg.frame_id:#x}, only 11-bit IDs are secured"
    if msg.length != SECURED_BYTES:
        return f"{msg.length} data bytes, secured messages have {SECURED_BYTES}"
    want = {FV_SIGNAL: (PAYLOAD_BYTES, FV_TX_BITS), MAC_SIGNAL: (PAYLOAD_BYTES + FV_TX_BITS // 8, MAC_TX_BITS)}
    for sig in msg.signals:
        if sig.name in want:
            first_byte, bits = want[sig.name]
            # a big-endian signal starts at the most significant bit of its first byte
            if (sig.byte_order, sig.start, sig.length, sig.is_signed) != ("big_endian", 8 * first_byte + 7, bits,
                                                                          False):
                return (f"{sig.name}: expected unsigned big-endian {bits} bits from byte {first_byte} "
                        f"(start bit {8 * first_byte + 7}@0+)")
        else:
            if sig.byte_order == "little_endian":
                last_bit = sig.start + sig.length - 1
            else:       # the start bit numbers the MSB; count on in big-endian bit order
                last_bit = 8 * (sig.start // 8) + 7 - sig.start % 8 + sig.length - 1
            if last_bit >= 8 * PAYLOAD_BYTES:
                return f"{sig.name}: outside the {PAYLOAD_BYTES}-byte authentic payload"
    return None


def messages(dbc_path) -> dict[str, int]:
    """The secured messages of the DBC (is_secured): name -> 11-bit CAN ID, in the DBC's order.
    KeyFileError naming the DBC when it cannot be read, has no secured message, or one is laid
    out otherwise than layout_error() wants."""
    import cantools
    try:
        db = cantools.database.load_file(str(dbc_path), database_format="dbc", strict=True)
    except OSError as exc:
        raise KeyFileError(f"{dbc_path}: cannot read DBC ({exc.strerror})") from None
    except Exception as exc:  # cantools raises several parse error types
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise KeyFileError(f"{dbc_path}: not a valid DBC ({first})") from None
    out = {}
    for msg in db.messages:
        if not is_secured(msg):
            continue
        err = layout_error(msg)
        if err:
            raise KeyFileError(f"{dbc_path}: {msg.name}: {err}")
        out[msg.name] = msg.frame_id
    if not out:
        raise KeyFileError(f"{dbc_path}: no secured messages (signals {', '.join(TRAILER_SIGNALS)})")
    return out


def _type_name(value) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", dict: "a table",
            list: "an array"}.get(type(value), type(value).__name__)


def _twice_given(text: str) -> str | None:
    """The first `table.name` defined twice in text (what tomllib reports without naming it)."""
    table, seen = "", set()
    for line in text.splitlines():
        m = _TABLE_LINE.match(line)
        if m:
            table = m.group(1) + "."
            continue
        m = _KEY_LINE.match(line)
        if m:
            field = table + m.group(1)
            if field in seen:
                return field
            seen.add(field)
    return None


def _read_toml(path) -> dict:
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise KeyFileError(f"{path}: cannot read key file ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise KeyFileError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        twice = _twice_given(text)
        if twice:
            raise KeyFileError(f"{path}: {twice}: given more than once") from None
        raise KeyFileError(f"{path}: not valid TOML ({str(exc).splitlines()[0]})") from None


def _key_bytes(path, field: str, value) -> bytes:
    if not isinstance(value, str):
        raise KeyFileError(f"{path}: {field}: expected a string of {KEY_HEX_DIGITS} hex digits, "
                           f"got {_type_name(value)}")
    if not _HEX.fullmatch(value):
        bad = next(c for c in value if not _HEX.fullmatch(c))
        raise KeyFileError(f"{path}: {field}: expected {KEY_HEX_DIGITS} hex digits, got {bad!r}")
    if len(value) != KEY_HEX_DIGITS:
        raise KeyFileError(f"{path}: {field}: expected {KEY_HEX_DIGITS} hex digits, got {len(value)}")
    key = bytes.fromhex(value)
    if not any(key):
        raise KeyFileError(f"{path}: {field}: all-zero key")
    return key


def load(path, dbc_path=DEFAULT_DBC) -> dict[int, bytes]:
    """The keys of the file at path: CAN ID -> 16-byte key for every message of the
    DBC at dbc_path, in the DBC's order. KeyFileError (one line naming the file and
    the field) for anything but a complete, well-formed file."""
    names = messages(dbc_path)
    doc = _read_toml(path)
    for field in doc:
        if field not in ("format", "version", "keys"):
            raise KeyFileError(f"{path}: {field}: unknown field (expected format, version, keys)")
    if doc.get("format") != FORMAT:
        got = repr(doc["format"]) if "format" in doc else "nothing"
        raise KeyFileError(f"{path}: format: expected {FORMAT!r}, got {got}")
    version = doc.get("version")
    if type(version) is not int or version != VERSION:
        got = repr(version) if "version" in doc else "nothing"
        raise KeyFileError(f"{path}: version: expected {VERSION}, got {got}")
    table = doc.get("keys")
    if not isinstance(table, dict):
        got = _type_name(table) if "keys" in doc else "nothing"
        raise KeyFileError(f"{path}: keys: expected a table of {len(names)} keys, got {got}")
    for name in table:
        if name not in names:
            raise KeyFileError(f"{path}: keys.{name}: not a message of {Path(dbc_path).name}")
    missing = [n for n in names if n not in table]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise KeyFileError(f"{path}: keys.{missing[0]}: missing{more}")
    keys, owner = {}, {}
    for name, can_id in names.items():
        key = _key_bytes(path, f"keys.{name}", table[name])
        if key in owner:
            raise KeyFileError(f"{path}: keys.{name}: same key as keys.{owner[key]}")
        owner[key] = name
        keys[can_id] = key
    return keys


def render(keys_by_name: dict[str, bytes], ids: dict[str, int]) -> str:
    """The text of a key file of keys_by_name (name -> key), each line noting its CAN ID."""
    lines = [HEADER, f'format = "{FORMAT}"', f"version = {VERSION}", "[keys]"]
    lines += [f'{name} = "{key.hex()}"  # {ids[name]:#05x}' for name, key in keys_by_name.items()]
    return "\n".join(lines) + "\n"


def generate(path, dbc_path=DEFAULT_DBC, rng=None, overwrite: bool = False) -> dict[int, bytes]:
    """Write a fresh key file at path (atomically, mode 0600): one random key per
    secured DBC message, from secrets.token_bytes unless rng (a random.Random, for tests) is
    given. KeyFileError when path exists and overwrite is False, or it cannot be
    written. Returns the keys as load() would."""
    path = Path(path)
    names = messages(dbc_path)
    if os.path.lexists(path) and not overwrite:
        raise KeyFileError(f"{path}: exists, not overwritten (overwrite=True / --force replaces it)")
    draw = (lambda: rng.randbytes(KEY_BYTES)) if rng is not None else (lambda: secrets.token_bytes(KEY_BYTES))
    keys_by_name, used = {}, set()
    for name in names:
        key = draw()
        while not any(key) or key in used:   # what load() refuses; practically never drawn
            key = draw()
        used.add(key)
        keys_by_name[name] = key
    try:
        write_atomic(path, render(keys_by_name, names), mode=FILE_MODE)
    except OSError as exc:
        raise KeyFileError(f"{path}: cannot write key file ({exc.strerror})") from None
    return {names[n]: k for n, k in keys_by_name.items()}


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line `secoc_keys: message` and exit status 2."""

    def error(self, message: str):
        print(f"{TOOL}: {message} (see --help)", file=sys.stderr)
        sys.exit(2)


def main(argv=None) -> int:
    """The command: 0 done, 2 bad input (one line on stderr)."""
    ap = _Parser(prog="secoc_keys.py", description=__doc__.splitlines()[0],
                 epilog="The file is secret: keep it out of the repository (.gitignore holds *.keys.toml "
                        "and secoc_keys.toml).")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
    gen = sub.add_parser("generate", help="write a fresh key file (random keys, mode 0600)",
                         description="Write a fresh key file OUT: one random AES-128 key per secured DBC message, "
                                     "written atomically with mode 0600.")
    gen.add_argument("out", metavar="OUT", help="the key file to write")
    gen.add_argument("--force", action="store_true", help="replace OUT if it exists")
    chk = sub.add_parser("check", help="load a key file and report whether it is valid",
                         description="Load the key file FILE strictly against the DBC; print one line.")
    chk.add_argument("file", metavar="FILE", help="the key file to check")
    for p in (gen, chk):
        p.add_argument("--dbc", default=str(DEFAULT_DBC), help="the DBC naming the messages (default: %(default)s)")
    a = ap.parse_args(argv)
    try:
        if a.command == "generate":
            keys = generate(a.out, a.dbc, overwrite=a.force)
            print(f"{TOOL}: {a.out}: {len(keys)} keys written (mode 0600)")
        else:
            keys = load(a.file, a.dbc)
            print(f"{TOOL}: {a.file}: {len(keys)} keys, ok")
    except KeyFileError as exc:
        print(f"{TOOL}: {exc}", file=sys.stderr)
        return 2
    return 0
