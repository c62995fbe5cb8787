"""Fault matrix of the diagnostics table: every fault of
firmware/diag.c injected at z = 0.1, at z = 0.35 (from 80 km/h) and during
UDDS, each run against the same run without the fault.

  tools/fault_matrix.py [--sil build/host/sil] [--out build/fault_matrix] [--doc docs/FAULT_MATRIX.md] [--table-only]

A row passes when
- the fault is reported: its DIAG_ID bit is set in the controller's
  diag_active_mask (the SIL trace's diag_active column, VCU_DIAG_FAULTS on CAN);
- from 100 ms after detection on (for 1 s), the braking force the wheels apply
  (brakes and motors) is within 5 % of the controller's demand, beyond the
  tracking error the run without the fault has at the same tick (the
  hydraulics' own lag is not the fault's);
- the commanded distribution never goes above curve I (curve_i_violation_s 0).
A fault whose reaction pushes the hydraulics through (push_through: the
driver's demand lost) promises something else once its hold
(controller.demand_hold_s) is over: the wheels brake with the driver's own
master-cylinder pressure times the calipers' gains, whatever the held
demand; from 100 ms after the push-through on (for 1 s) the applied force is
judged against that, within the same 5 %.
Writes OUT/results.json and OUT/fault_matrix.md, replaces the block between
`<!-- fault-matrix:begin -->` and `<!-- fault-matrix:end -->` of DOC with the
runs and the one between `<!-- diag-table:begin -->` and
`<!-- diag-table:end -->` with the diagnostics table read from the firmware
(brakeutil.firmware; `--table-only` rewrites that block alone, without a
run), and exits 1 if a row fails, 2 (one line on stderr) if the SIL or a
cycle is missing or a run fails.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

from brakeutil import firmware, paths
from brakeutil.files import replace_block, write_atomic

ROOT = paths.ROOT
CYCLES_DIR = paths.CYCLES
DIAG_C = ROOT / "firmware" / "diag.c"
BEGIN, END = "<!-- fault-matrix:begin -->", "<!-- fault-matrix:end -->"
# The diagnostics table alone, written from the firmware without a run (--table-only).
TABLE_BEGIN, TABLE_END = "<!-- diag-table:begin -->", "<!-- diag-table:end -->"
TICK_S = 0.005
RECOVERY_S = 0.100           # required: back within 5 % of demand within 100 ms of detection
WINDOW_S = 1.0               # judged for this long after that
TOL_FRAC = 0.05              # required: within 5 % of demand
TOL_ABS_N = 1.0              # quantisation of the integer forces
V_MIN_MPS = 1.0              # below it the car is stopping: regen is out anyway, brakes only hold

SCENARIOS = {
    "z=0.10": ["--brake-z", "0.1", "--v0-kmh", "80"],
    "z=0.35": ["--brake-z", "0.35", "--v0-kmh", "80"],
    "UDDS": ["--cycle", str(CYCLES_DIR / "udds.csv")],
}
Z_INJECT_S = 3.0             # constant-z runs: well inside the stop, pedal settled

# How each fault of the table is injected: (diag id name, label, sil options with {t}).
INJECTIONS = [
    ("DIAG_ID_DEMAND_LOST", "DRIVER_DEMAND frames stop", ["--link", "inproc", "--link-fault", "demand-stop@{t}:100000"]),
    ("DIAG_ID_DEMAND_SENSOR", "master-cylinder pressure sensor reads 0", ["--fault", "mcp-zero@{t}"]),
    ("DIAG_ID_DEMAND_SENSOR", "pedal-travel sensor A stuck at full travel", ["--fault", "pedal-a-high@{t}"]),
    ("DIAG_ID_DEMAND_IMPLAUSIBLE", "pedal A at full travel and MCP at 0 (no two agree)",
     ["--fault", "pedal-a-high@{t}", "--fault", "mcp-zero@{t}"]),
    ("DIAG_ID_WHEEL_SPEED_LOST", "FL wheel speed sensor drops out", ["--fault", "wheel-fl-zero@{t}"]),
    ("DIAG_ID_WHEEL_SPEED_LOST", "WHEEL_SPEEDS_F frames stop",
     ["--link", "inproc", "--link-fault", "wheels-front-stop@{t}:100000"]),
    ("DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE", "FL wheel speed sensor freezes", ["--fault", "wheel-fl-stuck@{t}"]),
    ("DIAG_ID_INV_FRONT", "front inverter faults (no torque)", ["--fault", "inv-front@{t}"]),
    ("DIAG_ID_INV_FRONT", "INV_FRONT_STATUS frames stop",
     ["--link", "inproc", "--link-fault", "inv-front-stop@{t}:100000"]),
    ("DIAG_ID_INV_REAR", "rear inverter faults (no torque)", ["--fault", "inv-rear@{t}"]),
    ("DIAG_ID_TORQUE_FRONT", "front motor delivers 50 % of its request",
     ["--fault", "motor-front-gain=0.5@{t}"]),
    ("DIAG_ID_TORQUE_REAR", "rear motor delivers no torque", ["--fault", "motor-rear-gain=0@{t}"]),
    ("DIAG_ID_BMS_LOST", "BMS frames stop", ["--link", "inproc", "--link-fault", "bms-stop@{t}:100000"]),
    ("DIAG_ID_ACCEL_LOST", "ESC_ACCEL frames stop", ["--link", "inproc", "--link-fault", "accel-stop@{t}:100000"]),
    ("DIAG_ID_DECEL", "rear motor gives nothing, both hydraulic circuits no pressure (nothing makes up)",
     ["--fault", "motor-rear-gain=0@{t}", "--fault", "hyd-front-gain=0@{t}", "--fault", "hyd-rear-gain=0@{t}"]),
]
NOT_INJECTABLE = {"DIAG_ID_CURVE_I": "self-check of the firmware's own output: no outside fault makes it; "
                                     "tests/firmware/test_diag.c forces it and checks the latched safe state",
                 "DIAG_ID_EXEC": "a VCU execution fault (tick overrun, calibration CRC), raised by the application "
                                 "loop, not the SIL: tests/firmware/test_app.c and test_monitor.c check the latched "
                                 "safe state and the stopped watchdog kicks",
                 "DIAG_ID_HYD_PRESSURE": "placeholder of the hydraulic pressure monitor's row (merged separately, "
                                         "with its own injection); nothing raises it on this branch",
                 "DIAG_ID_CAN_BUS": "a VCU bus fault (receive overflow, bus-off, transmit errors) from the HAL, not "
                                    "the SIL: tests/firmware/test_app.c and test_monitor.c check regen off while "
                                    "present and the heal"}


class Failure(Exception):
    pass


def diag_table() -> list[dict]:
    """The faults of firmware/diag.h / diag.c (brakeutil.firmware, the parser
    docs/SAFETY.md is generated with): id, name, severity, reaction, latched,
    debounce, heal."""
    try:
        return firmware.diag_table(ROOT)
    except firmware.FirmwareError as exc:
        raise Failure(str(exc)) from None


def push_through_params(vehicle: str = "ma2020") -> dict:
    """The vehicle table's demand hold (s), tyre force per kPa of both circuits (N/kPa) and the
    hydraulics' first-order lag (s) and rate limit (kPa/s)."""
    with open(ROOT / "tables" / f"{vehicle}.toml", "rb") as f:
        src = tomllib.load(f)
    hyd = src["hydraulic"]
    front = hyd["gain_front_N_per_kPa"]["value"]
    beta = hyd["beta_b"]["value"]
    return {"hold_s": src["controller"]["demand_hold_s"]["value"], "gain_N_per_kPa": front + front * (1.0 - beta) / beta,
            "tau_s": hyd["tau_s"]["value"], "rate_kPa_per_s": hyd["rate_kPa_per_s"]["value"]}


def push_through_expected_N(rows: list[dict], crows: list[dict], t_push: float) -> list[float | None]:
    """Per tick, the braking force the driver's master-cylinder pressure gives from t_push on
    (None before): the pressure through the hydraulics' first-order lag and rate limit, from the
    circuit pressure at t_push, times the calipers' gains."""
    pt = push_through_params()
    alpha = 1.0 - math.exp(-TICK_S / pt["tau_s"])
    step_max = pt["rate_kPa_per_s"] * TICK_S
    out: list[float | None] = []
    p = None
    for r, c in zip(rows, crows):
        if float(r["time_s"]) < t_push - 1e-9:
            out.append(None)
            prev = float(r["hyd_pressure_front_kPa"])
            continue
        if p is None:
            p = prev
        p += max(min((float(c["master_cyl_pressure_kPa"]) - p) * alpha, step_max), -step_max)
        out.append(p * pt["gain_N_per_kPa"])
    return out


def run(sil: str, out: Path, tag: str, args: list[str]) -> tuple[dict, list[dict], list[dict]]:
    """(summary, plant trace rows, controller trace rows) of one run."""
    summary, trace, ctrl = out / f"{tag}.json", out / f"{tag}.csv", out / f"{tag}_ctrl.csv"
    r = subprocess.run([sil, *args, "--summary-json", str(summary), "--trace-csv", str(trace),
                        "--ctrl-trace-csv", str(ctrl)], capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise Failure(f"{tag}: sil failed: {(r.stderr.strip().splitlines() or ['exit %d' % r.returncode])[-1]}")
    with open(trace, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    with open(ctrl, encoding="utf-8") as f:
        ctrl_rows = list(csv.DictReader(f))
    return json.loads(summary.read_text()), rows, ctrl_rows


def udds_inject_time(rows: list[dict]) -> float:
    """First tick after 100 s of the baseline UDDS run with real braking: z >= 0.08 above 8 m/s."""
    for r in rows:
        t = float(r["time_s"])
        if t > 100.0 and float(r["z_demand"]) >= 0.08 and float(r["speed_mps"]) > 8.0:
            return round(t - TICK_S, 3)
    raise Failure("UDDS: no braking phase with z >= 0.08 above 8 m/s after 100 s")


def judge(bit: int, t_inj: float, fault: tuple, base: tuple, push_through: bool = False) -> dict:
    s, rows, crows = fault
    _, brows, _ = base
    det = next((float(r["time_s"]) for r in rows
                if float(r["time_s"]) >= t_inj and int(r["diag_active"]) & (1 << bit)), None)
    res = {"t_inject_s": t_inj, "reported": det is not None, "curve_i_violation_s": s["curve_i_violation_s"],
           "occurrences_seen": bool(s["diag_faults_seen"] & (1 << bit))}
    if det is None:
        res.update(ok=False, detect_ms=None, excess_pct=None, judged_ticks=0)
        return res
    res["detect_ms"] = round((det - t_inj) * 1000.0 + TICK_S * 1000.0, 1)
    t_push = det + push_through_params()["hold_s"]
    t_from = (t_push if push_through else det) + RECOVERY_S
    expect = push_through_expected_N(rows, crows, t_push) if push_through else [None] * len(rows)
    worst = 0.0
    n = 0
    for r, b, e in zip(rows, brows, expect):
        t = float(r["time_s"])
        if t < t_from or t > t_from + WINDOW_S:
            continue
        # Pushed through, the driver's pressure brakes: no controller demand,
        # and its own lag is in the expectation, not in a baseline.
        dem = e if push_through else float(r["force_demand_N"])
        if dem <= 0.0 or float(r["speed_mps"]) < V_MIN_MPS:
            continue
        err = abs(float(r["brake_force_front_N"]) + float(r["brake_force_rear_N"]) - dem)
        base_err = 0.0 if push_through else abs(float(b["brake_force_front_N"]) + float(b["brake_force_rear_N"]) -
                                                float(b["force_demand_N"]))
        worst = max(worst, (err - base_err - TOL_ABS_N) / dem)
        n += 1
    res["excess_pct"] = round(100.0 * max(worst, 0.0), 2)
    res["judged_ticks"] = n
    res["ok"] = res["reported"] and n > 0 and worst <= TOL_FRAC and s["curve_i_violation_s"] == 0
    return res


def render_table(table: list[dict], tick_us: int) -> str:
    """The diagnostics table of firmware/diag.c as markdown (the TABLE_BEGIN block);
    tick_us: the calibrations' controller period the tick counts are in."""
    lines = ["### Diagnostics table (`firmware/diag.c`)", "",
             f"| id | fault | severity | reaction | latched | debounce / heal ({tick_us / 1000:g} ms ticks) |",
             "|---|---|---|---|---|---|"]
    for d in table:
        lines.append(f"| {d['id']} | `{d['name']}`: {d['what']} | {d['severity']} | {d['reaction']} | "
                     f"{'yes' if d['latched'] else 'no'} | {d['debounce']} / {d['heal'] if not d['latched'] else '-'} |")
    return "\n".join(lines) + "\n"


def render(results: list[dict]) -> str:
    """The injected runs as markdown (the BEGIN block)."""
    lines = ["### Injected (`make fault-matrix`)", "",
             "Detection: from injection to the first tick the fault is active. Excess: the largest shortfall or "
             "overshoot of the applied braking force against the demand, from 100 ms after detection for 1 s, "
             "beyond the same tick of the run without the fault, in % of the demand (limit 5 %); for a fault "
             "that pushes the hydraulics through, against the driver's master-cylinder pressure times the "
             "calipers' gains, from 100 ms after the demand hold.", "",
             "| fault | injected as | scenario | detected after | excess | curve-I violation | result |",
             "|---|---|---|---|---|---|---|"]
    for r in results:
        det = f"{r['detect_ms']:.0f} ms" if r["detect_ms"] is not None else "not reported"
        exc = f"{r['excess_pct']:.2f} %" if r["excess_pct"] is not None else "-"
        lines.append(f"| `{r['fault']}` | {r['label']} | {r['scenario']} | {det} | {exc} | "
                     f"{r['curve_i_violation_s']:.3f} s | {'pass' if r['ok'] else '**FAIL**'} |")
    for name, why in NOT_INJECTABLE.items():
        lines.append(f"| `{name}` | not injectable | - | - | - | - | {why} |")
    return "\n".join(lines) + "\n"


def matrix(sil: str, out: Path, progress=None) -> tuple[list[dict], list[dict]]:
    table = diag_table()
    bits = {d["name"]: d["id"] for d in table}
    pushes = {d["name"] for d in table if "push_through" in d["reaction"].split(" + ")}
    injected = {name for name, _, _ in INJECTIONS} | set(NOT_INJECTABLE)
    missing = set(bits) - injected
    if missing:
        raise Failure(f"{DIAG_C}: faults without an injection in tools/fault_matrix.py: {', '.join(sorted(missing))}")
    out.mkdir(parents=True, exist_ok=True)
    results = []
    total = len(INJECTIONS) * len(SCENARIOS)
    for sc, sc_args in SCENARIOS.items():
        tag = re.sub(r"[^a-z0-9]+", "_", sc.lower())
        if sc == "UDDS":
            # Find the braking phase, then run only up to the end of the judged window.
            t = udds_inject_time(run(sil, out, f"find_{tag}", sc_args + ["--max-time", "400"])[1])
            sc_args = sc_args + ["--max-time", f"{t + RECOVERY_S + WINDOW_S + 1.0:g}"]
        else:
            t = Z_INJECT_S
        base = run(sil, out, f"base_{tag}", sc_args)
        link_base = None
        for name, label, inj in INJECTIONS:
            args = [a.replace("{t}", f"{t:g}") for a in inj]
            if "--link" in args and link_base is None:
                link_base = run(sil, out, f"base_{tag}_inproc", sc_args + ["--link", "inproc"])
            ftag = f"{tag}_{re.sub(r'[^a-z0-9]+', '_', label.lower())}"
            res = judge(bits[name], t, run(sil, out, ftag, sc_args + args), link_base if "--link" in args else base,
                        name in pushes)
            res.update(fault=name, label=label, scenario=sc)
            results.append(res)
            if progress:
                progress(f"fault-matrix: {len(results)}/{total} {sc} {label}: {'pass' if res['ok'] else 'FAIL'}")
    return table, results


def write_table(doc: Path) -> bool:
    """Rewrite only the diagnostics-table block of doc from the firmware (no SIL run)."""
    try:
        text = render_table(diag_table(), firmware.tick_us(ROOT))
    except firmware.FirmwareError as exc:
        raise Failure(str(exc)) from None
    return replace_block(doc, TABLE_BEGIN, TABLE_END, text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sil", default=str(ROOT / "build" / "host" / "sil"))
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "fault_matrix")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "FAULT_MATRIX.md",
                    help="document whose marked blocks are replaced ('' for none)")
    ap.add_argument("--table-only", action="store_true",
                    help="rewrite only the diagnostics-table block of --doc from the firmware, no SIL run")
    args = ap.parse_args(argv)
    if args.table_only:
        try:
            if not (str(args.doc) and args.doc.is_file() and write_table(args.doc)):
                print(f"fault-matrix: {args.doc}: no document with {TABLE_BEGIN} ... {TABLE_END}", file=sys.stderr)
                return 2
        except Failure as exc:
            print(f"fault-matrix: {exc}", file=sys.stderr)
            return 2
        print(f"{args.doc}: diagnostics table rewritten")
        return 0
    if not os.access(args.sil, os.X_OK):
        print(f"fault-matrix: {args.sil}: not built (run make)", file=sys.stderr)
        return 2
    if not (CYCLES_DIR / "udds.csv").is_file():
        print(f"fault-matrix: {CYCLES_DIR / 'udds.csv'}: missing cycle", file=sys.stderr)
        return 2
    try:
        table, results = matrix(args.sil, args.out, progress=lambda m: print(m, file=sys.stderr, flush=True))
        table_text = render_table(table, firmware.tick_us(ROOT))
    except (Failure, firmware.FirmwareError) as exc:
        print(f"fault-matrix: {exc}", file=sys.stderr)
        return 2
    text = render(results)
    write_atomic(args.out / "fault_matrix.md", table_text + "\n" + text)
    write_atomic(args.out / "results.json", json.dumps({"table": table, "results": results}, indent=1) + "\n")
    if str(args.doc) and args.doc.is_file():
        replace_block(args.doc, TABLE_BEGIN, TABLE_END, table_text)
        replace_block(args.doc, BEGIN, END, text)
    bad = [r for r in results if not r["ok"]]
    print(f"{args.out}/fault_matrix.md: {len(results)} runs, {len(bad)} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
