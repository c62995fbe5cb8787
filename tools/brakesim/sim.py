"""The SIL in this process: build/host/libbrakesim.so through ctypes.

    import brakesim
    s = brakesim.run(vehicle="ma2020", brake_z=0.35, v0_kmh=80, mu=0.85)
    s, tr = brakesim.run(brake_z=0.35, trace=True)      # tr["speed_mps"] ... numpy arrays
    brakesim.run(brake_z=0.35, set={"regen.max_torque_front_Nm": 150})  # --set KEY=VALUE

Every keyword is a `build/host/sil` option: `v0_kmh=80` is `--v0-kmh 80`,
`launch=True` is `--launch` (False or None: left out), a list repeats the
option (`fault=["mcp-zero@1", ...]`), `set={KEY: VALUE}` gives one
`--set KEY=VALUE` per key. The library runs the CLI's own code
(host_sim/sil_cli.h), so the options, their checks and their error lines are
the CLI's, and the summary is parsed from the very bytes `--summary-json`
writes. An error raises SimError with the CLI's one-line message.

One run at a time per process (a lock; the C side keeps its large buffers
static); nothing carries over from one run to the next.
"""

from __future__ import annotations

import ctypes
import io
import json
import os
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from brakeutil import paths

LIB_ENV = "BRAKESIM_LIB"
LIB_DEFAULT = paths.BUILD / "host" / "libbrakesim.so"
API_VERSION = 1
ERR_LEN = 1024


class SimError(Exception):
    """A run the CLI refuses or fails: str() is the CLI's line (`sil: ...`), .status its exit status."""

    def __init__(self, line: str, status: int = 2):
        super().__init__(line)
        self.line = line
        self.status = status


class _Result(ctypes.Structure):
    _fields_ = [
        ("status", ctypes.c_int),
        ("summary", ctypes.c_void_p),
        ("summary_len", ctypes.c_size_t),
        ("trace", ctypes.c_void_p),
        ("trace_len", ctypes.c_size_t),
        ("out", ctypes.c_void_p),
        ("diag", ctypes.c_void_p),
        ("calib_crc32", ctypes.c_uint32),
        ("err", ctypes.c_char * ERR_LEN),
    ]


@dataclass
class RunResult:
    summary: dict                 # the summary JSON, parsed
    summary_text: str             # ... and its text, byte for byte what --summary-json writes
    calib_crc32: int              # CRC-32 of the calibration the run used (after --strategy, --set ...)
    version: str                  # the library's software version (git describe at build time)
    out: str = ""                 # what the CLI prints on stdout
    warnings: list[str] = field(default_factory=list)   # the CLI's "sil: warning:" lines
    trace: dict | None = None     # column name -> numpy array, as the --trace-csv columns
    trace_text: str | None = None


_lock = threading.Lock()
_lib = None
_lib_path: Path | None = None


def library_path() -> Path:
    return Path(os.environ.get(LIB_ENV) or LIB_DEFAULT)


def _load():
    global _lib, _lib_path
    if _lib is not None:
        return _lib
    path = library_path()
    if not path.is_file():
        raise SimError(f"brakesim: {path}: no such library (make lib)")
    # Calibration sources are compiled by the generator, found from the checkout's root:
    # the running executable is python here, not build/host/sil.
    os.environ.setdefault("BRAKE_ROOT", str(paths.ROOT))
    lib = ctypes.CDLL(str(path))
    lib.brakesim_api_version.restype = ctypes.c_int
    lib.brakesim_version.restype = ctypes.c_char_p
    lib.brakesim_run.restype = ctypes.c_int
    lib.brakesim_run.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_char_p), ctypes.c_int,
                                 ctypes.POINTER(_Result)]
    lib.brakesim_result_free.argtypes = [ctypes.POINTER(_Result)]
    lib.brakesim_result_free.restype = None
    if lib.brakesim_api_version() != API_VERSION:
        raise SimError(f"brakesim: {path}: API version {lib.brakesim_api_version()}, expected {API_VERSION} "
                       f"(rebuild: make lib)")
    _lib, _lib_path = lib, path
    return lib


def version() -> str:
    """The software version libbrakesim was built from."""
    return _load().brakesim_version().decode()


def format_value(v: Any) -> str:
    """An option value as the CLI gets it: floats in their shortest exact form (repr), so the
    C side parses the very same double."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def option_name(key: str) -> str:
    """`v0_kmh` -> `--v0-kmh`, `battery_temp_C` -> `--battery-temp-c`."""
    return "--" + key.lower().replace("_", "-")


def cli_args(options: Mapping[str, Any]) -> list[str]:
    """The sil arguments for keyword options (see the module's text); order kept, `set` last."""
    args: list[str] = []
    sets = None
    for key, v in options.items():
        if key == "set":
            sets = v
            continue
        if v is None or v is False:
            continue
        name = option_name(key)
        if v is True:
            args.append(name)
        elif isinstance(v, (list, tuple)):
            for x in v:
                args += [name, format_value(x)]
        else:
            args += [name, format_value(v)]
    if sets:
        for k, v in sets.items():
            args += ["--set", f"{k}={format_value(v)}"]
    return args


def _text(p: int | None, n: int | None = None) -> str:
    if not p:
        return ""
    raw = ctypes.string_at(p, n) if n is not None else ctypes.string_at(p)
    return raw.decode("utf-8", errors="replace")


def parse_trace(text: str) -> dict:
    """The trace CSV's text -> {column: numpy array} (float64; empty arrays when no row)."""
    import numpy as np

    header, _, body = text.partition("\n")
    names = header.strip().split(",")
    if body.strip():
        data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
    else:
        data = np.empty((0, len(names)))
    return {name: data[:, i].copy() for i, name in enumerate(names)}


def run_args(args: list[str], trace: bool = False) -> RunResult:
    """Run `sil ARGS` in this process; SimError on an error (the CLI's line)."""
    lib = _load()
    argv_py = [str(paths.SIL), *args]
    argv = (ctypes.c_char_p * (len(argv_py) + 1))(*[a.encode() for a in argv_py], None)
    r = _Result()
    with _lock:
        status = lib.brakesim_run(len(argv_py), argv, 1 if trace else 0, ctypes.byref(r))
        try:
            err = r.err.decode("utf-8", errors="replace")
            diag = _text(r.diag)
            out = _text(r.out)
            summary_text = _text(r.summary, r.summary_len) if status == 0 else ""
            trace_text = _text(r.trace, r.trace_len) if status == 0 and r.trace else None
            crc = int(r.calib_crc32)
        finally:
            lib.brakesim_result_free(ctypes.byref(r))
    if status != 0:
        raise SimError(err or f"sil: exit status {status}", status)
    res = RunResult(summary=json.loads(summary_text), summary_text=summary_text, calib_crc32=crc,
                    version=lib.brakesim_version().decode(), out=out,
                    warnings=[ln for ln in diag.splitlines() if ln.strip()])
    if trace_text is not None:
        res.trace_text = trace_text
        res.trace = parse_trace(trace_text)
    return res


def run_full(trace: bool = False, **options: Any) -> RunResult:
    """As run(), with everything the library gives (RunResult)."""
    return run_args(cli_args(options), trace=trace)


def run(trace: bool = False, **options: Any):
    """One SIL run with the CLI's options as keywords: the summary dict, or (summary, trace)
    with trace=True (trace: {column: numpy array})."""
    res = run_full(trace=trace, **options)
    return (res.summary, res.trace) if trace else res.summary
