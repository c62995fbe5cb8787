"""Strategy results: every strategy and hydraulic variant of both vehicles on
UDDS, NYCC and WLTC class 3, trace following and braking energy of both
vehicles on six cycles, the second paper's braking cases, and fixed against
independent hydraulics at z = 0.35 (what `make results` runs).

  tools/results.py [--sil build/host/sil] [--out build/results] [--doc docs/RESULTS.md] [--jobs N]

Writes one summary JSON per run into OUT, OUT/results.md, and replaces the
block between the markers `<!-- results:begin -->` and `<!-- results:end -->`
of DOC with the same tables (DOC is left alone if it has no markers).
Exit 2 with one line on stderr if the SIL or a cycle is missing or a run fails.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from brakeutil import paths
from brakeutil.files import replace_block, write_atomic

ROOT = paths.ROOT
CYCLES_DIR = paths.CYCLES
VEHICLES = {"ma2020": "0.40", "yang2020": "0.70"}   # paper's initial SOC of each vehicle
CYCLES = {"UDDS": "udds.csv", "NYCC": "nycc.csv", "WLTC 3": "wltc_class3.csv"}
# Trace following of each vehicle with its calibration's own strategy.
TRACE_CYCLES = {"UDDS": "udds.csv", "NYCC": "nycc.csv", "HWFET": "hwfet.csv", "WLTC 3": "wltc_class3.csv",
                "US06": "us06.csv", "NEDC": "nedc.csv"}
NOT_FOLLOWED = "†"   # marks the figures of a run whose car did not follow its cycle (summary cycle_followed)
NOT_FOLLOWED_NOTE = (f"{NOT_FOLLOWED} The car did not follow the cycle (more than 2 % of its distance short or more "
                     "than 1 m/s RMS off its speed, the SIL's SIL_TRACE_* limits): its figures are for the slower "
                     "trace it drove, not for the cycle, and are not comparable with other vehicles' on that cycle.")
# Strategy variants: name in the tables and file names -> sil options. The
# efficiency strategy uses the calibrations' R13-H rear allowance behind the
# stability guard (the others keep curve I whatever the rear limit says), so it
# also gets a variant held to curve I.
STRATEGIES = {
    "curve_i": ["--strategy", "curve_i"],
    "ideal_motor_first": ["--strategy", "ideal_motor_first"],
    "efficiency": ["--strategy", "efficiency"],
    "efficiency_curve_i": ["--strategy", "efficiency", "--rear-limit", "curve-i"],
}
HYDRAULICS = ("fixed", "independent")
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
PAPER = {0.2: "recovery 43.02 %", 0.4: "hydraulic 69.06 % of the losses", 0.6: "hydraulic 85.64 % of the losses"}


def run(sil: str, out: Path, name: str, args: list[str]) -> dict:
    path = out / f"{name}.json"
    res = subprocess.run([sil, *args, "--summary-json", str(path)], capture_output=True, text=True, timeout=900)
    if res.returncode != 0:
        raise RuntimeError(f"{name}: sil failed: {res.stderr.strip()}")
    return json.loads(path.read_text())


def jobs_list() -> list[tuple[str, list[str]]]:
    jobs = []
    for veh, soc in VEHICLES.items():
        for cyc, fname in CYCLES.items():
            for st in STRATEGIES:
                for hyd in HYDRAULICS:
                    jobs.append((f"{veh}_{fname[:-4]}_{st}_{hyd}",
                                 ["--vehicle", veh, "--cycle", str(CYCLES_DIR / fname), "--soc0", soc,
                                  *STRATEGIES[st], "--hydraulic", hyd]))
    for veh, soc in VEHICLES.items():
        for fname in TRACE_CYCLES.values():
            jobs.append((f"{veh}_{fname[:-4]}_trace",
                         ["--vehicle", veh, "--cycle", str(CYCLES_DIR / fname), "--soc0", soc]))
    for z in PAPER:
        for st in STRATEGIES:
            for hyd in HYDRAULICS:
                jobs.append((f"yang2020_z{int(z * 100):03d}_{st}_{hyd}",
                             ["--vehicle", "yang2020", "--brake-z", str(z), "--v0-kmh", "100", "--soc0", "0.7",
                              "--ramp-s", "0", "--no-road-load", *STRATEGIES[st], "--hydraulic", hyd]))
    for veh in VEHICLES:
        for st in STRATEGIES:
            for hyd in HYDRAULICS:
                jobs.append((f"{veh}_z035_{st}_{hyd}",
                             ["--vehicle", veh, "--brake-z", "0.35", "--v0-kmh", "80", "--launch", "--ramp-s", "0",
                              *STRATEGIES[st], "--hydraulic", hyd]))
    return jobs


def pct(x: float) -> str:
    return f"{x:.2f} %"


def followed(s: dict) -> str:
    return "yes" if s["cycle_followed"] else f"no {NOT_FOLLOWED}"


def mark(s: dict) -> str:
    return "" if s["cycle_followed"] else f" {NOT_FOLLOWED}"


def render_trace(r: dict[str, dict]) -> list[str]:
    lines = ["### Trace following and braking energy (`make results`)", "",
             "Each vehicle with its calibration's strategy, SOC 0.40 (ma2020) and 0.70 (yang2020), road load on.",
             "Speed miss: target minus actual speed, RMS over the cycle and largest; distance short: 100 (target -",
             "driven) / target. Braking at the wheels: `wheel_braking_energy_J`, the negative tractive work at the",
             "contact patches plus the rotating kinetic energy (wheels, rotors) the brakes and motors take, of which",
             "the contact patches alone (`patch_braking_energy_J`, FASTSim's definition without rotor inertia).",
             "Recovery: battery energy in while braking (`recovered_energy_J`) over the braking at the wheels",
             "(`recovery_of_wheel_braking_pct`, the conventional figure), and over the sum of the drops of",
             "1/2 m v^2 (`recovery_pct`, the older figure).", "",
             "| vehicle | cycle | followed | speed miss RMS / max | distance short | braking at the wheels (patches) "
             "| recovered | recovery of wheel braking | recovery of 1/2 m v^2 drops |",
             "|---|---|---|---|---|---|---|---|---|"]
    for veh in VEHICLES:
        for cyc, fname in TRACE_CYCLES.items():
            s = r[f"{veh}_{fname[:-4]}_trace"]
            lines.append(f"| {veh} | {cyc} | {followed(s)} | {s['trace_miss_rms_mps']:.3f} / "
                         f"{s['trace_miss_max_mps']:.2f} m/s | {pct(s['distance_shortfall_pct'])} | "
                         f"{s['wheel_braking_energy_J'] / 1e3:.1f} kJ ({s['patch_braking_energy_J'] / 1e3:.1f} kJ) | "
                         f"{s['recovered_energy_J'] / 1e3:.1f} kJ | {pct(s['recovery_of_wheel_braking_pct'])}{mark(s)} | "
                         f"{pct(s['recovery_pct'])}{mark(s)} |")
    return lines + ["", NOT_FOLLOWED_NOTE, ""]


def render(r: dict[str, dict]) -> str:
    lines = render_trace(r)
    lines += ["### Drive cycles (`make results`)", "",
              "Whether the car followed the cycle (above); recovered energy at the battery terminals while braking",
              "over the braking at the wheels (the conventional figure), over the sum of the drops of 1/2 m v^2, and",
              "over the recovery bound (`recovery_vs_bound_pct`); commanded curve-I violation time / applied-force",
              "violation time; commanded / applied time above both curve I and the R13-H rear allowance. SOC 0.40",
              "(ma2020) and 0.70 (yang2020), road load on. `efficiency` brakes the rear above curve I within R13-H below",
              "z 0.145 (the paper's rear-alone mode, the calibrations' `rear_limit` r13h) behind the stability guard;",
              "`efficiency_curve_i` is the same with `--rear-limit curve-i`. A run's bound allows what its rear limit does:",
              "the R13-H room with the calibrations' r13h (for curve_i and ideal_motor_first too, which keep curve I",
              "themselves), curve I with `--rear-limit curve-i`.", "",
              "| vehicle | cycle | strategy | hydraulic | followed | recovery of wheel braking | recovery of 1/2 m v^2 "
              "drops | vs bound | curve-I violation (commanded / applied) | R13-H violation (commanded / applied) |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for veh in VEHICLES:
        for cyc, fname in CYCLES.items():
            for st in STRATEGIES:
                for hyd in HYDRAULICS:
                    s = r[f"{veh}_{fname[:-4]}_{st}_{hyd}"]
                    lines.append(f"| {veh} | {cyc} | {st} | {hyd} | {followed(s)} | "
                                 f"{pct(s['recovery_of_wheel_braking_pct'])}{mark(s)} | "
                                 f"{pct(s['recovery_pct'])}{mark(s)} | "
                                 f"{pct(s['recovery_vs_bound_pct'])}{mark(s)} | {s['curve_i_violation_s']:.3f} s / "
                                 f"{s['curve_i_violation_actual_s']:.3f} s | {s['r13h_violation_s']:.3f} s / "
                                 f"{s['r13h_violation_actual_s']:.3f} s |")
    lines += ["", NOT_FOLLOWED_NOTE]
    lines += ["", "### NYCC: efficiency against ideal_motor_first (paper: +1.18 %)", "",
              "| vehicle | hydraulic | rear limit | efficiency | ideal_motor_first | gain (recovery) | gain (relative) |",
              "|---|---|---|---|---|---|---|"]
    for veh in VEHICLES:
        for hyd in HYDRAULICS:
            i_s = r[f"{veh}_nycc_ideal_motor_first_{hyd}"]
            for st, limit in (("efficiency_curve_i", "curve I"), ("efficiency", "R13-H, guarded")):
                e_s = r[f"{veh}_nycc_{st}_{hyd}"]
                e, i = e_s["recovered_energy_J"], i_s["recovered_energy_J"]
                lines.append(f"| {veh} | {hyd} | {limit} | {e / 1e3:.2f} kJ | {i / 1e3:.2f} kJ | "
                             f"{e_s['recovery_pct'] - i_s['recovery_pct']:+.2f} pp | {100.0 * (e - i) / i:+.2f} % |")
    lines += ["", "### Yang 2020 braking cases: yang2020 from 100 km/h, SOC 0.7, no road load", "",
              "| z | strategy | hydraulic | recovery | vs bound | hydraulic share of the losses | paper |",
              "|---|---|---|---|---|---|---|"]
    for z, paper in PAPER.items():
        for st in STRATEGIES:
            for hyd in HYDRAULICS:
                s = r[f"yang2020_z{int(z * 100):03d}_{st}_{hyd}"]
                loss = s["kinetic_energy_J"] - s["recovered_energy_J"]
                share = 100.0 * s["friction_energy_J"] / loss if loss > 0 else 0.0
                lines.append(f"| {z:.1f} | {st} | {hyd} | {pct(s['recovery_pct'])} | {pct(s['recovery_vs_bound_pct'])} | "
                             f"{share:.2f} % | {paper} |")
    lines += ["", "### Fixed against independent hydraulics at z = 0.35 (from 80 km/h after the launch)", "",
              "| vehicle | strategy | fixed beta_b | independent | difference |", "|---|---|---|---|---|"]
    for veh in VEHICLES:
        for st in STRATEGIES:
            f = r[f"{veh}_z035_{st}_fixed"]["recovery_pct"]
            i = r[f"{veh}_z035_{st}_independent"]["recovery_pct"]
            lines.append(f"| {veh} | {st} | {pct(f)} | {pct(i)} | {i - f:+.2f} pp |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sil", default=str(ROOT / "build" / "host" / "sil"))
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "results")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "RESULTS.md")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args(argv)
    if not os.access(args.sil, os.X_OK):
        print(f"results: {args.sil}: not built (run make)", file=sys.stderr)
        return 2
    for fname in sorted(set(CYCLES.values()) | set(TRACE_CYCLES.values())):
        if not (CYCLES_DIR / fname).is_file():
            print(f"results: {CYCLES_DIR / fname}: missing cycle", file=sys.stderr)
            return 2
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = jobs_list()
    finished = [0]

    def one(job: tuple[str, list[str]]) -> tuple[str, dict]:
        res = run(args.sil, args.out, job[0], job[1])
        finished[0] += 1
        print(f"results: {finished[0]}/{len(jobs)} {job[0]}", file=sys.stderr, flush=True)
        return job[0], res

    try:
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as ex:
            done = list(ex.map(one, jobs))
    except RuntimeError as exc:
        print(f"results: {exc}", file=sys.stderr)
        return 2
    text = render(dict(done))
    write_atomic(args.out / "results.md", text)
    if args.doc.is_file():
        replace_block(args.doc, BEGIN, END, text)
    print(f"{args.out}/results.md: {len(jobs)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
