# SPDX-License-Identifier: MIT
"""The efficiency strategy's R13-H rear allowance behind the stability guard (firmware/stab.h).

The calibrations let the efficiency strategy brake the rear above curve I below z 0.15, within the
R13-H minimum-braking line (rear_limit = "r13h"); curve_i and ideal_motor_first keep curve I as a
hard limit. The guard takes the allowance away for the rest of a stop once a rear wheel slips more
than the front by stab_slip_margin, any wheel slips as far as the tyre does at stab_adhesion_share
of its peak, or ABS, a diagnostic or an untrusted wheel speed is about.

- On NYCC, yang2020's efficiency strategy recovers at least 1.18 pp more than ideal_motor_first (the
  paper's gain, Yang et al. 2020) with no R13-H violation, for both hydraulic modes.
- On mu 0.2, 0.3 and split mu (0.8 / 0.2), efficiency braking at z 0.05-0.14 keeps every rear wheel's
  slip at or below the front's + 0.02 (the requirement) with no rear lock, both vehicles.
- Without the guard (its thresholds out of reach, in a calibration copy) the same stop on mu 0.2 breaks
  that bound: the check can fail, and the guard is what holds it.
- ideal_motor_first keeps curve I with rear_limit r13h.
"""
import csv
import json
import os
import re
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
NYCC = os.path.join(ROOT, "tables", "cycles", "nycc.csv")
PAPER_GAIN_PP = 1.18        # Yang et al. 2020: efficiency over the curve-I strategy on NYCC
SLIP_EXCESS_MAX = 0.02      # requirement: rear slip <= front slip + 0.02
LOCK_SLIP = 0.95            # a wheel turning at 5 % of the car's speed or less is locked
V_JUDGE_MPS = 0.5           # slips are judged above the plant's slip floor
ROADS = {"mu0.2": ["--mu", "0.2"], "mu0.3": ["--mu", "0.3"], "split": ["--mu-left", "0.8", "--mu-right", "0.2"]}
ZS = (0.05, 0.08, 0.11, 0.14)


def summary(tmp_path, tag, *args):
    js = tmp_path / f"{tag}.json"
    r = subprocess.run([SIL, *args, "--summary-json", str(js)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(js.read_text(encoding="utf-8"))


@pytest.mark.parametrize("hydraulic", ["fixed", "independent"])
def test_efficiency_nycc_yang2020_gains_the_papers_margin_over_ideal_motor_first(tmp_path, hydraulic):
    eff = summary(tmp_path, "eff", "--vehicle", "yang2020", "--cycle", NYCC, "--strategy", "efficiency",
                  "--hydraulic", hydraulic)
    ideal = summary(tmp_path, "ideal", "--vehicle", "yang2020", "--cycle", NYCC, "--strategy", "ideal_motor_first",
                    "--hydraulic", hydraulic)
    assert eff["recovery_pct"] - ideal["recovery_pct"] >= PAPER_GAIN_PP, (eff["recovery_pct"], ideal["recovery_pct"])
    assert eff["r13h_violation_s"] == 0.0
    assert ideal["curve_i_violation_s"] == 0.0


def worst_rear_excess(trace):
    """The largest (deepest rear slip - deepest front slip) and the rear lock ticks of a trace."""
    worst, locked = -1.0, 0
    with open(trace, encoding="utf-8", newline="") as f:
        for row in csv.DictReader(f):
            if float(row["speed_mps"]) <= V_JUDGE_MPS:
                continue
            front = max(-float(row["slip_fl"]), -float(row["slip_fr"]), 0.0)
            rear = max(-float(row["slip_rl"]), -float(row["slip_rr"]), 0.0)
            worst = max(worst, rear - front)
            locked += rear >= LOCK_SLIP
    return worst, locked


@pytest.mark.parametrize("road", sorted(ROADS))
@pytest.mark.parametrize("vehicle", ["ma2020", "yang2020"])
def test_efficiency_low_mu_rear_slip_within_front_plus_002_no_rear_lock(tmp_path, vehicle, road):
    for z in ZS:
        trace = tmp_path / f"z{z}.csv"
        r = subprocess.run([SIL, "--vehicle", vehicle, "--strategy", "efficiency", "--brake-z", f"{z}", "--v0-kmh", "80",
                            *ROADS[road], "--trace-csv", str(trace)], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        worst, locked = worst_rear_excess(trace)
        assert worst <= SLIP_EXCESS_MAX, f"{vehicle} {road} z {z}: rear slip {worst:.4f} beyond the front's"
        assert locked == 0, f"{vehicle} {road} z {z}: a rear wheel locked for {locked} ticks"


def test_efficiency_low_mu_without_the_guard_breaks_the_slip_bound(tmp_path):
    text = open(os.path.join(ROOT, "tables", "yang2020.toml"), encoding="utf-8").read()
    text = re.sub(r"stab_slip_margin = \{ value = [0-9.]+,", "stab_slip_margin = { value = 0.45,", text)
    text = re.sub(r"stab_adhesion_share = \{ value = [0-9.]+,", "stab_adhesion_share = { value = 0.999,", text)
    unguarded = tmp_path / "unguarded.toml"
    unguarded.write_text(text, encoding="utf-8")
    trace = tmp_path / "t.csv"
    r = subprocess.run([SIL, "--vehicle", str(unguarded), "--strategy", "efficiency", "--brake-z", "0.12", "--v0-kmh",
                        "60", "--mu", "0.2", "--trace-csv", str(trace)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    worst, _ = worst_rear_excess(trace)
    assert worst > SLIP_EXCESS_MAX


def test_ideal_motor_first_with_r13h_rear_limit_keeps_curve_i(tmp_path):
    s = summary(tmp_path, "ideal", "--vehicle", "yang2020", "--cycle", NYCC, "--strategy", "ideal_motor_first",
                "--rear-limit", "r13h")
    assert s["curve_i_violation_s"] == 0.0
