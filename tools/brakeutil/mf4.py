"""ASAM MDF 4 files of the SIL's traces and the LCM link's frames, written with asammdf.

unit_of(name) reads the unit from a column name's suffix, the house's naming rule (speed_mps ->
m/s, hyd_pressure_front_kPa -> kPa, motor_temp_front_C -> degC; no suffix: dimensionless, "").
write_groups() writes one channel group per (name, time, columns) with the units and a header
that names where the data came from: the vehicle, the calibration's source hash and CRC-32 and
the scenario, as ASAM common properties of the HD block's comment (readable by any MDF tool;
read_header() gives them back). Values are written as they were parsed: float64, or int64 for a
column whose every value was an integer in the CSV, so the file holds the trace exactly.
"""

from __future__ import annotations

import csv
import math
import xml.etree.ElementTree as ET

# Suffix -> unit; the longest match wins (_mNm before _Nm before _N).
UNIT_SUFFIXES = {
    "_s": "s", "_ms": "ms", "_us": "us",
    "_mps": "m/s", "_mmps": "mm/s", "_kmh": "km/h", "_mps2": "m/s^2", "_mmps2": "mm/s^2",
    "_radps": "rad/s", "_mradps": "mrad/s", "_rpm": "rpm",
    "_N": "N", "_Nm": "Nm", "_mNm": "mNm", "_kPa": "kPa",
    "_W": "W", "_kW": "kW", "_J": "J", "_kJ": "kJ", "_A": "A", "_mA": "mA", "_V": "V", "_mV": "mV",
    "_C": "degC", "_ddegC": "0.1 degC", "_pct": "%", "_permille": "permille", "_m": "m", "_um": "um",
    "_kg": "kg",
}
_BY_LENGTH = sorted(UNIT_SUFFIXES, key=len, reverse=True)


def unit_of(name: str) -> str:
    """The unit a column name carries in its suffix (case-sensitive), or "" (dimensionless)."""
    for suffix in _BY_LENGTH:
        if name.endswith(suffix) and len(name) > len(suffix):
            return UNIT_SUFFIXES[suffix]
    return ""


class Mf4Error(ValueError):
    """A trace that cannot be converted: the message names the file, line and field."""


def read_trace_csv(path: str) -> tuple[list[str], dict[str, list]]:
    """The columns of a SIL trace CSV (header row, numbers), as lists of int or float in file order."""
    try:
        fh = open(path, newline="", encoding="utf-8")
    except OSError as exc:
        raise Mf4Error(f"{path}: cannot read ({exc.strerror})") from None
    with fh:
        rows = csv.reader(fh)
        try:
            header = [h.strip() for h in next(rows)]
        except StopIteration:
            raise Mf4Error(f"{path}:1: header: empty file") from None
        if not header or header[0] != "time_s":
            raise Mf4Error(f"{path}:1: time_s: the first column must be time_s")
        cols: dict[str, list] = {h: [] for h in header}
        for lineno, row in enumerate(rows, 2):
            if len(row) != len(header):
                raise Mf4Error(f"{path}:{lineno}: row: {len(row)} fields, the header has {len(header)}")
            for name, text in zip(header, row):
                text = text.strip()
                try:
                    v = int(text) if text.lstrip("-").isdigit() else float(text)
                except ValueError:
                    raise Mf4Error(f"{path}:{lineno}: {name}: not a number ({text[:40]!r})") from None
                if isinstance(v, float) and not math.isfinite(v):
                    raise Mf4Error(f"{path}:{lineno}: {name}: not finite ({text[:40]!r})")
                cols[name].append(v)
    return header, cols


def _array(values: list):
    import numpy as np
    if all(isinstance(v, int) for v in values):
        return np.array(values, dtype=np.int64)
    return np.array(values, dtype=np.float64)


def header_comment(description: str, props: dict[str, str]) -> str:
    root = ET.Element("HDcomment")
    ET.SubElement(root, "TX").text = description
    common = ET.SubElement(root, "common_properties")
    for k, v in props.items():
        ET.SubElement(common, "e", name=k).text = str(v)
    return ET.tostring(root, encoding="unicode")


def read_header(mdf) -> dict[str, str]:
    """The common properties of an MDF's header comment (what write_groups put there)."""
    root = ET.fromstring(mdf.header.comment)
    return {e.get("name"): (e.text or "") for e in root.iter("e")}


def write_groups(path: str, groups: list[tuple[str, list, dict[str, list]]], description: str,
                 props: dict[str, str], units: dict[str, str] | None = None) -> None:
    """groups: (group name, time_s values, {column: values}); units overrides unit_of per column.
    path is written as it is given (the caller makes it atomic)."""
    import numpy as np
    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    for gname, times, cols in groups:
        t = np.array(times, dtype=np.float64)
        sigs = []
        for name, values in cols.items():
            unit = (units or {}).get(name, unit_of(name))
            arr = _array(values) if not isinstance(values, np.ndarray) else values
            sigs.append(Signal(samples=arr, timestamps=t, name=name, unit=unit))
        if sigs:
            mdf.append(sigs, comment=gname, common_timebase=True)
    mdf.header.comment = header_comment(description, props)
    mdf.header.author = props.get("tool", "")
    mdf.header.project = "regenerative brake controller"
    mdf.header.subject = props.get("vehicle", "")
    mdf.save(path, overwrite=True, compression=2)
    mdf.close()
