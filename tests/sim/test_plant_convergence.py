# SPDX-License-Identifier: MIT
"""The plant's numerical convergence on drive cycles: the default integration (1 ms substeps, and
one 5 ms substep on a calm tick: no ABS, every wheel's slip under 0.05, no motor near its
envelope's cut-off; host_sim/plant.h) against a uniform 0.125 ms substep (`sil --substep-s`),
eight times finer than the default's finest.

The tolerances are the SIL's stated resolution, the same the single-stop check holds
(tests/sim/test_sil_table4.c): 0.1 pp of every recovery figure and 0.2 % of distance and of the
braking energy at the wheels, far below every physical effect the tests judge (the paper
comparisons are +-3 pp). UDDS and NYCC are the stop-and-go cycles, where the most braking
transients fall; both vehicles, the product's two calibrations."""
import json
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
CYCLES = os.path.join(ROOT, "tables", "cycles")
FINE_SUBSTEP_S = 0.000125
RESOLUTION_PP = 0.1
RESOLUTION_REL = 0.002
PCT_FIELDS = ("recovery_pct", "recovery_of_wheel_braking_pct", "recovery_vs_bound_pct")
REL_FIELDS = ("wheel_braking_energy_J", "stop_distance_m", "recovered_energy_J")


def run_both(tmp_path, args):
    """The run with the default integration and with the uniform fine substep, both at once."""
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    procs = {}
    for name, extra in (("default", []), ("fine", ["--substep-s", str(FINE_SUBSTEP_S)])):
        out = tmp_path / f"{name}.json"
        procs[name] = (out, subprocess.Popen([SIL, *args, *extra, "--summary-json", str(out)],
                                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
    res = {}
    for name, (out, proc) in procs.items():
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
        res[name] = json.loads(out.read_text())
    return res["default"], res["fine"]


@pytest.mark.parametrize("vehicle", ["ma2020", "yang2020"])
@pytest.mark.parametrize("cycle", ["udds", "nycc"])
def test_sil_default_substeps_cycle_within_resolution_of_eighth_ms(tmp_path, vehicle, cycle):
    d, f = run_both(tmp_path, ["--vehicle", vehicle, "--cycle", os.path.join(CYCLES, f"{cycle}.csv")])
    for k in PCT_FIELDS:
        assert abs(d[k] - f[k]) <= RESOLUTION_PP, f"{k}: {d[k]} (default) against {f[k]} (0.125 ms)"
    for k in REL_FIELDS:
        assert abs(d[k] - f[k]) <= RESOLUTION_REL * abs(f[k]), f"{k}: {d[k]} (default) against {f[k]} (0.125 ms)"
    assert d["energy_balance_error_pct"] < 1e-6 and f["energy_balance_error_pct"] < 1e-6


def test_sil_substep_out_of_range_exit2_names_option(tmp_path):
    for bad in ("0", "-0.001", "0.0051", "nan"):
        r = subprocess.run([SIL, "--brake-z", "0.3", "--substep-s", bad, "--summary-json", str(tmp_path / "x.json")],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, bad
        assert r.stderr.count("\n") == 1 and "--substep-s" in r.stderr, r.stderr
        assert not (tmp_path / "x.json").exists()
