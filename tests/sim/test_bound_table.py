# SPDX-License-Identifier: MIT
"""The SIL's tabulated recovery bound (host_sim/bound.h, bound_table_power_W) against the exact
per-tick optimisation it replaces (bound_power_W, selected with SIL_BOUND=exact): every shipped
drive cycle on both vehicles, each run twice, the tabulated and the exact run side by side.

The tolerance is the SIL's numerical resolution: an eightfold finer plant substep moves the
energies by under 0.1 % (tests/sim/test_plant_convergence.py, the plant's convergence check), so a
tabulation within 0.1 % of the exact bound is as good a reference as the plant itself.
Everything else in the summary must be the same bit for bit: the table only computes the bound."""
import json
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
CYCLES = os.path.join(ROOT, "tables", "cycles")
VEHICLES = ("ma2020", "yang2020")
CYCLE_NAMES = sorted(f[:-4] for f in os.listdir(CYCLES) if f.endswith(".csv"))
BOUND_FIELDS = ("bound_energy_J", "recovery_vs_bound_pct")
TOL_REL = 1e-3  # 0.1 %: the plant's own convergence (see the module docstring)


def run_pair(tmp_path, args):
    """The same run with the tabulated and with the exact bound, both processes at once."""
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    procs = {}
    for mode in ("table", "exact"):
        env = dict(os.environ)
        env.pop("SIL_BOUND", None)
        if mode == "exact":
            env["SIL_BOUND"] = "exact"
        out = tmp_path / f"{mode}.json"
        procs[mode] = (out, subprocess.Popen([SIL, *args, "--summary-json", str(out)], env=env,
                                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
    res = {}
    for mode, (out, proc) in procs.items():
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"{mode}: {err}"
        res[mode] = (out.read_text(), json.loads(out.read_text()))
    return res["table"], res["exact"]


def other_lines(text):
    return [ln for ln in text.splitlines() if ln.strip().split(":")[0].strip('"') not in BOUND_FIELDS]


def check_pair(table, exact):
    (t_text, t), (e_text, e) = table, exact
    assert e["bound_energy_J"] > 0.0
    assert t["bound_energy_J"] == pytest.approx(e["bound_energy_J"], rel=TOL_REL)
    # Not the same number: the exact run really took the other path (SIL_BOUND=exact was read).
    assert t["bound_energy_J"] != e["bound_energy_J"]
    assert other_lines(t_text) == other_lines(e_text)


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("cycle", CYCLE_NAMES)
def test_bound_table_cycle_within_0p1pct_of_exact(tmp_path, vehicle, cycle):
    check_pair(*run_pair(tmp_path, ["--vehicle", vehicle, "--cycle", os.path.join(CYCLES, f"{cycle}.csv")]))


def test_bound_table_cycles_all_eight_present():
    assert len(CYCLE_NAMES) == 8, CYCLE_NAMES


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("args", [
    ["--brake-z", "0.35", "--v0-kmh", "80", "--launch", "--ramp-s", "0"],
    ["--brake-z", "1.0", "--mu", "0.3"],
    # The R13-H allowance's step at z = 0.15 inside the stop (the efficiency strategy uses it).
    ["--brake-z", "0.14", "--v0-kmh", "100", "--strategy", "efficiency"],
    ["--brake-z", "0.16", "--v0-kmh", "100", "--strategy", "efficiency", "--rear-limit", "curve-i"],
], ids=["z035", "abs_mu03", "z014_r13h", "z016_curve_i"])
def test_bound_table_stop_within_0p1pct_of_exact(tmp_path, vehicle, args):
    check_pair(*run_pair(tmp_path, ["--vehicle", vehicle, *args]))
