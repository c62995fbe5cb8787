"""sil --trace-mf4: the ASAM MDF 4 trace (tools/trace_mf4.py through asammdf) holds exactly the
CSV trace of the same run: every column a channel with the same values, time_s the master, the
unit of its name's suffix, and the vehicle and calibration identity in the header."""

from __future__ import annotations

import csv
import hashlib
import os
import subprocess

import numpy as np
import pytest

from brakeutil.mf4 import read_header, unit_of

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
RUN = ["--brake-z", "0.35", "--v0-kmh", "50", "--launch", "--ramp-s", "0", "--trace-every", "4"]


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("mf4")
    r = subprocess.run([SIL, *RUN, "--trace-csv", str(d / "t.csv"), "--trace-mf4", str(d / "t.mf4"),
                        "--summary-json", str(d / "s.json")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return d


def test_trace_mf4_channels_equal_csv_trace_of_the_same_run(run):
    from asammdf import MDF
    header, data = read_csv(run / "t.csv")
    assert len(data) > 100
    with MDF(str(run / "t.mf4")) as mdf:
        assert sorted(n for n in mdf.channels_db if n != "time") == sorted(header[1:])
        for k, name in enumerate(header[1:], 1):
            sig = mdf.get(name)
            assert np.array_equal(sig.timestamps, data[:, 0]), name
            assert np.array_equal(sig.samples.astype(np.float64), data[:, k]), name
            assert sig.unit == unit_of(name), name


def test_trace_mf4_units_from_name_suffixes():
    assert [unit_of(n) for n in ("speed_mps", "motor_torque_front_Nm", "hyd_pressure_rear_kPa", "force_demand_N",
                                 "battery_current_A", "battery_energy_J", "motor_temp_rear_C", "soc", "time_s",
                                 "wheel_speed_fl_mradps", "accel_long_mmps2", "brake_pedal_permille")] == [
        "m/s", "Nm", "kPa", "N", "A", "J", "degC", "", "s", "mrad/s", "mm/s^2", "permille"]


def test_trace_mf4_header_names_vehicle_and_calibration(run):
    from asammdf import MDF
    with MDF(str(run / "t.mf4")) as mdf:
        props = read_header(mdf)
    with open(os.path.join(ROOT, "tables", "ma2020.toml"), "rb") as f:
        source_hash = hashlib.sha256(f.read()).hexdigest()[:8]     # brake_calib_t.source_hash's rule
    assert props["vehicle"] == "ma2020"
    assert props["calib_source_hash"] == source_hash
    assert len(props["calib_crc32"]) == 8 and int(props["calib_crc32"], 16) != 0
    assert props["scenario"] == "brake_z 0.35 from 50 km/h"


def test_trace_mf4_without_trace_csv_same_channels_no_temporary_left(run, tmp_path):
    from asammdf import MDF
    r = subprocess.run([SIL, *RUN, "--trace-mf4", str(tmp_path / "only.mf4")], capture_output=True, text=True,
                       timeout=300, env={**os.environ, "TMPDIR": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp_path)) == ["only.mf4"]
    with MDF(str(tmp_path / "only.mf4")) as a, MDF(str(run / "t.mf4")) as b:
        for name in ("speed_mps", "hyd_pressure_front_kPa", "diag_active"):
            assert np.array_equal(a.get(name).samples, b.get(name).samples), name


def test_trace_mf4_converter_error_one_line_exit_2_no_outputs(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_mps\n0.005,x\n")
    r = subprocess.run([os.path.join(ROOT, "build", "venv", "bin", "python"), os.path.join(ROOT, "tools", "trace_mf4.py"),
                        str(bad), "--out", str(tmp_path / "x.mf4")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr == f"trace_mf4: {bad}:2: speed_mps: not a number ('x')\n"
    assert sorted(os.listdir(tmp_path)) == ["bad.csv"]
    r = subprocess.run([SIL, *RUN, "--trace-csv", str(tmp_path / "t.csv"), "--trace-mf4", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "is a directory" in r.stderr
    assert sorted(os.listdir(tmp_path)) == ["bad.csv"]
