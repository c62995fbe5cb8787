"""Facts the documents take from the C sources instead of repeating them:
the diagnostics table (firmware/diag.h ids and comments, firmware/diag.c
rows), the E2E timeout (firmware/e2e.h, firmware/can_msgs.h), the
controller tick of the generated calibrations, numeric #defines of a
header, and the fault kinds the SIL and its links inject (host_sim/sil.c,
host_sim/link.c). One parser for every tool, so a document generated from
it cannot say something the firmware does not do. Raises FirmwareError
(one line) when a source does not have the expected shape."""

from __future__ import annotations

import re
from pathlib import Path

from brakeutil import paths


class FirmwareError(Exception):
    pass


def _read(root: Path, rel: str) -> str:
    p = Path(root) / rel
    try:
        return p.read_text(encoding="utf-8")
    except OSError as exc:
        raise FirmwareError(f"{rel}: {exc.strerror or exc}") from None


def defines(root: Path, rel: str) -> dict[str, int]:
    """Integer #defines of a C source: NAME -> value, for `#define NAME 123u`
    and `#define NAME (-123)` forms (shifts and expressions are left out)."""
    text = _read(root, rel)
    out = {}
    for m in re.finditer(r"^#define\s+(\w+)\s+\(?(-?\d+)[uU]?\)?\s*(?:/\*.*)?$", text, re.M):
        out[m.group(1)] = int(m.group(2))
    return out


def diag_ids(root: Path = paths.ROOT) -> dict[str, int]:
    """DIAG_ID_* names of firmware/diag.h and their values, DIAG_ID_COUNT left out."""
    h = _read(root, "firmware/diag.h")
    ids = {m.group(1): int(m.group(2)) for m in re.finditer(r"^#define (DIAG_ID_\w+) (\d+)u", h, re.M)}
    ids.pop("DIAG_ID_COUNT", None)
    return ids


def diag_table(root: Path = paths.ROOT) -> list[dict]:
    """The faults of firmware/diag.h / diag.c, by id: id, name, what (the
    header's comment), severity, reaction (names joined by ' + '),
    reactions (list), latched, debounce and heal (ticks)."""
    h = _read(root, "firmware/diag.h")
    ids = diag_ids(root)
    m = re.search(r"^#define DIAG_ID_COUNT (\d+)u", h, re.M)
    if m is None:
        raise FirmwareError("firmware/diag.h: no DIAG_ID_COUNT")
    count = int(m.group(1))
    if sorted(ids.values()) != list(range(count)):
        raise FirmwareError(f"firmware/diag.h: ids {sorted(ids.values())} are not 0..DIAG_ID_COUNT-1 ({count})")
    comments = {m.group(1): m.group(2).strip()
                for m in re.finditer(r"^#define (DIAG_ID_\w+) \d+u\s*/\* (.*?) \*/", h, re.M)}
    c = _read(root, "firmware/diag.c")
    rows = []
    for name, num in sorted(ids.items(), key=lambda kv: kv[1]):
        m = re.search(r"\[" + name + r"\]\s*=\s*\{(.*?)\},", c, re.S)
        if m is None:
            raise FirmwareError(f"firmware/diag.c: no table entry for {name}")
        fields = [f.strip() for f in re.sub(r"\s+", " ", m.group(1)).split(",")]
        if len(fields) != 6 or fields[0] != name or fields[3] not in ("true", "false"):
            raise FirmwareError(f"firmware/diag.c: entry of {name} is not {{id, severity, reaction, latched, "
                                f"debounce, heal}}: {m.group(1).strip()}")
        try:
            debounce, heal = int(fields[4].rstrip("uU")), int(fields[5].rstrip("uU"))
        except ValueError:
            raise FirmwareError(f"firmware/diag.c: {name}: debounce/heal not integers: {fields[4]}, {fields[5]}") \
                from None
        reactions = [r.strip().replace("DIAG_REACT_", "").lower() for r in fields[2].split("|")]
        rows.append({"id": num, "name": name, "what": comments.get(name, ""),
                     "severity": fields[1].replace("DIAG_SEV_", "").lower(),
                     "reaction": " + ".join(reactions), "reactions": reactions,
                     "latched": fields[3] == "true", "debounce": debounce, "heal": heal})
    return rows


def tick_us(root: Path = paths.ROOT) -> int:
    """The controller period of the generated calibrations (tables/generated/calib_*.c
    `.tick_us`); every calibration must give the same one."""
    found = {}
    for p in sorted((Path(root) / "tables" / "generated").glob("calib_*.c")):
        m = re.search(r"\.tick_us\s*=\s*(\d+)u", p.read_text(encoding="utf-8"))
        if m:
            found[p.name] = int(m.group(1))
    if not found:
        raise FirmwareError("tables/generated: no calibration with .tick_us")
    if len(set(found.values())) != 1:
        raise FirmwareError(f"tables/generated: calibrations differ in tick_us: {found}")
    return next(iter(found.values()))


def e2e_timeout_us(root: Path = paths.ROOT) -> int:
    """Time from a message's last valid frame to its timeout:
    E2E_TIMEOUT_PERIODS (firmware/e2e.h) x CAN_MSGS_PERIOD_US (firmware/can_msgs.h)."""
    e = defines(root, "firmware/e2e.h")
    c = defines(root, "firmware/can_msgs.h")
    try:
        return e["E2E_TIMEOUT_PERIODS"] * c["CAN_MSGS_PERIOD_US"]
    except KeyError as exc:
        raise FirmwareError(f"no #define {exc.args[0]} in firmware/e2e.h / can_msgs.h") from None


def sil_fault_kinds(root: Path = paths.ROOT) -> set[str]:
    """The --fault kinds the SIL accepts: the names of host_sim/sil.c's fault table."""
    text = _read(root, "host_sim/sil.c")
    kinds = set(re.findall(r"\[SIL_FAULT_\w+\]\s*=\s*\{\s*\"([a-z0-9-]+)\"", text))
    if not kinds:
        raise FirmwareError("host_sim/sil.c: no fault table ([SIL_FAULT_X] = {\"name\", ...})")
    return kinds


def link_fault_kinds(root: Path = paths.ROOT) -> set[str]:
    """The --link-fault kinds: the names of host_sim/link.c's link_fault_kind()."""
    text = _read(root, "host_sim/link.c")
    m = re.search(r"int link_fault_kind\(.*?\{(.*?)\n\}", text, re.S)
    if m is None:
        raise FirmwareError("host_sim/link.c: no link_fault_kind()")
    kinds = set(re.findall(r"\"([a-z0-9-]+)\"", m.group(1)))
    if not kinds:
        raise FirmwareError("host_sim/link.c: link_fault_kind() names no fault")
    return kinds
