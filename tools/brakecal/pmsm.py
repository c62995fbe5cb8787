"""PMSM loss model with iron-loss resistance (Yang et al., Energies 2020,
eqs. 1-10), the CVT efficiency model of the front ISG path, and the joint
axle efficiencies of eqs. 24-27.

Pure stdlib floats, so everything the generator derives from it is
bit-reproducible. Conventions:
- omega_e is the electrical angular speed, p x the mechanical one (rad/s).
- R_f, the equivalent iron-loss resistance in parallel with the magnetising
  branch, is speed dependent: Table 1 gives "0.008 w + 1.8 ohm"; w is read as
  the same electrical angular speed omega_e (rad/s) that appears in eqs. 6-8
  (see tables/yang2020.toml pmsm_front.iron_resistance_slope_ohm_per_radps).
- Surface-mounted machine, L_d = L_q = L, so torque (eq. 5) depends on i_oq
  only and eq. 8 gives the loss-minimising i_od independently of the load.
- Mechanical loss P_M = K n (eq. 9), n in rpm.
- Torques are magnitudes; `regen` selects the power direction. In motoring
  the shaft delivers T and the air gap carries T + P_M / w; in generating the
  shaft takes in T and the air gap carries T - P_M / w.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

RPM_PER_RADPS = 60.0 / (2.0 * math.pi)


@dataclass(frozen=True)
class Pmsm:
    pole_pairs: int
    r_c_ohm: float               # stator winding resistance R_c
    l_H: float                   # d/q inductance, L_d = L_q
    psi_Wb: float                # magnet flux linkage psi_a
    r_f0_ohm: float              # iron-loss resistance at zero speed
    r_f_slope_ohm_per_radps: float  # dR_f / d omega_e
    k_mech_W_per_rpm: float      # K of eq. 9
    torque_peak_Nm: float        # envelope: constant torque ...
    power_peak_W: float          # ... then constant power ...
    speed_max_rpm: float         # ... up to the over-speed limit

    def r_f_ohm(self, omega_e: float) -> float:
        return self.r_f0_ohm + self.r_f_slope_ohm_per_radps * abs(omega_e)

    def envelope_Nm(self, n_rpm: float) -> float:
        """Peak torque magnitude at motor speed n_rpm (both quadrants)."""
        n = abs(n_rpm)
        if n > self.speed_max_rpm:
            return 0.0
        w = n / RPM_PER_RADPS
        if w <= 0.0:
            return self.torque_peak_Nm
        return min(self.torque_peak_Nm, self.power_peak_W / w)


def i_od_opt_A(m: Pmsm, omega_e: float) -> float:
    """Eq. 8: the d-axis magnetising current that minimises copper + iron loss."""
    rc, rf, l = m.r_c_ohm, m.r_f_ohm(omega_e), m.l_H
    w2 = omega_e * omega_e
    return -(m.psi_Wb * l * w2 * (rc + rf)) / (rc * rf * rf + w2 * l * l * (rc + rf))


def torque_e_Nm(m: Pmsm, i_oq: float, i_od: float) -> float:
    """Eq. 5 (with L_d = L_q the reluctance term vanishes)."""
    return 1.5 * m.pole_pairs * (m.psi_Wb * i_oq + (m.l_H - m.l_H) * i_oq * i_od)


def copper_loss_W(m: Pmsm, i_od: float, i_oq: float, omega_e: float) -> float:
    """Eq. 6: stator currents are the magnetising currents plus the iron-loss branch's."""
    rf = m.r_f_ohm(omega_e)
    i_d = i_od - omega_e * m.l_H * i_oq / rf
    i_q = i_oq + omega_e * (m.psi_Wb + m.l_H * i_od) / rf
    return 1.5 * m.r_c_ohm * (i_d * i_d + i_q * i_q)


def iron_loss_W(m: Pmsm, i_od: float, i_oq: float, omega_e: float) -> float:
    """Eq. 7."""
    rf = m.r_f_ohm(omega_e)
    i_cd = -omega_e * m.l_H * i_oq / rf
    i_cq = omega_e * (m.psi_Wb + m.l_H * i_od) / rf
    return 1.5 * rf * (i_cd * i_cd + i_cq * i_cq)


def mech_loss_W(m: Pmsm, n_rpm: float) -> float:
    """Eq. 9."""
    return m.k_mech_W_per_rpm * abs(n_rpm)


@dataclass(frozen=True)
class Point:
    """One operating point: shaft torque magnitude, speed, losses and efficiency."""
    torque_Nm: float
    n_rpm: float
    i_od_A: float
    i_oq_A: float
    p_cu_W: float
    p_fe_W: float
    p_m_W: float
    p_shaft_W: float   # |T| w
    p_elec_W: float    # electrical power: delivered to the inverter in regen, drawn in motoring
    eff: float         # regen: p_elec / p_shaft; motoring: p_shaft / p_elec (eq. 10)


def operating_point(m: Pmsm, torque_Nm: float, n_rpm: float, regen: bool) -> Point:
    """Losses at shaft torque magnitude torque_Nm and speed n_rpm with the
    loss-minimising i_od of eq. 8. In regen, eff <= 0 means the motor cannot
    cover its own losses at that point (it draws power)."""
    t = abs(torque_Nm)
    n = abs(n_rpm)
    w = n / RPM_PER_RADPS
    we = m.pole_pairs * w
    p_m = mech_loss_W(m, n)
    t_mech = p_m / w if w > 0.0 else 0.0
    t_e = t - t_mech if regen else t + t_mech   # air-gap torque magnitude
    sign = -1.0 if regen else 1.0
    i_oq = sign * t_e / (1.5 * m.pole_pairs * m.psi_Wb)
    i_od = i_od_opt_A(m, we)
    p_cu = copper_loss_W(m, i_od, i_oq, we)
    p_fe = iron_loss_W(m, i_od, i_oq, we)
    p_shaft = t * w
    if regen:
        p_elec = t_e * w - p_cu - p_fe
        eff = p_elec / p_shaft if p_shaft > 0.0 else 0.0
    else:
        p_elec = t_e * w + p_cu + p_fe
        eff = p_shaft / p_elec if p_elec > 0.0 else 0.0
    return Point(t, n, i_od, i_oq, p_cu, p_fe, p_m, p_shaft, p_elec, eff)


def eff_at_current(m: Pmsm, i_oq: float, n_rpm: float) -> float:
    """Eq. 10 as printed: motoring efficiency at q-axis magnetising current i_oq
    (> 0) with i_od from eq. 8: T_e w / (T_e w + P_cu + P_Fe + P_M)."""
    w = abs(n_rpm) / RPM_PER_RADPS
    we = m.pole_pairs * w
    i_od = i_od_opt_A(m, we)
    p_em = 1.5 * m.pole_pairs * m.psi_Wb * i_oq * w
    loss = copper_loss_W(m, i_od, i_oq, we) + iron_loss_W(m, i_od, i_oq, we) + mech_loss_W(m, n_rpm)
    return p_em / (p_em + loss)


# --------------------------------------------------------------------------
# CVT of the front ISG path
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Cvt:
    ratio_min: float           # motor speed / CVT input speed
    ratio_max: float
    eff_peak: float            # best mesh efficiency, at ratio 1 and high torque
    drop_underdrive: float     # eff falls by drop x ln(i)^2 for i < 1 (steep: paper Fig. 6)
    drop_overdrive: float      # ... and for i > 1 (gentle)
    drag_torque_Nm: float      # load-independent loss torque at the CVT input (pump, clamping)

    def ratio_eff(self, ratio: float) -> float:
        """The ratio term of eff: eff_peak - drop ln(ratio)^2."""
        drop = self.drop_underdrive if ratio < 1.0 else self.drop_overdrive
        return self.eff_peak - drop * math.log(ratio) ** 2

    def eff(self, ratio: float, torque_in_Nm: float) -> float:
        """Efficiency from the CVT input (wheel side) to the output (motor
        side) at input torque magnitude torque_in_Nm: ratio term x load term.
        The load term T / (T + T_drag) makes low torque inefficient (Fig. 7)."""
        e_ratio = self.ratio_eff(ratio)
        t = abs(torque_in_Nm)
        if t <= 0.0:
            return 0.0
        return max(0.0, e_ratio * t / (t + self.drag_torque_Nm))


# --------------------------------------------------------------------------
# Axles (eqs. 24-27): wheel braking torque in, electrical power out
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Axle:
    motor: Pmsm
    final_drive: float         # wheel speed -> CVT input (front) or motor (rear)
    gear_eff: float            # final drive + differential, each direction
    cvt: Cvt | None            # front path only


def axle_elec_W(ax: Axle, wheel_torque_Nm: float, wheel_radps: float, ratio: float = 1.0) -> float:
    """Electrical power out of the axle's motor terminals for wheel braking
    torque wheel_torque_Nm (>= 0) at wheel speed wheel_radps (> 0), CVT at
    `ratio`; -inf if the motor envelope is exceeded. The CVT path has a clutch
    (Yang 2020 Fig. 5) that opens at zero torque; a direct motor does not."""
    t_in = wheel_torque_Nm * ax.gear_eff / ax.final_drive
    w_in = wheel_radps * ax.final_drive
    if ax.cvt is not None:
        t_m = t_in * ax.cvt.eff(ratio, t_in) / ratio
        w_m = w_in * ratio
    else:
        t_m, w_m = t_in, w_in
    n = w_m * RPM_PER_RADPS
    if t_m > ax.motor.envelope_Nm(n) * (1.0 + 1e-12):
        return -math.inf
    if wheel_torque_Nm <= 0.0 and ax.cvt is not None:
        return 0.0  # the front clutch opens: an idle ISG and CVT cost nothing
    # A direct-drive motor spins with the wheels: idle, it still draws its
    # iron and mechanical losses (p_elec < 0).
    return operating_point(ax.motor, t_m, n, regen=True).p_elec_W


def axle_torque_max_Nm(ax: Axle, wheel_radps: float, ratio: float = 1.0) -> float:
    """Largest wheel braking torque the axle's motor envelope allows."""
    w_in = wheel_radps * ax.final_drive
    if ax.cvt is None:
        return ax.motor.envelope_Nm(w_in * RPM_PER_RADPS) * ax.final_drive / ax.gear_eff
    n = w_in * ratio * RPM_PER_RADPS
    t_m_max = ax.motor.envelope_Nm(n)
    # t_m = t_in eff(t_in) / ratio is increasing in t_in: bisect for t_in.
    lo, hi = 0.0, 10.0 * t_m_max * ratio + 10.0 * ax.cvt.drag_torque_Nm + 1.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if mid * ax.cvt.eff(ratio, mid) / ratio <= t_m_max:
            lo = mid
        else:
            hi = mid
    return lo * ax.final_drive / ax.gear_eff


def ratio_grid(cvt: Cvt, steps: int = 43) -> list[float]:
    """Candidate CVT ratios, uniform from ratio_min to ratio_max (0.05 apart by default)."""
    return [cvt.ratio_min + (cvt.ratio_max - cvt.ratio_min) * k / (steps - 1) for k in range(steps)]


def front_best(ax: Axle, wheel_torque_Nm: float, wheel_radps: float,
               ratios: list[float]) -> tuple[float, float]:
    """(electrical W, ratio) of the best CVT ratio on the grid (first best on ties)."""
    best_p, best_i = -math.inf, ratios[0]
    for i in ratios:
        p = axle_elec_W(ax, wheel_torque_Nm, wheel_radps, i)
        if p > best_p:
            best_p, best_i = p, i
    return best_p, best_i


def joint_eff(ax: Axle, wheel_torque_Nm: float, wheel_radps: float, ratio: float = 1.0) -> float:
    """eta_inf / eta_inr of eq. 27: electrical out / wheel braking power in."""
    p_in = wheel_torque_Nm * wheel_radps
    if p_in <= 0.0:
        return 0.0
    return axle_elec_W(ax, wheel_torque_Nm, wheel_radps, ratio) / p_in
