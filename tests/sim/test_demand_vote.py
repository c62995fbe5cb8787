# SPDX-License-Identifier: MIT
"""Two-out-of-three brake demand (firmware/vote.c): the master-cylinder
pressure and the two pedal-travel sensors vote, so one stuck, dead or
drifting sensor is outvoted (DIAG_ID_DEMAND_SENSOR) and the car brakes as the
driver asks. For the z 0.35 stop from 80 km/h at mu 0.85 (ma2020), each
single sensor fault injected at 1 s is detected within 100 ms by the right
diagnostic, the stop is within 5 % of the same stop without the fault, and
the applied rear force is above curve I for at most 0.1 s after detection
(the three figures are the requirement's; the fault-free distance is
measured here). Two sensors wrong at once leave no agreeing pair: the
safe state (DIAG_ID_DEMAND_IMPLAUSIBLE) brakes on the remaining sensor. Clean
runs (Table 4, UDDS, NYCC, HWFET, both vehicles) never raise either."""
import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
CYCLES = os.path.join(ROOT, "tables", "cycles")
STOP = ["--vehicle", "ma2020", "--brake-z", "0.35", "--v0-kmh", "80", "--mu", "0.85"]
T_FAULT_S = 1.0
DETECT_WITHIN_S = 0.100      # required: detected within 100 ms of the fault
DISTANCE_TOL = 0.05          # required: stop distance within 5 % of the fault-free stop
CURVE_I_AFTER_MAX_S = 0.100  # required: applied rear above curve I at most 0.1 s after detection
SENSOR = "DIAG_ID_DEMAND_SENSOR"
IMPLAUSIBLE = "DIAG_ID_DEMAND_IMPLAUSIBLE"
VEHICLES = ("ma2020", "yang2020")
# mcp-offset=1000: a 10 bar offset, 5 % of the board's 20 MPa sensor range, is
# +0.10 in z at z 0.35 on the MCP map (3.3e-4 z per kPa): twice the vote's
# 0.05 band, and +29 % deceleration had it gone unnoticed. mcp-gain=1.25 is
# the issue's +25 % drift (+0.09 z at z 0.35).
SINGLE_FAULTS = ["pedal-a-high", "pedal-b-high", "pedal-a-zero", "pedal-b-zero", "mcp-gain=1.25",
                 "mcp-offset=1000", "mcp-zero", "pedal-a-open", "pedal-b-open", "mcp-open"]
LOST = "DIAG_ID_DEMAND_LOST"
TICK_S = 0.005


def diag_bit(name):
    """The mask bit of DIAG_ID name, read from firmware/diag.h."""
    with open(os.path.join(ROOT, "firmware", "diag.h"), encoding="utf-8") as f:
        for line in f:
            parts = line.split()
            if len(parts) >= 3 and parts[0] == "#define" and parts[1] == name:
                return 1 << int(parts[2].rstrip("u"))
    raise AssertionError(f"{name} not in firmware/diag.h")


def sil(tmp_path, tag, args):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    out = tmp_path / f"{tag}.json"
    env = dict(os.environ, BRAKE_PYTHON=sys.executable)
    r = subprocess.run([SIL, *args, "--summary-json", str(out)], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def clean_stop(tmp_path_factory):
    """The fault-free stop, measured once."""
    return sil(tmp_path_factory.mktemp("clean"), "clean", STOP)


def assert_detected_and_braking_kept(s, base, diag):
    for f in s["faults"]:
        assert f["detected"] == diag, f
        assert f["t_detect_s"] - T_FAULT_S <= DETECT_WITHIN_S + 1e-9, f
        assert f["curve_i_violation_actual_after_detect_s"] <= CURVE_I_AFTER_MAX_S + 1e-9, f
    d0 = base["stop_distance_m"]
    assert abs(s["stop_distance_m"] - d0) <= DISTANCE_TOL * d0, (s["stop_distance_m"], d0)


@pytest.mark.parametrize("fault", SINGLE_FAULTS)
def test_single_demand_sensor_fault_outvoted_within_100ms_stop_within_5pct(tmp_path, clean_stop, fault):
    s = sil(tmp_path, "f", [*STOP, "--fault", f"{fault}@{T_FAULT_S}"])
    assert_detected_and_braking_kept(s, clean_stop, SENSOR)
    # outvoted, not a safe state: the two agreeing sensors still confirm the demand
    assert s["diag_faults_seen"] & diag_bit(IMPLAUSIBLE) == 0


def test_pedal_a_high_no_over_braking_before_detection(tmp_path, clean_stop):
    """The stuck sensor never decides, not even during the debounce: the old
    larger-of-two rule braked at 6 m/s^2 here (45.8 m). The stop is no shorter
    than the fault-free one beyond the 5 %."""
    s = sil(tmp_path, "f", [*STOP, "--fault", f"pedal-a-high@{T_FAULT_S}"])
    assert s["stop_distance_m"] >= (1.0 - DISTANCE_TOL) * clean_stop["stop_distance_m"]


def test_two_sensors_wrong_no_pair_agrees_safe_state_on_the_third(tmp_path, clean_stop):
    # A reads full travel, the MCP 0: only B tells the truth, and as the median it decides.
    s = sil(tmp_path, "f", [*STOP, "--fault", f"pedal-a-high@{T_FAULT_S}", "--fault", f"mcp-zero@{T_FAULT_S}"])
    assert_detected_and_braking_kept(s, clean_stop, IMPLAUSIBLE)


@pytest.mark.parametrize("link", [None, "inproc"])
@pytest.mark.parametrize("fault", ["pedal-a-open", "pedal-b-open", "mcp-open"])
def test_one_sensor_open_left_out_in_the_tick_it_reports_itself(tmp_path, clean_stop, fault, link):
    """A sensor that reports itself broken (its wire open: "signal not
    available" on the bus) is left out in the tick it first says so: no
    debounce, since no chance agreement is possible; over the link the
    DRIVER_DEMAND frame still comes, so the demand is not lost."""
    args = [*STOP, "--fault", f"{fault}@{T_FAULT_S}"] + (["--link", link] if link else [])
    s = sil(tmp_path, "f", args)
    assert_detected_and_braking_kept(s, clean_stop, SENSOR)
    assert s["faults"][0]["t_detect_s"] - T_FAULT_S <= TICK_S + 1e-9, s["faults"]
    assert s["diag_faults_seen"] & (diag_bit(LOST) | diag_bit(IMPLAUSIBLE)) == 0


def test_two_sensors_open_over_link_demand_lost_push_through(tmp_path, clean_stop):
    """Two of three sensors give no reading (a shared supply, say): no vote is
    possible, so the ECU counts the demand lost at once (firmware/ecu.h):
    the same reaction as for a lost pedal unit (the last valid demand held,
    then the driver's pressure pushed through: tests/sim/test_demand_loss.py)."""
    s = sil(tmp_path, "f", [*STOP, "--link", "inproc", "--fault", f"pedal-a-open@{T_FAULT_S}",
                            "--fault", f"pedal-b-open@{T_FAULT_S}"])
    for f in s["faults"]:
        assert f["detected"] == LOST, f
        assert f["t_detect_s"] - T_FAULT_S <= TICK_S + 1e-9, f


def test_clean_stop_raises_no_demand_diagnostic(clean_stop):
    assert clean_stop["diag_faults_seen"] & (diag_bit(SENSOR) | diag_bit(IMPLAUSIBLE)) == 0


CLEAN = [pytest.param(["--brake-z", z, "--v0-kmh", "80", "--launch", "--ramp-s", "0"], id=f"t4_z{z}")
         for z in ("0.10", "0.35", "0.75")] + \
        [pytest.param(["--brake-z", z, "--v0-kmh", "80"], id=f"stop_z{z}_ramp") for z in ("0.10", "0.35", "0.75")] + \
        [pytest.param(["--cycle", os.path.join(CYCLES, f"{c}.csv")], id=c) for c in ("udds", "nycc", "hwfet")]


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("scenario", CLEAN)
def test_clean_run_raises_no_demand_diagnostic(tmp_path, vehicle, scenario):
    s = sil(tmp_path, "c", ["--vehicle", vehicle, *scenario])
    assert s["diag_faults_seen"] & (diag_bit(SENSOR) | diag_bit(IMPLAUSIBLE)) == 0
