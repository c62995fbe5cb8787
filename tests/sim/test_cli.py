# SPDX-License-Identifier: MIT
"""CLI contract of build/host/sil: every error is one line on stderr naming
the file and field, exit status 2, and no output file is left behind; a good
run writes a valid summary JSON and a trace CSV with the documented columns."""
import csv
import json
import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
SOURCE = os.path.join(ROOT, "tables", "ma2020.toml")
TRACE_COLUMNS = (
    "time_s,speed_mps,speed_est_mps,z_demand,mode,motor_torque_front_Nm,motor_torque_rear_Nm,"
    "hyd_pressure_front_kPa,hyd_pressure_rear_kPa,force_regen_front_N,force_regen_rear_N,"
    "force_hyd_front_N,force_hyd_rear_N,force_demand_N,brake_force_front_N,brake_force_rear_N,"
    "battery_current_A,battery_voltage_V,battery_energy_J,soc,slip_fl,slip_fr,slip_rl,slip_rr,abs_active,"
    "diag_active,z_driver,wheel_pressure_fl_kPa,wheel_pressure_fr_kPa,wheel_pressure_rl_kPa,wheel_pressure_rr_kPa,"
    "regen_avail_front_Nm,regen_avail_rear_Nm,thermal_derate_front,thermal_derate_rear,"
    "motor_temp_front_C,motor_temp_rear_C,inverter_temp_front_C,inverter_temp_rear_C,"
    "calib_source_hash,calib_layout_version"
).split(",")
SUMMARY_KEYS = [
    "vehicle", "strategy", "scenario", "z", "v0_kmh", "mu", "soc0", "kinetic_energy_J",
    "recovered_energy_J", "recovery_pct", "friction_energy_J", "stop_distance_m", "duration_s",
    "curve_i_violation_s", "curve_i_violation_actual_s", "max_abs_slip_front", "max_abs_slip_rear",
    "energy_balance_error_pct", "energy", "soc_end", "regen_off_time_s", "ticks",
]


def run_sil(args, out_dir=None):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    env = dict(os.environ, BRAKE_PYTHON=sys.executable)
    extra = []
    if out_dir is not None:
        extra = ["--summary-json", str(out_dir / "s.json"), "--trace-csv", str(out_dir / "t.csv")]
    return subprocess.run([SIL, *args, *extra], capture_output=True, text=True, env=env, timeout=120)


def assert_clean_error(r, out_dir, *needles):
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip("\n").split("\n")
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("sil: "), lines[0]
    for n in needles:
        assert n in lines[0], f"{n!r} not in {lines[0]!r}"
    if out_dir is not None:
        assert sorted(os.listdir(out_dir)) == [], os.listdir(out_dir)


@pytest.fixture
def out_dir(tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    return d


def edited_source(tmp_path, edit):
    with open(SOURCE, encoding="utf-8") as f:
        text = f.read()
    new = edit(text)
    assert new != text, "the edit did not change the source"
    p = tmp_path / "bad.toml"
    p.write_text(new, encoding="utf-8")
    return str(p)


def write_cycle(tmp_path, text, name="cycle.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return str(p)


def test_sil_help_exit0_prints_usage():
    r = run_sil(["--help"])
    assert r.returncode == 0
    assert "usage: sil" in r.stdout and "--brake-z" in r.stdout and "--cycle" in r.stdout


def test_sil_help_fault_kinds_every_kind_listed():
    """Every --fault kind the SIL accepts (host_sim/sil.c) is named in --help
    ("wheel-fl-K .. wheel-rr-K" stands for the four wheels)."""
    with open(os.path.join(ROOT, "host_sim", "sil.c"), encoding="utf-8") as f:
        kinds = re.findall(r'\[SIL_FAULT_\w+\] = \{"([a-z-]+)"', f.read())
    assert len(kinds) > 10
    text = run_sil(["--help"]).stdout
    text = re.sub(r"wheel-fl-([a-z]+) \.\. wheel-rr-\1",
                  lambda m: " ".join(f"wheel-{w}-{m.group(1)}" for w in ("fl", "fr", "rl", "rr")), text)
    listed = set(re.findall(r"[a-z][a-z-]+[a-z]", text))
    assert [k for k in kinds if k not in listed] == []


def test_sil_unknown_option_exit2_one_line(out_dir):
    r = run_sil(["--brake-z", "0.1", "--frobnicate"], out_dir)
    assert_clean_error(r, out_dir, "--frobnicate")


def test_sil_bad_number_exit2_names_option(out_dir):
    r = run_sil(["--brake-z", "abc"], out_dir)
    assert_clean_error(r, out_dir, "--brake-z")


def test_sil_unknown_strategy_exit2_names_option(out_dir):
    r = run_sil(["--brake-z", "0.1", "--strategy", "nope"], out_dir)
    assert_clean_error(r, out_dir, "--strategy", "nope")


def test_sil_unknown_rear_limit_exit2_names_option(out_dir):
    r = run_sil(["--brake-z", "0.1", "--rear-limit", "loose"], out_dir)
    assert_clean_error(r, out_dir, "--rear-limit", "loose")


def test_sil_calibration_rear_limit_unknown_exit2_names_file_and_key(out_dir, tmp_path):
    src = edited_source(tmp_path, lambda t: t.replace('rear_limit = { value = "r13h"',
                                                      'rear_limit = { value = "rear_only"'))
    r = run_sil(["--vehicle", src, "--brake-z", "0.1"], out_dir)
    assert_clean_error(r, out_dir, src, "rear_limit")


def test_sil_missing_calibration_file_exit2_names_file(out_dir, tmp_path):
    missing = str(tmp_path / "no_such_vehicle.toml")
    r = run_sil(["--vehicle", missing, "--brake-z", "0.1"], out_dir)
    assert_clean_error(r, out_dir, missing, "vehicle")


def test_sil_negative_mass_exit2_names_file_and_key(out_dir, tmp_path):
    src = edited_source(tmp_path, lambda t: re.sub(r"(?m)^mass_test_kg = \{ value = [0-9.]+",
                                                   "mass_test_kg = { value = -5.0", t))
    r = run_sil(["--vehicle", src, "--brake-z", "0.1"], out_dir)
    assert_clean_error(r, out_dir, src, "mass_test_kg")


def test_sil_beta_b_above_one_exit2_names_file_and_key(out_dir, tmp_path):
    src = edited_source(tmp_path, lambda t: re.sub(r"(?m)^beta_b = \{ value = [0-9.]+",
                                                   "beta_b = { value = 1.2", t))
    r = run_sil(["--vehicle", src, "--brake-z", "0.1"], out_dir)
    assert_clean_error(r, out_dir, src, "beta_b")


def test_sil_missing_key_exit2_names_file_and_key(out_dir, tmp_path):
    src = edited_source(tmp_path, lambda t: re.sub(r"(?m)^drag_coeff = .*\n", "", t))
    r = run_sil(["--vehicle", src, "--brake-z", "0.1"], out_dir)
    assert_clean_error(r, out_dir, src, "drag_coeff")


def test_sil_image_missing_field_exit2_names_file_line_key(out_dir, tmp_path):
    img = tmp_path / "v.cal"
    subprocess.run([sys.executable, os.path.join(ROOT, "tools", "gen_tables.py"), "--image", str(img), SOURCE],
                   check=True, capture_output=True)
    lines = [l for l in img.read_text().splitlines() if not l.startswith("calib.beta_b_q15")]
    img.write_text("\n".join(lines) + "\n")
    r = run_sil(["--vehicle", str(img), "--brake-z", "0.1"], out_dir)
    assert_clean_error(r, out_dir, str(img), "calib.beta_b_q15")


def test_sil_cycle_wrong_header_exit2_names_file_and_field(out_dir, tmp_path):
    cyc = write_cycle(tmp_path, "t,v\n0,0\n1,1\n")
    r = run_sil(["--cycle", cyc], out_dir)
    assert_clean_error(r, out_dir, cyc + ":1", "header")


def test_sil_cycle_time_backwards_exit2_names_line_and_field(out_dir, tmp_path):
    cyc = write_cycle(tmp_path, "time_s,speed_mps\n0,0\n1,1\n3,2\n2,1\n4,0\n")
    r = run_sil(["--cycle", cyc], out_dir)
    assert_clean_error(r, out_dir, cyc + ":5", "time_s")


def test_sil_cycle_negative_speed_exit2_names_field(out_dir, tmp_path):
    cyc = write_cycle(tmp_path, "time_s,speed_mps\n0,0\n1,-1\n")
    r = run_sil(["--cycle", cyc], out_dir)
    assert_clean_error(r, out_dir, cyc + ":3", "speed_mps")


def test_sil_good_cycle_writes_json_and_csv(out_dir, tmp_path):
    rows = ["time_s,speed_mps"]
    for t in range(0, 41):
        v = min(t, 10) * 1.0 if t <= 20 else max(0.0, 10.0 - (t - 20) * 1.0)
        rows.append(f"{t},{v}")
    cyc = write_cycle(tmp_path, "\n".join(rows) + "\n")
    r = run_sil(["--cycle", cyc, "--trace-every", "10"], out_dir)
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(out_dir)) == ["s.json", "t.csv"]
    with open(out_dir / "s.json", encoding="utf-8") as f:
        s = json.load(f)
    for k in SUMMARY_KEYS:
        assert k in s, k
    assert s["scenario"] == "cycle" and s["vehicle"] == "ma2020" and s["strategy"] == "curve_i"
    assert s["kinetic_energy_J"] > 0 and 0 < s["recovery_pct"] < 100
    assert s["energy_balance_error_pct"] < 0.5
    # Default rear limit (curve-i): the commanded rear share is never above curve I by design (one
    # rear-limit guard), so not a single tick may count.
    assert s["rear_limit"] == "curve-i" and s["curve_i_violation_s"] == 0
    with open(out_dir / "t.csv", encoding="utf-8", newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        body = list(reader)
    assert header == TRACE_COLUMNS
    assert len(body) == pytest.approx(40 / 0.005 / 10, abs=2)
    assert all(len(row) == len(TRACE_COLUMNS) for row in body)
    assert max(float(row[1]) for row in body) > 8.0


def test_sil_source_file_vehicle_runs_like_registry(out_dir, tmp_path):
    a = run_sil(["--brake-z", "0.3", "--v0-kmh", "30"])
    b = run_sil(["--vehicle", SOURCE, "--brake-z", "0.3", "--v0-kmh", "30"])
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    assert a.stdout == b.stdout


def test_sil_ctrl_trace_same_file_as_summary_exit2_names_option(out_dir):
    same = str(out_dir / "x.json")
    r = run_sil(["--brake-z", "0.2", "--summary-json", same, "--ctrl-trace-csv", same])
    assert_clean_error(r, out_dir, "--ctrl-trace-csv", "same file")


def test_sil_fault_bad_gain_exit2_names_option(out_dir):
    r = run_sil(["--brake-z", "0.2", "--fault", "hyd-front-gain=11@1"], out_dir)
    assert_clean_error(r, out_dir, "--fault", "hyd-front-gain", "[0, 10]")


def test_sil_fault_ninth_exit2_names_option(out_dir):
    args = ["--brake-z", "0.2"]
    for k in range(9):
        args += ["--fault", f"wheel-fl-zero@{k}"]
    r = run_sil(args, out_dir)
    assert_clean_error(r, out_dir, "--fault", "at most 8")
