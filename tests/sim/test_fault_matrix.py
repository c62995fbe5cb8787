# SPDX-License-Identifier: MIT
"""Fault matrix (tools/fault_matrix.py, also `make fault-matrix`):
every fault of the diagnostics table (firmware/diag.c) injected at z = 0.1,
z = 0.35 and during UDDS is reported, the applied braking is back within 5 %
of the demand within 100 ms of detection (beyond the no-fault run's own
tracking error), and the commanded distribution never goes above curve I.
The exceptions are listed below, each with its strict expected failure."""
import os

import pytest

from brakesim import fault_matrix

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")


@pytest.fixture(scope="module")
def matrix(tmp_path_factory):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    return fault_matrix, fault_matrix.matrix(SIL, tmp_path_factory.mktemp("fault_matrix"))


def test_fault_matrix_every_fault_injected_or_explained(matrix):
    fm, (table, results) = matrix
    names = {d["name"] for d in table}
    covered = {r["fault"] for r in results} | set(fm.NOT_INJECTABLE)
    assert names == covered
    assert len(results) == len(fm.INJECTIONS) * len(fm.SCENARIOS)


# Rows known to fail, each with its own strict expected-failure test below
# (tests/expected_skips.txt lists it): (scenario, label).
KNOWN_FAILING = {("UDDS", "rear motor delivers no torque")}
# Rows a scenario cannot show: in the UDDS braking phase the hydraulics build
# at most about 500 kPa, so a modulator at 50 % or 150 % is at most 250 kPa
# off, inside DIAG_ID_HYD_PRESSURE's band (300 kPa of sensor accuracy + 10 %,
# firmware/hyd_mon.h): not reported, by design. Each has its own strict
# expected-failure test below (tests/expected_skips.txt lists it).
BELOW_BAND = {("UDDS", "front circuit builds 50 % of its request"),
              ("UDDS", "rear circuit builds 150 % of its request")}


def test_fault_matrix_every_row_reported_recovered_no_curve_i_violation(matrix):
    _, (_, results) = matrix
    bad = [f"{r['scenario']} {r['label']}: reported {r['reported']}, excess {r['excess_pct']} %, "
           f"curve-I {r['curve_i_violation_s']} s" for r in results
           if not r["ok"] and (r["scenario"], r["label"]) not in KNOWN_FAILING | BELOW_BAND]
    assert not bad, "; ".join(bad)
    for r in results:
        if (r["scenario"], r["label"]) not in BELOW_BAND:
            assert r["judged_ticks"] > 0 and r["occurrences_seen"]


@pytest.mark.xfail(strict=True, reason="the front regen taking over the lost rear's share rises faster than the "
                   "released hydraulics fall (40 ms lag against the motor's 10 ms): 6.2 % over the demand beyond "
                   "the no-fault run's own onset overshoot; see docs/RESULTS.md")
def test_fault_matrix_udds_rear_motor_no_torque_within_5pct(matrix):
    _, (_, results) = matrix
    rows = [r for r in results if (r["scenario"], r["label"]) in KNOWN_FAILING]
    assert len(rows) == len(KNOWN_FAILING)
    assert all(r["ok"] for r in rows), [(r["label"], r["excess_pct"]) for r in rows]


@pytest.mark.xfail(strict=True, reason="the UDDS braking phase builds at most about 500 kPa: a modulator at 50 % or "
                   "150 % stays inside DIAG_ID_HYD_PRESSURE's 300 kPa + 10 % band (sensor accuracy), so it is not "
                   "reported; see docs/SAFETY.md")
def test_fault_matrix_udds_hyd_gain_reported(matrix):
    _, (_, results) = matrix
    rows = [r for r in results if (r["scenario"], r["label"]) in BELOW_BAND]
    assert len(rows) == len(BELOW_BAND)
    assert all(r["reported"] for r in rows), [(r["label"], r["reported"]) for r in rows]
