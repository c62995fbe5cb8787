# SPDX-License-Identifier: MIT
"""Loss of the driver demand never accelerates the car, and braking follows the driver again.

Accelerating: a UDDS acceleration phase at an 80 % accelerator on a flat
road; at T_STOP_S the plant side stops sending DRIVER_DEMAND (sil
--link-fault demand-stop). The ECU holds the last frame and times it out 4
periods (20 ms) later (firmware/ecu.h); both motors' commanded traction torque
is 0 from the tick the frame is overdue (two ticks before the controller sees
the timeout, DIAG_ID_DEMAND_LOST in the diag_active column of
--ctrl-trace-csv), and stays 0 after the frames come back until the
diagnostic has healed (200 ms of valid frames). The car's momentum (body,
wheels and rotors) never rises from the timeout on; the body's speed stops
rising once the inverters' torque (motor.tau_s, 10 ms) and the wheels'
traction slip have gone and does not rise again until the frames are back.
The summary's
traction_after_demand_loss_max_Nm, counted from the tick the controller
reports the loss, is 0 when the frames never return. The checks are
tests/sim/link_fault_cases.py's (demand_loss_failures).

Braking and coasting (firmware/pushthru.h): from the timeout the last valid
brake demand is held for controller.demand_hold_s, then the VCU asks for
hydraulic push-through and requests no pressure; the plant's circuits then
follow the driver's master-cylinder pressure (both axles the same pressure,
so the tyre forces split at beta_b), with the hydraulics' first-order lag
(hydraulic.tau_s, 40 ms): within 1 % (e^-5) five lags later."""
import csv
import json
import math
import os
import subprocess
import tomllib

import pytest

import link_fault_cases as cases

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
UDDS = os.path.join(ROOT, "tables", "cycles", "udds.csv")

DT_S = 0.005
HEAL_S = 0.200                 # DIAG_ID_DEMAND_LOST heal time (firmware/diag.c)
T_STOP_S = 193.4               # UDDS: accelerating, the driver model's accelerator at ~80 %
STOP_DUR_S = 2.0               # frames back at T_STOP_S + STOP_DUR_S


def run(tmp_path, dur_s, max_time_s, link="inproc", args=None, t_stop_s=T_STOP_S):
    """(ctrl trace rows, plant trace rows, summary) of one faulted run (default: the UDDS case)."""
    ctrl, trace, summ = (str(tmp_path / n) for n in ("ctrl.csv", "trace.csv", "s.json"))
    args = ["--cycle", UDDS, "--grade-pct", "0"] if args is None else args
    cmd = [SIL, *args, "--max-time", str(max_time_s), "--link", link,
           "--link-fault", f"demand-stop@{t_stop_s}:{dur_s}", "--ctrl-trace-csv", ctrl,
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


# ---------------------------------------------------------------- braking and coasting: hold, then push-through

def _vehicle(name="ma2020"):
    with open(os.path.join(ROOT, "tables", f"{name}.toml"), "rb") as f:
        return tomllib.load(f)


VEH = _vehicle()
HOLD_S = VEH["controller"]["demand_hold_s"]["value"]
HYD_TAU_S = VEH["hydraulic"]["tau_s"]["value"]
HYD_RATE_KPA_PER_S = VEH["hydraulic"]["rate_kPa_per_s"]["value"]
BETA_B = VEH["hydraulic"]["beta_b"]["value"]
SETTLE_S = 5 * HYD_TAU_S               # first-order lag within e^-5 < 1 %
STOP_ARGS = ["--brake-z", "0.35", "--v0-kmh", "80"]


def cmd_kPa(r):
    return int(r["hyd_pressure_front_cmd_kPa"]) + int(r["hyd_pressure_rear_cmd_kPa"])


def push_through_failures(c, t, k_lost):
    """From k_lost + HOLD_S: no pressure request, and the plant's circuits follow the driver's MCP at beta_b:
    the hydraulics' first-order lag and rate limit applied to the MCP the driver gives, from the
    pressure at the push-through on (within 1 % and 1 kPa: the MCP column is rounded to 1 kPa and
    the plant integrates in substeps)."""
    fails = []
    k_push = k_lost + round(HOLD_S / DT_S)
    if any(cmd_kPa(r) != 0 for r in c[k_push:]):
        k = next(i for i in range(k_push, len(c)) if cmd_kPa(c[i]) != 0)
        fails.append(f"{c[k]['time_s']} s: {cmd_kPa(c[k])} kPa requested after the hold")
    alpha = 1.0 - math.exp(-DT_S / HYD_TAU_S)
    expect = float(t[k_push - 1]["hyd_pressure_front_kPa"])
    checked = 0
    for r, p in zip(c[k_push:], t[k_push:]):
        mcp = float(r["master_cyl_pressure_kPa"])
        step = max(min((mcp - expect) * alpha, HYD_RATE_KPA_PER_S * DT_S), -HYD_RATE_KPA_PER_S * DT_S)
        expect += step
        if float(p["speed_mps"]) < 1.0:
            break                      # at standstill the brakes only hold
        pf, pr = float(p["hyd_pressure_front_kPa"]), float(p["hyd_pressure_rear_kPa"])
        if abs(pf - expect) > 0.01 * expect + 1.0 or pr != pf:
            fails.append(f"{r['time_s']} s: circuits ({pf}, {pr}) kPa, expected {expect:.1f} from the "
                         f"driver's MCP {mcp} kPa")
            break
        if float(r["time_s"]) < float(c[k_push]["time_s"]) + SETTLE_S:
            continue
        ff, fr = float(p["brake_force_front_N"]), float(p["brake_force_rear_N"])
        # Same pressure on both axles: the calipers' split, beta_b (the
        # tyres far from their limit at mu 0.85 give the brakes' torque).
        if abs(ff / (ff + fr) - BETA_B) > 0.001:
            fails.append(f"{r['time_s']} s: front share {ff / (ff + fr):.4f}, beta_b {BETA_B}")
            break
        checked += 1
    if checked < 10:
        fails.append(f"only {checked} ticks of push-through checked")
    return fails


def test_demand_stop_braking_held_then_push_through_follows_driver_mcp(tmp_path):
    t_stop = 1.0
    c, t, s = run(tmp_path, 100000, 20.0, args=STOP_ARGS, t_stop_s=t_stop)
    k_stop = next(i for i, r in enumerate(c) if float(r["time_s"]) >= t_stop - 1e-9)
    k_lost = next(i for i, r in enumerate(c) if i >= k_stop and lost(r))
    assert float(c[k_lost]["time_s"]) - t_stop <= cases.TIMEOUT_S + 2 * DT_S + 1e-9
    # The hold: the last valid demand's pressure, unchanged, up to the push-through.
    k_push = k_lost + round(HOLD_S / DT_S)
    held = {cmd_kPa(r) for r in c[k_lost + 1:k_push]}
    assert len(held) == 1 and held.pop() > 0
    assert push_through_failures(c, t, k_lost) == []
    assert s["stop_distance_m"] > 0.0 and t[-1]["speed_mps"] and float(t[-1]["speed_mps"]) < 0.1


def test_demand_stop_coasting_push_through_brakes_when_driver_brakes(tmp_path):
    """Lost while the driver is not (yet) braking: the held demand is no braking, but once the
    hold is over the driver's pedal brakes the car through the hydraulics, to a stop."""
    t_stop = 0.02
    c, t, s = run(tmp_path, 100000, 20.0, args=[*STOP_ARGS, "--ramp-s", "2.0"], t_stop_s=t_stop)
    k_lost = next(i for i, r in enumerate(c) if lost(r))
    k_push = k_lost + round(HOLD_S / DT_S)
    # Held: the demand of the last frame, below the MCP dead band (no pressure).
    assert all(cmd_kPa(r) == 0 for r in c[k_lost:k_push])
    assert int(c[k_push]["master_cyl_pressure_kPa"]) > 0
    assert push_through_failures(c, t, k_lost) == []
    assert float(t[-1]["speed_mps"]) < 0.1
