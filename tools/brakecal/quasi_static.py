"""Quasi-static energy reference for a constant-z stop (independent of the C code).

Integrates one straight-line stop at constant braking demand z G from v0 to
standstill, with no tyre slip: every tick the demand is split by the paper's
curve-I strategy (Ma & Sun 2020, eqs. 7-20) between front/rear motors and the
fixed-ratio hydraulics, using the motor envelope with the regen fade band and
cut-off, the inverter/battery current limits (the BMS's SOC taper and
charge cut-off voltage), and the road loads. Regen force
at the tyres passes through gear, motor and inverter losses into a battery
with OCV(SOC) and charge resistance. Rotational inertia (4 wheels + 2 rotors)
adds to the translating mass. Regen torque slew and hydraulic lag are not
modelled (they are transients of well under 1 s in a stop of many seconds).

Recovery rate eta = E_b / E_k (eq. 22) with E_k = m v0^2 / 2 (eq. 21) and
E_b the energy into the battery terminals during the stop.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

from .errors import CalibError
from .source import Source, curve_i_front_share, envelope_torque_Nm, motor_loss_params
from .vehicle import load_vehicle, repo_root

DEFAULT_SOURCE = "tables/ma2020.toml"


@dataclass
class Result:
    vehicle: str
    brake_z: float
    v0_kmh: float
    soc0: float
    emergency: bool
    recovery_pct: float          # E_b / E_k x 100
    E_k_J: float                 # m v0^2 / 2 (eq. 21)
    E_b_J: float                 # energy into the battery terminals
    E_stored_J: float            # E_b minus battery resistance loss (OCV x current)
    E_rot_J: float               # wheels + rotors kinetic energy at v0
    E_road_J: float              # aerodynamic drag + rolling resistance
    E_friction_J: float          # hydraulic brakes
    E_gear_loss_J: float
    E_motor_loss_J: float
    E_inverter_loss_J: float
    E_battery_loss_J: float
    regen_share_pct: float       # regen share of the braking work at the tyres
    stop_time_s: float
    stop_distance_m: float
    soc_end: float
    peak_battery_current_A: float


def _interp(x: float, xs: list[float], ys: list[float]) -> float:
    if x <= xs[0]:
        return ys[0]
    for i in range(1, len(xs)):
        if x <= xs[i]:
            t = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
            return ys[i - 1] + t * (ys[i] - ys[i - 1])
    return ys[-1]


def allocate(F_z: float, share_I: float, max_F: float, max_R: float, beta: float) -> tuple[float, float, float, float]:
    """Paper eqs. 7-20: (F_reg1, F_reg2, F_hyF, F_hyR) for total demand F_z,
    curve-I front share share_I and the available regen forces at the tyres."""
    F_FI = F_z * share_I
    F_RI = F_z - F_FI
    if max_F >= F_FI:                                       # (1): eqs. 9-12
        if max_R >= F_RI:
            return F_FI, F_RI, 0.0, 0.0
        # The paper assumes the rear motor always covers F_RI here (identical
        # motors and ratios). When it cannot, a rear below curve I is stable,
        # so the front motor takes the rest and only what neither motor can
        # give goes to the hydraulics at beta_b (front stays >= F_FI).
        F1 = min(max_F, F_z - max_R)
        rest = F_z - F1 - max_R
        return F1, max_R, rest * beta, rest * (1.0 - beta)
    hyF = F_FI - max_F                                      # (2): eq. 13
    hyR = hyF * (1.0 - beta) / beta                         # eq. 14
    if max_R + hyR >= F_RI:                                 # 1): eq. 15
        return max_F, F_RI - hyR, hyF, hyR
    hyR = F_RI - max_R                                      # 2): eqs. 16-18
    hyF = hyR * beta / (1.0 - beta)
    if F_FI >= hyF and max_F + hyF >= F_FI:                 # (a): eq. 19
        return F_FI - hyF, max_R, hyF, hyR
    return _eq20(F_z, max_F, max_R, beta)                   # (b): eq. 20


def _eq20(F_z: float, max_F: float, max_R: float, beta: float) -> tuple[float, float, float, float]:
    rest = max(0.0, F_z - max_F - max_R)
    return max_F, max_R, rest * beta, rest * (1.0 - beta)


class Model:
    """Plant and strategy constants of one source, in SI units."""

    def __init__(self, s: Source, conversion_losses: bool = True):
        g = s["environment.gravity_mps2"]
        self.name = s.name
        self.m = s["vehicle.mass_test_kg"]
        self.G = self.m * g
        self.r = s["tyre.radius_dynamic_m"]
        self.i_f = s["drivetrain.gear_ratio_front"]
        self.i_r = s["drivetrain.gear_ratio_rear"]
        self.J_w = s["tyre.wheel_inertia_kgm2"]
        self.J_m = s["motor.inertia_kgm2"]
        self.m_eff = self.m + (4.0 * self.J_w + self.J_m * (self.i_f ** 2 + self.i_r ** 2)) / self.r ** 2
        self.aero = 0.5 * s["environment.air_density_kgpm3"] * s["vehicle.drag_coeff"] * s["vehicle.frontal_area_m2"]
        self.F_roll = s["vehicle.rolling_coeff"] * self.G
        self.src = s
        self.beta = s["hydraulic.beta_b"]
        self.cutoff = float(s["controller.regen_cutoff_rpm"])
        self.fade = float(s["controller.regen_fade_start_rpm"])
        self.z_on = s["controller.z_emergency_on"]
        self.ns = s["battery.cells_series"]
        self.np = s["battery.cells_parallel"]
        self.cap_As = s["battery.cell_capacity_Ah"] * 3600.0 * self.np
        self.ocv = list(s["battery.cell_ocv_V"])
        self.soc_grid = [i / (len(self.ocv) - 1) for i in range(len(self.ocv))]
        self.v_charge_max = s["battery.cell_v_charge_max_V"] * self.ns
        self.taper_soc = s["battery.charge_taper_soc"]
        self.full_soc = s["battery.charge_full_soc"]
        self.I_inv_max = s["inverter.regen_current_max_A"]
        self.I_pack_max = s["battery.cell_charge_current_max_A"] * self.np
        if conversion_losses:
            self.gear_eff = s["drivetrain.gear_eff"]
            self.k_mot = motor_loss_params(s)
            self.k_sw = s["inverter.k_sw_W_per_A"]
            self.k_cond = s["inverter.k_cond_W_per_A2"]
            self.R_pack = s["battery.cell_r_charge_ohm"] * self.ns / self.np
        else:
            self.gear_eff, self.k_mot, self.k_sw, self.k_cond, self.R_pack = 1.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0

    def fade_factor(self, n_rpm: float) -> float:
        if n_rpm <= self.cutoff:
            return 0.0
        if n_rpm >= self.fade:
            return 1.0
        return (n_rpm - self.cutoff) / (self.fade - self.cutoff)

    def motor_dc_W(self, T_em: float, w: float) -> tuple[float, float]:
        """(DC power out of the motor in regen, motor loss) for braking torque T_em >= 0."""
        k = self.k_mot
        loss = k[0] * T_em * T_em + k[1] * w ** 1.5 + k[2] * w if T_em > 0.0 else 0.0
        return T_em * w - loss, loss

    def inverter_current_A(self, P_dc: float, V: float) -> float:
        """DC current into the battery for P_dc from the motor: P_dc = V I + k_sw |I| + k_cond I^2."""
        if P_dc <= 0.0:
            return 0.0 if P_dc == 0.0 else P_dc / V
        if self.k_cond == 0.0:
            return P_dc / (V + self.k_sw)
        b = V + self.k_sw
        return (-b + math.sqrt(b * b + 4.0 * self.k_cond * P_dc)) / (2.0 * self.k_cond)

    def max_regen_force(self, v: float, i: float, V: float, I_limit: float) -> float:
        """Largest regen force at the tyres of one axle at speed v, from the
        envelope with the fade band and the DC current limit."""
        w = v / self.r * i
        n = w * 60.0 / (2.0 * math.pi)
        T = envelope_torque_Nm(self.src, n) * self.fade_factor(n)
        if T <= 0.0:
            return 0.0
        if self.inverter_current_A(self.motor_dc_W(T, w)[0], V) > I_limit:
            lo, hi = 0.0, T
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                if self.inverter_current_A(self.motor_dc_W(mid, w)[0], V) > I_limit:
                    hi = mid
                else:
                    lo = mid
            T = lo
        return T * i / (self.gear_eff * self.r)


def run(s: Source, brake_z: float, v0_kmh: float, soc0: float = 0.40, dt_s: float = 1e-3,
        conversion_losses: bool = True) -> Result:
    if not 0.0 < brake_z <= 1.0:
        raise ValueError(f"--brake-z: must be inside (0, 1] (got {brake_z!r})")
    if not v0_kmh > 0.0:
        raise ValueError(f"--v0-kmh: must be > 0 (got {v0_kmh!r})")
    if not 0.0 <= soc0 <= 1.0:
        raise ValueError(f"--soc0: must be inside [0, 1] (got {soc0!r})")
    M = Model(s, conversion_losses)
    v0 = v0_kmh / 3.6
    F_z = brake_z * M.G
    share_I = curve_i_front_share(s, brake_z)
    emergency = brake_z >= M.z_on

    E = dict(b=0.0, stored=0.0, road=0.0, fric=0.0, gear=0.0, mot=0.0, inv=0.0, bat=0.0, regen=0.0, brake=0.0)
    v, t, x, soc, I_peak = v0, 0.0, 0.0, soc0, 0.0
    while v > 0.0:
        V_oc = _interp(soc, M.soc_grid, M.ocv) * M.ns
        V = V_oc
        # Each inverter gets its own limit and half of the BMS's charge limit:
        # the cap tapered by SOC (at the 25 degC the resistances are quoted at,
        # so no temperature derating) and the current reaching the charge
        # cut-off voltage (the plant's plant_bms_limits).
        I_bms = M.I_pack_max * min(max((M.full_soc - soc) / (M.full_soc - M.taper_soc), 0.0), 1.0)
        if M.R_pack > 0.0:
            I_bms = min(I_bms, max((M.v_charge_max - V_oc) / M.R_pack, 0.0))
        I_lim = min(M.I_inv_max, 0.5 * I_bms)
        F_road = M.aero * v * v + M.F_roll
        if emergency:
            F1 = F2 = 0.0
        else:
            mF = M.max_regen_force(v, M.i_f, V, I_lim)
            mR = M.max_regen_force(v, M.i_r, V, I_lim)
            F1, F2, _, _ = allocate(F_z, share_I, mF, mR, M.beta)
        P_in = I_tot = 0.0
        loss_mot = loss_inv = loss_gear = 0.0
        for _ in range(4):  # terminal voltage depends on the current it carries
            I_tot = 0.0
            loss_mot = loss_inv = loss_gear = 0.0
            for F, i in ((F1, M.i_f), (F2, M.i_r)):
                if F <= 0.0:
                    continue
                w = v / M.r * i
                T_em = F * M.gear_eff * M.r / i
                P_dc, lm = M.motor_dc_W(T_em, w)
                I = M.inverter_current_A(P_dc, V)
                I_tot += I
                loss_gear += F * v * (1.0 - M.gear_eff)
                loss_mot += lm
                loss_inv += P_dc - V * I
            V = V_oc + I_tot * M.R_pack
        P_in = V * I_tot
        decel = (F_z + F_road) / M.m_eff
        h = dt_s if v - decel * dt_s > 0.0 else v / decel
        v_mid = v - 0.5 * decel * h
        E["b"] += P_in * h
        E["stored"] += V_oc * I_tot * h
        E["bat"] += I_tot * I_tot * M.R_pack * h
        E["gear"] += loss_gear * h
        E["mot"] += loss_mot * h
        E["inv"] += loss_inv * h
        E["regen"] += (F1 + F2) * v * h
        E["brake"] += F_z * v * h
        E["fric"] += (F_z - F1 - F2) * v * h
        E["road"] += (M.aero * v_mid * v_mid + M.F_roll) * v_mid * h
        soc += I_tot * h / M.cap_As
        I_peak = max(I_peak, I_tot)
        x += v_mid * h
        v -= decel * h
        t += h
        if h < dt_s:
            break
    E_k = 0.5 * M.m * v0 * v0
    w_w0 = v0 / M.r
    E_rot = 0.5 * (4.0 * M.J_w * w_w0 ** 2 + M.J_m * ((w_w0 * M.i_f) ** 2 + (w_w0 * M.i_r) ** 2))
    return Result(
        vehicle=M.name, brake_z=brake_z, v0_kmh=v0_kmh, soc0=soc0, emergency=emergency,
        recovery_pct=100.0 * E["b"] / E_k, E_k_J=E_k, E_b_J=E["b"], E_stored_J=E["stored"], E_rot_J=E_rot,
        E_road_J=E["road"], E_friction_J=E["fric"], E_gear_loss_J=E["gear"], E_motor_loss_J=E["mot"],
        E_inverter_loss_J=E["inv"], E_battery_loss_J=E["bat"],
        regen_share_pct=100.0 * E["regen"] / E["brake"] if E["brake"] > 0.0 else 0.0,
        stop_time_s=t, stop_distance_m=x, soc_end=soc, peak_battery_current_A=I_peak)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--vehicle", default=None, help=f"calibration source (default {DEFAULT_SOURCE})")
    ap.add_argument("--brake-z", type=float, required=True, help="constant braking strength z (demand z G)")
    ap.add_argument("--v0-kmh", type=float, required=True, help="initial speed in km/h")
    ap.add_argument("--soc0", type=float, default=0.40, help="initial state of charge (default 0.40, the paper's)")
    ap.add_argument("--dt-s", type=float, default=1e-3, help="integration step (default 0.001 s)")
    ap.add_argument("--no-conversion-losses", action="store_true",
                    help="ideal gear, motor, inverter and battery (same strategy and road loads): an upper bound")
    ap.add_argument("--json", action="store_true", help="print the result as one JSON object")
    args = ap.parse_args(argv)
    path = Path(args.vehicle) if args.vehicle else repo_root() / DEFAULT_SOURCE
    display = args.vehicle or DEFAULT_SOURCE
    try:
        src, _, _ = load_vehicle(path, display)
        if not args.dt_s > 0.0:
            raise ValueError(f"--dt-s: must be > 0 (got {args.dt_s!r})")
        res = run(src, args.brake_z, args.v0_kmh, args.soc0, args.dt_s, not args.no_conversion_losses)
    except CalibError as exc:
        print(exc.line(), file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"quasi_static: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(asdict(res), sort_keys=True))
    else:
        for k, val in asdict(res).items():
            print(f"{k:24s} {val:.6g}" if isinstance(val, float) else f"{k:24s} {val}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
