"""PMSM, CVT and axle models of a calibration source (tables/<name>.toml).

yang2020 carries its motors' Table 1 data in [pmsm_front]/[pmsm_rear] and its
CVT in [cvt]. ma2020 gives only rated data (Table 2 of the first paper), so
pmsm_from_rated() builds an equivalent PMSM from them with the assumptions
stated there; it is used for its efficiency map only (the ma2020 plant keeps
its empirical loss model, docs/CALIBRATION.md).
"""

from __future__ import annotations

import math

from .pmsm import RPM_PER_RADPS, Axle, Cvt, Pmsm, axle_torque_max_Nm
from .source import Source
from .split import Pair, feasible_q, optimal_q

# Assumptions of pmsm_from_rated (the first paper gives none of these).
RATED_POLE_PAIRS = 4          # a 10 kW / 2000 rpm traction PMSM
RATED_VOLTAGE_USE = 0.9       # back-EMF at the rated speed / (V_dc / sqrt 3)
RATED_L_H = 0.0003            # 0.3 mH, same order as the second paper's motors


def _envelope(s: Source, sec: str) -> tuple[float, float, float]:
    return s[f"{sec}.torque_peak_Nm"], s[f"{sec}.power_peak_W"], s[f"{sec}.speed_overspeed_rpm"]


def pmsm_of(s: Source, axle: str) -> Pmsm:
    """The physical PMSM of axle 'front' or 'rear' from [pmsm_<axle>]."""
    sec = f"pmsm_{axle}"
    env_sec = "motor_rear" if axle == "rear" and s.has("motor_rear") else "motor"
    t_pk, p_pk, n_max = _envelope(s, env_sec)
    return Pmsm(s[f"{sec}.pole_pairs"], s[f"{sec}.resistance_ohm"], s[f"{sec}.inductance_H"],
                s[f"{sec}.flux_linkage_Wb"], s[f"{sec}.iron_resistance_base_ohm"],
                s[f"{sec}.iron_resistance_slope_ohm_per_radps"], s[f"{sec}.mech_loss_W_per_rpm"],
                t_pk, p_pk, n_max)


def pmsm_from_rated(s: Source) -> Pmsm:
    """Equivalent PMSM from rated data ([motor] of a source without
    [pmsm_*]): psi from the back-EMF at the rated speed (RATED_VOLTAGE_USE of
    the phase voltage a V_dc bus gives), R_c from the copper share of the
    rated-point losses, a constant R_f from the iron share (no-load form
    1.5 (omega_e psi)^2 / R_f) and K from the mechanical share."""
    p = RATED_POLE_PAIRS
    w_r = s["motor.speed_rated_rpm"] / RPM_PER_RADPS
    t_r = s["motor.torque_rated_Nm"]
    eta = s["motor.eff_rated"]
    p_loss = t_r * w_r * (1.0 - eta) / eta
    psi = RATED_VOLTAGE_USE * s["motor.voltage_nominal_V"] / math.sqrt(3.0) / (p * w_r)
    i_q = t_r / (1.5 * p * psi)
    r_c = s["motor.loss_share_copper"] * p_loss / (1.5 * i_q * i_q)
    r_f = 1.5 * (p * w_r * psi) ** 2 / (s["motor.loss_share_iron"] * p_loss)
    k = s["motor.loss_share_mech"] * p_loss / s["motor.speed_rated_rpm"]
    t_pk, p_pk, n_max = _envelope(s, "motor")
    return Pmsm(p, r_c, RATED_L_H, psi, r_f, 0.0, k, t_pk, p_pk, n_max)


def cvt_of(s: Source) -> Cvt:
    return Cvt(s["cvt.ratio_min"], s["cvt.ratio_max"], s["cvt.eff_peak"], s["cvt.drop_underdrive"],
               s["cvt.drop_overdrive"], s["cvt.drag_torque_Nm"])


def pair_of(s: Source) -> Pair:
    """Front (final drive + CVT + ISG) and rear (reduction + PMSM) axles."""
    eff = s["drivetrain.gear_eff"]
    front = Axle(pmsm_of(s, "front"), s["cvt.final_drive"], eff, cvt_of(s))
    rear = Axle(pmsm_of(s, "rear"), s["drivetrain.gear_ratio_rear"], eff, None)
    return Pair(front, rear, s["tyre.radius_dynamic_m"])


def plant_pair_of(s: Source) -> tuple[Pair, list[float]]:
    """The axles as the plant has them, and the CVT ratios it can take: the
    PMSM truth when the source has [pmsm_*] (CVT held at ratio_braking),
    else the PMSM built from the rated data on both axles, no CVT."""
    eff = s["drivetrain.gear_eff"]
    if s.has("pmsm_front"):
        front_m, rear_m = pmsm_of(s, "front"), pmsm_of(s, "rear")
    else:
        front_m = rear_m = pmsm_from_rated(s)
    if s.has("cvt"):
        front = Axle(front_m, s["cvt.final_drive"], eff, cvt_of(s))
        ratios = [s["cvt.ratio_braking"]]
    else:
        front = Axle(front_m, s["drivetrain.gear_ratio_front"], eff, None)
        ratios = [1.0]
    rear = Axle(rear_m, s["drivetrain.gear_ratio_rear"], eff, None)
    return Pair(front, rear, s["tyre.radius_dynamic_m"]), ratios


def q_map(s: Source) -> list[list[float]]:
    """Optimal rear share q[speed][force] on the controller's grid
    (controller.eff_q_speed_mps x controller.eff_q_force_N), stdlib
    optimiser (split.optimal_q), rounded to 0.001 so the table is
    reproducible. Beyond both envelopes: the axles' share of capability."""
    pair, ratios = plant_pair_of(s)
    r = pair.wheel_radius_m
    out = []
    for v in s["controller.eff_q_speed_mps"]:
        w = max(v, 0.1) / r
        row = []
        for f in s["controller.eff_q_force_N"]:
            res = optimal_q(pair, f * r, w, ratios)
            span = feasible_q(pair, f * r, w, ratios)
            if res is not None and span is not None:
                # Round to 0.001 inside the feasible span: an optimum on an
                # envelope must not be rounded over it.
                lo, hi = math.ceil(span[0] * 1000.0 - 1e-9) / 1000.0, math.floor(span[1] * 1000.0 + 1e-9) / 1000.0
                row.append(min(max(round(res[0], 3), lo), hi) if lo <= hi else round(res[0], 3))
                continue
            if res is None:
                t_r = axle_torque_max_Nm(pair.rear, w)
                t_f = axle_torque_max_Nm(pair.front, w, ratios[0])
                q = t_r / (t_r + t_f) if t_r + t_f > 0.0 else 0.5  # above both over-speeds: no regen anyway
            else:
                q = res[0]
            row.append(round(min(1.0, max(0.0, q)), 3))
        out.append(row)
    return out

