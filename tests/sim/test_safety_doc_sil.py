# SPDX-License-Identifier: MIT
"""The times docs/SAFETY.md computes, against the closed loop: every
implemented failure mode with a SIL injection (`--fault` or `--link-fault`),
injected 1 s into a z 0.35 stop from 80 km/h (ma2020), is reported by the
diagnostic its row names, no later than the row's time to the safe state
less the tick the reaction needs to reach the actuators (the SIL reports
the tick the diagnostic became active); a row that changes the
deceleration keeps the stop within 5 % of the no-fault run (the issue's
bound for single-point faults). A row whose diagnostic pushes the
hydraulics through (the demand lost, after its hold; a modulator fault, at
once) brakes with the driver's
master-cylinder pressure times the calipers' gains, which for the same
pressure give more force than the demand map: its stop may not be longer
than the no-fault run's plus 5 % (no loss of braking) nor shorter than that
run's times the map-to-caliper force ratio, less 5 %. Planned rows are not run: their mechanism
does not exist yet."""
import csv
import json
import os
import subprocess
import tomllib

import pytest

from brakecheck import safety_doc
from brakesim import fault_matrix
from brakeutil import secoc_keys

import fault_effect

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
T_INJECT_S = 1.0
SCENARIO = ["--brake-z", "0.35", "--v0-kmh", "80"]

STOP_TOL_FRAC = 0.05

SOURCE = safety_doc.load_source(safety_doc.SOURCE)
FACTS = safety_doc.Facts()
ROWS = [m for m in SOURCE["mode"] if m["status"] == "implemented" and m.get("diag")
        and (m.get("fault") or m.get("link_fault"))]


def push_through_floor_frac(vehicle: str = "ma2020") -> float:
    """Demand-map force per kPa over the calipers' force per kPa: the shortest stop a
    push-through can give, as a fraction of the by-wire stop (distance ~ 1 / force)."""
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        src = tomllib.load(f)
    mass_kg = src["vehicle"]["mass_test_kg"]["value"]
    dem = src["driver"]
    map_N_per_kPa = mass_kg * 9.81 / (dem["mcp_full_kPa"]["value"] - dem["mcp_zero_kPa"]["value"])
    return map_N_per_kPa / fault_matrix.vehicle_params(vehicle)["gain_N_per_kPa"]


def _id(m):
    return f"{m.get('fault') or m.get('link_fault')}-{m['diag']}"


@pytest.fixture(scope="module")
def clean_stop_m(tmp_path_factory):
    """Stop distance of the no-fault run (the in-process link does not change it)."""
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    summary = tmp_path_factory.mktemp("clean") / "s.json"
    r = subprocess.run([SIL, *SCENARIO, "--summary-json", str(summary)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(summary.read_text())["stop_distance_m"]


@pytest.fixture(scope="module")
def key_file(tmp_path_factory):
    """A key file of the test's own (the attack rows need authentication on)."""
    path = tmp_path_factory.mktemp("keys") / "rows.keys.toml"
    secoc_keys.generate(path)
    return str(path)


ATTACKS = {"forge-nokey", "forge-wrongkey", "forge-unsecured", "replay"}   # host_sim/link.h: they need keys


@pytest.mark.parametrize("m", ROWS, ids=[_id(m) for m in ROWS])
def test_safety_doc_row_detected_by_its_diag_within_its_time(m, tmp_path, clean_stop_m, key_file):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    if m.get("fault"):
        inj = ["--fault", f"{m['fault']}@{T_INJECT_S:g}"]
    else:
        inj = ["--link", "inproc", "--link-fault", f"{m['link_fault']}@{T_INJECT_S:g}:100000"]
        if m["link_fault"] in ATTACKS:
            inj += ["--key-file", key_file]
    summary, trace, ctrl = tmp_path / "s.json", tmp_path / "t.csv", tmp_path / "c.csv"
    r = subprocess.run([SIL, *SCENARIO, *inj, "--summary-json", str(summary), "--trace-csv", str(trace),
                        "--ctrl-trace-csv", str(ctrl)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    bit = 1 << FACTS.diag[m["diag"]]["id"]
    with open(trace, encoding="utf-8") as f:
        # The trace's time_s is the end of the tick the row records (its first row is 0.005).
        t_det = next((float(row["time_s"]) for row in csv.DictReader(f)
                      if float(row["time_s"]) > T_INJECT_S and int(row["diag_active"]) & bit), None)
    assert t_det is not None, f"{m['diag']} never active"
    if m.get("fault"):
        f0 = json.loads(summary.read_text())["faults"][0]
        assert f0["detected"] == m["diag"], f0
    total_ms, how = safety_doc.timing(m, FACTS)
    t0 = fault_effect.first_shown_s(trace, ctrl, m["shows_in"], T_INJECT_S) if m.get("shows_in") else T_INJECT_S
    assert t0 is not None and t0 <= t_det, f"the fault never shows in {m.get('shows_in')} before detection"
    detect_ms = (t_det - t0) * 1000.0
    assert detect_ms <= total_ms - FACTS.tick_ms + 1e-6, f"detected after {detect_ms:.1f} ms; SAFETY.md: {how}"
    if m["decel"]:
        stop_m = json.loads(summary.read_text())["stop_distance_m"]
        if {"push_through", "push_through_now"} & set(FACTS.diag[m["diag"]]["reaction"].split(" + ")):
            floor = push_through_floor_frac() * (1.0 - STOP_TOL_FRAC) * clean_stop_m
            assert floor <= stop_m <= (1.0 + STOP_TOL_FRAC) * clean_stop_m, (stop_m, floor, clean_stop_m)
        else:
            assert abs(stop_m - clean_stop_m) <= STOP_TOL_FRAC * clean_stop_m, (stop_m, clean_stop_m)
