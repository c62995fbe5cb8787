"""The firmware's own check of a compiled calibration: the brake_calib_t
bytes (brakecal.crc.image_bytes) through build/host/calib_check_tool, which
runs firmware/calib_check.c's calib_check_image and calib_check_field on
them. A refusal comes back as the refused member's offset; this module names
the member, the source key it was computed from and the firmware's limit
where calib_check.h states one, as the one CalibError line of the tools.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from . import crc
from .cheaders import Struct, parse_defines
from .errors import CalibError
from .fields import Value
from .source import Source

TOOL_REL = "build/host/calib_check_tool"
TOOL_ENV = "BRAKE_CALIB_CHECK_TOOL"
CHECK_HEADER = "firmware/calib_check.h"
WHERE = "(firmware check)"


def find_tool(root: Path, given: str | None) -> Path:
    """--calib-check-tool, else $BRAKE_CALIB_CHECK_TOOL, else <root>/build/host/calib_check_tool."""
    for cand in (given, os.environ.get(TOOL_ENV) or None, str(root / TOOL_REL)):
        if cand:
            p = Path(cand)
            if p.is_file() and os.access(p, os.X_OK):
                return p
            if cand == given:
                raise CalibError(WHERE, "--calib-check-tool", f"{cand} is not an executable file")
    raise CalibError(WHERE, TOOL_REL, "not built: run `make build/host/calib_check_tool` (the generator runs "
                     "the firmware's calib_check on every calibration), or pass --calib-check-tool")


def offsets(calib: Struct) -> list[tuple[int, str]]:
    """(offset, member) of every member, laid out as brakecal.crc.layout lays them."""
    out, at = [], 0
    for f in calib.fields:
        size = 1 if f.ctype == "char" else crc._size(f.ctype)
        at += -at % size
        out.append((at, f.name))
        at += size * f.count
    return out


def member_at(calib: Struct, offset: int) -> str | None:
    for at, name in offsets(calib):
        if at == offset:
            return name
    return None


def _limits(root: Path) -> dict[str, int]:
    try:
        return parse_defines(root / CHECK_HEADER)
    except OSError:
        return {}


def _why(member: str, cvals: dict[str, Value], lim: dict[str, int]) -> str:
    """The firmware's rule for member, in words, where calib_check.h gives its limit."""
    v = cvals[member].value
    bounds = {
        "tick_us": ("CALIB_CHECK_TICK_MIN_us", "CALIB_CHECK_TICK_MAX_us"),
        "hyd_tau_us": (None, "CALIB_CHECK_LAG_MAX_us"),
        "motor_tau_us": (None, "CALIB_CHECK_LAG_MAX_us"),
        "abs_predict_us": (None, "CALIB_CHECK_LAG_MAX_us"),
        "hyd_lag_comp_us": (None, "CALIB_CHECK_LAG_MAX_us"),
        "demand_hold_us": (None, "CALIB_CHECK_DEMAND_HOLD_MAX_us"),
    }
    if member in bounds and bounds[member][1] in lim:
        lo, hi = bounds[member]
        names = f"{lo} .. {hi}" if lo else f"at most {hi}"
        return f"-> {member} = {v} outside [{lim.get(lo, 0) if lo else 0}, {lim[hi]}] us ({names}, {CHECK_HEADER})"
    if member == "beta_b_q15":
        shares = cvals["curve_i_front_share_q15"].value
        zs = cvals["curve_i_z_q15"].value
        z_on = cvals["z_emergency_on_q15"].value
        need = max(sh for z, sh in zip(zs, shares) if z <= z_on)
        return (f"outside [{need / 32768:.4f}, 1): below curve I's front share up to z_emergency_on "
                f"(the hydraulic line would brake the rear above curve I)")
    if member == "hyd_pressure_max_kPa":
        return ("-> hyd_pressure_max_kPa = {v} is not a multiple of ABS_CAP_STEP_kPa (4 kPa) in (0, ABS_CAP_MAX_kPa "
                "16380 kPa]: VCU_ABS_REQ's cap signal (firmware/abs.h)").format(v=v)
    return f"-> {member} = {_short(v)}"


def answer(tool: Path, data: bytes) -> tuple[int, str]:
    """(exit status, answer line) of the tool on the bytes of one brake_calib_t."""
    try:
        r = subprocess.run([str(tool), "-"], input=data, capture_output=True, timeout=60)
    except OSError as exc:
        raise CalibError(WHERE, str(tool), f"cannot run ({exc.strerror})") from None
    return r.returncode, r.stdout.decode("utf-8", "replace").strip()


def check(root: Path, tool: Path, calib: Struct, cvals: dict[str, Value], src: Source) -> None:
    """CalibError (one line, naming the source key) unless the firmware accepts cvals."""
    data = crc.image_bytes(calib, cvals)
    status, out = answer(tool, data)
    if status == 0 and out == "ok":
        return
    if out.startswith("error: expected"):
        raise CalibError(WHERE, str(tool), f"built for another brake_calib_t ({out[7:]}; this header's is "
                         f"{len(data)}): rebuild it with `make build/host/calib_check_tool`")
    if out.startswith("field "):
        member = member_at(calib, int(out.split()[1]))
        if member is None:
            raise CalibError(WHERE, str(tool), f"refused a member at offset {out.split()[1]} this header does not have")
        v = cvals[member]
        typed = _source_value(src, v.key)
        raise src.err(v.key, f"{typed}{_why(member, cvals, _limits(root))}: refused by the firmware's calib_check")
    if out.startswith("image "):
        raise CalibError(src.display, f"calib.{out.split()[1]}", "the compiled image fails the firmware's image check")
    raise CalibError(WHERE, str(tool), f"unexpected answer {out[:80]!r} (status {status})")


def _source_value(src: Source, key: str) -> str:
    sec, _, name = key.partition(".")
    try:
        v = src.values[sec][name]
    except KeyError:
        return ""
    if isinstance(v, list):
        return ""
    return f"{v!r} "


def _short(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(str(getattr(x, "number", x)) for x in v[:4]) + (", ...]" if len(v) > 4 else "]")
    return str(getattr(v, "number", v))
