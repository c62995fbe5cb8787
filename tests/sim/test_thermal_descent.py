# SPDX-License-Identifier: MIT
"""Motors heat on a long descent: a 20-minute 6 % descent at 60 km/h.

The SIL drives a constant 60 km/h cycle (written here) with --grade-pct -6;
the cycle driver (host_sim/driver.c, feedforward + PI on the speed error)
holds the speed with the brake pedal. The plant's lumped thermal nodes
(host_sim/thermal.c) heat the motors and inverters from their losses, and
each inverter reports its temperature-derated regen torque
(INV_*_STATUS motor_regen_avail_mNm), which the controller obeys.

Finding with the shipped parameters (tables/*.toml [thermal]): the descent
needs about 9 kW of braking (ma2020; 12 kW for yang2020), below the
continuous rating of one of the car's two motors, so from the coolant
temperature the windings level off near 102 degC (yang2020: 97 and 100),
below the 140 degC derating start: no derating. The derating
and the friction brake taking over are shown with the motors hot at the top
of the descent (--motor-temp-c at the winding's derating limit, as after a
full-power climb), against the same descent from the coolant temperature.
The figures are read from the trace and the vehicle's TOML, not the SIL's
own judgement.
"""
import csv
import json
import os
import subprocess
import sys
import tomllib

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
VEHICLES = ("ma2020", "yang2020")
SPEED_MPS = 60.0 / 3.6
DESCENT_S = 1200.0
GRADE_PCT = -6.0
TICK_S = 0.005
# Printed resolution of the trace's temperature columns (host_sim/report.c %.3f).
TEMP_RES_C = 0.001
# Speed of the hot run against the cold run, m/s. The cycle driver answers a
# braking-force shortfall dF with a speed error of about dF / (m Kp)
# (DRIVER_KP_PER_S 1.5 /s): 0.05 m/s is a shortfall of 0.05 x 1391 x 1.5 =
# 104 N for ma2020 (135 N for yang2020's 1800 kg), a fifth of the 530 N
# (700 N) the descent needs. Without a friction take-over
# the derated regen (all of it at the start) would leave the speed several
# times that much off. 0.05 m/s (0.18 km/h) is also far below the 1 km/h a
# driver can read on the speedometer.
SPEED_DIFF_MAX_MPS = 0.05
# Deceleration step: ISO 15622 (adaptive cruise control) bounds the rate of
# change of deceleration at 2.5 m/s^3; over a 0.1 s window that is a change
# of at most 0.25 m/s^2 between consecutive windows.
JERK_MAX_MPS3 = 2.5
WINDOW_S = 0.1


def thermal_params(vehicle):
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        th = tomllib.load(f)["thermal"]
    return {k: v["value"] for k, v in th.items()}


def run_descent(tmp, vehicle, name, motor_temp_C=None):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    cyc = tmp / "descent_60kmh.csv"
    if not cyc.exists():
        cyc.write_text(f"time_s,speed_mps\n0,{SPEED_MPS!r}\n{DESCENT_S!r},{SPEED_MPS!r}\n")
    summary, trace = tmp / f"{name}.json", tmp / f"{name}.csv"
    args = [SIL, "--vehicle", vehicle, "--cycle", str(cyc), "--grade-pct", str(GRADE_PCT),
            "--summary-json", str(summary), "--trace-csv", str(trace)]
    if motor_temp_C is not None:
        args += ["--motor-temp-c", str(motor_temp_C)]
    r = subprocess.run(args, capture_output=True, text=True, timeout=600,
                       env=dict(os.environ, BRAKE_PYTHON=sys.executable))
    assert r.returncode == 0, r.stderr
    cols = {}
    with open(trace, encoding="utf-8") as f:
        rd = csv.reader(f)
        head = next(rd)
        data = list(zip(*rd))
    for i, h in enumerate(head):
        cols[h] = [float(x) for x in data[i]]
    trace.unlink()  # about 60 MB
    return json.loads(summary.read_text()), cols


@pytest.fixture(scope="module", params=VEHICLES)
def runs(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(f"descent_{request.param}")
    th = thermal_params(request.param)
    cold = run_descent(tmp, request.param, "cold")
    hot = run_descent(tmp, request.param, "hot", th["motor_derate_limit_C"])
    return th, cold, hot


NODES = ("motor_temp_front_C", "motor_temp_rear_C", "inverter_temp_front_C", "inverter_temp_rear_C")


def test_descent_from_coolant_temps_rise_monotonically_below_derating(runs):
    th, (s, c), _ = runs
    assert s["cycle_followed"] is True
    assert s["motor_temp0_C"] == th["coolant_temp_C"]
    for node in NODES:
        t = c[node]
        drops = [t[i - 1] - t[i] for i in range(1, len(t)) if t[i] < t[i - 1] - TEMP_RES_C]
        assert not drops, f"{node} falls by up to {max(drops):.3f} K while not derated"
        assert t[-1] > th["coolant_temp_C"] + 1.0, f"{node} did not heat"
    # The finding: 20 minutes are about 4 winding time constants, and the
    # windings level off below the derating start, so nothing is derated.
    assert max(c["motor_temp_front_C"][-1], c["motor_temp_rear_C"][-1]) < th["motor_derate_start_C"]
    assert s["regen_derated_s"] == 0.0
    assert min(c["thermal_derate_front"]) == 1.0 and min(c["thermal_derate_rear"]) == 1.0


def test_descent_hot_start_regen_derated_below_envelope(runs):
    th, (_, c), (s, h) = runs
    assert s["regen_derated_s"] > 0.0
    derated = [i for i, f in enumerate(h["thermal_derate_front"]) if f < 1.0]
    assert derated
    # The inverter's report is the derated one: below the cold run's (envelope
    # and current limit) on every derated tick, by the factor. 1 %: the
    # envelope is constant power here (torque ~ 1 / speed) and the two runs'
    # speeds may differ by SPEED_DIFF_MAX_MPS, 0.3 % of 16.7 m/s.
    for i in derated[::200]:
        cold_avail = c["regen_avail_front_Nm"][i]
        assert h["regen_avail_front_Nm"][i] <= cold_avail * h["thermal_derate_front"][i] * 1.01 + 0.01
        if h["thermal_derate_front"][i] < 0.99:
            assert h["regen_avail_front_Nm"][i] < cold_avail
    # The regen torque itself falls below what the cold motor delivers (a
    # tenth of a newton metre: the trace's torque resolution is 1e-4).
    below = [i for i in derated if abs(h["motor_torque_front_Nm"][i]) < abs(c["motor_torque_front_Nm"][i]) - 0.1]
    assert len(below) * TICK_S > 10.0


def test_descent_hot_start_motor_torque_within_derated_avail(runs):
    _, _, (_, h) = runs
    for axle in ("front", "rear"):
        t, avail = h[f"motor_torque_{axle}_Nm"], h[f"regen_avail_{axle}_Nm"]
        # The plant clamps the request to the previous tick's report; the
        # report only grows while the part cools, so the torque stays below it.
        worst = max(-t[i] - avail[i - 1] for i in range(1, len(t)) if t[i] < 0.0)
        assert worst <= 1e-3, f"{axle} regen exceeds the derated torque by {worst:.4f} N m"


def test_descent_hot_start_temps_never_exceed_limits(runs):
    th, _, (s, h) = runs
    for part in ("motor", "inverter"):
        limit = th[f"{part}_derate_limit_C"]
        for axle in ("front", "rear"):
            t = h[f"{part}_temp_{axle}_C"]
            # A part that starts above its limit (the inverters: the one
            # --motor-temp-c sets both) must cool below it without rising,
            # and never come back above it.
            i = 0
            while i < len(t) and t[i] > limit:
                assert i == 0 or t[i] <= t[i - 1] + TEMP_RES_C
                i += 1
            assert i * TICK_S < 60.0, f"{part} {axle} above its limit for {i * TICK_S:.1f} s"
            assert max(t[i:], default=limit) <= limit + TEMP_RES_C
            assert s[f"{part}_temp_max_{axle}_C"] <= max(limit, s["motor_temp0_C"])


def test_descent_hot_start_friction_takes_over_speed_unchanged(runs):
    _, (sc, c), (s, h) = runs
    assert s["cycle_followed"] is True
    # Friction takes over what regen cannot: more friction energy, the same
    # speed as from the coolant temperature, and nothing the monitors notice.
    dv = max(abs(a - b) for a, b in zip(h["speed_mps"], c["speed_mps"]))
    assert dv <= SPEED_DIFF_MAX_MPS, f"speed differs from the cold run by {dv:.4f} m/s"
    assert s["friction_energy_J"] > sc["friction_energy_J"] + 50e3
    assert s["diag_faults_seen"] == 0
    took_over = [i for i in range(len(h["time_s"]))
                 if h["thermal_derate_front"][i] < 1.0
                 and abs(h["motor_torque_front_Nm"][i]) < abs(c["motor_torque_front_Nm"][i]) - 0.1]
    assert any(h["hyd_pressure_front_kPa"][i] > c["hyd_pressure_front_kPa"][i] + 50.0 for i in took_over)


def test_descent_hot_start_decel_step_within_iso15622_jerk(runs):
    _, _, (_, h) = runs
    v = h["speed_mps"]
    n = round(WINDOW_S / TICK_S)
    acc = [(v[i + n] - v[i]) / WINDOW_S for i in range(0, len(v) - n, n)]
    # From the first window after the driver's start-up (its pedal ramps in
    # from zero at 3 /s: DRIVER_Z_RATE_PER_S) on.
    start = round(2.0 / WINDOW_S)
    step = max(abs(acc[k] - acc[k - 1]) for k in range(start + 1, len(acc)))
    assert step <= JERK_MAX_MPS3 * WINDOW_S, f"deceleration step {step:.3f} m/s^2 in {WINDOW_S} s"


@pytest.mark.parametrize("value", ["-40.5", "200.5", "nan", "hot"])
def test_sil_motor_temp_bad_value_one_line_exit_2(tmp_path, value):
    js = tmp_path / "s.json"
    p = subprocess.run([SIL, "--brake-z", "0.35", "--v0-kmh", "80", "--motor-temp-c", value,
                        "--summary-json", str(js)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stdout == "" and len(p.stderr.strip().splitlines()) == 1
    assert "--motor-temp-c" in p.stderr
    assert not js.exists()


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_sil_motor_temp_at_coolant_stop_identical_to_default(tmp_path, vehicle):
    """--motor-temp-c at the coolant temperature is the default: the same run."""
    th = thermal_params(vehicle)
    out = []
    for name, extra in (("default", []), ("coolant", ["--motor-temp-c", repr(th["coolant_temp_C"])])):
        js = tmp_path / f"{name}.json"
        p = subprocess.run([SIL, "--vehicle", vehicle, "--brake-z", "0.35", "--v0-kmh", "80", *extra,
                            "--summary-json", str(js)], capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        out.append(json.loads(js.read_text()))
    assert out[0] == out[1]
    assert out[0]["regen_derated_s"] == 0.0


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("cycle", ["hwfet", "us06", "wltc_class3"])
def test_sil_fast_cycle_from_coolant_never_derated(tmp_path, vehicle, cycle):
    """The clean runs stay what they were: a winding's continuous rating holds
    at every speed, so even the fastest shipped cycles never derate regen."""
    th = thermal_params(vehicle)
    js = tmp_path / "s.json"
    p = subprocess.run([SIL, "--vehicle", vehicle, "--cycle", os.path.join(ROOT, "tables", "cycles", f"{cycle}.csv"),
                        "--summary-json", str(js)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    s = json.loads(js.read_text())
    assert s["regen_derated_s"] == 0.0
    assert max(s["motor_temp_max_front_C"], s["motor_temp_max_rear_C"]) < th["motor_derate_start_C"]
    assert max(s["inverter_temp_max_front_C"], s["inverter_temp_max_rear_C"]) < th["inverter_derate_start_C"]
