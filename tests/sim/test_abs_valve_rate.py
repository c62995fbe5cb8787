# SPDX-License-Identifier: MIT
"""The plant keeps its own hydraulic rules in ABS stops: no wheel's pressure
(trace columns wheel_pressure_*_kPa) changes faster than the ABS valves allow,
rising at most at hydraulic.abs_valve_apply_rate_kPa_per_s and falling at most
at hydraulic.abs_valve_release_rate_kPa_per_s of the vehicle's table, over every
traced tick: ABS apply, hold, release and exit alike (the exit once let a wheel
jump to its circuit pressure in one tick). The bound is the table's, not a
figure the SIL printed; the only slack is the trace's 0.01 kPa print rounding."""
import csv
import os
import subprocess
import tomllib

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
WHEELS = ("fl", "fr", "rl", "rr")
PRINT_KPA = 0.01  # two decimals in the trace, on both ends of a difference


def valve_rates(vehicle):
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        hyd = tomllib.load(f)["hydraulic"]
    return (hyd["abs_valve_apply_rate_kPa_per_s"]["value"], hyd["abs_valve_release_rate_kPa_per_s"]["value"])


def abs_stop_trace(tmp_path, vehicle, *mu_args):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    trace = tmp_path / "t.csv"
    r = subprocess.run([SIL, "--vehicle", vehicle, "--brake-z", "1.0", *mu_args, "--trace-csv", str(trace),
                        "--summary-json", str(tmp_path / "s.json")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    with open(trace, newline="") as f:
        return list(csv.DictReader(f))


def worst_steps(rows, apply_rate, release_rate):
    """Largest rise and fall of any wheel over one traced step, each over what the valves allow then."""
    worst_rise = worst_fall = float("-inf")
    for a, b in zip(rows, rows[1:]):
        dt = float(b["time_s"]) - float(a["time_s"])
        for w in WHEELS:
            d = float(b[f"wheel_pressure_{w}_kPa"]) - float(a[f"wheel_pressure_{w}_kPa"])
            worst_rise = max(worst_rise, d - apply_rate * dt)
            worst_fall = max(worst_fall, -d - release_rate * dt)
    return worst_rise, worst_fall


CASES = [("mu05", ["--mu", "0.5"]), ("mu03", ["--mu", "0.3"]), ("split", ["--mu-left", "0.8", "--mu-right", "0.2"])]


@pytest.mark.parametrize("vehicle", ["ma2020", "yang2020"])
@pytest.mark.parametrize("case,mu_args", CASES, ids=[c[0] for c in CASES])
def test_wheel_pressure_abs_stop_changes_within_valve_rates(tmp_path, vehicle, case, mu_args):
    rows = abs_stop_trace(tmp_path, vehicle, *mu_args)
    assert any(int(r["abs_active"]) != 0 for r in rows), "the ABS never acted: the case tests nothing"
    # The ABS must have both released and let go of a wheel, or the rates were not exercised.
    assert any(int(a["abs_active"]) != 0 and int(b["abs_active"]) != int(a["abs_active"])
               for a, b in zip(rows, rows[1:]))
    apply_rate, release_rate = valve_rates(vehicle)
    rise, fall = worst_steps(rows, apply_rate, release_rate)
    assert rise <= 2 * PRINT_KPA, f"a wheel rose {rise:.2f} kPa beyond the apply rate in one step"
    assert fall <= 2 * PRINT_KPA, f"a wheel fell {fall:.2f} kPa beyond the release rate in one step"


def test_wheel_pressure_no_abs_equals_circuit_pressure(tmp_path):
    """Outside ABS (a z 0.35 stop) every wheel is at its circuit pressure (the valves are faster than it)."""
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    trace = tmp_path / "c.csv"
    r = subprocess.run([SIL, "--brake-z", "0.35", "--v0-kmh", "80", "--trace-csv", str(trace)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    with open(trace, newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows and all(int(x["abs_active"]) == 0 for x in rows)
    for x in rows:
        for w, axle in zip(WHEELS, ("front", "front", "rear", "rear")):
            assert float(x[f"wheel_pressure_{w}_kPa"]) == float(x[f"hyd_pressure_{axle}_kPa"])
