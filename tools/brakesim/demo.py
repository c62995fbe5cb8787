"""The main job: reproduce the curve-I paper's Table 4 and run a UDDS cycle.

Runs build/host/sil for the three fixed braking strengths of Ma & Sun (2020),
Table 4 (z = 0.10, 0.35, 0.75 from 80 km/h after the acceleration phase,
mu 0.85, SOC 0.40) and for the EPA UDDS cycle, prints the paper's figures and
ours side by side together with the independent quasi-static estimate
(tools/quasi_static.py), and writes the summaries, trace CSVs and PNG plots
(like the paper's Figures 6, 7, 8 and 11) into the output folder.
"""
import argparse
import json
import os
import subprocess
import sys
import time

from brakeutil import paths

ROOT = str(paths.ROOT)

# Ma & Sun, IEEE Access 2020, Table 4: z -> (E_k kJ, E_b kJ, recovery %)
PAPER_TABLE4 = {0.10: (343.49, 269.88, 78.55), 0.35: (343.49, 96.45, 28.80), 0.75: (343.49, 0.0, 0.0)}


def run(cmd, what):
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.stderr.write(r.stderr)
        raise SystemExit(f"demo: {what} failed (exit {r.returncode}): {' '.join(cmd)}")
    print(f"  {what}: {time.monotonic() - t0:.1f} s", flush=True)
    return r


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sil", default=os.path.join(ROOT, "build", "host", "sil"), help="SIL runner")
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "demo"), help="output folder")
    ap.add_argument("--vehicle", default="ma2020", help="vehicle name or calibration file")
    ap.add_argument("--cycles-dir", default=str(paths.CYCLES),
                    help="folder of drive-cycle CSVs (default tables/cycles)")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    args = ap.parse_args()

    if not os.access(args.sil, os.X_OK):
        raise SystemExit(f"demo: {args.sil}: SIL runner not built (run make)")
    udds = os.path.join(args.cycles_dir, "udds.csv")
    if not os.path.exists(udds):
        raise SystemExit(f"demo: {udds}: drive cycle not found (--cycles-dir)")
    os.makedirs(args.out, exist_ok=True)
    py = sys.executable
    qs_source = args.vehicle if os.path.isfile(args.vehicle) else os.path.join(ROOT, "tables", args.vehicle + ".toml")

    print(f"demo: vehicle {args.vehicle}, output in {os.path.abspath(args.out)}")
    cases = []
    for z in sorted(PAPER_TABLE4):
        tag = f"table4_z{int(round(z * 100)):03d}"
        js, csv = os.path.join(args.out, tag + ".json"), os.path.join(args.out, tag + ".csv")
        run([args.sil, "--vehicle", args.vehicle, "--brake-z", f"{z:.2f}", "--v0-kmh", "80",
             "--launch", "--ramp-s", "0", "--mu", "0.85", "--soc0", "0.40", "--summary-json", js, "--trace-csv", csv],
            f"SIL z = {z:.2f}")
        qs = run([py, str(paths.tool("quasi_static.py")), "--vehicle", qs_source,
                  "--brake-z", f"{z:.2f}", "--v0-kmh", "80", "--json"], f"quasi-static z = {z:.2f}")
        with open(js, encoding="utf-8") as f:
            summary = json.load(f)
        cases.append((z, tag, summary, json.loads(qs.stdout)))

    js, csv = os.path.join(args.out, "udds.json"), os.path.join(args.out, "udds.csv")
    run([args.sil, "--vehicle", args.vehicle, "--cycle", udds, "--mu", "0.85", "--soc0", "0.40",
         "--summary-json", js, "--trace-csv", csv], "SIL UDDS")
    with open(js, encoding="utf-8") as f:
        udds_summary = json.load(f)

    lines = []
    lines.append("| z | E_k paper (kJ) | E_k ours (kJ) | E_b paper (kJ) | E_b ours (kJ) "
                 "| recovery paper (%) | recovery ours (%) | ours - paper (pp) "
                 "| quasi-static (%) | curve-I violation (s) | energy balance error (%) |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for z, _tag, s, qs in cases:
        ek_p, eb_p, eta_p = PAPER_TABLE4[z]
        lines.append(
            f"| {z:.2f} | {ek_p:.2f} | {s['kinetic_energy_J'] / 1e3:.2f} | {eb_p:.2f} "
            f"| {s['recovered_energy_J'] / 1e3:.2f} | {eta_p:.2f} | {s['recovery_pct']:.2f} "
            f"| {s['recovery_pct'] - eta_p:+.2f} | {qs['recovery_pct']:.2f} "
            f"| {s['curve_i_violation_s']:.3f} | {s['energy_balance_error_pct']:.3f} |")
    u = udds_summary
    followed = "followed" if u["cycle_followed"] else "NOT followed (the figures are not the cycle's)"
    udds_line = (f"UDDS ({followed}: {u['trace_miss_rms_mps']:.3f} m/s RMS speed miss, "
                 f"{u['distance_shortfall_pct']:.2f} % of the distance short): recovered "
                 f"{u['recovered_energy_J'] / 1e3:.1f} kJ, {u['recovery_of_wheel_braking_pct']:.1f} % of the braking "
                 f"at the wheels ({u['wheel_braking_energy_J'] / 1e3:.1f} kJ) and {u['recovery_pct']:.1f} % of the "
                 f"sum of the drops of 1/2 m v^2 ({u['kinetic_energy_J'] / 1e3:.1f} kJ), friction "
                 f"{u['friction_energy_J'] / 1e3:.1f} kJ, curve-I violation {u['curve_i_violation_s']:.3f} s, "
                 f"energy balance error {u['energy_balance_error_pct']:.3f} %")
    table = "\n".join(lines)
    print()
    print("Ma & Sun (2020) Table 4 against this controller on the host plant:")
    print(table)
    print()
    print(udds_line)
    with open(os.path.join(args.out, "summary.md"), "w", encoding="utf-8") as f:
        f.write("# Demo results\n\n" + table + "\n\n" + udds_line + "\n")

    if not args.no_plots:
        for _z, tag, _s, _q in cases:
            run([py, str(paths.tool("plot_run.py")), os.path.join(args.out, tag + ".csv"),
                 "--out", os.path.join(args.out, "plots", tag), "--title", tag],
                f"plots {tag}")
        run([py, str(paths.tool("plot_run.py")), csv, "--out",
             os.path.join(args.out, "plots", "udds"), "--title", "UDDS"], "plots UDDS")
        if not os.path.isfile(args.vehicle):
            run([py, str(paths.tool("bms_sweep.py")), "--sil", args.sil, "--vehicle", args.vehicle, "--out",
                 os.path.join(args.out, "plots", "bms")], "plots of a cold battery against the BMS table")
    print(f"\ndemo: wrote {os.path.abspath(args.out)} (summary.md, *.json, *.csv, plots/)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
