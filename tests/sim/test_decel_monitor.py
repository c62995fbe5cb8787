# SPDX-License-Identifier: MIT
"""Deceleration monitor and accelerometer plausibility (firmware/decel_mon.h)
in the SIL:
- no clean run raises DIAG_ID_DECEL or DIAG_ID_ACCEL_LOST (Table 4 stops
  with the launch, the cycles, ABS stops, split mu, 10 % grades, both
  vehicles);
- both hydraulic circuits losing their pressure 1 s into a z 0.35 stop is
  DIAG_ID_DECEL within 100 ms (never the accelerometer), and after the
  push-through hold the wheels brake at least the demand again;
- an accelerometer stuck from 1 s (at the launch's +2 m/s^2) is
  DIAG_ID_ACCEL_LOST within 100 ms of the brake demand, never DIAG_ID_DECEL,
  and the stop is the clean one (the ABS is not misled into releasing);
- stuck at 1 s of an ABS stop on mu 0.3 it reads the true deceleration,
  which stays so to the end: harmless and not seen, and the stop keeps the
  bound of tests/sim/test_abs.py."""
import csv
import json
import os
import subprocess

import pytest

from vehicle_sources import no_feedback_source

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
CYCLES = os.path.join(ROOT, "tables", "cycles")
VEHICLES = ["ma2020", "yang2020"]
DECEL_BIT = 1 << 15      # DIAG_ID_DECEL (firmware/diag.h)
ACCEL_BIT = 1 << 6       # DIAG_ID_ACCEL_LOST
DETECT_S = 0.100         # the brief: anything that changes the deceleration, within 100 ms
TICK_S = 0.005
HOLD_S = 0.100           # demand_hold_us of both calibrations (push-through after it)
RECOVERY_S = 0.100       # as tools/brakesim/fault_matrix.py: the force is back 100 ms after that
G = 9.8
ABS_DIST_LIMIT = 1.10    # tests/sim/test_abs.py: within 110 % of v0^2 / (2 mu g)

TABLE4 = ["--v0-kmh", "80", "--launch", "--ramp-s", "0"]
CLEAN = {
    "z0.10": ["--brake-z", "0.10", *TABLE4],
    "z0.35": ["--brake-z", "0.35", *TABLE4],
    "z0.75": ["--brake-z", "0.75", *TABLE4],
    "udds": ["--cycle", os.path.join(CYCLES, "udds.csv")],
    "nycc": ["--cycle", os.path.join(CYCLES, "nycc.csv")],
    "hwfet": ["--cycle", os.path.join(CYCLES, "hwfet.csv")],
    "abs_mu0.3": ["--brake-z", "1.0", "--mu", "0.3"],
    "abs_mu0.85": ["--brake-z", "1.0", "--mu", "0.85"],
    "split_mu": ["--brake-z", "1.0", "--mu-left", "0.8", "--mu-right", "0.2"],
    "uphill10": ["--brake-z", "0.35", "--grade-pct", "10"],
    "downhill10": ["--brake-z", "0.35", "--grade-pct", "-10"],
}


def sil(tmp_path, tag, args, trace=False):
    assert os.access(SIL, os.X_OK), f"{SIL} not built"
    summary = tmp_path / f"{tag}.json"
    cmd = [SIL, *args, "--summary-json", str(summary)]
    if trace:
        cmd += ["--trace-csv", str(tmp_path / f"{tag}.csv")]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    s = json.loads(summary.read_text())
    rows = None
    if trace:
        with open(tmp_path / f"{tag}.csv", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    return s, rows


def first_time(rows, pred):
    return next((float(r["time_s"]) for r in rows if pred(r)), None)


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("name", sorted(CLEAN))
def test_sil_clean_run_no_decel_nor_accel_fault(tmp_path, vehicle, name):
    s, _ = sil(tmp_path, name, ["--vehicle", vehicle, *CLEAN[name]])
    assert s["diag_faults_seen"] & (DECEL_BIT | ACCEL_BIT) == 0, (vehicle, name, s["diag_faults_seen"])


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_sil_both_circuits_lose_pressure_decel_in_100ms_push_through_brakes(tmp_path, vehicle):
    s, rows = sil(tmp_path, "hyd0", ["--vehicle", no_feedback_source(tmp_path, vehicle), "--brake-z", "0.35",
                                     "--v0-kmh", "80", "--fault", "hyd-front-gain=0@1", "--fault",
                                     "hyd-rear-gain=0@1"], trace=True)
    assert [f["detected"] for f in s["faults"]] == ["DIAG_ID_DECEL", "DIAG_ID_DECEL"]
    t_det = s["faults"][0]["t_detect_s"]
    assert 1.0 < t_det <= 1.0 + DETECT_S + 1e-9
    assert s["diag_faults_seen"] & ACCEL_BIT == 0  # the accelerometer is not blamed
    # Push-through after the hold: the driver's pressure brakes through the
    # open isolation valves, past the failed pressure control.
    t_from = t_det + HOLD_S + RECOVERY_S
    judged = [r for r in rows if t_from <= float(r["time_s"]) <= t_from + 1.0 and float(r["speed_mps"]) > 1.0]
    assert judged
    for r in judged:
        applied = float(r["brake_force_front_N"]) + float(r["brake_force_rear_N"])
        assert applied >= 0.95 * float(r["force_demand_N"]), (r["time_s"], applied, r["force_demand_N"])


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_sil_accel_stuck_at_launch_lost_within_100ms_of_braking_stop_unchanged(tmp_path, vehicle):
    args = ["--vehicle", vehicle, *CLEAN["z0.35"]]
    base, _ = sil(tmp_path, "base", args)
    s, rows = sil(tmp_path, "stuck", args + ["--fault", "accel-stuck@1"], trace=True)
    (f,) = s["faults"]
    assert f["detected"] == "DIAG_ID_ACCEL_LOST"
    t_brake = first_time(rows, lambda r: float(r["z_demand"]) > 0.0)
    t_lost = first_time(rows, lambda r: int(r["diag_active"]) & ACCEL_BIT)
    assert t_brake is not None and t_lost is not None
    assert t_lost - t_brake <= DETECT_S + 1e-9, (t_brake, t_lost)
    assert s["diag_faults_seen"] & DECEL_BIT == 0  # the brakes are not blamed
    assert s["abs_active_s"] == base["abs_active_s"] == 0
    assert s["stop_distance_m"] == pytest.approx(base["stop_distance_m"], rel=0.01)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_sil_accel_stuck_in_abs_stop_harmless_within_abs_bound(tmp_path, vehicle):
    mu, v0 = 0.3, 80.0 / 3.6
    s, rows = sil(tmp_path, "abs", ["--vehicle", vehicle, "--brake-z", "1.0", "--mu", f"{mu}",
                                    "--fault", "accel-stuck@1"], trace=True)
    assert s["stopped"]
    assert s["stop_distance_m"] <= ABS_DIST_LIMIT * v0 * v0 / (2.0 * mu * G)
    assert s["diag_faults_seen"] & DECEL_BIT == 0
