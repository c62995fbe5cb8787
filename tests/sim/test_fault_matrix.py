# SPDX-License-Identifier: MIT
"""Fault matrix (tools/fault_matrix.py, also `make fault-matrix`): every
failure mode of the safety concept (docs/safety/failure_modes.toml) the SIL
can inject is a row, on z = 0.1, z = 0.35, UDDS and an ABS stop on mu 0.3;
each row is reported within the mode's fault-tolerant time interval, keeps
the diagnostics table's reaction, brakes within 5 % of the driver's own
demand (beyond the hydraulics' lag) from 100 ms after detection, stops within
the no-fault stop + v_f t_r, and in the ABS stop keeps the ABS's promises
(tools/brakesim/fault_matrix.py derives each bound)."""
import json
import os
import subprocess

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
    covered = {r["fault"] for r in results} | set(fm.NOT_INJECTABLE_DIAG)
    assert names <= covered
    # One row per injection and scenario it runs on, and each braking scenario's clean run as a row.
    assert len(results) == sum(len(fm.row_scenarios(inj)) for inj in fm.INJECTIONS) + len(fm.BRAKING)
    assert {r["scenario"] for r in results} == set(fm.SCENARIOS)


def test_coverage_every_failure_mode_row_or_explained_none_missing(matrix):
    fm, _ = matrix
    _, modes = fm.safety_concept()
    covered, planned, problems = fm.coverage(modes)
    assert not problems
    # Only a mode whose mechanism is still planned may wait for its row, and only with a SIL fault kind.
    assert all(m["status"] == "planned" and fm.mode_kind(m) for m in planned)
    # Every mode with a SIL fault kind that is not planned is a row.
    for m in modes:
        if fm.mode_kind(m) and m["status"] != "planned":
            assert (m["item"], m["what"]) in covered, m["what"]


def test_distance_bound_full_hole_equals_v_times_reaction_time():
    # A 100 ms FTTI at z 0.35 (4772 N, 2.74 MPa at 40 MPa/s: 69 ms), the 40 ms and 10 ms lags: t_r = 0.219 s.
    pt = fault_matrix.vehicle_params()
    rows = [{"time_s": "3.0", "speed_mps": "10.0"}]
    v_f, allowed = fault_matrix.distance_bound(3.0, rows, 100, 0.35, pt)
    force = 0.35 * pt["mass_kg"] * pt["g_mps2"]
    t_r = 0.100 + pt["tau_s"] + pt["valve_tau_s"] + force / pt["gain_N_per_kPa"] / pt["rate_kPa_per_s"]
    assert v_f == 10.0 and allowed == pytest.approx(10.0 * t_r)
    assert 0.21 < t_r < 0.23


def test_lagged_step_response_slower_than_circuit_alone():
    pt = fault_matrix.vehicle_params()
    y = fault_matrix.lagged([1000.0] * 40, 0.0, pt)
    # One tick of the 40 ms lag alone would give 1 - exp(-5/40) = 11.75 %; the valves in series less.
    assert 0.0 < y[0] < 1000.0 * (1.0 - 2.718281828 ** (-0.125))
    assert all(b >= a for a, b in zip(y, y[1:])) and y[-1] < 1000.0


# Rows known to fail, each group with its own strict expected-failure test below
# (tests/expected_skips.txt lists them): (scenario, label).
MCP_GAIN_UNDETECTED = {("z=0.10", "master-cylinder pressure reads 25 % high"),
                       ("UDDS", "master-cylinder pressure reads 25 % high")}
BOTH_PEDALS = {(sc, "both pedal-travel sensors stuck at full travel") for sc in ("z=0.10", "z=0.35", "UDDS")}
TORQUE_REAR_LATE = {("z=0.35", "rear motor delivers 150 % of its request"),
                    ("UDDS", "rear motor delivers 150 % of its request")}
WHEEL_STUCK_LATE = {(sc, lb) for sc in ("z=0.10", "UDDS") for lb in ("FL wheel speed sensor freezes",
                                                                   "RR wheel speed sensor freezes")}
UDDS_ONSET = {("UDDS", fault_matrix.NO_FAULT)}
HYD_GAIN_LATE = {(sc, f"{c} circuit builds {g} % of its request") for sc in ("z=0.10", "z=0.35", "UDDS")
                 for c in ("front", "rear") for g in (50, 150)}
DECEL_SUPERSEDED = {(sc, "rear motor gives nothing, both hydraulic circuits no pressure (nothing makes up)")
                    for sc in ("z=0.10", "z=0.35", "UDDS", "ABS mu=0.3")}
KNOWN_FAILING = (UDDS_ONSET | HYD_GAIN_LATE | DECEL_SUPERSEDED | MCP_GAIN_UNDETECTED | BOTH_PEDALS | TORQUE_REAR_LATE | WHEEL_STUCK_LATE)


def test_fault_matrix_rows_left_out_of_abs_stop_change_nothing_there(tmp_path):
    # The rows that do not run on the ABS stop (NOT_ON) injected there all the same: no diagnostic, and
    # the stop to the millimetre of the run without them, which is why they are left out.
    sc_args = fault_matrix.SCENARIOS["ABS mu=0.3"][0]
    left_out = [inj for inj in fault_matrix.INJECTIONS if "ABS mu=0.3" not in fault_matrix.row_scenarios(inj)
                and fault_matrix.NOT_ON[inj[1]] in (fault_matrix.SAME_AT_FULL_PEDAL, fault_matrix.DORMANT)]
    assert len(left_out) >= 8

    def stop(tag, extra):
        out = tmp_path / f"{tag}.json"
        r = subprocess.run([SIL, "--vehicle", fault_matrix.VEHICLE, *sc_args, *extra, "--summary-json", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        return json.loads(out.read_text())

    base = stop("base", [])
    for i, inj in enumerate(left_out):
        s = stop(f"f{i}", [a.replace("{t}", f"{fault_matrix.Z_INJECT_S:g}") for a in inj[2]])
        assert s["diag_faults_seen"] == 0, inj[1]
        assert abs(s["stop_distance_m"] - base["stop_distance_m"]) < 1e-3, inj[1]


def test_fault_matrix_demand_lost_while_accelerating_row_judged_traction_off(matrix):
    fm, (table, results) = matrix
    rows = [r for r in results if r["scenario"] == "UDDS accelerating"]
    assert [r["fault"] for r in rows] == ["DIAG_ID_DEMAND_LOST"]
    react = {d["name"]: d["reaction"] for d in table}["DIAG_ID_DEMAND_LOST"]
    assert "traction_off" in react and rows[0]["checks"]["reaction"] and rows[0]["ok"]


def test_fault_matrix_every_row_reported_reacts_brakes_stops_within_bounds(matrix):
    _, (_, results) = matrix
    bad = [f"{r['scenario']} {r['label']}: {[k for k, v in r['checks'].items() if not v]}" for r in results
           if not r["ok"] and (r["scenario"], r["label"]) not in KNOWN_FAILING]
    assert not bad, "; ".join(bad)
    labels = {(r["scenario"], r["label"]) for r in results}
    assert KNOWN_FAILING <= labels
    for r in results:
        if r["scenario"] in ("z=0.10", "z=0.35", "UDDS") and r["fault"] != "-":
            assert r["judged_ticks"] > 0 or not r["checks"].get("reported", True)


def rows_of(results, keys):
    rows = [r for r in results if (r["scenario"], r["label"]) in keys]
    assert len(rows) == len(keys)
    return rows


def test_fault_matrix_udds_no_fault_onset_within_5pct_of_driver(matrix):
    _, (_, results) = matrix
    assert all(r["ok"] for r in rows_of(results, UDDS_ONSET))


@pytest.mark.xfail(strict=True, reason="a modulator at 50 % or 150 % of its request leaves the circuit-pressure band "
                   "(300 kPa of sensor accuracy + 10 %, firmware/hyd_mon.h) only at high pressures: at the matrix's "
                   "injection points (about 870 kPa at z 0.35, less at z 0.10 and in UDDS) it is found after "
                   "135-140 ms, near the end of the stop or not at all (FTTI 100 ms)")
def test_fault_matrix_hyd_gain_within_ftti(matrix):
    _, (_, results) = matrix
    assert all(r["ok"] for r in rows_of(results, HYD_GAIN_LATE))


@pytest.mark.xfail(strict=True, reason="with the ESC's circuit pressures (both shipped vehicles) lost hydraulics are "
                   "found first by DIAG_ID_HYD_PRESSURE (late at the low pressures of z 0.10 and UDDS), which pushes "
                   "through at once, so the deceleration monitor's own hold is not what happens; under ABS nothing "
                   "is judged. tests/sim/test_decel_monitor.py checks DIAG_ID_DECEL on a vehicle without the "
                   "pressures")
def test_fault_matrix_applied_force_row_by_decel(matrix):
    _, (_, results) = matrix
    assert all(r["ok"] for r in rows_of(results, DECEL_SUPERSEDED))


@pytest.mark.xfail(strict=True, reason="below z 0.2 a 25 % gain stays inside the vote's 0.05 agreement band: "
                   "not detected, and the pressure, the demand source, brakes 28 % over the driver's demand")
def test_fault_matrix_mcp_gain_low_z_detected(matrix):
    _, (_, results) = matrix
    assert all(r["ok"] for r in rows_of(results, MCP_GAIN_UNDETECTED))


@pytest.mark.xfail(strict=True, reason="gap of the safety concept: two pedal sensors wrong the same way outvote "
                   "the correct pressure (no mechanism)")
def test_fault_matrix_both_pedal_sensors_high_brakes_as_driver(matrix):
    _, (_, results) = matrix
    assert all(r["ok"] for r in rows_of(results, BOTH_PEDALS))


@pytest.mark.xfail(strict=True, reason="gap: a rear motor giving 150 % stays inside the torque monitor's band "
                   "until the request falls inside its envelope (205 ms at z 0.35, FTTI 100 ms); in UDDS the "
                   "observer's cut of the rear request it does not follow delays the monitor to 90 ms, and 100 ms "
                   "later the hydraulics still lack 5.6 % of the demand (limit 5 %)")
def test_fault_matrix_rear_motor_150pct_within_ftti(matrix):
    _, (_, results) = matrix
    assert all(r["ok"] for r in rows_of(results, TORQUE_REAR_LATE))


@pytest.mark.xfail(strict=True, reason="a frozen wheel speed departs from its axle's motor speed slowly at a "
                   "low deceleration: FL and RR detected after 155-160 ms at z 0.10 and 125-130 ms in UDDS (FTTI 100 ms)")
def test_fault_matrix_wheel_stuck_udds_within_ftti(matrix):
    _, (_, results) = matrix
    assert all(r["ok"] for r in rows_of(results, WHEEL_STUCK_LATE))
