# SPDX-License-Identifier: MIT
"""Hydraulic circuit-pressure monitor (firmware/hyd_mon.h) in the SIL: a
modulator that builds G x the requested pressure, injected 1 s into a z 0.35
stop from 80 km/h (ma2020 and yang2020, mu 0.85), is reported as
DIAG_ID_HYD_PRESSURE within 100 ms, the driver's master-cylinder pressure is
then pushed through (past the modulator: the gain no longer acts), the stop
is no longer than the no-fault run's plus 5 % (no loss of braking) nor
shorter than a push-through can make it (the run's times the demand map's
over the calipers' force per kPa, less 5 %: the push-through brakes with the
pedal's pressure, docs/SAFETY.md), and the applied rear is above curve I for
at most 0.1 s after detection. A vehicle whose ESC reports no circuit
pressures judges nothing; while ESC_HYD_PRESSURE is timed out nothing is
judged, and the fault is found once the frames are back; no clean run raises
the fault."""
import csv
import json
import os
import subprocess
import tomllib

import pytest

from vehicle_sources import no_feedback_source

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
UDDS = os.path.join(ROOT, "tables", "cycles", "udds.csv")
STOP = ["--brake-z", "0.35", "--v0-kmh", "80"]
T_INJECT_S = 1.0
DETECT_S = 0.100         # anything that changes the deceleration: found within 100 ms
DIST_FRAC = 0.05         # stop within 5 % of the no-fault run (H2)
CURVE_I_AFTER_S = 0.100  # rear above curve I at most 0.1 s after detection (H4)
HYD_BIT = 1 << 14        # DIAG_ID_HYD_PRESSURE (firmware/diag.h)
VEHICLES = ("ma2020", "yang2020")


def table(vehicle):
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        return tomllib.load(f)


def push_through_floor_frac(vehicle):
    """The demand map's tyre force per kPa over the calipers' (both circuits): the shortest
    stop a push-through gives, as a fraction of the by-wire one (distance ~ 1 / force)."""
    src = table(vehicle)
    dem, hyd = src["driver"], src["hydraulic"]
    assert dem["demand_source"]["value"] == "mcp"
    map_N_per_kPa = src["vehicle"]["mass_test_kg"]["value"] * src["environment"]["gravity_mps2"]["value"] / (
        dem["mcp_full_kPa"]["value"] - dem["mcp_zero_kPa"]["value"])
    front = hyd["gain_front_N_per_kPa"]["value"]
    beta = hyd["beta_b"]["value"]
    return map_N_per_kPa / (front + front * (1.0 - beta) / beta)


def sil(tmp_path, tag, args):
    assert os.access(SIL, os.X_OK), f"{SIL} not built"
    summary, trace, ctrl = tmp_path / f"{tag}.json", tmp_path / f"{tag}.csv", tmp_path / f"{tag}_c.csv"
    r = subprocess.run([SIL, *args, "--summary-json", str(summary), "--trace-csv", str(trace),
                        "--ctrl-trace-csv", str(ctrl)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    with open(trace, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    with open(ctrl, encoding="utf-8") as f:
        crows = list(csv.DictReader(f))
    return json.loads(summary.read_text()), rows, crows


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    out = tmp_path_factory.mktemp("base")
    runs = {}
    for v in VEHICLES:
        s, _, _ = sil(out, v, [*STOP, "--vehicle", v])
        assert s["faults"] == [] and s["diag_faults_seen"] == 0
        runs[v] = s
    return runs


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("axle,gain", [("front", 0.5), ("rear", 1.5)])
def test_hyd_gain_fault_detected_pushed_through_stop_held(tmp_path, base, vehicle, axle, gain):
    s, rows, crows = sil(tmp_path, "f", [*STOP, "--vehicle", vehicle,
                                         "--fault", f"hyd-{axle}-gain={gain:g}@{T_INJECT_S:g}"])
    (f,) = s["faults"]
    assert f["detected"] == "DIAG_ID_HYD_PRESSURE"
    assert T_INJECT_S < f["t_detect_s"] <= T_INJECT_S + DETECT_S + 1e-9
    assert s["diag_faults_seen"] == HYD_BIT
    clean = base[vehicle]["stop_distance_m"]
    floor = push_through_floor_frac(vehicle) * (1.0 - DIST_FRAC) * clean
    assert floor <= s["stop_distance_m"] <= (1.0 + DIST_FRAC) * clean, (s["stop_distance_m"], floor, clean)
    assert f["curve_i_violation_actual_after_detect_s"] <= CURVE_I_AFTER_S
    # Pushed through from the tick after detection: no pressure requests, and
    # once the 40 ms lag has settled (10 lags) both circuits carry the
    # driver's pressure (the faulty gain no longer acts), within 1 % + 2 kPa.
    lag_s = table(vehicle)["hydraulic"]["tau_s"]["value"]
    after = [(r, c) for r, c in zip(rows, crows) if float(r["time_s"]) > f["t_detect_s"] + 0.006]
    assert after and all(float(c["hyd_pressure_front_cmd_kPa"]) == 0.0 == float(c["hyd_pressure_rear_cmd_kPa"])
                         for _, c in after)
    settled = [(r, c) for r, c in after if float(r["time_s"]) > f["t_detect_s"] + 10 * lag_s
               and float(r["speed_mps"]) > 1.0]
    assert len(settled) > 100
    for r, c in settled:
        mcp = float(c["master_cyl_pressure_kPa"])
        for col in ("hyd_pressure_front_kPa", "hyd_pressure_rear_kPa"):
            assert abs(float(r[col]) - mcp) <= 0.01 * mcp + 2.0, (r["time_s"], col, r[col], mcp)


@pytest.mark.parametrize("link", [[], ["--link", "inproc"]], ids=["direct", "inproc"])
def test_hyd_gain_fault_no_feedback_vehicle_not_judged(tmp_path, link):
    """Without the ESC's circuit pressures the hydraulic monitor judges nothing;
    what the lost front pressure does to the car is the deceleration
    monitor's to find (tests/sim/test_decel_monitor.py)."""
    s, rows, _ = sil(tmp_path, "n", [*STOP, *link, "--vehicle", no_feedback_source(tmp_path, "ma2020"),
                                     "--fault", f"hyd-front-gain=0.5@{T_INJECT_S:g}"])
    assert s["faults"][0]["detected"] != "DIAG_ID_HYD_PRESSURE"
    assert s["diag_faults_seen"] & HYD_BIT == 0
    assert all(int(r["diag_active"]) & HYD_BIT == 0 for r in rows)


def test_hyd_pressure_frames_timed_out_not_judged_then_judged(tmp_path):
    """ESC_HYD_PRESSURE stopped from 0.9 s to 1.4 s, the front circuit at half from 1 s: nothing
    while the frames are away (timed out 20 ms after the last), DIAG_ID_HYD_PRESSURE within
    100 ms of their return."""
    t_back = 1.4
    s, rows, _ = sil(tmp_path, "t", [*STOP, "--link", "inproc", "--link-fault", "hyd-pressure-stop@0.9:0.5",
                                     "--fault", f"hyd-front-gain=0.5@{T_INJECT_S:g}"])
    first = next(float(r["time_s"]) for r in rows if int(r["diag_active"]) & HYD_BIT)
    assert t_back < first <= t_back + DETECT_S + 1e-9
    assert s["faults"][0]["detected"] == "DIAG_ID_HYD_PRESSURE"


CLEAN = [
    *[(v, f"z{z}", ["--brake-z", z, "--v0-kmh", "80", "--launch", "--ramp-s", "0"])
      for v in VEHICLES for z in ("0.10", "0.35", "0.75")],
    *[(v, "udds", ["--cycle", UDDS]) for v in VEHICLES],
    *[(v, "abs", ["--brake-z", "1.0", "--mu", "0.3"]) for v in VEHICLES],
    *[(v, "split", ["--brake-z", "0.5", "--mu-left", "0.8", "--mu-right", "0.3"]) for v in VEHICLES],
    ("yang2020", "independent-abs", ["--brake-z", "1.0", "--mu", "0.3", "--hydraulic", "independent"]),
    ("ma2020", "inproc-z0.75", ["--brake-z", "0.75", "--link", "inproc"]),
]


@pytest.mark.parametrize("vehicle,name,args", CLEAN, ids=[f"{v}-{n}" for v, n, _ in CLEAN])
def test_hyd_clean_run_raises_nothing(tmp_path, vehicle, name, args):
    s, rows, _ = sil(tmp_path, "c", [*args, "--vehicle", vehicle])
    assert s["diag_faults_seen"] & HYD_BIT == 0
    assert all(int(r["diag_active"]) & HYD_BIT == 0 for r in rows)
