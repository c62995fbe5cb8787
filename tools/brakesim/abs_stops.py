"""Emergency stops with ABS: full-pedal stops from 80 and 120 km/h
on mu 0.85, 0.5 and 0.3 and on split mu 0.8 / 0.2, for both vehicles; the
same on the wet and snow tyre shapes, on 6 % up and down, and with the MF
5.2 tyre.

  tools/abs_stops.py [--sil build/host/sil] [--out build/abs_stops] [--doc docs/RESULTS.md]

Writes OUT/abs_stops.md and replaces the block between `<!-- abs:begin -->`
and `<!-- abs:end -->` of DOC. The limits (tests/sim/test_abs.py checks the
same): stopping distance within 110 % of v0^2 / (2 mu g), no wheel locked
for more than 100 ms, split-mu mean deceleration at least 55 % of uniform mu
0.8, yaw moment within (mu_high - mu_low) m g / 2 x track / 2, and on a
uniform road under 2 % of that. Exit 2 with one line on stderr if the SIL is
missing or a run fails.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

from brakeutil import paths
from brakeutil.files import replace_block, write_atomic

ROOT = paths.ROOT
BEGIN, END = "<!-- abs:begin -->", "<!-- abs:end -->"
G = 9.8
VEHICLES = {"ma2020": (1391.1, 1.49), "yang2020": (1800.0, 1.58)}  # mass_test_kg, largest track (tables/*.toml)
UNIFORM_YAW_SHARE = 0.02   # a uniform road's peak yaw moment stays under this share of the split-mu bound


def run(sil: str, out: Path, tag: str, args: list[str], trace: bool = False) -> dict:
    path = out / f"{tag}.json"
    extra = ["--trace-csv", str(out / f"{tag}.csv")] if trace else []
    r = subprocess.run([sil, "--brake-z", "1.0", "--ramp-s", "0", *args, "--summary-json", str(path), *extra],
                       capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise RuntimeError(f"{tag}: sil failed: {r.stderr.strip()}")
    return json.loads(path.read_text())


def reference_error_mps(trace: Path) -> tuple[float, float]:
    """How far the ABS's speed reference (speed_est_mps) fell behind and ran ahead of the car
    while slip control was on above 1 m/s: (behind, ahead), each >= 0."""
    behind = ahead = 0.0
    with open(trace, encoding="utf-8") as f:
        for row in csv.DictReader(f):
            v = float(row["speed_mps"])
            if v > 1.0 and int(row["abs_active"]) != 0:
                d = v - float(row["speed_est_mps"])
                behind, ahead = max(behind, d), max(ahead, -d)
    return behind, ahead


def yaw_bound_Nm(veh: str) -> float:
    mass, track = VEHICLES[veh]
    return (0.8 - 0.2) * mass * G / 2 * track / 2


def render(sil: str, out: Path) -> tuple[str, bool]:
    ok = True
    lines = ["### Full-pedal stops (`make abs-stops`)", "",
             "Brake-z 1.0 as a step, road load on, default hydraulics (fixed beta_b). Limit: 110 % of "
             "v0^2 / (2 mu g); no wheel locked (below 10 % of the car's speed above 1 m/s) over 100 ms; "
             "peak yaw moment under 2 % of the split-mu bound below (a uniform road brakes both sides alike).", "",
             "| vehicle | v0 | mu | distance | v0^2/(2 mu g) | ratio | longest lock | peak yaw moment | ABS active |",
             "|---|---|---|---|---|---|---|---|---|"]
    for veh in VEHICLES:
        for v0 in (80, 120):
            for mu in (0.85, 0.5, 0.3):
                s = run(sil, out, f"{veh}_{v0}_{mu}", ["--vehicle", veh, "--v0-kmh", str(v0), "--mu", str(mu)])
                ideal = (v0 / 3.6) ** 2 / (2 * mu * G)
                ratio = s["stop_distance_m"] / ideal
                good = (ratio <= 1.10 and s["wheel_lock_max_s"] <= 0.100 and
                        s["yaw_moment_max_Nm"] < UNIFORM_YAW_SHARE * yaw_bound_Nm(veh))
                ok &= good
                lines.append(f"| {veh} | {v0} km/h | {mu} | {s['stop_distance_m']:.1f} m | {ideal:.1f} m | "
                             f"{100 * ratio:.1f} %{'' if good else ' **FAIL**'} | {1000 * s['wheel_lock_max_s']:.0f} ms | "
                             f"{s['yaw_moment_max_Nm']:.0f} Nm | {s['abs_active_s']:.2f} s |")
    lines += ["", "### Split mu 0.8 (left) / 0.2 (right)", "",
              "Yaw moment: peak |left/right tyre force difference x track / 2| while braking; bound "
              "(mu_high - mu_low) m g / 2 x track / 2, the most the two sides' adhesion can make. The ABS "
              "controls each wheel alone (no yaw-moment build-up delay): the driver has to counter-steer "
              "this much.", "",
              "| vehicle | v0 | mean decel split | mean decel mu 0.8 | ratio (>= 55 %) | peak yaw moment | bound | "
              "longest lock |", "|---|---|---|---|---|---|---|---|"]
    for veh in VEHICLES:
        for v0 in (80, 120):
            hi = run(sil, out, f"{veh}_{v0}_hi", ["--vehicle", veh, "--v0-kmh", str(v0), "--mu", "0.8"])
            sp = run(sil, out, f"{veh}_{v0}_split", ["--vehicle", veh, "--v0-kmh", str(v0), "--mu-left", "0.8",
                                                   "--mu-right", "0.2"])
            bound = yaw_bound_Nm(veh)
            ratio = sp["decel_mean_mps2"] / hi["decel_mean_mps2"]
            good = ratio >= 0.55 and sp["yaw_moment_max_Nm"] <= bound and sp["wheel_lock_max_s"] <= 0.100
            ok &= good
            lines.append(f"| {veh} | {v0} km/h | {sp['decel_mean_mps2']:.2f} m/s^2 | {hi['decel_mean_mps2']:.2f} m/s^2 | "
                         f"{100 * ratio:.1f} %{'' if good else ' **FAIL**'} | {sp['yaw_moment_max_Nm']:.0f} Nm | "
                         f"{bound:.0f} Nm | {1000 * sp['wheel_lock_max_s']:.0f} ms |")
    lines += ["", "### Wet and snow: the surfaces' own Magic Formula shapes (`--surface`)", "",
              "The same full-pedal stops on the wet and snow shapes of the vehicle files' [tyre] (wet_mf_*, "
              "snow_mf_*; MathWorks' typical coefficients after Pacejka), the dry shape above being the "
              "default. The ABS's slip target is the dry curve's optimum (0.18); the wet curve peaks at "
              "0.089 and gives about 93 % of its peak at 0.18, the snow curve peaks at 0.31. The rows at "
              "the wet shape's own mu 0.82 are not within the limit (a known gap, `not met`: the ABS does "
              "not yet find the road's peak); the others are required.", "",
              "| vehicle | v0 | surface | mu | distance | v0^2/(2 mu g) | ratio | longest lock |",
              "|---|---|---|---|---|---|---|---|"]
    for veh in VEHICLES:
        for v0 in (80, 120):
            for surface, mu, required in (("wet", 0.82, False), ("wet", 0.5, True), ("snow", 0.3, True)):
                s = run(sil, out, f"{veh}_{v0}_{surface}_{mu}", ["--vehicle", veh, "--v0-kmh", str(v0),
                                                                   "--surface", surface, "--mu", str(mu)])
                ideal = (v0 / 3.6) ** 2 / (2 * mu * G)
                ratio = s["stop_distance_m"] / ideal
                good = ratio <= 1.10 and s["wheel_lock_max_s"] <= 0.100
                if required:
                    ok &= good
                mark = "" if good else (" **FAIL**" if required else " (not met)")
                lines.append(f"| {veh} | {v0} km/h | {surface} | {mu} | {s['stop_distance_m']:.1f} m | {ideal:.1f} m | "
                             f"{100 * ratio:.1f} %{mark} | {1000 * s['wheel_lock_max_s']:.0f} ms |")
    lines += ["", "### On a 6 % grade, up and down", "",
              "The accelerometer reads g sin(theta) besides the car's deceleration, so the ABS's speed "
              "reference drifts (behind the car downhill, ahead of it uphill) and only its re-anchoring "
              "holds it to the car. Required: no wheel locked over 100 ms. Reference behind / ahead: the "
              "most the trace's `speed_est_mps` trailed or led the car while slip control was on above "
              "1 m/s (informative).", "",
              "| vehicle | v0 | grade | mu | distance | longest lock | reference behind / ahead |",
              "|---|---|---|---|---|---|---|"]
    for veh in VEHICLES:
        for v0 in (80, 120):
            for grade in (6, -6):
                for mu in (0.5, 0.2):
                    tag = f"{veh}_{v0}_g{grade}_{mu}"
                    s = run(sil, out, tag, ["--vehicle", veh, "--v0-kmh", str(v0), "--mu", str(mu),
                                            "--grade-pct", str(grade)], trace=True)
                    behind, ahead = reference_error_mps(out / f"{tag}.csv")
                    good = s["stopped"] and s["wheel_lock_max_s"] <= 0.100
                    ok &= good
                    lines.append(f"| {veh} | {v0} km/h | {grade:+d} % | {mu} | {s['stop_distance_m']:.1f} m | "
                                 f"{1000 * s['wheel_lock_max_s']:.0f} ms{'' if good else ' **FAIL**'} | "
                                 f"{behind:.2f} / {ahead:.2f} m/s |")
    lines += ["", "### The MF 5.2 tyre (`--tyre mf52`; not what the results rest on yet)", "",
              "The dry stops above with MF 5.2's load sensitivity and longitudinal relaxation length ([tyre] "
              "mf_p*, TUM FTM's passenger-car tyre file) added to the plant's tyre. Informative: the ABS and "
              "the stability guard are calibrated on the default tyre (docs/RESULTS.md, the tyre section).", "",
              "| vehicle | v0 | mu | distance | ratio | default tyre | longest lock |", "|---|---|---|---|---|---|---|"]
    for veh in VEHICLES:
        for v0 in (80, 120):
            for mu in (0.85, 0.5, 0.3):
                s = run(sil, out, f"{veh}_{v0}_{mu}_mf52", ["--vehicle", veh, "--v0-kmh", str(v0), "--mu", str(mu),
                                                            "--tyre", "mf52"])
                base = json.loads((out / f"{veh}_{v0}_{mu}.json").read_text())
                ideal = (v0 / 3.6) ** 2 / (2 * mu * G)
                ratio = s["stop_distance_m"] / ideal
                over = "" if ratio <= 1.10 and s["wheel_lock_max_s"] <= 0.100 else " (over)"
                lines.append(f"| {veh} | {v0} km/h | {mu} | {s['stop_distance_m']:.1f} m | {100 * ratio:.1f} %{over} | "
                             f"{100 * base['stop_distance_m'] / ideal:.1f} % | {1000 * s['wheel_lock_max_s']:.0f} ms |")
    return "\n".join(lines) + "\n", ok


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sil", default=str(ROOT / "build" / "host" / "sil"))
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "abs_stops")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "RESULTS.md")
    args = ap.parse_args(argv)
    if not os.access(args.sil, os.X_OK):
        print(f"abs-stops: {args.sil}: not built (run make)", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        text, ok = render(args.sil, args.out)
    except RuntimeError as exc:
        print(f"abs-stops: {exc}", file=sys.stderr)
        return 2
    write_atomic(args.out / "abs_stops.md", text)
    if str(args.doc) and args.doc.is_file():
        replace_block(args.doc, BEGIN, END, text)
    print(f"{args.out}/abs_stops.md: {'all within the limits' if ok else 'LIMITS NOT MET'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
