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
reports the loss, is 0 when the frames never return."""
import csv
import json
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
UDDS = os.path.join(ROOT, "tables", "cycles", "udds.csv")

DT_S = 0.005
TIMEOUT_S = 4 * DT_S           # E2E_TIMEOUT_PERIODS x CAN_MSGS_PERIOD_US
HEAL_S = 0.200                 # DIAG_ID_DEMAND_LOST heal time (firmware/diag.c)
MOTOR_TAU_S = 0.010            # plant inverter torque lag (tables/ma2020.toml motor.tau_s)
T_STOP_S = 193.4               # UDDS: accelerating, the driver model's accelerator at ~80 %
STOP_DUR_S = 2.0               # frames back at T_STOP_S + STOP_DUR_S
DEMAND_LOST_BIT = 1 << 0       # DIAG_ID_DEMAND_LOST
EPS_MPS = 1e-6                 # trace rounding of speed_mps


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


def drive_Nm(r):
    return max(float(r["motor_torque_front_cmd_Nm"]), 0.0) + max(float(r["motor_torque_rear_cmd_Nm"]), 0.0)


def lost(r):
    return (int(r["diag_active"]) & DEMAND_LOST_BIT) != 0


def figures(c, t, t_back_s):
    """Index of the tick the controller sees the loss, and the checks' failures."""
    k_stop = next(i for i, r in enumerate(c) if float(r["time_s"]) >= T_STOP_S - 1e-9)
    k_lost = next(i for i, r in enumerate(c) if i >= k_stop and lost(r))
    k_back = next((i for i, r in enumerate(c) if float(r["time_s"]) >= t_back_s - 1e-9), len(c))
    fails = []
    pedal = int(c[k_stop]["accel_pedal_permille"])
    if not 780 <= pedal <= 830 or float(t[k_stop]["speed_mps"]) <= float(t[k_stop - 1]["speed_mps"]):
        fails.append(f"the fault must hit while accelerating at ~80 % (pedal {pedal} permille)")
    if drive_Nm(c[k_stop - 1]) < 50.0:
        fails.append(f"only {drive_Nm(c[k_stop - 1]):.1f} Nm of traction before the fault")
    # The timeout: 4 periods after the last frame, seen within two ticks.
    if float(c[k_lost]["time_s"]) - T_STOP_S > TIMEOUT_S + 2 * DT_S + 1e-9:
        fails.append(f"DEMAND_LOST only at {c[k_lost]['time_s']} s")
    for r in c[k_lost:k_back]:
        if drive_Nm(r) != 0.0:
            fails.append(f"{r['time_s']} s: {drive_Nm(r):.3f} Nm traction after the timeout")
            break
    # The inverters follow the cut with their lag: the speed may rise by what
    # the decaying torque gives (acceleration at the timeout x tau, twice for
    # margin), and not at all from 5 lags on until the frames are back.
    v0 = float(t[k_lost]["speed_mps"])
    a0 = (v0 - float(t[k_lost - 1]["speed_mps"])) / DT_S
    k_settled = k_lost + round(5 * MOTOR_TAU_S / DT_S)
    rise = max(float(r["speed_mps"]) for r in t[k_lost:k_back]) - v0
    if rise > 2.0 * max(a0, 0.0) * MOTOR_TAU_S:
        fails.append(f"speed rises {rise:.4f} m/s after the timeout (a0 {a0:.2f} m/s2)")
    for prev, r in zip(t[k_settled:k_back], t[k_settled + 1:k_back]):
        if float(r["speed_mps"]) > float(prev["speed_mps"]) + EPS_MPS:
            fails.append(f"{r['time_s']} s: speed rises ({prev['speed_mps']} -> {r['speed_mps']} m/s)")
            break
    return k_lost, k_back, fails


@pytest.fixture(scope="module")
def recovering(tmp_path_factory):
    return run(tmp_path_factory.mktemp("back"), STOP_DUR_S, T_STOP_S + STOP_DUR_S + 1.0)


def test_demand_stop_accelerating_traction_zero_speed_not_rising(recovering):
    c, t, _ = recovering
    _, _, fails = figures(c, t, T_STOP_S + STOP_DUR_S)
    assert fails == []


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
    _, _, fails = figures(c, t, float("inf"))
    assert fails == []
    assert s["t_demand_lost_s"] == pytest.approx(T_STOP_S)
    assert s["traction_after_demand_loss_max_Nm"] == 0
