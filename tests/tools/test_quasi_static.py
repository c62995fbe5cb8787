"""tools/quasi_static.py: the independent energy reference."""

from __future__ import annotations

import json

import pytest
from conftest import ROOT, SOURCE, run_tool

from brakecal import quasi_static as qs
from brakecal.source import curve_i_front_share
from brakecal.vehicle import load_vehicle


@pytest.fixture(scope="module")
def src():
    return load_vehicle(ROOT / SOURCE, SOURCE)[0]


def test_run_emergency_z075_no_regen(src):
    r = qs.run(src, 0.75, 80.0)
    assert r.emergency
    assert r.recovery_pct == 0.0 and r.E_b_J == 0.0
    assert r.E_k_J == pytest.approx(343.49e3, rel=1e-3)


def test_run_z010_below_lossless_bound(src):
    r = qs.run(src, 0.10, 80.0)
    ideal = qs.run(src, 0.10, 80.0, conversion_losses=False)
    assert 0.0 < r.recovery_pct < ideal.recovery_pct
    # Nothing can return more than the kinetic energy of body, wheels and rotors.
    assert ideal.recovery_pct < 100.0 * (r.E_k_J + r.E_rot_J) / r.E_k_J
    assert r.E_gear_loss_J > 0 and r.E_motor_loss_J > 0 and r.E_inverter_loss_J > 0 and r.E_battery_loss_J > 0


@pytest.mark.parametrize("z", [0.05, 0.10, 0.35, 0.60])
def test_run_energy_balance_closes(src, z):
    r = qs.run(src, z, 80.0)
    out = (r.E_b_J + r.E_road_J + r.E_friction_J + r.E_gear_loss_J + r.E_motor_loss_J + r.E_inverter_loss_J)
    assert out == pytest.approx(r.E_k_J + r.E_rot_J, rel=2e-3)


def test_run_recovery_falls_with_z_in_normal_band(src):
    rec = [qs.run(src, z, 80.0).recovery_pct for z in (0.10, 0.35, 0.60)]
    assert rec[0] > rec[1] > rec[2] > 0.0


def test_run_z010_close_to_paper(src):
    # Table 4: 78.55 %; the model is not the paper's AVL CRUISE model, so only a band.
    assert 70.0 < qs.run(src, 0.10, 80.0).recovery_pct < 85.0


def test_run_stop_kinematics(src):
    r = qs.run(src, 0.35, 80.0)
    m = qs.Model(src)
    v0 = 80 / 3.6
    F_z = 0.35 * m.G
    # Rotating inertia (wheels + rotors through 5.46) adds ~10 % mass; road loads
    # lie between the rolling force alone and their value at v0.
    lo = v0 * m.m_eff / (F_z + m.F_roll + m.aero * v0 * v0)
    hi = v0 * m.m_eff / (F_z + m.F_roll)
    assert lo < r.stop_time_s < hi
    assert m.m_eff == pytest.approx(1391.1 + (4 * 0.6 + 2 * 0.15 * 5.46 ** 2) / 0.28 ** 2, rel=1e-12)


@pytest.mark.parametrize("z", [0.02, 0.1, 0.2, 0.35, 0.5, 0.69])
@pytest.mark.parametrize("avail", [0.0, 100.0, 400.0, 800.0, 1500.0, 2500.0, 6000.0])
def test_allocate_never_above_curve_i_and_meets_demand(src, z, avail):
    G = 1391.1 * 9.8
    F_z = z * G
    share = curve_i_front_share(src, z)
    for mR in (avail, 0.5 * avail, 0.0):
        F1, F2, hF, hR = qs.allocate(F_z, share, avail, mR, 0.75)
        assert min(F1, F2, hF, hR) >= 0.0
        assert F1 <= avail + 1e-9 and F2 <= mR + 1e-9
        assert F1 + F2 + hF + hR == pytest.approx(F_z, rel=1e-12)
        assert (F1 + hF) >= share * F_z - 1e-6            # front never below curve I = rear never above
        assert hR == pytest.approx(0.0, abs=1e-9) or hF / (hF + hR) == pytest.approx(0.75, rel=1e-9)


def test_cli_json_and_help():
    res = run_tool(ROOT / "tools/quasi_static.py", "--brake-z", "0.1", "--v0-kmh", "80", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["vehicle"] == "ma2020" and 0.0 < data["recovery_pct"] < 100.0
    assert run_tool(ROOT / "tools/quasi_static.py", "--help").returncode == 0


def test_cli_bad_argument_exit2():
    res = run_tool(ROOT / "tools/quasi_static.py", "--brake-z", "0", "--v0-kmh", "80")
    assert res.returncode == 2
    assert "--brake-z" in res.stderr
