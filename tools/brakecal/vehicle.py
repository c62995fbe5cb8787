"""Load a calibration source the way the generator does (headers first, then
the source, then the derived field values checked against the headers)."""

from __future__ import annotations

import hashlib
from pathlib import Path

from typing import Any

from . import crc, emit, fwcheck
from .cheaders import Struct, parse_struct
from .fields import Value, derive
from .source import Source, load

CALIB_HEADER = "firmware/brake_calib.h"
PLANT_HEADER = "host_sim/plant_params.h"


def repo_root() -> Path:
    return Path(__file__).resolve().parent.parent.parent


def load_headers(root: Path) -> tuple[Struct, Struct, list[emit.Provenance]]:
    calib = parse_struct(root / CALIB_HEADER, CALIB_HEADER, "brake_calib_t")
    plant = parse_struct(root / PLANT_HEADER, PLANT_HEADER, "plant_params_t")
    prov = [emit.Provenance(rel, hashlib.sha256((root / rel).read_bytes()).hexdigest())
            for rel in (CALIB_HEADER, PLANT_HEADER)]
    return calib, plant, prov


def list_counts(calib: Struct, plant: Struct) -> dict[tuple[str, str], tuple[int, str]]:
    out = {}
    for which, struct in (("calib", calib), ("plant", plant)):
        for f in struct.fields:
            if f.is_array:
                out[(which, f.name)] = (f.count, f"{f.count_expr} for {struct.typedef}.{f.name} in {struct.header}")
    return out


def compile_source(path: Path, display: str, calib: Struct, plant: Struct,
                   overrides: list[tuple[str, Any]] | None = None,
                   fw: tuple[Path, Path] | None = None) -> tuple[Source, dict[str, Value], dict[str, Value]]:
    """Validated source and the values of every calib and plant field
    (CalibError otherwise). overrides: --set pairs (source.parse_override).
    fw: (root, calib_check_tool) to run the firmware's own check on the result."""
    src = load(path, display, list_counts(calib, plant), overrides)
    cvals, pvals = derive(src)
    emit.check_against_struct({**cvals, crc.CRC_FIELD: Value(0, "vehicle.name")}, calib, src, "calib")
    crc.seal(calib, cvals)
    emit.check_against_struct(pvals, plant, src, "plant")
    if fw is not None:
        fwcheck.check(fw[0], fw[1], calib, cvals, src)
    return src, cvals, pvals


def load_vehicle(path: Path, display: str | None = None, root: Path | None = None
                 ) -> tuple[Source, dict[str, Value], dict[str, Value]]:
    root = root or repo_root()
    calib, plant, _ = load_headers(root)
    return compile_source(path, display or str(path), calib, plant)
