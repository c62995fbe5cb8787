# SPDX-License-Identifier: MIT
"""The best strategy comes within 95 % of the recovery bound, and the applied rule holds while it does.

The product's aim for a calibration's strategies against the recovery bound (host_sim/bound.h, the most
the motors, the battery and the rear limit allow per tick from the plant's own loss models): on NYCC,
UDDS and WLTC class 3, for both vehicles, the best of the strategies (curve_i, ideal_motor_first and
efficiency, each with fixed and independent hydraulics) recovers at least 95 % of the bound. The runs
are those of `make results` (road load on, SOC 0.40 for ma2020 and 0.70 for yang2020, the papers'
initial states).

The strategy that gets there may not buy it with the regulation: in the best run neither the commanded
nor the applied rear is ever beyond R13-H's allowance, and the applied rear is above curve I only at
applied strengths below R13-H's z 0.15 (curve_i_above_z_actual_max).
"""
import json
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
CYCLES = {"nycc": "nycc.csv", "udds": "udds.csv", "wltc3": "wltc_class3.csv"}
SOC0 = {"ma2020": "0.40", "yang2020": "0.70"}
STRATEGIES = ["curve_i", "ideal_motor_first", "efficiency"]
HYDRAULICS = ["fixed", "independent"]
BOUND_SHARE_MIN_PCT = 95.0   # the product's aim
R13H_Z_ORDER = 0.15          # R13-H: from z 0.15 the rear may not be above curve I


def summary(tmp_path, tag, *args):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    js = tmp_path / f"{tag}.json"
    r = subprocess.run([SIL, *args, "--quiet", "--summary-json", str(js)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(js.read_text(encoding="utf-8"))


@pytest.mark.parametrize("cycle", sorted(CYCLES))
@pytest.mark.parametrize("vehicle", sorted(SOC0))
def test_recovery_bound_best_strategy_reaches_95_pct(tmp_path, vehicle, cycle):
    path = os.path.join(ROOT, "tables", "cycles", CYCLES[cycle])
    runs = {}
    for strategy in STRATEGIES:
        for hydraulic in HYDRAULICS:
            runs[(strategy, hydraulic)] = summary(tmp_path, f"{strategy}-{hydraulic}", "--vehicle", vehicle,
                                                  "--cycle", path, "--soc0", SOC0[vehicle], "--strategy",
                                                  strategy, "--hydraulic", hydraulic)
    best = max(runs, key=lambda k: runs[k]["recovery_vs_bound_pct"])
    s = runs[best]
    shares = {f"{k[0]}/{k[1]}": round(v["recovery_vs_bound_pct"], 2) for k, v in runs.items()}
    assert s["bound_energy_J"] > 0.0
    assert s["recovery_vs_bound_pct"] >= BOUND_SHARE_MIN_PCT, shares
    assert s["r13h_violation_s"] == 0, best
    assert s["r13h_violation_actual_s"] == 0, best
    assert s["curve_i_above_z_actual_max"] < R13H_Z_ORDER, (best, s["curve_i_above_z_actual_max"])
