"""A cold battery against the BMS table: z 0.15 stops from 80 km/h at battery temperatures.

  tools/bms_sweep.py --out DIR [--vehicle ma2020] [--temps=-10,0,3,5,8,10,15,25] [--sil build/host/sil]

For each temperature one SIL stop (`sil --brake-z 0.15 --v0-kmh 80 --battery-temp-c T`, SOC 0.40)
gives the highest charging current the battery took and the energy it took in. Beside them, the
BMS table of the vehicle source (tables/<vehicle>.toml, [battery]): the pack's charge current cap
cells_parallel x cell_charge_current_max_A, none at or below charge_temp_min_C, rising linearly
to full at charge_temp_full_C (the plant's plant_charge_derate at SOC 0.40, below the taper).

Writes into DIR (created if missing; each file replaced whole):
  bms_sweep.csv       temperature, the table's limit, the stop's peak charge current and energy in
  bms_temperature.png the table's limit against temperature with the stops' peak charge currents,
                      and the energy each stop put into the battery
and prints the table as markdown. A failed run or a bad vehicle source: one line, exit 2.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

from brakeutil import paths
from brakeutil.files import write_atomic

DEFAULT_TEMPS = (-10.0, 0.0, 3.0, 5.0, 8.0, 10.0, 15.0, 25.0)
STOP = ["--brake-z", "0.15", "--v0-kmh", "80"]
BATTERY_KEYS = ("cells_parallel", "cell_charge_current_max_A", "charge_temp_min_C", "charge_temp_full_C")


class SweepError(Exception):
    """One line for stderr."""


def bms_table(vehicle_toml: Path) -> dict[str, float]:
    """The battery fields of a vehicle source that make its charge-temperature table."""
    try:
        with open(vehicle_toml, "rb") as f:
            bat = tomllib.load(f)["battery"]
        return {k: float(bat[k]["value"]) for k in BATTERY_KEYS}
    except OSError as exc:
        raise SweepError(f"{vehicle_toml}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{vehicle_toml}: not TOML ({exc})") from None
    except (KeyError, TypeError, ValueError) as exc:
        raise SweepError(f"{vehicle_toml}: battery.{exc.args[0] if exc.args else '?'}: missing or not a number") from None


def table_limit_A(t: dict[str, float], temp_C: float) -> float:
    """The pack's charge current limit at temp_C (SOC below the taper)."""
    k = (temp_C - t["charge_temp_min_C"]) / (t["charge_temp_full_C"] - t["charge_temp_min_C"])
    return t["cells_parallel"] * t["cell_charge_current_max_A"] * min(1.0, max(0.0, k))


def run_stop(sil: str, vehicle: str, temp_C: float, work: Path) -> dict[str, float]:
    """One stop at temp_C: its peak charge current (A, charging > 0) and the energy it took in (J)."""
    js, tr = work / f"t{temp_C:g}.json", work / f"t{temp_C:g}.csv"
    r = subprocess.run([sil, "--vehicle", vehicle, *STOP, "--battery-temp-c", f"{temp_C:g}", "--summary-json",
                        str(js), "--trace-csv", str(tr)], capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise SweepError(f"sil at {temp_C:g} degC: " + ((r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1]))
    with open(js, encoding="utf-8") as f:
        s = json.load(f)
    with open(tr, encoding="utf-8", newline="") as f:
        peak = max(float(row["battery_current_A"]) for row in csv.DictReader(f))
    return {"peak_charge_A": max(0.0, peak), "charge_in_J": float(s["recovered_charge_J"])}


def plot(rows: list[dict[str, float]], t: dict[str, float], vehicle: str, out: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from brakesim.plot_run import _save
    lo, hi = min(r["temp_C"] for r in rows), max(r["temp_C"] for r in rows)
    grid = [lo + (hi - lo) * i / 200.0 for i in range(201)]
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.plot(grid, [table_limit_A(t, x) for x in grid], color="k", label="BMS table: charge current limit")
    ax.plot([r["temp_C"] for r in rows], [r["peak_charge_A"] for r in rows], "o", color="tab:blue",
            label="SIL stop: peak charge current")
    ax.set_xlabel("battery temperature (degC)")
    ax.set_ylabel("pack charge current (A)")
    ax.grid(True, alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot([r["temp_C"] for r in rows], [r["charge_in_J"] / 1e3 for r in rows], "s--", color="tab:green",
             label="SIL stop: energy into the battery")
    ax2.set_ylabel("energy into the battery (kJ)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=8)
    ax.set_title(f"{vehicle}: z 0.15 stop from 80 km/h, SOC 0.40, by battery temperature")
    fig.tight_layout()
    target = _save(fig, out, "bms_temperature.png")
    plt.close(fig)
    return target


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="output folder (created if missing)")
    ap.add_argument("--vehicle", default="ma2020", help="vehicle name (tables/NAME.toml; default ma2020)")
    ap.add_argument("--temps", default=",".join(f"{x:g}" for x in DEFAULT_TEMPS),
                    help="comma-separated battery temperatures, degC")
    ap.add_argument("--sil", default=str(paths.SIL), help="the SIL binary")
    args = ap.parse_args(argv)
    try:
        try:
            temps = [float(x) for x in args.temps.split(",") if x.strip()]
        except ValueError:
            raise SweepError(f"--temps: not a comma-separated list of numbers: {args.temps!r}") from None
        if not temps:
            raise SweepError("--temps: no temperature given")
        table = bms_table(paths.ROOT / "tables" / f"{args.vehicle}.toml")
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        rows = []
        with tempfile.TemporaryDirectory() as work:
            for i, temp in enumerate(sorted(temps)):
                print(f"bms_sweep: {i + 1}/{len(temps)} at {temp:g} degC", file=sys.stderr)
                r = run_stop(args.sil, args.vehicle, temp, Path(work))
                rows.append({"temp_C": temp, "limit_A": table_limit_A(table, temp), **r})
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["battery_temp_C", "bms_charge_limit_A", "peak_charge_A", "charge_in_J"])
        for r in rows:
            w.writerow([f"{r['temp_C']:g}", f"{r['limit_A']:.1f}", f"{r['peak_charge_A']:.1f}", f"{r['charge_in_J']:.0f}"])
        write_atomic(out / "bms_sweep.csv", buf.getvalue())
        png = plot(rows, table, args.vehicle, out)
    except SweepError as exc:
        print(f"bms_sweep: {exc}", file=sys.stderr)
        return 2
    print("| battery temperature | BMS table's charge limit | stop's peak charge current | energy into the battery |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['temp_C']:g} degC | {r['limit_A']:.0f} A | {r['peak_charge_A']:.1f} A | "
              f"{r['charge_in_J'] / 1e3:.1f} kJ |")
    print(png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
