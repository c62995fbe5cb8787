"""build/host/libbrakesim.so through brakesim.run (tools/brakesim/sim.py) against
build/host/sil: the summary bytes, the trace, the error lines, and no state
carried from one run to the next in one process (the sweeps' workers run
thousands of cases in one process)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

import brakesim
from brakesim import sim
from brakeutil import paths

ROOT = paths.ROOT
SIL = paths.SIL
UDDS = str(ROOT / "tables/cycles/udds.csv")

CASES = {
    "z35_launch": dict(brake_z=0.35, v0_kmh=80, launch=True, ramp_s=0),
    "z10": dict(brake_z=0.10, v0_kmh=80),
    "abs_low_mu": dict(brake_z=1.0, mu=0.3),
    "yang_grade_soc": dict(vehicle="yang2020", brake_z=0.5, grade_pct=5.0, soc0=0.9),
    "split_mu": dict(brake_z=0.8, mu_left=0.8, mu_right=0.2, v0_kmh=100),
    "fault": dict(brake_z=0.4, fault=["mcp-gain=1.3@0.5", "wheel-fl-zero@1.0:0.5"]),
    "mass_heavy_cold": dict(brake_z=0.3, mass_scale=1.15, battery_temp_c=-10.0, strategy="curve_i"),
    "udds": dict(cycle=UDDS, max_time=200.0),
}


def cli(args: list[str], tmp: Path, trace: bool = False) -> tuple[int, str, str, str]:
    """(status, stderr, summary text, trace text) of build/host/sil."""
    js, csv = tmp / "s.json", tmp / "t.csv"
    extra = ["--summary-json", str(js)] + (["--trace-csv", str(csv)] if trace else [])
    r = subprocess.run([str(SIL), *args, *extra], capture_output=True, text=True, timeout=120)
    return (r.returncode, r.stderr, js.read_text() if js.exists() else "",
            csv.read_text() if trace and csv.exists() else "")


@pytest.fixture(scope="module", autouse=True)
def built():
    if not sim.library_path().is_file() or not SIL.is_file():
        pytest.fail(f"{sim.library_path()} or {SIL} missing: make lib build/host/sil")


@pytest.mark.parametrize("name", sorted(CASES))
def test_run_full_any_case_summary_bytes_equal_cli(name, tmp_path):
    opts = CASES[name]
    status, err, text, _ = cli(sim.cli_args(opts), tmp_path)
    assert status == 0, err
    res = brakesim.run_full(**opts)
    assert res.summary_text == text
    assert brakesim.run(**opts) == res.summary


def test_run_trace_true_equals_cli_csv(tmp_path):
    opts = dict(brake_z=0.6, v0_kmh=60, trace_every=3)
    status, err, text, csv = cli(sim.cli_args(opts), tmp_path, trace=True)
    assert status == 0, err
    res = brakesim.run_full(trace=True, **opts)
    assert res.summary_text == text and res.trace_text == csv
    header = csv.splitlines()[0].split(",")
    assert list(res.trace) == header
    rows = np.loadtxt(tmp_path / "t.csv", delimiter=",", skiprows=1)
    for i, name in enumerate(header):
        np.testing.assert_array_equal(res.trace[name], rows[:, i])
    summary, trace = brakesim.run(trace=True, **opts)
    assert summary == res.summary and trace["speed_mps"][0] > 16.0


def test_run_many_cases_in_one_process_no_state_carried(tmp_path):
    """Each case after every other kind of case (faults, a trace, a cycle, an error, another
    vehicle, a heavier plant) gives the bytes of a fresh process."""
    fresh = {}
    for name, opts in CASES.items():
        fresh[name] = cli(sim.cli_args(opts), tmp_path)[2]
    order = list(CASES) + list(reversed(CASES)) + ["fault", "z10", "udds", "z10", "mass_heavy_cold", "z35_launch"]
    for i, name in enumerate(order):
        if i % 4 == 1:
            with pytest.raises(brakesim.SimError):
                brakesim.run(brake_z=0.3, mu=-1.0)
        res = brakesim.run_full(trace=(i % 3 == 0), **CASES[name])
        assert res.summary_text == fresh[name], f"{name} at position {i}"


@pytest.mark.parametrize("opts", [
    dict(brake_z=3.0),
    dict(brake_z=0.3, cycle=UDDS),
    dict(brake_z=0.3, mass_scale=2.5),
    dict(brake_z=0.3, strategy="fastest"),
    dict(brake_z=0.3, vehicle="no_such_car"),
    dict(brake_z=0.3, no_such_option=1.0),
    dict(brake_z=0.3, fault=["mcp-zero@1"] * 9),
])
def test_run_bad_option_raises_cli_error_line(opts, tmp_path):
    status, err, _, _ = cli(sim.cli_args(opts), tmp_path)
    assert status == 2 and err.count("\n") == 1
    with pytest.raises(brakesim.SimError) as e:
        brakesim.run(**opts)
    assert str(e.value) == err.strip() and e.value.status == 2


def test_cli_args_set_mapping_repeated_set_options():
    args = sim.cli_args(dict(brake_z=0.25, launch=True, no_road_load=False, v0_kmh=None,
                             set={"regen.max_torque_front_Nm": 150, "abs.slip_target": 0.1}))
    assert args == ["--brake-z", "0.25", "--launch", "--set", "regen.max_torque_front_Nm=150",
                    "--set", "abs.slip_target=0.1"]


def test_run_set_key_cli_same_outcome(tmp_path):
    """--set is the CLI's option: the library gives what the CLI gives, a run or the same error line."""
    opts = dict(brake_z=0.3, set={"no_such.key": 1})
    status, err, text, _ = cli(sim.cli_args(opts), tmp_path)
    assert status == 2, "an unknown calibration key must be refused"
    with pytest.raises(brakesim.SimError) as e:
        brakesim.run(**opts)
    assert str(e.value) == err.strip()


def test_run_mass_scale_changes_plant_only():
    base = brakesim.run(brake_z=0.3, v0_kmh=100)
    heavy = brakesim.run(brake_z=0.3, v0_kmh=100, mass_scale=1.15)
    # The kinetic energy at brake start scales with the plant's mass (same speed).
    assert heavy["kinetic_energy_J"] == pytest.approx(1.15 * base["kinetic_energy_J"], rel=1e-3)
    assert heavy["vehicle"] == base["vehicle"]


def test_version_reported():
    assert brakesim.sim.version() not in ("", "unknown")
