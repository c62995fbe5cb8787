"""brakesim.sweep_report: the invariants of every row hold on real runs and fail on rows that
break them (curve I, energy balance, the adhesion bound of the stop distance)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

import brakesim
from brakesim import sweep, sweep_report

G = 9.8


def rows(*cases: dict) -> pd.DataFrame:
    out = []
    for i, opts in enumerate(cases):
        r = {"scenario_id": i, "in.mass_scale": opts.get("mass_scale", 1.0), "error": None}
        r.update(sweep.flatten_summary(brakesim.run(**opts)))
        out.append(r)
    return pd.DataFrame(out)


@pytest.fixture(scope="module")
def clean() -> pd.DataFrame:
    return rows(dict(brake_z=0.3, v0_kmh=80), dict(brake_z=1.0, mu=0.3, v0_kmh=100),
                dict(brake_z=0.6, v0_kmh=60, grade_pct=6.0, mass_scale=1.1))


def test_check_rows_clean_runs_every_invariant_holds(clean):
    df = sweep_report.check_rows(clean)
    assert df["inv_distribution"].tolist() == [True] * 3
    assert df["inv_energy"].tolist() == [True] * 3
    assert df["inv_stop"].tolist() == [1.0] * 3


def test_check_rows_full_pedal_stop_near_adhesion_bound(clean):
    df = sweep_report.check_rows(clean)
    r = df.iloc[1]
    # The ABS stop on mu 0.3 comes within 20 % of v^2 / (2 mu g) and above the bound with road load.
    assert r["stop_bound_m"] < r["stop_distance_m"] < 1.2 * r["v_brake_start_mps"] ** 2 / (2 * 0.3 * G)


def test_check_rows_broken_rows_each_invariant_fails(clean):
    bad = pd.concat([clean.iloc[[0]]] * 3, ignore_index=True)
    bad.loc[0, "curve_i_violation_actual_s"] = 0.005          # one tick above curve I
    bad.loc[1, "energy_balance_error_pct"] = 0.02
    bound = sweep_report.check_rows(bad).loc[2, "stop_bound_m"]
    tick = 0.005 * bad.loc[2, "v_brake_start_mps"]
    bad.loc[2, "stop_distance_m"] = bound - 1.01 * tick
    df = sweep_report.check_rows(bad)
    assert df["inv_distribution"].tolist() == [False, True, True]
    assert df["inv_energy"].tolist() == [True, False, True]
    assert df["inv_stop"].tolist() == [1.0, 1.0, 0.0]


def test_check_rows_error_row_not_judged(clean):
    bad = clean.copy()
    bad.loc[0, "error"] = "sil: --brake-z: must be in (0, 1] (got 3)"
    df = sweep_report.check_rows(bad)
    assert math.isnan(df.loc[0, "inv_energy"]) and math.isnan(df.loc[0, "inv_stop"])


def test_write_report_failing_row_reported_and_false(clean, tmp_path):
    bad = clean.copy()
    bad.loc[2, "r13h_violation_actual_s"] = 0.01
    bad.to_parquet(tmp_path / "r.parquet")
    doc = tmp_path / "R.md"
    assert sweep_report.write_report(tmp_path / "r.parquet", doc, tmp_path / "f") is False
    text = doc.read_text()
    assert "distribution fails at scenario_id 2" in text
    assert (tmp_path / "f" / "r_recovery.png").is_file() and (tmp_path / "f" / "r_stop_distance.png").is_file()
    clean.to_parquet(tmp_path / "c.parquet")
    assert sweep_report.write_report(tmp_path / "c.parquet", tmp_path / "C.md", tmp_path / "f") is True
