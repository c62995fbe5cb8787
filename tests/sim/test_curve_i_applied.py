# SPDX-License-Identifier: MIT
"""The applied braking distribution holds curve I in clean runs: the plant's
axle forces after the actuators' lags (curve_i_violation_actual_s, judged by
the SIL with one pressure-request step on the larger axle gain as its
tolerance) never put the rear above curve I, for the Table 4 stops and UDDS,
both vehicles, every strategy, and on the default strategy with independent
hydraulics too. The controller's applied-force observer (firmware/applied.c)
holds the rear regen back while the front's hydraulics build; that must cost
no recovery the SIL can resolve."""
import json
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
UDDS = os.path.join(ROOT, "tables", "cycles", "udds.csv")

# The SIL's numerical resolution: an eightfold finer plant substep moves
# recovery by < 0.1 pp (tests/sim/test_plant_convergence.py). The observer only delays
# rear regen for a few hydraulic lags per transient, so it may cost no more.
RESOLUTION_PP = 0.1

# ma2020, default strategy (curve_i, fixed hydraulics), before the observer:
# Table 4 recovery at z 0.10 / 0.35 / 0.75 and UDDS (docs/RESULTS.md).
RECOVERY_BEFORE_PCT = {"0.10": 78.08, "0.35": 44.31, "0.75": -0.85, "udds": 58.04}

SCENARIOS = ["0.10", "0.35", "0.75", "udds"]


def sil(tmp_path, *args):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    out = tmp_path / "s.json"
    res = subprocess.run([SIL, *args, "--summary-json", str(out)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return json.loads(out.read_text())


def scenario_args(scenario):
    if scenario == "udds":
        return ["--cycle", UDDS]
    return ["--brake-z", scenario, "--v0-kmh", "80", "--launch", "--ramp-s", "0"]


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("strategy", ["curve_i", "efficiency", "ideal_motor_first"])
@pytest.mark.parametrize("vehicle", ["ma2020", "yang2020"])
def test_curve_i_applied_clean_run_never_above(tmp_path, vehicle, strategy, scenario):
    s = sil(tmp_path, "--vehicle", vehicle, "--strategy", strategy, *scenario_args(scenario))
    if strategy == "efficiency":
        # Its rule is R13-H's allowance below z 0.15 (rear_limit r13h, firmware/stab.h): above curve I
        # only within it, commanded and applied.
        assert s["rear_limit"] == "r13h"
        assert s["r13h_violation_s"] == 0
        assert s["r13h_violation_actual_s"] == 0, s["curve_i_excess_actual_max_N"]
        return
    assert s["curve_i_violation_s"] == 0
    assert s["curve_i_violation_actual_s"] == 0, s["curve_i_excess_actual_max_N"]


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("vehicle", ["ma2020", "yang2020"])
def test_curve_i_applied_independent_hydraulics_never_above(tmp_path, vehicle, scenario):
    s = sil(tmp_path, "--vehicle", vehicle, "--hydraulic", "independent", *scenario_args(scenario))
    assert s["curve_i_violation_actual_s"] == 0, s["curve_i_excess_actual_max_N"]


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_curve_i_applied_recovery_not_below_before(tmp_path, scenario):
    s = sil(tmp_path, "--vehicle", "ma2020", *scenario_args(scenario))
    assert s["recovery_pct"] >= RECOVERY_BEFORE_PCT[scenario] - RESOLUTION_PP
