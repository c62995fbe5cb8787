# SPDX-License-Identifier: MIT
"""Trace following and braking energy at the wheels in the SIL summary.

Cycle runs report how well the car followed its cycle (trace_miss_rms_mps,
trace_miss_max_mps, distance_shortfall_pct, cycle_followed) and warn on
stderr past the product owner's limits (SIL_TRACE_* in host_sim/sil.h:
2 % of distance short, 1 m/s RMS). Every run reports the braking energy at
the wheels (wheel_braking_energy_J, with the rotating kinetic energy;
patch_braking_energy_J, the contact patches alone) and the conventional
recovery figure recovery_of_wheel_braking_pct. The figures are recomputed
here from the trace, the cycle CSV and the vehicle's TOML, not from the SIL.
"""
import csv
import json
import math
import os
import subprocess
import sys
import tomllib

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
CYCLES = os.path.join(ROOT, "tables", "cycles")
SHORTFALL_MAX_PCT = 2.0     # host_sim/sil.h SIL_TRACE_SHORTFALL_MAX_PCT (product owner)
MISS_RMS_MAX_MPS = 1.0      # host_sim/sil.h SIL_TRACE_MISS_RMS_MAX_MPS (product owner)
TICK_S = 0.005              # controller tick of both vehicles (calib tick_us 5000)
# NREL FASTSim 3.1.0 (PyPI), run with ma2020's parameters (mass, C_D A, rolling
# coefficient, tyre radius) on UDDS: braking energy at the wheels, the negative
# tractive work at the contact patches, 546.7 Wh.
FASTSIM_UDDS_MA2020_BRAKING_WH = 546.7


def run_sil(tmp_path, name, args, trace=False):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    out = tmp_path / f"{name}.json"
    extra = ["--summary-json", str(out)]
    if trace:
        extra += ["--trace-csv", str(tmp_path / f"{name}.csv")]
    r = subprocess.run([SIL, *args, *extra], capture_output=True, text=True, timeout=600,
                       env=dict(os.environ, BRAKE_PYTHON=sys.executable))
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text()), r.stderr


def read_cycle(name):
    with open(os.path.join(CYCLES, name), encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return [float(r["time_s"]) for r in rows], [float(r["speed_mps"]) for r in rows]


def target_at(ts, vs, t):
    """host_sim/cycle.c cycle_target: linear between samples, held outside."""
    if t <= ts[0]:
        return vs[0]
    if t >= ts[-1]:
        return vs[-1]
    lo, hi = 0, len(ts) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ts[mid] <= t:
            lo = mid
        else:
            hi = mid
    return vs[lo] + (vs[hi] - vs[lo]) / (ts[hi] - ts[lo]) * (t - ts[lo])


def read_trace(path):
    with open(path, encoding="utf-8") as f:
        return [(float(r["time_s"]), float(r["speed_mps"]), float(r["brake_force_front_N"]),
                 float(r["brake_force_rear_N"])) for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("trace")
    res = {}
    for name, cyc in (("udds", "udds.csv"), ("wltc", "wltc_class3.csv"), ("us06", "us06.csv")):
        res[name] = run_sil(d, name, ["--vehicle", "ma2020", "--cycle", os.path.join(CYCLES, cyc)], trace=True)
        res[name] = (*res[name], str(d / f"{name}.csv"), cyc)
    return res


def test_sil_udds_ma2020_followed_no_warning(runs):
    s, err, _, _ = runs["udds"]
    assert s["distance_shortfall_pct"] < SHORTFALL_MAX_PCT
    assert s["trace_miss_rms_mps"] < MISS_RMS_MAX_MPS
    assert s["cycle_followed"] is True
    assert "warning" not in err, err


@pytest.mark.parametrize("name", ["wltc", "us06"])
def test_sil_fast_cycle_ma2020_not_followed_warns_past_limits(runs, name):
    # ma2020's envelope ends at 5000 rpm: 5000 x 2 pi / 60 x 0.280 m / 5.46 = 26.9 m/s
    # (96.7 km/h); WLTC class 3 and US06 ask for 131 and 129 km/h.
    s, err, _, _ = runs[name]
    assert s["distance_shortfall_pct"] > SHORTFALL_MAX_PCT
    assert s["trace_miss_rms_mps"] > MISS_RMS_MAX_MPS
    assert s["cycle_followed"] is False
    warnings = [ln for ln in err.splitlines() if ln.startswith("sil: warning:")]
    assert len(warnings) == 1, err
    assert "did not follow" in warnings[0] and os.path.basename(runs[name][3]) in warnings[0]


def write_cycle(path, points, end_s):
    """A 1 Hz cycle CSV, linear between (time_s, speed_mps) points."""
    rows = ["time_s,speed_mps"]
    for t in range(0, end_s + 1):
        for (t0, v0), (t1, v1) in zip(points, points[1:]):
            if t0 <= t <= t1:
                rows.append(f"{t},{v0 + (v1 - v0) * (t - t0) / (t1 - t0):.3f}")
                break
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return str(path)


# Each exceeds one limit only, so each limit is tested on its own:
# "cruise": 27.5 m/s held for 600 s, above ma2020's top speed (its envelope
# falls to 0 at 5000 rpm = 26.9 m/s; the car settles ~0.7 m/s below the
# target): about 2.6 % short at about 0.7 m/s RMS.
# "burst": 15 m/s for 40 min with one minute at 35 m/s: about 8 m/s missed
# for a minute: about 1.4 m/s RMS, but about 1.5 % short over the whole cycle.
SYNTHETIC = {
    "cruise": ([(0, 27.5), (600, 27.5)], 600, "shortfall"),
    "burst": ([(0, 15.0), (2100, 15.0), (2120, 35.0), (2180, 35.0), (2200, 15.0), (2400, 15.0)], 2400, "rms"),
}


@pytest.mark.parametrize("name", sorted(SYNTHETIC))
def test_sil_cycle_one_limit_exceeded_warns(tmp_path, name):
    points, end_s, which = SYNTHETIC[name]
    cyc = write_cycle(tmp_path / f"{name}.csv", points, end_s)
    s, err = run_sil(tmp_path, name, ["--vehicle", "ma2020", "--cycle", cyc])
    if which == "shortfall":
        assert s["distance_shortfall_pct"] > SHORTFALL_MAX_PCT and s["trace_miss_rms_mps"] < MISS_RMS_MAX_MPS
    else:
        assert s["distance_shortfall_pct"] < SHORTFALL_MAX_PCT and s["trace_miss_rms_mps"] > MISS_RMS_MAX_MPS
    assert s["cycle_followed"] is False
    assert sum(ln.startswith("sil: warning:") for ln in err.splitlines()) == 1, err


@pytest.mark.parametrize("name", ["udds", "wltc"])
def test_trace_miss_from_trace_csv_matches_summary(runs, name):
    s, _, trace_path, cyc = runs[name]
    ts, vs = read_cycle(cyc)
    rows = read_trace(trace_path)
    assert len(rows) == s["ticks"]
    sq = 0.0
    mx = 0.0
    for t, v, _, _ in rows:
        miss = target_at(ts, vs, ts[0] + t) - v
        sq += miss * miss * TICK_S
        mx = max(mx, abs(miss))
    duration = rows[-1][0]
    rms = math.sqrt(sq / duration)
    # The trace rounds speed to 1e-5 m/s (report.c "%.5f") and time to 1e-4 s
    # (exact for 5 ms ticks): each miss is off by at most 5e-6 m/s, and so are
    # its RMS and maximum.
    assert rms == pytest.approx(s["trace_miss_rms_mps"], abs=5e-6 + 1e-9)
    assert mx == pytest.approx(s["trace_miss_max_mps"], abs=5e-6 + 1e-9)
    # Target distance: the exact integral of the piecewise-linear cycle
    # (trapezoids between its samples) up to the run's end.
    t_end = ts[0] + duration
    target = 0.0
    for i in range(1, len(ts)):
        if ts[i] <= t_end:
            target += 0.5 * (vs[i - 1] + vs[i]) * (ts[i] - ts[i - 1])
        elif ts[i - 1] < t_end:
            target += 0.5 * (vs[i - 1] + target_at(ts, vs, t_end)) * (t_end - ts[i - 1])
    assert target == pytest.approx(s["distance_target_m"], rel=1e-9)
    # Driven distance from the trace's speeds (trapezoids over the ticks,
    # starting from the cycle's first speed). Between two samples 5 ms apart
    # the speed is monotonic, so the exact integral lies within half the
    # left/right rectangle spread: TICK_S / 2 x the total variation of v.
    speeds = [vs[0]] + [r[1] for r in rows]
    driven = sum(0.5 * (a + b) * TICK_S for a, b in zip(speeds, speeds[1:]))
    tol_m = 0.5 * TICK_S * sum(abs(b - a) for a, b in zip(speeds, speeds[1:])) + 1e-5 * TICK_S * len(rows)
    shortfall = 100.0 * (target - driven) / target
    assert shortfall == pytest.approx(s["distance_shortfall_pct"], abs=100.0 * tol_m / target)


def rotor_gear_bound_J(rows, vehicle="ma2020"):
    """What the gear's loss on the rotors' inertia torque can move the braking
    at the wheels by: (1 / eta - 1) of the rotors' kinetic energy the braking
    takes (the rotor sits on the motor side of the gear, so its inertia torque
    passes the gear's efficiency eta; the rotors' energy is 1/2 J_m (G v / r)^2
    on each axle, from the traced speeds)."""
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        t = tomllib.load(f)
    d = t["drivetrain"]
    r = t["tyre"]["radius_dynamic_m"]["value"]
    eta = d["gear_eff"]["value"]
    j_eq = t["motor"]["inertia_kgm2"]["value"] * (d["gear_ratio_front"]["value"] ** 2 +
                                                  d["gear_ratio_rear"]["value"] ** 2) / (r * r)
    drops = sum(max(0.0, 0.5 * j_eq * (a[1] ** 2 - b[1] ** 2)) for a, b in zip(rows, rows[1:]))
    return (1.0 / eta - 1.0) * drops


def test_wheel_braking_energy_from_trace_brake_forces_agrees(runs):
    # The trace's brake_force_*_N are the brakes and the motors' torque at the
    # wheels (+ braking): their power F v is the braking the wheel assemblies
    # take, which per wheel equals wheel_braking power up to the tyre slip
    # times the wheel's inertia power (second order, below 1e-4 of it here)
    # and the gear's loss on the rotors' inertia torque (rotor_gear_bound_J).
    # Sampled once per tick against the plant's 1 ms substeps: the
    # rectangle sum differs from the integral by at most TICK_S / 2 x the
    # total variation of the braking power.
    s, _, trace_path, _ = runs["udds"]
    rows = read_trace(trace_path)
    p = [max(0.0, (ff + fr) * v) for _, v, ff, fr in rows]
    energy = sum(p) * TICK_S
    tol = (0.5 * TICK_S * sum(abs(b - a) for a, b in zip(p, p[1:])) + 1e-4 * s["wheel_braking_energy_J"] +
           rotor_gear_bound_J(rows))
    assert energy == pytest.approx(s["wheel_braking_energy_J"], abs=tol)
    assert s["recovery_of_wheel_braking_pct"] == pytest.approx(
        100.0 * s["recovered_energy_J"] / s["wheel_braking_energy_J"], rel=1e-9)


def road_load_params(vehicle="ma2020"):
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        t = tomllib.load(f)
    v = t["vehicle"]
    return (v["mass_test_kg"]["value"], t["environment"]["gravity_mps2"]["value"],
            t["environment"]["air_density_kgpm3"]["value"] * v["drag_coeff"]["value"] * v["frontal_area_m2"]["value"],
            v["rolling_coeff"]["value"])


def tractive_work_J(m, g, rho_cda, crr, v0, v1, dt):
    """FASTSim's tractive work over one step: 1/2 m (v1^2 - v0^2) plus aero and
    rolling resistance at the step's mean speed (flat road; the plant fades
    rolling resistance in below 0.05 m/s, PLANT_V_ROLL_MPS)."""
    va = 0.5 * (v0 + v1)
    return 0.5 * m * (v1 * v1 - v0 * v0) + (0.5 * rho_cda * va * va + crr * m * g * min(1.0, va / 0.05)) * va * dt


def test_patch_braking_energy_from_trace_speeds_agrees(runs):
    # Contact-patch power is sum fx v = m a v + road load x v (no rotating
    # part), so the patch braking follows from the traced speeds and the
    # vehicle's road-load data alone. Per tick against the plant's 1 ms
    # substeps, the two differ only where the power changes sign inside a
    # tick: bounded by the |work| of the ticks next to a sign change, plus the
    # speed rounding (1e-5 m/s: m v 1e-5 J per sign change, the sums
    # telescope in between).
    s, _, trace_path, cyc = runs["udds"]
    m, g, rho_cda, crr = road_load_params()
    ts, vs = read_cycle(cyc)
    speeds = [vs[0]] + [r[1] for r in read_trace(trace_path)]
    w = [tractive_work_J(m, g, rho_cda, crr, a, b, TICK_S) for a, b in zip(speeds, speeds[1:])]
    energy = sum(max(0.0, -x) for x in w)
    edges = [k for k in range(1, len(w) - 1) if (w[k - 1] < 0) != (w[k] < 0) or (w[k + 1] < 0) != (w[k] < 0)]
    tol = sum(abs(w[k]) for k in edges) + len(edges) * m * max(speeds) * 1e-5
    assert energy == pytest.approx(s["patch_braking_energy_J"], abs=tol)


def test_fastsim_formula_udds_ma2020_gives_documented_figure():
    # FASTSim's braking energy at the wheels: sum of max(0, -tractive work)
    # over the cycle's own 1 s steps, followed exactly. Recomputed here from
    # the cycle CSV and ma2020's TOML it must give the documented 546.7 Wh
    # (printed to 0.1 Wh).
    m, g, rho_cda, crr = road_load_params()
    ts, vs = read_cycle("udds.csv")
    energy = sum(max(0.0, -tractive_work_J(m, g, rho_cda, crr, vs[i - 1], vs[i], ts[i] - ts[i - 1]))
                 for i in range(1, len(ts)))
    assert energy / 3600.0 == pytest.approx(FASTSIM_UDDS_MA2020_BRAKING_WH, abs=0.05)


def test_wheel_braking_energy_udds_ma2020_matches_fastsim(runs):
    # FASTSim's wheel power is the contact patches' (no motor rotor inertia):
    # compare the patch figure. The formula is the same (the two tests above),
    # so the gap is the SIL's own speed against FASTSim's exact 1 s trace: the
    # driver model misses UDDS by ~0.01 m/s RMS, and each correction is a
    # little braking the cycle does not have. 1 % is a judgement, not a bound
    # (measured 0.15 % on 2026-12-24): tight enough to tell the patch figure
    # from the one with the rotating part (14 % above it on ma2020).
    s, _, _, _ = runs["udds"]
    assert s["patch_braking_energy_J"] / 3600.0 == pytest.approx(FASTSIM_UDDS_MA2020_BRAKING_WH, rel=0.01)


def test_wheel_braking_energy_stop_no_launch_equals_kinetic_energy_drop(tmp_path):
    # A stop from 80 km/h without the launch brakes from the first tick, so the
    # tractive power is never positive and the braking at the wheels is the
    # kinetic energy lost less the road load's work (energy terms of the plant),
    # the rotating part being the rotors' and wheels' own kinetic energy.
    s, _ = run_sil(tmp_path, "z35", ["--vehicle", "ma2020", "--brake-z", "0.35", "--v0-kmh", "80", "--ramp-s", "0"])
    e = s["energy"]
    with open(os.path.join(ROOT, "tables", "ma2020.toml"), "rb") as f:
        t = tomllib.load(f)
    v0 = 80.0 / 3.6
    m = t["vehicle"]["mass_test_kg"]["value"]
    r = t["tyre"]["radius_dynamic_m"]["value"]
    j_w = t["tyre"]["wheel_inertia_kgm2"]["value"]
    j_m = t["motor"]["inertia_kgm2"]["value"]
    i_f = t["drivetrain"]["gear_ratio_front"]["value"]
    i_r = t["drivetrain"]["gear_ratio_rear"]["value"]
    # Hand calculation of the initial kinetic energies (wheels rolling at v0 / r).
    assert e["ke_trans_init_J"] == pytest.approx(0.5 * m * v0 ** 2, rel=1e-9)
    ke_rot0 = 0.5 * (4 * j_w + j_m * (i_f ** 2 + i_r ** 2)) * (v0 / r) ** 2
    assert e["ke_rot_init_J"] == pytest.approx(ke_rot0, rel=1e-9)
    road = e["aero_J"] + e["rolling_J"] + e["grade_J"]
    # Summary numbers carry 10 significant digits: 1e-9 relative of the sums.
    patch = e["ke_trans_init_J"] - e["ke_trans_end_J"] - road
    assert s["patch_braking_energy_J"] == pytest.approx(patch, rel=1e-8)
    rot = e["ke_rot_init_J"] - e["ke_rot_end_J"]
    assert s["wheel_braking_energy_J"] == pytest.approx(patch + rot, rel=1e-8)
    assert s["trace_miss_rms_mps"] is None and s["distance_shortfall_pct"] is None
    assert s["cycle_followed"] is None
