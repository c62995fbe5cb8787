# SPDX-License-Identifier: MIT
"""A frozen wheel-speed sensor is detected and outvoted (firmware/monitor.c,
DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE): for the z 0.35 stop from 80 km/h at mu
0.85, a wheel frozen at 1 s is detected within 100 ms and the stop is within
5 % of the same stop without the fault (both figures are the requirement's;
the fault-free distance is measured here). Clean runs, the ABS stops on
mu 0.3 and split mu among them, never raise it."""
import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
STOP = ["--brake-z", "0.35", "--v0-kmh", "80", "--mu", "0.85"]
T_FAULT_S = 1.0
DETECT_WITHIN_S = 0.100      # required: detected within 100 ms of the fault
DISTANCE_TOL = 0.05          # required: stop distance within 5 % of the fault-free stop
IMPLAUSIBLE = "DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE"
VEHICLES = ("ma2020", "yang2020")
WHEELS = ("fl", "fr", "rl", "rr")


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
                       timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def clean_stop(tmp_path_factory):
    """The fault-free stop of each vehicle, measured once."""
    tmp = tmp_path_factory.mktemp("clean")
    return {veh: sil(tmp, veh, ["--vehicle", veh, *STOP]) for veh in VEHICLES}


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("wheel", WHEELS)
def test_wheel_stuck_detected_within_100ms_stop_within_5pct(tmp_path, clean_stop, vehicle, wheel):
    s = sil(tmp_path, "f", ["--vehicle", vehicle, *STOP, "--fault", f"wheel-{wheel}-stuck@{T_FAULT_S}"])
    f = s["faults"][0]
    assert f["detected"] == IMPLAUSIBLE
    assert f["t_detect_s"] - T_FAULT_S <= DETECT_WITHIN_S + 1e-9
    base = clean_stop[vehicle]["stop_distance_m"]
    assert abs(s["stop_distance_m"] - base) <= DISTANCE_TOL * base, (s["stop_distance_m"], base)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_clean_stop_never_raises_implausible(clean_stop, vehicle):
    assert clean_stop[vehicle]["diag_faults_seen"] & diag_bit(IMPLAUSIBLE) == 0


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("road", [["--mu", "0.3"], ["--mu", "0.8"], ["--mu-left", "0.8", "--mu-right", "0.2"]],
                         ids=["mu0.3", "mu0.8", "split"])
def test_abs_stop_slipping_wheels_never_raise_implausible(tmp_path, vehicle, road):
    s = sil(tmp_path, "abs", ["--vehicle", vehicle, "--brake-z", "1.0", "--ramp-s", "0", "--v0-kmh", "100", *road])
    assert s["diag_faults_seen"] & diag_bit(IMPLAUSIBLE) == 0
