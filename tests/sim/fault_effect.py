# SPDX-License-Identifier: MIT
"""When an injected actuator fault first has an effect a healthy actuator
could not have: the SIL trace's delivered motor torque against a healthy
motor's response to the same requests (the controller trace's commands
through the motor's first-order lag, exact over each tick), beyond a healthy
inverter's specified accuracy (firmware/applied.h, torque_mon.h: 5 % of the
torque or 5 Nm, the larger). A fault that an actuator's limit hides (a motor
at 150 % whose request is its envelope delivers that envelope) has no effect
before that tick."""
import csv
import math
import os
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TICK_S = 0.005
ACCURACY_ABS_NM, ACCURACY_REL = 5.0, 0.05


def motor_tau_s(vehicle="ma2020"):
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        return tomllib.load(f)["motor"]["tau_s"]["value"]


def first_shown_s(trace, ctrl, column, t_inject_s, vehicle="ma2020"):
    """The first tick from t_inject_s on whose delivered torque (the plant trace's `column`_Nm)
    leaves the healthy response to the controller trace's `column`_cmd_Nm by more than the
    accuracy, starting from the delivered torque at the injection; None if it never does."""
    with open(trace, encoding="utf-8") as f:
        plant = list(csv.DictReader(f))
    with open(ctrl, encoding="utf-8") as f:
        cmd = list(csv.DictReader(f))
    decay = math.exp(-TICK_S / motor_tau_s(vehicle))
    healthy, req = None, 0.0
    for p, c in zip(plant, cmd):
        t = float(p["time_s"])
        got = float(p[f"{column}_Nm"])
        if healthy is not None:
            healthy = req + (healthy - req) * decay
            if abs(got - healthy) > max(ACCURACY_ABS_NM, ACCURACY_REL * abs(healthy)):
                return t
        if t >= t_inject_s - 1e-9 and healthy is None:
            healthy = got
        req = float(c[f"{column}_cmd_Nm"])
    return None
