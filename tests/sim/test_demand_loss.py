# SPDX-License-Identifier: MIT
"""Loss of the driver demand never accelerates the car.

A UDDS acceleration phase at an 80 % accelerator on a flat road; at T_STOP_S
the plant side stops sending DRIVER_DEMAND (sil --link-fault demand-stop).
The ECU holds the last frame and times it out 4 periods (20 ms) later
(firmware/ecu.h); from the tick the controller sees the loss
(DIAG_ID_DEMAND_LOST active, the diag_active column of --ctrl-trace-csv) both
motors' commanded traction torque is 0, and stays 0 after the frames come back
until the diagnostic has healed (200 ms of valid frames). The speed stops
rising once the inverters' torque has decayed (motor.tau_s, 10 ms) and does not
rise again until the frames are back. The summary's
traction_after_demand_loss_max_Nm, counted from the tick the controller
reports the loss, is 0 when the frames never return. The checks are
tests/sim/link_fault_cases.py's (demand_loss_failures)."""
import csv
import json
import os
import subprocess

import pytest

import link_fault_cases as cases

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
UDDS = os.path.join(ROOT, "tables", "cycles", "udds.csv")

DT_S = 0.005
HEAL_S = 0.200                 # DIAG_ID_DEMAND_LOST heal time (firmware/diag.c)
T_STOP_S = 193.4               # UDDS: accelerating, the driver model's accelerator at ~80 %
STOP_DUR_S = 2.0               # frames back at T_STOP_S + STOP_DUR_S


def run(tmp_path, dur_s, max_time_s, link="inproc"):
    """(ctrl trace rows, plant trace rows, summary) of one faulted run."""
    ctrl, trace, summ = (str(tmp_path / n) for n in ("ctrl.csv", "trace.csv", "s.json"))
    cmd = [SIL, "--cycle", UDDS, "--max-time", str(max_time_s), "--grade-pct", "0", "--link", link,
           "--link-fault", f"demand-stop@{T_STOP_S}:{dur_s}", "--ctrl-trace-csv", ctrl,
           "--trace-csv", trace, "--summary-json", summ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with open(ctrl, encoding="utf-8") as f:
        c = list(csv.DictReader(f))
    with open(trace, encoding="utf-8") as f:
        t = list(csv.DictReader(f))
    with open(summ, encoding="utf-8") as f:
        s = json.load(f)
    assert len(c) == len(t)
    return c, t, s


drive_Nm = cases.drive_Nm
lost = cases.demand_lost


@pytest.fixture(scope="module")
def recovering(tmp_path_factory):
    return run(tmp_path_factory.mktemp("back"), STOP_DUR_S, T_STOP_S + STOP_DUR_S + 1.0)


def test_demand_stop_accelerating_traction_zero_speed_not_rising(recovering):
    c, t, _ = recovering
    fig = {}
    assert cases.demand_loss_failures(c, t, T_STOP_S, T_STOP_S + STOP_DUR_S, fig) == [], fig
    assert 780 <= fig["pedal_permille"] <= 830


def test_demand_stop_frames_back_traction_only_after_heal(recovering):
    c, _, _ = recovering
    t_back = T_STOP_S + STOP_DUR_S
    k_back = next(i for i, r in enumerate(c) if float(r["time_s"]) >= t_back - 1e-9)
    k_heal = next(i for i, r in enumerate(c) if i >= k_back and not lost(r))
    # Healed after 200 ms of valid frames, give or take the link's tick.
    assert abs(float(c[k_heal]["time_s"]) - (t_back + HEAL_S)) <= 2 * DT_S + 1e-9
    assert all(drive_Nm(r) == 0.0 for r in c[k_back:k_heal])
    # The driver still presses the accelerator: traction returns once healed.
    assert int(c[k_heal]["accel_pedal_permille"]) > 0 and drive_Nm(c[k_heal]) > 0.0


@pytest.mark.parametrize("link", ["inproc", "lcm"])
def test_demand_stop_never_back_summary_no_traction_after_loss(tmp_path, link):
    c, t, s = run(tmp_path, 100000, T_STOP_S + 5.0, link)
    assert cases.demand_loss_failures(c, t, T_STOP_S, float("inf")) == []
    assert s["t_demand_lost_s"] == pytest.approx(T_STOP_S)
    assert s["traction_after_demand_loss_max_Nm"] == 0
