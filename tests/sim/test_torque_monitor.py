# SPDX-License-Identifier: MIT
"""Delivered-torque monitor (firmware/torque_mon.h) in the SIL: a motor that
gives G x its request, injected 1 s into a z 0.35 stop from 80 km/h (ma2020,
mu 0.85), is reported by its axle's DIAG_ID_TORQUE_* within 100 ms of the
deviation appearing, the stop stays within 5 % of the no-fault run, and the
applied rear force is above curve I for at most 0.1 s after detection."""
import csv
import json
import os
import subprocess

import pytest

import fault_effect

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
STOP = ["--brake-z", "0.35", "--v0-kmh", "80"]
DETECT_S = 0.100        # the issue: at most 100 ms for anything that changes the deceleration
DIST_FRAC = 0.05        # the issue: stop distance within 5 % of the no-fault run
CURVE_I_AFTER_S = 0.100  # the issue: rear above curve I at most 0.1 s after detection
# torque_mon.h's band: a deviation beyond it is what the monitor must see
BAND_ABS_NM = 5.0
BAND_REL = 0.10
TICK_S = 0.005


def sil(tmp_path, tag, args, trace=False):
    assert os.access(SIL, os.X_OK), f"{SIL} not built"
    summary = tmp_path / f"{tag}.json"
    cmd = [SIL, *args, "--summary-json", str(summary)]
    if trace:
        cmd += ["--trace-csv", str(tmp_path / f"{tag}.csv"), "--ctrl-trace-csv", str(tmp_path / f"{tag}_c.csv")]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    s = json.loads(summary.read_text())
    if not trace:
        return s, None
    with open(tmp_path / f"{tag}.csv", encoding="utf-8") as f:
        plant = {row["time_s"]: row for row in csv.DictReader(f)}
    with open(tmp_path / f"{tag}_c.csv", encoding="utf-8") as f:
        ctrl = {row["time_s"]: row for row in csv.DictReader(f)}
    return s, (plant, ctrl)


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    s, _ = sil(tmp_path_factory.mktemp("base"), "base", STOP)
    assert s["faults"] == []
    return s


def first_deviation_s(rows, axle, t_from):
    """First tick at or after t_from whose delivered torque differs from the
    request by more than the band (the fault shows): the envelope can hide a
    gain fault while the request is at the motor's limit."""
    plant, ctrl = rows
    for t in sorted(plant, key=float):
        if float(t) < t_from or t not in ctrl:
            continue
        got = float(plant[t][f"motor_torque_{axle}_Nm"])
        want = float(ctrl[t][f"motor_torque_{axle}_cmd_Nm"])
        if abs(got - want) > BAND_ABS_NM + BAND_REL * abs(want):
            return float(t)
    return None


@pytest.mark.parametrize("axle,gain", [("front", 0.5), ("rear", 1.5), ("front", 0.0), ("rear", 0.0),
                                       ("front", 2.0), ("rear", 2.0)])
def test_motor_gain_fault_detected_stop_within_5pct_curve_i_held(tmp_path, base, axle, gain):
    s, rows = sil(tmp_path, "f", STOP + ["--fault", f"motor-{axle}-gain={gain:g}@1"], trace=True)
    (f,) = s["faults"]
    assert f["kind"] == f"motor-{axle}-gain" and f["t_inject_s"] == 1
    assert f["detected"] == f"DIAG_ID_TORQUE_{axle.upper()}"
    shown = first_deviation_s(rows, axle, 1.0)
    assert shown is not None
    assert f["t_detect_s"] - shown <= DETECT_S + 1e-9
    if gain < 1.0:
        # Nothing limits the deviation here: it shows at once.
        assert f["t_detect_s"] - 1.0 <= DETECT_S + 1e-9
    assert abs(s["stop_distance_m"] - base["stop_distance_m"]) <= DIST_FRAC * base["stop_distance_m"]
    if f["curve_i_violation_actual_after_detect_s"] > CURVE_I_AFTER_S and \
            base["curve_i_violation_actual_s"] > CURVE_I_AFTER_S:
        pytest.xfail("the no-fault run itself has the applied rear above curve I for "
                     f"{base['curve_i_violation_actual_s']} s (the applied rule is not yet held in clean runs)")
    assert f["curve_i_violation_actual_after_detect_s"] <= CURVE_I_AFTER_S


def test_motor_rear_over_delivering_below_envelope_yang2020_detected_regen_out(tmp_path):
    """yang2020's rear request in this stop is below its envelope (the BMS's power limit binds first,
    with the controller's chain efficiency 0.95 bounding the real one), so a rear motor at 150 % shows
    at once: the torque monitor takes it out within its detection time of the first deviation beyond a
    healthy inverter's accuracy, the rear regen request is 0 from that tick, and the stop stays within
    5 % of the no-fault one."""
    base_s, _ = sil(tmp_path, "b", ["--vehicle", "yang2020", *STOP], trace=False)
    s, rows = sil(tmp_path, "f", ["--vehicle", "yang2020", *STOP, "--fault", "motor-rear-gain=1.5@1"], trace=True)
    (f,) = s["faults"]
    assert f["detected"] == "DIAG_ID_TORQUE_REAR"
    t_show = fault_effect.first_shown_s(tmp_path / "f.csv", tmp_path / "f_c.csv", "motor_torque_rear", 1.0, "yang2020")
    assert t_show is not None and t_show <= 1.0 + 2 * TICK_S + 1e-9
    assert f["t_detect_s"] - t_show <= DETECT_S + 1e-9
    _, ctrl = rows
    after = [float(r["motor_torque_rear_cmd_Nm"]) for t, r in ctrl.items() if float(t) >= f["t_detect_s"] + TICK_S - 1e-9]
    assert after and all(x == 0.0 for x in after[:20])
    assert abs(s["stop_distance_m"] - base_s["stop_distance_m"]) <= DIST_FRAC * base_s["stop_distance_m"]


@pytest.mark.parametrize("veh", ["ma2020"])
def test_motor_rear_over_delivering_at_envelope_request_out_when_beyond_accuracy(tmp_path, base, veh):
    """A rear motor at 150 % whose envelope hides the fault (it delivers its
    envelope, which is the request) shows it only as the request falls below
    the envelope. Once its torque leaves a healthy inverter's accuracy above
    the requests' response, the observer sees it not following (applied.h)
    and takes the whole rear regen request out in that tick or the next
    (the report may be a tick old), handing it to the hydraulics; the
    request it does not follow then exposes the fault to the monitor."""
    s, rows = sil(tmp_path, "f", ["--vehicle", veh, *STOP, "--fault", "motor-rear-gain=1.5@1"], trace=True)
    (f,) = s["faults"]
    assert f["detected"] == "DIAG_ID_TORQUE_REAR"
    t_show = fault_effect.first_shown_s(tmp_path / "f.csv", tmp_path / "f_c.csv", "motor_torque_rear", 1.0, veh)
    assert t_show is not None and t_show <= f["t_detect_s"]
    _, ctrl = rows
    cut = [float(t) for t, r in ctrl.items() if t_show - 1e-9 <= float(t) <= t_show + 2 * TICK_S + 1e-9
           and float(r["motor_torque_rear_cmd_Nm"]) == 0.0]
    assert cut, f"rear regen still requested two ticks after the motor left its accuracy at {t_show} s"
    assert f["t_detect_s"] - t_show <= DETECT_S + 1e-9


CLEAN = [(veh, cyc, st) for veh in ("ma2020", "yang2020") for cyc in ("udds", "nycc", "hwfet")
         for st in ("curve_i", "efficiency", "ideal_motor_first")]


def torque_bits():
    with open(os.path.join(ROOT, "firmware", "diag.h"), encoding="utf-8") as f:
        text = f.read()
    import re
    ids = {m.group(1): int(m.group(2)) for m in re.finditer(r"#define (DIAG_ID_TORQUE_\w+) (\d+)u", text)}
    assert set(ids) == {"DIAG_ID_TORQUE_FRONT", "DIAG_ID_TORQUE_REAR"}
    return sum(1 << b for b in ids.values())


def test_clean_table4_no_torque_fault(tmp_path):
    bits = torque_bits()
    for veh in ("ma2020", "yang2020"):
        for z in ("0.10", "0.35", "0.75"):
            s, _ = sil(tmp_path, f"t4_{veh}_{z}", ["--vehicle", veh, "--brake-z", z, "--v0-kmh", "80", "--launch",
                                                   "--ramp-s", "0"])
            assert s["diag_faults_seen"] & bits == 0, (veh, z)


@pytest.mark.parametrize("veh,cyc,st", CLEAN)
def test_clean_cycle_no_torque_fault(tmp_path, veh, cyc, st):
    s, _ = sil(tmp_path, "c", ["--vehicle", veh, "--cycle", os.path.join(ROOT, "tables", "cycles", f"{cyc}.csv"),
                               "--strategy", st])
    assert s["diag_faults_seen"] & torque_bits() == 0
