# SPDX-License-Identifier: MIT
"""Sensor and actuator fault injection of build/host/sil (--fault
KIND[=VALUE]@T[:D], repeatable): each kind changes what the controller is
told (the --ctrl-trace-csv columns) or what the plant delivers (the trace's
plant columns against the commands) in the intended direction, repeated faults
combine, the summary lists one `faults` entry per fault, and bad input is one
line on stderr, exit status 2 and no output files. Detection and reaction are
the monitors' tests (test_demand_vote, test_torque_monitor,
test_wheel_plausibility, test_hyd_monitor); here only the motor gains look at
the torque monitor, which ends the window their delivered torque can be judged
in, and the hydraulic gains run on a vehicle without pressure feedback, whose
monitor would end theirs."""
import csv
import json
import os
import math
import subprocess
import sys
import tomllib

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
STOP = ["--brake-z", "0.35", "--v0-kmh", "80"]
# A gentle stop: the regen commands stay below the motors' torque envelope, which
# bounds what a gain above 1 can deliver (at z 0.35 the commands sit on it).
GENTLE = ["--brake-z", "0.10", "--v0-kmh", "50"]
DIAG_NAMES = {
    "DIAG_ID_DEMAND_LOST", "DIAG_ID_DEMAND_SENSOR", "DIAG_ID_WHEEL_SPEED_LOST", "DIAG_ID_INV_FRONT",
    "DIAG_ID_INV_REAR", "DIAG_ID_BMS_LOST", "DIAG_ID_ACCEL_LOST", "DIAG_ID_CURVE_I",
    "DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE", "DIAG_ID_DEMAND_IMPLAUSIBLE", "DIAG_ID_TORQUE_FRONT", "DIAG_ID_TORQUE_REAR",
    "DIAG_ID_HYD_PRESSURE",
}
WHEELS = ("fl", "fr", "rl", "rr")


def sil(args, out=None):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    extra = []
    if out is not None:
        extra = ["--summary-json", str(out / "s.json"), "--trace-csv", str(out / "t.csv"),
                 "--ctrl-trace-csv", str(out / "c.csv")]
    env = dict(os.environ, BRAKE_PYTHON=sys.executable)
    return subprocess.run([SIL, *args, *extra], capture_output=True, text=True, env=env, timeout=120)


def rows(path):
    with open(path, newline="", encoding="utf-8") as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


class Run:
    """One successful run: summary, plant trace and controller trace (same rows)."""

    def __init__(self, tmp_path, name, args):
        out = tmp_path / name
        out.mkdir()
        r = sil(args, out)
        assert r.returncode == 0, r.stderr
        with open(out / "s.json", encoding="utf-8") as f:
            self.summary = json.load(f)
        self.trace = rows(out / "t.csv")
        self.ctrl = rows(out / "c.csv")
        assert [t["time_s"] for t in self.trace] == [c["time_s"] for c in self.ctrl]

    def after(self, t_s):
        """(plant row, controller row) pairs of the ticks that start at or after t_s."""
        return [(t, c) for t, c in zip(self.trace, self.ctrl) if t["time_s"] > t_s + 0.004]

    def before(self, t_s):
        return [(t, c) for t, c in zip(self.trace, self.ctrl) if t["time_s"] <= t_s]


def steady(pairs, column, min_abs, window=20):
    """Pairs where the controller command `column` is above min_abs and has not
    changed by more than 1 % over the last `window` ticks: the plant's first-order
    lag has settled, so delivered / commanded is the actuator's gain."""
    keep = []
    for i in range(window, len(pairs)):
        x = pairs[i][1][column]
        past = [p[1][column] for p in pairs[i - window:i]]
        if abs(x) > min_abs and all(abs(v - x) <= 0.01 * abs(x) for v in past):
            keep.append(pairs[i])
    return keep


@pytest.fixture(scope="module")
def healthy(tmp_path_factory):
    return Run(tmp_path_factory.mktemp("healthy"), "run", STOP)


@pytest.mark.parametrize("wheel", range(4))
def test_fault_wheel_stuck_after_t_constant_while_car_decelerates(tmp_path, wheel):
    name = WHEELS[wheel]
    run = Run(tmp_path, name, [*STOP, "--fault", f"wheel-{name}-stuck@1"])
    col = f"wheel_speed_{name}_mradps"
    after = run.after(1.0)
    held = {c[col] for _, c in after}
    assert len(held) == 1, sorted(held)[:5]
    assert held.pop() > 10000.0
    assert after[0][0]["speed_mps"] - after[-1][0]["speed_mps"] > 15.0
    others = [f"wheel_speed_{w}_mradps" for w in WHEELS if w != name]
    for o in others:
        assert after[-1][1][o] < 0.5 * after[0][1][o]
    before = [c[col] for _, c in run.before(1.0)]
    assert len(set(before)) > 10


def test_fault_wheel_stuck_with_duration_released_after_d(tmp_path):
    run = Run(tmp_path, "d", [*STOP, "--fault", "wheel-fl-stuck@1:1"])
    during = {c["wheel_speed_fl_mradps"] for t, c in run.after(1.0) if t["time_s"] <= 2.0}
    later = [c["wheel_speed_fl_mradps"] for t, c in run.after(2.0)]
    assert len(during) == 1
    assert later[-1] < 0.5 * during.pop()
    assert run.summary["faults"][0]["duration_s"] == 1


PEDAL_COL = {"a": "brake_pedal_permille", "b": "brake_pedal_b_permille"}


@pytest.mark.parametrize("kind,reading", [("pedal-a-high", 1000.0), ("pedal-a-zero", 0.0),
                                          ("pedal-b-high", 1000.0), ("pedal-b-zero", 0.0)])
def test_fault_pedal_after_t_reads_fixed_travel_other_sensor_untouched(tmp_path, healthy, kind, reading):
    run = Run(tmp_path, kind, [*STOP, "--fault", f"{kind}@1"])
    col = PEDAL_COL[kind.split("-")[1]]
    other = PEDAL_COL["b" if col == PEDAL_COL["a"] else "a"]
    assert {c[col] for _, c in run.after(1.0)} == {reading}
    healthy_travel = {c[col] for _, c in healthy.after(1.0)}
    assert reading not in healthy_travel
    assert [c[col] for _, c in run.before(1.0)] == [c[col] for _, c in healthy.before(1.0)]
    # the other sensor reads the true travel: the same as the healthy run's while the car is on the same path
    assert [c[other] for _, c in run.before(1.0)] == [c[other] for _, c in healthy.before(1.0)]
    assert {c[other] for _, c in run.after(1.0)} != {reading}


def test_fault_mcp_gain_reads_g_times_true(tmp_path, healthy):
    run = Run(tmp_path, "g", [*STOP, "--fault", "mcp-gain=1.25@1"])
    n = 0
    for (_, c), (_, h) in zip(run.after(1.0), healthy.after(1.0)):
        assert abs(c["master_cyl_pressure_kPa"] - 1.25 * h["master_cyl_pressure_kPa"]) <= 1.0
        n += h["master_cyl_pressure_kPa"] > 100.0
    assert n > 100


def test_fault_mcp_offset_reads_true_plus_kpa(tmp_path, healthy):
    run = Run(tmp_path, "o", [*STOP, "--fault", "mcp-offset=-300@1"])
    pairs = list(zip(run.after(1.0), healthy.after(1.0)))
    assert len(pairs) > 100
    for (_, c), (_, h) in pairs:
        assert c["master_cyl_pressure_kPa"] == h["master_cyl_pressure_kPa"] - 300.0


def test_fault_mcp_zero_after_t_reads_zero(tmp_path):
    run = Run(tmp_path, "z", [*STOP, "--fault", "mcp-zero@1"])
    assert {c["master_cyl_pressure_kPa"] for _, c in run.after(1.0)} == {0.0}
    assert max(c["master_cyl_pressure_kPa"] for _, c in run.before(1.0)) > 100.0


def motor_tau_s(vehicle="ma2020"):
    """The plant's first-order motor torque lag (s), from the vehicle table the plant is generated from."""
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        return tomllib.load(f)["motor"]["tau_s"]["value"]


@pytest.mark.parametrize("axle,gain", [("front", 0.5), ("front", 1.5), ("rear", 1.5), ("rear", 0.0)])
def test_fault_motor_gain_delivered_torque_is_g_times_command(tmp_path, axle, gain):
    """Each tick the motor moves from the torque it gave toward G x the tick's command through its
    first-order lag (motor.tau_s; G = 1 before the fault), whatever the controller does with the
    command (the observer trims it, the torque monitor takes the axle out)."""
    run = Run(tmp_path, f"{axle}{gain}", [*GENTLE, "--fault", f"motor-{axle}-gain={gain:g}@1"])
    col_cmd, col = f"motor_torque_{axle}_cmd_Nm", f"motor_torque_{axle}_Nm"
    step = 1.0 - math.exp(-0.005 / motor_tau_s())
    pairs = list(zip(run.trace, run.ctrl))
    judged = 0
    for (t_prev, _), (t, c) in zip(pairs, pairs[1:]):
        g = gain if t_prev["time_s"] >= 1.0 - 1e-9 else 1.0
        expect = t_prev[col] + (g * c[col_cmd] - t_prev[col]) * step
        assert abs(t[col] - expect) <= 0.03 * abs(c[col_cmd]) + 0.05, (t["time_s"], t[col], expect)
        judged += abs(c[col_cmd]) > 5.0 and t["time_s"] > 1.0
    assert judged >= 3
    assert run.summary["faults"][0]["detected"] == f"DIAG_ID_TORQUE_{axle.upper()}"


def no_pressure_feedback(tmp_path, vehicle="ma2020"):
    """A copy of the vehicle's calibration source whose ESC reports no circuit pressures."""
    text = open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), encoding="utf-8").read()
    key = 'pressure_feedback = { value = "circuit"'
    assert text.count(key) == 1
    path = tmp_path / f"{vehicle}_nofb.toml"
    path.write_text(text.replace(key, 'pressure_feedback = { value = "none"'), encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("hydraulic", ["fixed", "independent"])
@pytest.mark.parametrize("axle,gain", [("front", 0.5), ("rear", 2.0)])
def test_fault_hyd_gain_delivered_pressure_is_g_times_request(tmp_path, hydraulic, axle, gain):
    """On a vehicle without circuit pressure feedback: the hydraulic monitor (test_hyd_monitor)
    would push the driver's pressure through within 100 ms and end the window."""
    run = Run(tmp_path, f"{hydraulic}{axle}", [*STOP, "--vehicle", no_pressure_feedback(tmp_path),
                                               "--hydraulic", hydraulic,
                                               "--fault", f"hyd-{axle}-gain={gain:g}@1"])
    # In the fixed mode one circuit request (the front's) feeds both axles.
    request = f"hyd_pressure_{axle if hydraulic == 'independent' else 'front'}_cmd_kPa"
    pairs = steady(run.after(1.0), request, 200.0)
    assert len(pairs) > 10
    for t, c in pairs:
        assert abs(t[f"hyd_pressure_{axle}_kPa"] - gain * c[request]) <= 0.02 * gain * c[request] + 2.0
    other = "rear" if axle == "front" else "front"
    other_request = f"hyd_pressure_{other if hydraulic == 'independent' else 'front'}_cmd_kPa"
    for t, c in steady(run.after(1.0), other_request, 200.0):
        assert abs(t[f"hyd_pressure_{other}_kPa"] - c[other_request]) <= 0.02 * c[other_request] + 2.0


def test_fault_accel_stuck_after_t_holds_its_reading(tmp_path, healthy):
    run = Run(tmp_path, "a", [*STOP, "--fault", "accel-stuck@0.1"])
    held = {c["accel_long_mmps2"] for _, c in run.after(0.1)}
    assert len(held) == 1
    value = held.pop()
    true_late = [c["accel_long_mmps2"] for _, c in healthy.after(2.0)]
    assert all(abs(a - value) > 500.0 for a in true_late)


def test_fault_existing_kinds_still_zero_their_input(tmp_path):
    run = Run(tmp_path, "z", [*STOP, "--fault", "wheel-rl-zero@1"])
    assert {c["wheel_speed_rl_mradps"] for _, c in run.after(1.0)} == {0.0}
    inv = Run(tmp_path, "i", [*STOP, "--fault", "inv-front@1"])
    assert {c["motor_fault_front"] for _, c in inv.after(1.0)} == {1.0}
    assert all(abs(t["motor_torque_front_Nm"]) < 1e-3 for t, _ in inv.after(1.2))


def test_fault_repeated_faults_combine_in_order(tmp_path, healthy):
    args = [*STOP, "--fault", "wheel-fl-stuck@1", "--fault", "mcp-offset=500@1.5:1",
            "--fault", "motor-front-gain=0.5@1", "--fault", "pedal-a-high@2"]
    run = Run(tmp_path, "m", args)
    assert len({c["wheel_speed_fl_mradps"] for _, c in run.after(1.0)}) == 1
    assert {c["brake_pedal_permille"] for _, c in run.after(2.0)} == {1000.0}
    for (t, c), (_, h) in zip(run.after(1.5), healthy.after(1.5)):
        if t["time_s"] <= 2.5:
            assert c["master_cyl_pressure_kPa"] == h["master_cyl_pressure_kPa"] + 500.0
    for t, c in steady(run.after(1.0), "motor_torque_front_cmd_Nm", 5.0):
        assert abs(t["motor_torque_front_Nm"] - 0.5 * c["motor_torque_front_cmd_Nm"]) <= 0.03 * abs(
            c["motor_torque_front_cmd_Nm"]) + 0.05
    faults = run.summary["faults"]
    assert [f["kind"] for f in faults] == ["wheel-fl-stuck", "mcp-offset", "motor-front-gain", "pedal-a-high"]
    assert [f["value"] for f in faults] == [None, 500, 0.5, None]
    assert [f["t_inject_s"] for f in faults] == [1, 1.5, 1, 2]
    assert [f["duration_s"] for f in faults] == [None, 1, None, None]


def test_fault_summary_faults_entry_per_fault_with_detection_fields(tmp_path):
    run = Run(tmp_path, "s", [*STOP, "--fault", "wheel-fr-zero@1", "--fault", "accel-stuck@1"])
    faults = run.summary["faults"]
    assert len(faults) == 2
    for f in faults:
        assert set(f) == {"kind", "value", "t_inject_s", "duration_s", "detected", "t_detect_s",
                          "curve_i_violation_actual_after_detect_s"}
        assert (f["detected"] is None) == (f["t_detect_s"] is None)
        assert (f["detected"] is None) == (f["curve_i_violation_actual_after_detect_s"] is None)
        if f["detected"] is not None:
            assert f["detected"] in DIAG_NAMES
            assert f["t_detect_s"] >= f["t_inject_s"]
    # A wheel speed dropping to zero at once is what DIAG_ID_WHEEL_SPEED_LOST monitors.
    assert faults[0]["detected"] == "DIAG_ID_WHEEL_SPEED_LOST"


def test_fault_none_summary_empty_faults_no_demand_loss(healthy):
    s = healthy.summary
    assert s["faults"] == []
    assert s["t_demand_lost_s"] is None
    assert s["traction_after_demand_loss_max_Nm"] == 0


def test_fault_demand_stop_link_fault_sets_demand_loss_time(tmp_path):
    out = tmp_path / "l"
    out.mkdir()
    r = sil([*STOP, "--link", "inproc", "--link-fault", "demand-stop@1:100000", "--summary-json",
             str(out / "s.json")])
    assert r.returncode == 0, r.stderr
    with open(out / "s.json", encoding="utf-8") as f:
        s = json.load(f)
    assert s["t_demand_lost_s"] == 1
    assert s["traction_after_demand_loss_max_Nm"] >= 0
    assert s["faults"] == []


def assert_clean_error(r, out_dir, *needles):
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip("\n").split("\n")
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("sil: "), lines[0]
    for n in needles:
        assert n in lines[0], f"{n!r} not in {lines[0]!r}"
    assert sorted(os.listdir(out_dir)) == [], os.listdir(out_dir)


@pytest.mark.parametrize("spec,needle", [
    ("wheel-fl-melted@1", "unknown fault 'wheel-fl-melted'"),
    ("mcp-gain@1", "mcp-gain: needs a value"),
    ("motor-front-gain=@1", "motor-front-gain: value '' is not a finite number"),
    ("hyd-rear-gain=half@1", "hyd-rear-gain: value 'half' is not a finite number"),
    ("motor-rear-gain=-0.5@1", "motor-rear-gain: gain must be in [0, 10]"),
    ("mcp-gain=10.5@1", "mcp-gain: gain must be in [0, 10]"),
    ("mcp-gain=nan@1", "mcp-gain: value 'nan' is not a finite number"),
    ("mcp-offset=1e6@1", "mcp-offset: offset must be within"),
    ("wheel-fl-stuck=2@1", "wheel-fl-stuck: takes no value"),
    ("accel-stuck", "expected KIND[=VALUE]@T[:D]"),
    ("accel-stuck@-1", "accel-stuck: start time '-1'"),
    ("accel-stuck@soon", "accel-stuck: start time 'soon'"),
    ("accel-stuck@1:0", "accel-stuck: duration '0'"),
    ("accel-stuck@1:-2", "accel-stuck: duration '-2'"),
    ("accel-stuck@1:", "accel-stuck: duration ''"),
    ("accel-stuck@1:2:3", "accel-stuck: duration '2:3'"),
    ("x" * 80 + "@1", "longer than 64 characters"),
])
def test_fault_bad_spec_exit2_one_line_no_files(tmp_path, spec, needle):
    r = sil([*STOP, "--fault", spec], tmp_path)
    assert_clean_error(r, tmp_path, "--fault: ", needle)


def test_fault_nine_faults_exit2_names_limit(tmp_path):
    args = [*STOP]
    for k in range(9):
        args += ["--fault", f"mcp-offset={k}@1"]
    r = sil(args, tmp_path)
    assert_clean_error(r, tmp_path, "--fault: at most 8 faults")


def test_fault_eight_faults_all_reported(tmp_path):
    args = [*STOP]
    for k in range(8):
        args += ["--fault", f"mcp-offset={k}@{k}"]
    run = Run(tmp_path, "8", args)
    assert [f["value"] for f in run.summary["faults"]] == list(range(8))
