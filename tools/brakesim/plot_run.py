"""Plot one SIL trace like the paper's figures (Ma & Sun 2020).

  tools/plot_run.py TRACE.csv --out DIR [--title T] [--vehicle tables/ma2020.toml]

Writes into DIR:
  torques.png         front/rear motor and hydraulic torque at the wheels vs time (Fig. 6-8 a)
  battery_energy.png  battery energy vs time (Fig. 6-8 b)
  curve_i.png         applied front vs rear braking force against curve I, the
                      beta_b line and lines of constant z (Fig. 11)
The vehicle source supplies gear ratios, radius, hydraulic gains, G, a, b, h_g
and beta_b. Extra CSV columns are ignored; a missing one is an error (exit 2).
Braking torques are drawn negative, as in the paper.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import tempfile
from pathlib import Path

from brakecal.errors import CalibError
from brakecal.vehicle import load_vehicle, repo_root

DEFAULT_SOURCE = "tables/ma2020.toml"
REQUIRED = (
    "time_s",
    "motor_torque_front_Nm", "motor_torque_rear_Nm",
    "hyd_pressure_front_kPa", "hyd_pressure_rear_kPa",
    "battery_energy_J",
    "brake_force_front_N", "brake_force_rear_N",
)
Z_LINES = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)


class TraceError(Exception):
    pass


def read_trace(path: str) -> dict[str, list[float]]:
    """Columns named in REQUIRED (plus force_demand_N if present) as floats."""
    try:
        fh = open(path, newline="", encoding="utf-8")
    except OSError as exc:
        raise TraceError(f"{path}: cannot open ({exc.strerror})") from None
    with fh:
        reader = csv.reader(fh)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise TraceError(f"{path}: empty file (no header)") from None
        for col in REQUIRED:
            if col not in header:
                raise TraceError(f"{path}: column {col}: missing from the header")
        wanted = list(REQUIRED) + (["force_demand_N"] if "force_demand_N" in header else [])
        idx = {c: header.index(c) for c in wanted}
        cols: dict[str, list[float]] = {c: [] for c in wanted}
        for lineno, row in enumerate(reader, start=2):
            if not row or all(not cell.strip() for cell in row):
                continue
            for c, i in idx.items():
                if i >= len(row):
                    raise TraceError(f"{path}:{lineno}: column {c}: missing value (row has {len(row)} fields)")
                try:
                    val = float(row[i])
                except ValueError:
                    raise TraceError(f"{path}:{lineno}: column {c}: not a number ({row[i]!r})") from None
                if not math.isfinite(val):
                    raise TraceError(f"{path}:{lineno}: column {c}: not finite ({row[i]!r})")
                cols[c].append(val)
    if not cols["time_s"]:
        raise TraceError(f"{path}: no data rows")
    return cols


def _save(fig, out: Path, name: str) -> Path:
    target = out / name
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".png", dir=out)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110, format="png")
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target


def plot(cols: dict[str, list[float]], src, out: Path, title: str) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = cols["time_s"]
    r = src["tyre.radius_dynamic_m"]
    eff = src["drivetrain.gear_eff"]

    def wheel_motor(T: float, i: float) -> float:
        # Regen loses gear efficiency on the way from wheel to shaft, drive on the way out.
        return T * i / eff if T < 0.0 else T * i * eff

    i_f, i_r = src["drivetrain.gear_ratio_front"], src["drivetrain.gear_ratio_rear"]
    g_f = src["hydraulic.gain_front_N_per_kPa"]
    beta = src["hydraulic.beta_b"]
    g_r = g_f * (1.0 - beta) / beta
    written = []

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(t, [wheel_motor(T, i_f) for T in cols["motor_torque_front_Nm"]], label="front motor")
    ax.plot(t, [wheel_motor(T, i_r) for T in cols["motor_torque_rear_Nm"]], label="rear motor", linestyle="--")
    ax.plot(t, [-p * g_f * r for p in cols["hyd_pressure_front_kPa"]], label="front hydraulic")
    ax.plot(t, [-p * g_r * r for p in cols["hyd_pressure_rear_kPa"]], label="rear hydraulic", linestyle="--")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("axle torque at the wheels (Nm), braking < 0")
    ax.set_title(f"{title}: driving/braking torque")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    written.append(_save(fig, out, "torques.png"))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(t, [e / 1000.0 for e in cols["battery_energy_J"]])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("battery energy (kJ)")
    ax.set_title(f"{title}: battery energy")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    written.append(_save(fig, out, "battery_energy.png"))
    plt.close(fig)

    G = src["vehicle.mass_test_kg"] * src["environment.gravity_mps2"]
    a, b, h, L = (src["vehicle.cg_to_front_m"], src["vehicle.cg_to_rear_m"],
                  src["vehicle.cg_height_m"], src["vehicle.wheelbase_m"])
    zs = [k / 100.0 for k in range(0, 101)]
    fig, ax = plt.subplots(figsize=(6.5, 6))
    ax.plot([z * G * (b + z * h) / L for z in zs], [z * G * (a - z * h) / L for z in zs], label="curve I", color="k")
    f_max = G * (b + h) / L
    ax.plot([0.0, f_max], [0.0, f_max * (1.0 - beta) / beta], label=f"beta line ({beta:g})", color="tab:red")
    for z in Z_LINES:
        ax.plot([0.0, z * G], [z * G, 0.0], color="0.7", linewidth=0.8)
        ax.annotate(f"z={z:g}", (z * G * 0.02, z * G * 0.98), fontsize=7, color="0.4")
    braking = [i for i in range(len(t)) if abs(cols["brake_force_front_N"][i]) + abs(cols["brake_force_rear_N"][i]) > 0.0]
    if "force_demand_N" in cols:
        braking = [i for i in braking if cols["force_demand_N"][i] > 0.0]
    ax.plot([abs(cols["brake_force_front_N"][i]) for i in braking],
            [abs(cols["brake_force_rear_N"][i]) for i in braking], ".", markersize=3, label="applied", color="tab:blue")
    ax.set_xlim(0.0, f_max)
    ax.set_ylim(0.0, G * a / L * 0.8)
    ax.set_xlabel("front braking force (N)")
    ax.set_ylabel("rear braking force (N)")
    ax.set_title(f"{title}: braking force distribution")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    fig.tight_layout()
    written.append(_save(fig, out, "curve_i.png"))
    plt.close(fig)
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("trace", help="SIL trace CSV")
    ap.add_argument("--out", required=True, help="output folder (created if missing)")
    ap.add_argument("--title", default=None, help="plot title prefix (default: trace file name)")
    ap.add_argument("--vehicle", default=None, help=f"calibration source (default {DEFAULT_SOURCE})")
    args = ap.parse_args(argv)
    try:
        cols = read_trace(args.trace)
        path = Path(args.vehicle) if args.vehicle else repo_root() / DEFAULT_SOURCE
        src, _, _ = load_vehicle(path, args.vehicle or DEFAULT_SOURCE)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        for p in plot(cols, src, out, args.title or Path(args.trace).stem):
            print(p)
    except TraceError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except CalibError as exc:
        print(exc.line(), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
