# SPDX-License-Identifier: MIT
"""Table 4 of Ma & Sun (2020) on the closed loop, judged two ways.

1. Against the paper, where the published parameters can get there: E_k
   within 1 % of 343.49 kJ for every case, recovery within +-3 pp of 78.55 %
   at z = 0.10 and of 0 % at z = 0.75 (the required tolerance).
2. Against tools/quasi_static.py, an energy integration written apart from
   the C code that evaluates the same eqs. 7-20 with the same parameters but
   no tyre slip, no actuator lag and no slew. At z = 0.35 this is the only
   honest yardstick: with the published motor ratings both the SIL and the
   reference recover ~44 %, not the paper's 28.80 % (see docs/RESULTS.md).
   The tolerance is what the dynamics the reference leaves out can cost:
   the regen torque slews in at 300 Nm/s while hydraulics cover, so at most
   ~0.3 s of up to 2 x 20 kW goes to friction (~12 kJ, 3.5 % of E_k) at
   brake start, plus slip losses below 0.1 %; 4 pp bounds it.
"""
import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
QS = os.path.join(ROOT, "tools", "quasi_static.py")
SOURCE = os.path.join(ROOT, "tables", "ma2020.toml")

PAPER_EK_J = 343490.0
PAPER = {0.10: 78.55, 0.35: 28.80, 0.75: 0.0}
PAPER_TOL_PP = 3.0
REFERENCE_TOL_PP = 4.0


def sil_summary(z, tmp_path):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    out = tmp_path / f"z{z}.json"
    r = subprocess.run([SIL, "--brake-z", f"{z}", "--v0-kmh", "80", "--launch", "--ramp-s", "0",
                        "--mu", "0.85", "--soc0", "0.40", "--summary-json", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    with open(out, encoding="utf-8") as f:
        return json.load(f)


def reference(z):
    r = subprocess.run([sys.executable, QS, "--vehicle", SOURCE, "--brake-z", f"{z}",
                        "--v0-kmh", "80", "--soc0", "0.40", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.mark.parametrize("z", sorted(PAPER))
def test_sil_table4_kinetic_energy_within_1pct_of_paper(z, tmp_path):
    s = sil_summary(z, tmp_path)
    assert abs(s["kinetic_energy_J"] - PAPER_EK_J) <= 0.01 * PAPER_EK_J


@pytest.mark.parametrize("z", [0.10, 0.75])
def test_sil_table4_recovery_within_3pp_of_paper(z, tmp_path):
    s = sil_summary(z, tmp_path)
    assert abs(s["recovery_pct"] - PAPER[z]) <= PAPER_TOL_PP, s["recovery_pct"]


@pytest.mark.parametrize("z", [0.10, 0.35, 0.75])
def test_sil_table4_recovery_matches_quasi_static_reference(z, tmp_path):
    s = sil_summary(z, tmp_path)
    ref = reference(z)
    assert abs(s["recovery_pct"] - ref["recovery_pct"]) <= REFERENCE_TOL_PP, (s["recovery_pct"], ref["recovery_pct"])
    assert s["curve_i_violation_s"] == 0.0
    assert s["energy_balance_error_pct"] < 0.5
