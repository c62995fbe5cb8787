"""The A2L (ASAM MCD-2 MC 1.7) of an ECU image: every field of the calibration
field table (tables/generated/calib_fields.c, the one the calibration images
are made from) as a CHARACTERISTIC (VALUE, CURVE or MAP; AXIS_PTS for the
table axes) at the working page of the XCP slave (firmware/calpage.h), and the
controller's outputs, the inputs it received and its key state as
MEASUREMENTs, at the addresses of the linked ELF.

Addresses are the symbol of the board's application (vcu_app in the VCU image,
ecu_run in build/host/brake_ecu, whose first member is the application) from
`nm`, plus member offsets computed by the compiler of that image: a tiny C
file of `char a2l_off_<i>[1 + offsetof(app_t, <member>)]` is compiled with the
image's compiler and flags, and `nm -S` gives each array's size. Its
_Static_asserts also check every member's size against the type written here.

Conversions follow the unit in each name (docs/CALIBRATION.md): _q15 is
raw / 32768, _milli and _mNm raw / 1000, _permille raw / 10 in %, _us raw / 1000
in ms, and so on (UNITS); enumerations get a COMPU_VTAB (brakecal.fields'
CALIB_ENUMS, mode.h's BRAKE_MODE_*), flags one of false / true.
"""

from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .fields import CALIB_ENUMS

FIELDS_C = "tables/generated/calib_fields.c"
CALIB_H = "firmware/brake_calib.h"
IO_H = "firmware/brake_io.h"
MODE_H = "firmware/mode.h"
INCLUDES = ["firmware", "firmware/app", "hal", "tables/generated"]
GENERATOR = "tools/gen_a2l.py"

# C type -> (A2L data type, size, min, max)
CTYPES = {
    "bool": ("UBYTE", 1, 0, 1),
    "char": ("UBYTE", 1, 0, 255),
    "uint8_t": ("UBYTE", 1, 0, 255),
    "uint16_t": ("UWORD", 2, 0, 65535),
    "uint32_t": ("ULONG", 4, 0, 4294967295),
    "int32_t": ("SLONG", 4, -2147483648, 2147483647),
}
FIELD_TYPES = {"CALIB_FIELD_U8": "uint8_t", "CALIB_FIELD_U16": "uint16_t", "CALIB_FIELD_U32": "uint32_t",
               "CALIB_FIELD_I32": "int32_t", "CALIB_FIELD_CHAR": "char"}

# Name suffix -> (COMPU_METHOD name, physical = raw x factor, unit); longest first.
UNITS = [
    ("_mNm_per_s", "CM_mNm_per_s", 1e-3, "Nm/s"),
    ("_mN_per_kPa", "CM_mN_per_kPa", 1e-3, "N/kPa"),
    ("_kPa_per_s", "CM_kPa_per_s", 1.0, "kPa/s"),
    ("_mmps2", "CM_mmps2", 1e-3, "m/s^2"),
    ("_mradps", "CM_mradps", 1e-3, "rad/s"),
    ("_mmps", "CM_mmps", 1e-3, "m/s"),
    ("_umps", "CM_umps", 1e-6, "m/s"),
    ("_permille", "CM_permille", 0.1, "%"),
    ("_milli", "CM_milli", 1e-3, "-"),
    ("_q15", "CM_q15", 1.0 / 32768.0, "-"),
    ("_mNm", "CM_mNm", 1e-3, "Nm"),
    ("_mN", "CM_mN", 1e-3, "N"),
    ("_kPa", "CM_kPa", 1.0, "kPa"),
    ("_Pa", "CM_Pa", 1e-3, "kPa"),
    ("_N", "CM_N", 1.0, "N"),
    ("_um", "CM_um", 1e-6, "m"),
    ("_us", "CM_us", 1e-3, "ms"),
    ("_ms", "CM_ms", 1.0, "ms"),
    ("_rpm", "CM_rpm", 1.0, "rpm"),
    ("_W", "CM_W", 1.0, "W"),
    ("_mA", "CM_mA", 1e-3, "A"),
    ("_mV", "CM_mV", 1e-3, "V"),
]
IDENTITY = ("CM_identity", 1.0, "")

# Table axes: value array -> its axis arrays (x, then y for a MAP). The
# efficiency map is [speed * FORCE_POINTS + force]: for each speed (x) all
# forces (y) in a row, so its values are stored COLUMN_DIR.
AXES = {
    "curve_i_front_share_q15": ["curve_i_z_q15"],
    "demand_mcp_z_q15": ["demand_mcp_kPa"],
    "demand_pedal_z_q15": ["demand_pedal_permille"],
    "env_torque_front_mNm": ["env_speed_rpm"],
    "env_torque_rear_mNm": ["env_speed_rpm"],
    "eff_q_rear_q15": ["eff_q_speed_mmps", "eff_q_force_N"],
}
# Written by the generator or given to the board at start-up: a tool may
# read them only (firmware/calpage.h CALPAGE_WRITE_FIRST .. _END).
READ_ONLY = {"name", "source_hash", "tick_us", "crc32"}

# Controller state measured besides its outputs and inputs: member path in
# brake_ctrl_t, C type, count, description.
CTRL_SIGNALS = [
    ("mode", "uint8_t", 1, "operating mode of the last tick (mode.h)"),
    ("regen.front_mNm", "int32_t", 1, "commanded front regen torque magnitude (slew state)"),
    ("regen.rear_mNm", "int32_t", 1, "commanded rear regen torque magnitude (slew state)"),
    ("hyd.p_front_kPa", "int32_t", 1, "commanded front pressure (slew state)"),
    ("hyd.p_rear_kPa", "int32_t", 1, "commanded rear pressure (slew state)"),
    ("hyd.regen_drop_filt_mN", "int32_t", 1, "low-passed regen lost per tick while it ramps out (make-up lead)"),
    ("applied.motor_front_mN", "int32_t", 1, "modelled regen tyre force, front"),
    ("applied.motor_rear_mN", "int32_t", 1, "modelled regen tyre force, rear"),
    ("applied.p_front_Pa", "int32_t", 1, "modelled circuit pressure, front"),
    ("applied.p_rear_Pa", "int32_t", 1, "modelled circuit pressure, rear"),
    ("abs.v_ref_umps", "int32_t", 1, "vehicle speed reference of the ABS"),
    ("abs.active_mask", "uint8_t", 1, "wheels under slip control (bit BRAKE_WHEEL_*)"),
    ("abs.cap_kPa", "int32_t", 4, "ABS pressure cap per wheel (FL, FR, RL, RR)"),
    ("abs.p_est_kPa", "int32_t", 4, "modelled wheel pressure per wheel"),
    ("monitor.diag.active_mask", "uint32_t", 1, "diagnostics active (bit DIAG_ID_*)"),
    ("monitor.diag.latched_mask", "uint32_t", 1, "diagnostics latched (bit DIAG_ID_*)"),
    ("monitor.wheel_lost_mask", "uint8_t", 1, "wheel speed sensors dropped out (bit BRAKE_WHEEL_*)"),
    ("monitor.self_check_failed", "bool", 1, "last tick's curve-I self-check failed"),
    ("monitor.torque.cmd_mNm", "int32_t", 2, "torque requests that left last tick (front, rear)"),
    ("monitor.torque.model_mNm", "int32_t", 2, "torque monitor's predicted delivered torque (front, rear)"),
]
APP_SIGNALS = [
    ("ticks", "uint32_t", 1, "control ticks since start-up: +1 per DAQ sample, a gap is a lost sample"),
    ("now_us", "uint32_t", 1, "time of the last tick"),
]


class A2lError(Exception):
    pass


@dataclass
class Member:
    name: str
    ctype: str
    count: int
    desc: str


def _defines(text: str) -> dict[str, int]:
    out = {}
    for m in re.finditer(r"^\s*#\s*define\s+(\w+)\s+\(?\s*(\d+)[uU]?\s*\)?", text, flags=re.M):
        out[m.group(1)] = int(m.group(2))
    return out


def parse_members(path: Path, typedef: str, defines: dict[str, int]) -> list[Member]:
    """Members of `typedef struct {...} typedef;` with their trailing comments."""
    text = path.read_text(encoding="utf-8")
    m = re.search(r"typedef\s+struct\s*\{((?:(?!typedef).)*?)\}\s*" + re.escape(typedef) + r"\s*;", text, flags=re.S)
    if not m:
        raise A2lError(f"{path}: {typedef} not found")
    out = []
    for line in m.group(1).splitlines():
        mm = re.match(r"^\s*(\w+)\s+(\w+)\s*(?:\[\s*(\w+)\s*\])?\s*;\s*(?:/\*\s*(.*?)\s*(?:\*/)?)?$", line)
        if not mm:
            continue
        ctype, name, size, desc = mm.groups()
        if ctype not in CTYPES:
            raise A2lError(f"{path}: {typedef}.{name}: unsupported type {ctype}")
        count = 1 if size is None else (int(size) if size.isdigit() else defines[size])
        out.append(Member(name, ctype, count, (desc or "").replace('"', "'")))
    return out


def calib_fields(root: Path) -> list[tuple[str, str, int]]:
    """(field, C type, count) of every calibration row of the field table."""
    rows = re.findall(r'\{"calib\.(\w+)",\s*CALIB_FIELD_IN_CALIB,\s*(\w+),\s*(\w+),', (root / FIELDS_C).read_text())
    defs = _defines((root / CALIB_H).read_text())
    out = []
    for name, t, n in rows:
        out.append((name, FIELD_TYPES[t], int(n) if n.isdigit() else defs[n]))
    if not out:
        raise A2lError(f"{FIELDS_C}: no calibration rows")
    return out


def unit_of(name: str) -> tuple[str, float, str]:
    for suffix, cm, factor, unit in UNITS:
        if name.endswith(suffix):
            return cm, factor, unit
    return IDENTITY


def _nm_sizes(nm: list[str], obj: Path) -> dict[str, int]:
    out = subprocess.run(nm + ["-S", "--defined-only", str(obj)], capture_output=True, text=True, check=True).stdout
    sizes = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3].startswith("a2l_off_"):
            sizes[parts[3]] = int(parts[1], 16)
    return sizes


def member_offsets(root: Path, cc: list[str], nm: list[str], exprs: list[tuple[str, str, int]]) -> list[int]:
    """offsetof(app_t, expr) for each (expr, C type, count), compiled with cc
    (the image's compiler and flags), with each member's size checked."""
    lines = ["#include <stddef.h>", "#include <stdbool.h>", "#include <stdint.h>", '#include "app.h"']
    for i, (expr, ctype, count) in enumerate(exprs):
        lines.append(f"char a2l_off_{i}[1u + offsetof(app_t, {expr})];")
        lines.append(f"_Static_assert(sizeof(((app_t *)0)->{expr}) == sizeof({ctype}) * {count}u, \"{expr}\");")
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "a2l_offsets.c"
        obj = Path(tmp) / "a2l_offsets.o"
        src.write_text("\n".join(lines) + "\n")
        cmd = cc + ["-std=c11", "-c"] + [f"-I{root / d}" for d in INCLUDES] + [str(src), "-o", str(obj)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise A2lError("offset helper did not compile:\n" + r.stderr)
        sizes = _nm_sizes(nm, obj)
    return [sizes[f"a2l_off_{i}"] - 1 for i in range(len(exprs))]


def symbol_address(nm: list[str], elf: Path, symbol: str) -> int:
    out = subprocess.run(nm + ["--defined-only", str(elf)], capture_output=True, text=True, check=True).stdout
    found = [int(p[0], 16) for p in (ln.split() for ln in out.splitlines()) if len(p) == 3 and p[2] == symbol]
    if len(found) != 1:
        raise A2lError(f"{elf}: symbol {symbol} found {len(found)} times")
    return found[0]


def _fmt(x: float) -> str:
    return repr(float(x))


def _limits(ctype: str, factor: float, count_q15_share: bool) -> tuple[float, float]:
    lo, hi = CTYPES[ctype][2], CTYPES[ctype][3]
    if count_q15_share:
        return 0.0, 1.0
    return lo * factor, hi * factor


class Writer:
    def __init__(self) -> None:
        self.compu: dict[str, str] = {}
        self.vtabs: dict[str, str] = {}
        self.layouts: dict[str, str] = {}
        self.chars: list[str] = []
        self.axes: list[str] = []
        self.meas: list[str] = []

    def linear(self, cm: str, factor: float, unit: str) -> str:
        if cm not in self.compu:
            fmt = "%12.6" if factor < 1.0 else "%12.0"
            self.compu[cm] = (f'    /begin COMPU_METHOD {cm} "raw x {factor:g}"\n      LINEAR "{fmt}" "{unit}"\n'
                              f"      COEFFS_LINEAR {_fmt(factor)} 0.0\n    /end COMPU_METHOD\n")
        return cm

    def verbal(self, name: str, items: list[tuple[int, str]]) -> str:
        cm = f"CM_{name}"
        if cm not in self.compu:
            vt = f"VT_{name}"
            pairs = " ".join(f'{n} "{s}"' for n, s in items)
            self.vtabs[vt] = f'    /begin COMPU_VTAB {vt} "{name}" TAB_VERB {len(items)}\n      {pairs}\n    /end COMPU_VTAB\n'
            self.compu[cm] = (f'    /begin COMPU_METHOD {cm} "{name}"\n      TAB_VERB "%.0" ""\n'
                              f"      COMPU_TAB_REF {vt}\n    /end COMPU_METHOD\n")
        return cm

    def layout(self, kind: str, dtype: str, index_mode: str = "ROW_DIR") -> str:
        name = f"RL_{kind}_{dtype}"
        if name not in self.layouts:
            if kind == "AXIS":
                body = f"      AXIS_PTS_X 1 {dtype} INDEX_INCR DIRECT\n"
            else:
                body = f"      FNC_VALUES 1 {dtype} {index_mode} DIRECT\n"
            self.layouts[name] = f"    /begin RECORD_LAYOUT {name}\n{body}    /end RECORD_LAYOUT\n"
        return name


def _calib_conversion(w: Writer, name: str, ctype: str) -> tuple[str, float, float]:
    enum = sorted({(e.number, key[1]) for key, e in CALIB_ENUMS.items() if key[0] == name})
    if enum:
        return w.verbal(name, enum), float(enum[0][0]), float(enum[-1][0])
    cm, factor, unit = unit_of(name)
    lo, hi = _limits(ctype, factor, cm == "CM_q15")
    return w.linear(cm, factor, unit), lo, hi


def _meas_conversion(w: Writer, name: str, ctype: str, modes: list[tuple[int, str]]) -> tuple[str, float, float]:
    leaf = name.rsplit(".", 1)[-1]
    if ctype == "bool":
        return w.verbal("bool", [(0, "false"), (1, "true")]), 0.0, 1.0
    if leaf == "mode":
        return w.verbal("mode", modes), float(modes[0][0]), float(modes[-1][0])
    cm, factor, unit = unit_of(leaf)
    lo, hi = _limits(ctype, factor, False)
    return w.linear(cm, factor, unit), lo, hi


def build(root: Path, elf: Path, symbol: str, name: str, cc: list[str], nm: list[str]) -> str:
    calib_defs = _defines((root / CALIB_H).read_text())
    io_defs = _defines((root / IO_H).read_text())
    calib_desc = {m.name: m.desc for m in parse_members(root / CALIB_H, "brake_calib_t", calib_defs)}
    fields = calib_fields(root)
    outputs = parse_members(root / IO_H, "brake_outputs_t", io_defs)
    inputs = parse_members(root / IO_H, "brake_inputs_t", io_defs)
    modes = sorted((int(v), k[len("BRAKE_MODE_"):]) for k, v in _defines((root / MODE_H).read_text()).items()
                   if k.startswith("BRAKE_MODE_"))

    exprs = [("cal.working", "brake_calib_t", 1)]
    exprs += [(f"cal.working.{f}", t, n) for f, t, n in fields]
    meas = [(f"out.{m.name}", f"out.{m.name}", m.ctype, m.count, m.desc) for m in outputs]
    meas += [(f"in.{m.name}", f"ecu.last.{m.name}", m.ctype, m.count, m.desc) for m in inputs]
    meas += [(f"ctrl.{p}", f"ecu.ctrl.{p}", t, n, d) for p, t, n, d in CTRL_SIGNALS]
    meas += [(f"app.{p}", p, t, n, d) for p, t, n, d in APP_SIGNALS]
    exprs += [(expr, t, n) for _, expr, t, n, _ in meas]
    offs = member_offsets(root, cc, nm, exprs)
    base = symbol_address(nm, elf, symbol)
    page = base + offs[0]
    cal_offs = offs[1:1 + len(fields)]
    meas_offs = offs[1 + len(fields):]

    w = Writer()
    axis_of = {a for axes in AXES.values() for a in axes}
    by_name = {f: (t, n, o) for (f, t, n), o in zip(fields, cal_offs)}
    for f, t, n in fields:
        ctype_size = CTYPES[t][1]
        addr = base + by_name[f][2]
        if by_name[f][2] - offs[0] + n * ctype_size > 4 * (1 << 20):
            raise A2lError(f"calib.{f}: offset out of the page")
        dtype = CTYPES[t][0]
        desc = calib_desc.get(f, "") or f
        key = f"calib.{f}"
        ro = "      READ_ONLY\n" if f in READ_ONLY else ""
        if t == "char":
            w.chars.append(f'    /begin CHARACTERISTIC {key} "{desc}"\n      ASCII 0x{addr:X} {w.layout("VALUE", "UBYTE")}'
                           f" 0 NO_COMPU_METHOD 0 255\n      MATRIX_DIM {n} 1 1\n{ro}    /end CHARACTERISTIC\n")
            continue
        conv, lo, hi = _calib_conversion(w, f, t)
        if f in axis_of:
            w.axes.append(f'    /begin AXIS_PTS {key} "{desc}"\n      0x{addr:X} NO_INPUT_QUANTITY '
                          f"{w.layout('AXIS', dtype)} 0 {conv} {n} {_fmt(lo)} {_fmt(hi)}\n{ro}    /end AXIS_PTS\n")
            continue
        if n == 1:
            w.chars.append(f'    /begin CHARACTERISTIC {key} "{desc}"\n      VALUE 0x{addr:X} {w.layout("VALUE", dtype)}'
                           f" 0 {conv} {_fmt(lo)} {_fmt(hi)}\n{ro}    /end CHARACTERISTIC\n")
            continue
        axes = AXES.get(f)
        if axes is None:
            raise A2lError(f"calib.{f}: an array with no axis in AXES (add it, or its axis)")
        descrs = []
        for ax in axes:
            at, an, _ = by_name[ax]
            aconv, alo, ahi = _calib_conversion(w, ax, at)
            descrs.append(f"      /begin AXIS_DESCR COM_AXIS NO_INPUT_QUANTITY {aconv} {an} {_fmt(alo)} {_fmt(ahi)}\n"
                          f"        AXIS_PTS_REF calib.{ax}\n      /end AXIS_DESCR\n")
        if len(axes) == 1:
            kind, layout = "CURVE", w.layout("CURVE", dtype)
        else:
            kind, layout = "MAP", w.layout("MAP", dtype, "COLUMN_DIR")
        want = 1
        for ax in axes:
            want *= by_name[ax][1]
        if want != n:
            raise A2lError(f"calib.{f}: {n} values, its axes make {want}")
        w.chars.append(f'    /begin CHARACTERISTIC {key} "{desc}"\n      {kind} 0x{addr:X} {layout} 0 {conv} '
                       f"{_fmt(lo)} {_fmt(hi)}\n" + "".join(descrs) + f"{ro}    /end CHARACTERISTIC\n")

    for (key, _, t, n, d), off in zip(meas, meas_offs):
        conv, lo, hi = _meas_conversion(w, key, t, modes)
        dim = f"      MATRIX_DIM {n} 1 1\n" if n > 1 else ""
        w.meas.append(f'    /begin MEASUREMENT {key} "{d or key}"\n      {CTYPES[t][0]} {conv} 0 0 {_fmt(lo)} {_fmt(hi)}\n'
                      f"      ECU_ADDRESS 0x{base + off:X}\n{dim}    /end MEASUREMENT\n")

    page_size = 0
    for f, t, n in fields:
        page_size = max(page_size, by_name[f][2] - offs[0] + n * CTYPES[t][1])
    out = [f"/* DO NOT EDIT: generated by {GENERATOR} from {elf.name} ({symbol}) and {FIELDS_C}. */\n",
           "ASAP2_VERSION 1 71\n",
           f'/begin PROJECT {name} "regenerative brake controller: {name}"\n',
           f'  /begin HEADER "XCP slave firmware/xcp.h; GET_ID answers {name}"\n    VERSION "1"\n  /end HEADER\n',
           f'  /begin MODULE {name} "calibration {symbol}.cal.working, measurements {symbol}"\n',
           '    /begin MOD_COMMON ""\n      BYTE_ORDER MSB_LAST\n      ALIGNMENT_BYTE 1\n      ALIGNMENT_WORD 2\n'
           "      ALIGNMENT_LONG 4\n    /end MOD_COMMON\n",
           '    /begin MOD_PAR ""\n',
           f'      /begin MEMORY_SEGMENT calibration "working page (RAM, page 0) over the linked reference (page 1)"\n'
           f"        DATA RAM INTERN 0x{page:X} 0x{page_size:X} -1 -1 -1 -1 -1\n      /end MEMORY_SEGMENT\n",
           "    /end MOD_PAR\n"]
    out += list(w.compu.values()) + list(w.vtabs.values()) + list(w.layouts.values())
    out += w.axes + w.chars + w.meas
    out += ["  /end MODULE\n", "/end PROJECT\n"]
    return "".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--elf", required=True, type=Path)
    ap.add_argument("--symbol", required=True, help="the application's symbol (vcu_app, ecu_run)")
    ap.add_argument("--name", required=True, help="PROJECT / MODULE name, the XCP slave's GET_ID answer")
    ap.add_argument("--cc", required=True, help="the image's compiler and target flags")
    ap.add_argument("--nm", default="nm")
    ap.add_argument("--out", required=True, type=Path)
    a = ap.parse_args(argv)
    root = Path(__file__).resolve().parent.parent.parent
    try:
        text = build(root, a.elf, a.symbol, a.name, shlex.split(a.cc), shlex.split(a.nm))
    except (A2lError, subprocess.CalledProcessError, OSError, KeyError) as exc:
        print(f"{GENERATOR}: {exc}", file=sys.stderr)
        return 2
    from brakeutil.files import write_atomic
    write_atomic(a.out, text)
    return 0
