"""Loss model of Yang et al. 2020 (eqs. 5-10), CVT, joint efficiency and the
optimal rear share q, against hand-computed points and brute force."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from conftest import ROOT, run_tool

from brakecal.motors import pair_of, pmsm_from_rated, pmsm_of
from brakecal.pmsm import (Cvt, copper_loss_W, eff_at_current, i_od_opt_A, iron_loss_W, operating_point,
                           torque_e_Nm)
from brakecal.split import optimal_q, total_elec_W
from brakecal.vehicle import load_vehicle

YANG = ROOT / "tables/yang2020.toml"


@pytest.fixture(scope="module")
def src():
    return load_vehicle(YANG, "tables/yang2020.toml")[0]


@pytest.fixture(scope="module")
def isg(src):
    return pmsm_of(src, "front")


def test_i_od_opt_isg_3000rpm_matches_hand_value(isg):
    # omega_e = 6 x 2 pi 3000/60 = 1884.956 rad/s; R_f = 1.8 + 0.008 x 1884.956 = 16.87965 ohm
    # eq. 8: -(0.037 x 0.00021 x 1884.956^2 x (0.017 + 16.87965))
    #        / (0.017 x 16.87965^2 + 1884.956^2 x 0.00021^2 x (0.017 + 16.87965)) = -62.269 A
    assert isg.r_f_ohm(1884.956) == pytest.approx(16.87965, abs=1e-5)
    assert i_od_opt_A(isg, 1884.956) == pytest.approx(-62.269, abs=1e-3)


def test_i_od_opt_minimises_copper_plus_iron_loss(isg):
    we, i_oq = 1884.956, 150.0
    best = i_od_opt_A(isg, we)

    def loss(i_od: float) -> float:
        return copper_loss_W(isg, i_od, i_oq, we) + iron_loss_W(isg, i_od, i_oq, we)

    grid = [best + d for d in (-20.0, -5.0, -1.0, -0.1, 0.1, 1.0, 5.0, 20.0)]
    assert all(loss(x) > loss(best) for x in grid)


def test_torque_e_100A_is_33p3Nm(isg):
    # eq. 5 with L_d = L_q: 1.5 x 6 x 0.037 x 100 = 33.3 N m
    assert torque_e_Nm(isg, 100.0, -62.0) == pytest.approx(33.3, abs=1e-9)


def test_eff_at_current_isg_100A_3000rpm_matches_hand_value(isg):
    # i_cd = -1884.956 x 0.00021 x 100 / 16.87965 = -2.34508 A
    # i_cq = 1884.956 x (0.037 + 0.00021 x -62.269) / 16.87965 = 2.67155 A
    # P_cu = 1.5 x 0.017 x ((-62.269 - 2.34508)^2 + (100 + 2.67155)^2) = 375.27 W (eq. 6)
    # P_Fe = 1.5 x 16.87965 x (2.34508^2 + 2.67155^2) = 319.95 W (eq. 7)
    # P_M = 0.0467 x 3000 = 140.1 W (eq. 9); T_e w = 33.3 x 314.159 = 10461.50 W
    # eq. 10: 10461.50 / (10461.50 + 375.27 + 319.95 + 140.1) = 0.92606
    assert eff_at_current(isg, 100.0, 3000.0) == pytest.approx(0.92606, abs=1e-5)


def test_operating_point_regen_balance_closes(isg):
    pt = operating_point(isg, 60.0, 4000.0, regen=True)
    assert pt.p_elec_W == pytest.approx(pt.p_shaft_W - pt.p_cu_W - pt.p_fe_W - pt.p_m_W, rel=1e-12)
    assert 0.85 < pt.eff < 0.97


def test_rated_pmsm_ma2020_rated_point_eff_near_source():
    src = load_vehicle(ROOT / "tables/ma2020.toml", "tables/ma2020.toml")[0]
    m = pmsm_from_rated(src)
    pt = operating_point(m, src["motor.torque_rated_Nm"], src["motor.speed_rated_rpm"], regen=False)
    # Built from the no-load iron loss form: with load the iron-loss branch
    # adds a little, so motoring efficiency lands within 1 pp of eff_rated.
    assert pt.eff == pytest.approx(src["motor.eff_rated"], abs=0.01)


def test_cvt_eff_peak_at_ratio_one_and_underdrive_steeper():
    c = Cvt(0.4, 2.5, 0.93, 0.25, 0.03, 2.0)
    big = 1e9
    assert c.eff(1.0, big) == pytest.approx(0.93, abs=1e-6)
    assert c.eff(0.4, big) == pytest.approx(0.93 - 0.25 * math.log(0.4) ** 2, abs=1e-6)
    assert c.eff(0.5, big) < c.eff(2.0, big) < c.eff(1.0, big)
    assert c.eff(1.0, 2.0) == pytest.approx(0.465, abs=1e-9)  # T = drag: half


BRUTE_Q = [k / 200 for k in range(201)]
BRUTE_RATIO = [0.4 + 2.1 * k / 42 for k in range(43)]


@pytest.mark.parametrize("v_kmh", [15.0, 50.0, 100.0])
@pytest.mark.parametrize("share", [0.15, 0.45, 0.8])
def test_optimal_q_coarse_grid_matches_brute_force(src, v_kmh, share):
    pair = pair_of(src)
    w = v_kmh / 3.6 / pair.wheel_radius_m
    from brakecal.pmsm import axle_torque_max_Nm
    t_max = axle_torque_max_Nm(pair.rear, w) + max(axle_torque_max_Nm(pair.front, w, i) for i in BRUTE_RATIO)
    t = share * t_max
    brute = max(total_elec_W(pair, q, t, w, BRUTE_RATIO) for q in BRUTE_Q)
    q_std, p_std = optimal_q(pair, t, w, BRUTE_RATIO)
    # The optimisers search the same objective continuously: never worse
    # than the 0.005-step brute force by more than its own resolution
    # allows (0.2 % of the power), never better than the true optimum.
    assert p_std >= brute * (1.0 - 0.002)
    from brakecal import effmaps  # scipy version
    q_sp, p_sp = effmaps.optimal_q_scipy(pair, t, w)
    best_ratio_p = p_sp  # continuous ratio: may beat the 43-ratio grid slightly
    assert best_ratio_p >= brute * (1.0 - 0.002)
    assert 0.0 <= q_std <= 1.0 and 0.0 <= q_sp <= 1.0


def test_effmaps_coarse_writes_every_png(tmp_path: Path):
    res = run_tool(ROOT / "tools/effmaps.py", "--coarse", "--out", str(tmp_path / "m"))
    assert res.returncode == 0, res.stderr
    names = sorted(p.name for p in (tmp_path / "m").iterdir())
    assert names == sorted(["eff_isg.png", "eff_rear.png", "eff_ma2020.png", "cvt_efficiency.png",
                            "cvt_isg_joint_r1p5.png", "cvt_optimal_ratio.png", "q_optimal.png",
                            "tq_boundary.png", "maps.json"])


def test_effmaps_vehicle_without_pmsm_exits_2_writes_nothing(tmp_path: Path):
    res = run_tool(ROOT / "tools/effmaps.py", "--coarse", "--out", str(tmp_path / "m"),
                   "--vehicle", str(ROOT / "tables/ma2020.toml"))
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "pmsm_front" in res.stderr
    assert not (tmp_path / "m").exists()


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    text = YANG.read_text(encoding="utf-8")
    assert old in text
    p = tmp_path / "y.toml"
    p.write_text(text.replace(old, new, 1), encoding="utf-8")
    return p


def test_gen_image_cvt_ratio_mismatch_exits_2_naming_field(tmp_path: Path):
    bad = _edited(tmp_path, 'final_drive = { value = 4.0,', 'final_drive = { value = 4.1,')
    res = run_tool(ROOT / "tools/gen_tables.py", "--image", str(tmp_path / "img"), str(bad))
    assert res.returncode == 2
    assert "drivetrain.gear_ratio_front" in res.stderr and res.stderr.count("\n") == 1
    assert not (tmp_path / "img").exists()


def test_gen_image_pmsm_front_without_rear_exits_2(tmp_path: Path):
    text = YANG.read_text(encoding="utf-8")
    start = text.index("\n[pmsm_rear]\n")
    end = text.index("\n[cvt]\n")
    p = tmp_path / "y.toml"
    p.write_text(text[:start] + text[end:], encoding="utf-8")
    res = run_tool(ROOT / "tools/gen_tables.py", "--image", str(tmp_path / "img"), str(p))
    assert res.returncode == 2
    assert "pmsm_rear" in res.stderr
    assert not (tmp_path / "img").exists()


@pytest.mark.parametrize("node", [(2, 3), (4, 5), (5, 6), (6, 4), (7, 7)])
def test_generated_q_map_node_matches_brute_force(src, node):
    """The generator's q (rounded to 0.001) at a grid node is as good as a
    0.005-step brute force on the plant's own axles (CVT at ratio_braking)."""
    from brakecal.motors import plant_pair_of, q_map
    pair, ratios = plant_pair_of(src)
    i, j = node
    v = src["controller.eff_q_speed_mps"][i]
    f = src["controller.eff_q_force_N"][j]
    w = v / pair.wheel_radius_m
    t = f * pair.wheel_radius_m
    q = q_map(src)[i][j]
    brute = max(total_elec_W(pair, x, t, w, ratios) for x in BRUTE_Q)
    if brute == -math.inf:
        pytest.skip("beyond both envelopes: q is the capability share")
    got = total_elec_W(pair, q, t, w, ratios)
    assert got >= brute - 0.002 * abs(brute)


def test_generated_q_map_is_reproducible(src):
    from brakecal.motors import q_map
    assert q_map(src) == q_map(src)
    assert all(0.0 <= q <= 1.0 for row in q_map(src) for q in row)
