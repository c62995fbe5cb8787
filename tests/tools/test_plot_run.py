"""tools/plot_run.py: PNGs from a small synthetic trace; clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import ROOT, run_tool

pytest.importorskip("matplotlib")

PLOT = ROOT / "tools/plot_run.py"
COLUMNS = ("time_s,speed_mps,speed_est_mps,z_demand,mode,motor_torque_front_Nm,motor_torque_rear_Nm,"
           "hyd_pressure_front_kPa,hyd_pressure_rear_kPa,force_regen_front_N,force_regen_rear_N,"
           "force_hyd_front_N,force_hyd_rear_N,force_demand_N,brake_force_front_N,brake_force_rear_N,"
           "battery_current_A,battery_voltage_V,battery_energy_J,soc,slip_fl,slip_fr,slip_rl,slip_rr,extra_col")


def write_trace(path: Path, columns: str = COLUMNS, bad_value: bool = False) -> Path:
    names = columns.split(",")
    rows = [columns]
    for k in range(200):
        t = k * 0.05
        v = max(0.0, 22.2 - 3.4 * t)
        braking = t > 1.0
        vals = {
            "time_s": t, "speed_mps": v, "speed_est_mps": v, "z_demand": 0.35 if braking else 0.0, "mode": 1,
            "motor_torque_front_Nm": -40.0 if braking else 20.0, "motor_torque_rear_Nm": -40.0 if braking else 20.0,
            "hyd_pressure_front_kPa": 1500.0 if braking else 0.0, "hyd_pressure_rear_kPa": 1500.0 if braking else 0.0,
            "force_demand_N": 4771.0 if braking else 0.0,
            "brake_force_front_N": 3200.0 if braking else 0.0, "brake_force_rear_N": 1571.0 if braking else 0.0,
            "battery_energy_J": 1000.0 * t, "extra_col": "x",
        }
        row = [str(vals.get(n, 0.0)) for n in names]
        if bad_value and k == 7:
            row[names.index("battery_energy_J")] = "abc"
        rows.append(",".join(row))
    path.write_text("\n".join(rows) + "\n")
    return path


def test_plot_run_synthetic_trace_writes_pngs(tmp_path: Path):
    trace = write_trace(tmp_path / "run.csv")
    out = tmp_path / "plots"
    res = run_tool(PLOT, str(trace), "--out", str(out), "--title", "synthetic")
    assert res.returncode == 0, res.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == ["battery_energy.png", "curve_i.png", "torques.png"]
    for n in names:
        data = (out / n).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_plot_run_missing_column_exit2(tmp_path: Path):
    trace = write_trace(tmp_path / "run.csv", COLUMNS.replace("brake_force_rear_N,", ""))
    out = tmp_path / "plots"
    res = run_tool(PLOT, str(trace), "--out", str(out))
    assert res.returncode == 2
    assert res.stderr.strip() == f"{trace}: column brake_force_rear_N: missing from the header"
    assert not out.exists()


def test_plot_run_bad_value_exit2_names_line(tmp_path: Path):
    trace = write_trace(tmp_path / "run.csv", bad_value=True)
    res = run_tool(PLOT, str(trace), "--out", str(tmp_path / "plots"))
    assert res.returncode == 2
    assert res.stderr.strip() == f"{trace}:9: column battery_energy_J: not a number ('abc')"
