# SPDX-License-Identifier: MIT
"""Required cases of the efficiency strategy on the SIL (build/host/sil): the second paper's
braking cases (Yang et al. 2020 section 5.1), NYCC efficiency against
ideal_motor_first, independent against fixed hydraulics at z = 0.35, the
recovery bound, and the new options' CLI contract."""
import json
import os
import subprocess
import tomllib

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
CYCLES = os.path.join(ROOT, "tables", "cycles")

# The SIL's numerical resolution: an eightfold finer plant substep moves
# recovery by < 0.1 pp (tests/sim/test_plant_convergence.py); differences below it are noise.
RESOLUTION_PP = 0.1


def sil(tmp_path, *args):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    out = tmp_path / "s.json"
    res = subprocess.run([SIL, *args, "--summary-json", str(out)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return json.loads(out.read_text())


def paper_case(tmp_path, z, strategy="efficiency", hydraulic="fixed"):
    return sil(tmp_path, "--vehicle", "yang2020", "--strategy", strategy, "--hydraulic", hydraulic,
               "--brake-z", str(z), "--v0-kmh", "100", "--soc0", "0.7", "--ramp-s", "0", "--no-road-load")


@pytest.mark.parametrize("z", [0.2, 0.4, 0.6])
def test_yang2020_paper_case_physics_holds(tmp_path, z):
    s = paper_case(tmp_path, z)
    # E_k = 0.5 x 1800 x (100 / 3.6)^2 = 694.44 kJ; the paper prints 694.45 (rounded).
    assert s["kinetic_energy_J"] == pytest.approx(694450.0, abs=10.0)
    assert s["road_load"] is False and s["strategy"] == "efficiency"
    assert s["curve_i_violation_s"] == 0
    assert s["energy_balance_error_pct"] < 1e-6
    # The bound is the best any allocation could do on the same braking.
    assert s["recovered_energy_J"] <= s["bound_energy_J"]
    assert s["stopped"] is True


# yang2020 with the motors' rated power as their envelope (not a product
# calibration; its header says why it exists).
RATED_VARIANT = os.path.join(ROOT, "tables", "variants", "yang2020_rated.toml")
PAPER_Z020_PCT = 43.02   # Yang et al. 2020, recovery at z = 0.2 in the table of recovery by strategy
PAPER_TOL_PP = 3.0       # the project's tolerance for reproducing the paper's figures


# What the SIL counts as lost on a stop: every sink of the energy balance but the battery's store.
LOSS_KEYS = ("battery_loss_J", "inverter_loss_J", "motor_loss_J", "gear_loss_J", "friction_brake_J",
             "tyre_slip_J", "aero_J", "rolling_J", "grade_J")


def stored_J(s):
    """What the paper counts as recovered: the chemical energy stored (OCV x I), the battery's
    terminal energy less its I^2 R. Its loss accounting counts the battery's own loss (section 4:
    the energy loss rates of the motor, the CVT and the battery)."""
    e = s["energy"]
    return e["chem_in_J"] - e["chem_out_J"]


def paper_recovery_rate_pct(s):
    """The paper's recovery rate: recovered over recovered plus lost (section 5.1.1, z = 0.2:
    298.745 kJ recovered, 395.71 kJ lost, 43.02 %). The paper's car has no rotating kinetic
    energy (its balance closes on E_k = 1/2 m v^2 = 694.45 kJ); the SIL's has the wheels' and
    rotors' too, which the battery also recovers, so the same ratio divides by all the energy the
    stop took, not by 1/2 m v^2 alone."""
    e = s["energy"]
    lost = sum(e[k] for k in LOSS_KEYS)
    return 100.0 * stored_J(s) / (stored_J(s) + lost)


def test_paper_case_rated_power_variant_z020_within_3pp_of_paper(tmp_path):
    """The paper's z = 0.2 stop under the assumption its figure fits: the motors limited to their
    rated power, and recovery as the paper counts it (paper_recovery_rate_pct). The product's peak
    envelope recovers more (docs/RESULTS.md); so does this variant with the rated torque derived
    from rated power too, less."""
    s = sil(tmp_path, "--vehicle", RATED_VARIANT, "--strategy", "efficiency", "--hydraulic", "fixed",
            "--brake-z", "0.2", "--v0-kmh", "100", "--soc0", "0.7", "--ramp-s", "0", "--no-road-load")
    assert s["vehicle"] == "yang2020_rated"
    assert s["stopped"] is True and s["curve_i_violation_s"] == 0
    assert s["energy_balance_error_pct"] < 1e-6
    e = s["energy"]
    # the stored energy is the terminal energy less the battery's I^2 R, never more
    assert stored_J(s) < e["battery_terminal_in_J"]
    assert abs(e["battery_terminal_in_J"] - e["battery_loss_J"] - stored_J(s)) < 1e-6 * s["kinetic_energy_J"]
    # recovered + lost is all the kinetic energy the stop took: translational and rotating, from
    # the start to standstill (the balance closes, so no sink is left out of LOSS_KEYS)
    took = e["ke_trans_init_J"] + e["ke_rot_init_J"] - e["ke_trans_end_J"] - e["ke_rot_end_J"]
    assert stored_J(s) + sum(e[k] for k in LOSS_KEYS) == pytest.approx(took, rel=1e-6)
    rate = paper_recovery_rate_pct(s)
    assert abs(rate - PAPER_Z020_PCT) <= PAPER_TOL_PP, (rate, 100.0 * stored_J(s) / s["kinetic_energy_J"])


def test_yang2020_rated_variant_differs_only_in_envelope_power():
    """The variant is yang2020 but for its name and the two motors' power_peak_W (rated instead)."""
    with open(os.path.join(ROOT, "tables", "yang2020.toml"), "rb") as f:
        base = tomllib.load(f)
    with open(RATED_VARIANT, "rb") as f:
        var = tomllib.load(f)
    assert var["vehicle"].pop("name")["value"] == "yang2020_rated"
    base["vehicle"].pop("name")
    for sec in ("motor", "motor_rear"):
        assert var[sec]["power_peak_W"]["value"] == base[sec]["power_rated_W"]["value"]
        assert var[sec]["power_peak_W"]["value"] < base[sec]["power_peak_W"]["value"]
        del var[sec]["power_peak_W"], base[sec]["power_peak_W"]
    assert var == base


@pytest.mark.parametrize("hydraulic", ["fixed", "independent"])
def test_nycc_efficiency_not_below_ideal_motor_first(tmp_path, hydraulic):
    cyc = os.path.join(CYCLES, "nycc.csv")
    runs = {st: sil(tmp_path, "--vehicle", "yang2020", "--strategy", st, "--hydraulic", hydraulic,
                    "--cycle", cyc, "--soc0", "0.7", "--rear-limit", "curve-i")
            for st in ("efficiency", "ideal_motor_first")}
    gain = runs["efficiency"]["recovery_pct"] - runs["ideal_motor_first"]["recovery_pct"]
    assert gain >= -RESOLUTION_PP
    assert runs["efficiency"]["curve_i_violation_s"] == 0


@pytest.mark.parametrize("hydraulic", ["fixed", "independent"])
def test_nycc_efficiency_r13h_recovers_more_than_ideal_motor_first(tmp_path, hydraulic):
    """Under --rear-limit r13h: with the rear allowed above
    curve I below z = 0.15 (within R13-H), the paper's rear-alone mode gains;
    the commanded rear never leaves the R13-H allowance and the run stays above
    curve I only where R13-H permits it."""
    cyc = os.path.join(CYCLES, "nycc.csv")
    base = ["--vehicle", "yang2020", "--hydraulic", hydraulic, "--cycle", cyc, "--soc0", "0.7"]
    eff = sil(tmp_path, *base, "--strategy", "efficiency", "--rear-limit", "r13h")
    ideal = sil(tmp_path, *base, "--strategy", "ideal_motor_first")
    assert eff["rear_limit"] == "r13h" and ideal["rear_limit"] == "curve-i"
    assert eff["recovery_pct"] > ideal["recovery_pct"] + RESOLUTION_PP
    assert eff["r13h_violation_s"] == 0
    assert ideal["curve_i_violation_s"] == 0
    assert eff["recovered_energy_J"] <= eff["bound_energy_J"]


def test_r13h_rear_limit_z020_stays_on_curve_i(tmp_path):
    """From z = 0.15 R13-H wants the front to lock first: r13h is curve I there."""
    s = sil(tmp_path, "--vehicle", "yang2020", "--strategy", "efficiency", "--rear-limit", "r13h",
            "--brake-z", "0.2", "--v0-kmh", "100", "--soc0", "0.7", "--ramp-s", "0", "--no-road-load")
    assert s["curve_i_violation_s"] == 0


def test_independent_hydraulics_z035_recovers_more_than_fixed(tmp_path):
    runs = {h: sil(tmp_path, "--vehicle", "ma2020", "--strategy", "ideal_motor_first", "--hydraulic", h,
                   "--brake-z", "0.35", "--v0-kmh", "80", "--launch", "--ramp-s", "0")
            for h in ("fixed", "independent")}
    assert runs["independent"]["recovery_pct"] > runs["fixed"]["recovery_pct"] + RESOLUTION_PP
    assert runs["independent"]["curve_i_violation_s"] == 0
    assert runs["independent"]["hydraulic"] == "independent"


def test_table4_z010_recovery_below_bound(tmp_path):
    s = sil(tmp_path, "--brake-z", "0.1", "--v0-kmh", "80", "--launch", "--ramp-s", "0")
    assert 0.0 < s["recovered_energy_J"] <= s["bound_energy_J"]
    assert 0.0 < s["recovery_vs_bound_pct"] <= 100.0


@pytest.mark.parametrize("args,field", [
    (["--hydraulic", "split"], "--hydraulic"),
    (["--strategy", "greedy"], "--strategy"),
])
def test_sil_bad_new_option_exits_2_one_line(tmp_path, args, field):
    out = tmp_path / "s.json"
    res = subprocess.run([SIL, "--brake-z", "0.1", *args, "--summary-json", str(out)], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and field in res.stderr
    assert not out.exists()
