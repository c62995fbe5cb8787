/* SPDX-License-Identifier: MIT */
#include "plant.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "thermal.h"

_Static_assert(PLANT_THERMAL_AXLES == PLANT_AXLES, "one motor thermal node per axle");

#define TWO_PI 6.283185307179586
#define RPM_PER_RADPS (60.0 / TWO_PI)
#define BATTERY_ITERATIONS 4 /* terminal voltage fixed point; R is milliohms, converges in 2 */

/* a and b are the same double, bit for bit (a signed zero or a NaN included). */
static bool same_bits(double a, double b)
{
    uint64_t ua;
    uint64_t ub;
    memcpy(&ua, &a, sizeof ua);
    memcpy(&ub, &b, sizeof ub);
    return ua == ub;
}

static double clamp(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* fmax(0, x) without the library call (NaN gives 0 as with fmax; a zero
 * comes back +0, which adds to a sum as fmax's would). */
static double positive_part(double x)
{
    return x > 0.0 ? x : 0.0;
}

static int axle_of(int wheel)
{
    return wheel / 2;
}

static double gear_ratio(const plant_params_t *p, int axle)
{
    return axle == PLANT_AXLE_FRONT ? p->gear_ratio_front : p->gear_ratio_rear;
}

static double hyd_gain(const plant_params_t *p, int axle)
{
    return axle == PLANT_AXLE_FRONT ? p->hyd_gain_front_N_per_kPa : p->hyd_gain_rear_N_per_kPa;
}

/* The wheel's inertia with its half of the axle's rotor reflected through the
 * gear ratio: the rotating kinetic energy. The rotor sits on the motor side of
 * the gear, so in the wheel's dynamics its share passes the gear's efficiency
 * (rotor_factor in substep). */
static double wheel_inertia(const plant_params_t *p, int wheel)
{
    double g = gear_ratio(p, axle_of(wheel));
    return p->wheel_inertia_kgm2 + 0.5 * p->motor_inertia_kgm2 * g * g;
}

double plant_magic_formula(const plant_params_t *p, double k)
{
    double bk = p->tyre_B * k;
    double phi = bk - p->tyre_E * (bk - atan(bk));
    return sin(p->tyre_C * atan(phi));
}

/* Magic Formula with stiffness factor b (the load's, tyre_at_load) and its
 * slope d(MF)/dk together (one atan pair, one sincos), for the semi-implicit
 * wheel update: this is the plant's hottest code. */
static void magic_formula_with_slope(const plant_params_t *p, double b, double k, double *mf, double *slope)
{
    double bk = b * k;
    double phi = bk - p->tyre_E * (bk - atan(bk));
    double dphi = b * (1.0 - p->tyre_E + p->tyre_E / (1.0 + bk * bk));
    double arg = p->tyre_C * atan(phi);
    *mf = sin(arg);
    *slope = cos(arg) * p->tyre_C / (1.0 + phi * phi) * dphi;
}

/* plant_tyre_at_load (plant.h) under PLANT_TYRE_MF52 (plant_params.h): the
 * share of the step is vd dt / (sigma + vd dt), the relaxation's first-order
 * lag sigma dk'/dt = vd (k - k') stepped implicitly. */
static inline void tyre_at_load(const plant_params_t *p, int model, double fz_N, double vd_mps, double dt_s,
                                double *peak_share, double *b, double *lam)
{
    if (model != PLANT_TYRE_MF52) {
        *peak_share = 1.0;
        *b = p->tyre_B;
        *lam = 1.0;
        return;
    }
    /* At the nominal load (dfz 0) every share below is 1 exactly. */
    const double load = p->tyre_fz_nominal_N > 0.0 ? fz_N / p->tyre_fz_nominal_N : 1.0;
    const double dfz = load - 1.0;
    *peak_share = fmax(1.0 + p->tyre_mu_load_slope * dfz, PLANT_TYRE_SHARE_MIN);
    const double stiffness_share =
        fmax((1.0 + p->tyre_k_load_slope * dfz) * exp(p->tyre_k_load_exp * dfz), PLANT_TYRE_SHARE_MIN);
    *b = p->tyre_B * stiffness_share / *peak_share; /* B C D is the slip stiffness */
    const double sigma_m =
        p->tyre_relax_length_m * load * (1.0 + p->tyre_relax_load_slope * dfz) * exp(-p->tyre_relax_load_exp * dfz);
    *lam = sigma_m > 0.0 ? vd_mps * dt_s / (sigma_m + vd_mps * dt_s) : 1.0;
}

void plant_tyre_at_load(const plant_params_t *p, int model, double fz_N, double vd_mps, double dt_s,
                        double *peak_share, double *b, double *lam)
{
    tyre_at_load(p, model, fz_N, vd_mps, dt_s, peak_share, b, lam);
}

static bool mf_memo_hit(const plant_memo_t *mo, int wheel, double k, double b)
{
    return mo->mf_valid[wheel] && mo->mf_slip[wheel] == k && mo->mf_b[wheel] == b;
}

/* Forget the Magic Formula entries when the tyre's coefficients are not the
 * ones they were computed with (once per plant_step). */
static void mf_memo_check_tyre(plant_t *pl)
{
    const plant_params_t *p = pl->p;
    plant_memo_t *mo = &pl->memo;
    if (!(mo->mf_tyre[0] == p->tyre_B && mo->mf_tyre[1] == p->tyre_C && mo->mf_tyre[2] == p->tyre_E)) {
        for (int i = 0; i < PLANT_WHEELS; i++) {
            mo->mf_valid[i] = false;
        }
        mo->mf_tyre[0] = p->tyre_B;
        mo->mf_tyre[1] = p->tyre_C;
        mo->mf_tyre[2] = p->tyre_E;
    }
}

/* magic_formula_with_slope, reused when the slip and the stiffness factor are bitwise the ones last
 * computed for this wheel or for the other wheel of its axle (on a uniform
 * road both wheels of an axle turn alike, and a car at rest keeps every
 * wheel at slip 0). */
static void magic_formula_memo(plant_t *pl, int wheel, double k, double b, double *mf, double *slope)
{
    plant_memo_t *mo = &pl->memo;
    const int other = wheel ^ 1;
    if (!mf_memo_hit(mo, wheel, k, b)) {
        if (mf_memo_hit(mo, other, k, b)) {
            mo->mf[wheel] = mo->mf[other];
            mo->mf_slope[wheel] = mo->mf_slope[other];
        } else {
            magic_formula_with_slope(pl->p, b, k, &mo->mf[wheel], &mo->mf_slope[wheel]);
        }
        mo->mf_slip[wheel] = k;
        mo->mf_b[wheel] = b;
        mo->mf_valid[wheel] = true;
    }
    *mf = mo->mf[wheel];
    *slope = mo->mf_slope[wheel];
}

/* plant_env_torque_Nm, trying the segment of the last call first (*hint:
 * 1 .. PLANT_ENV_POINTS - 1, else none): the same segment, the same numbers. */
static double env_torque_hint_Nm(const plant_params_t *p, int axle, double speed_rpm, int *hint)
{
    const double *s = p->env_speed_rpm;
    const double n = fabs(speed_rpm);
    const int h = *hint;
    if (h >= 1 && h < PLANT_ENV_POINTS && n > s[h - 1] && n <= s[h]) {
        const double *t = axle == PLANT_AXLE_FRONT ? p->env_torque_front_Nm : p->env_torque_rear_Nm;
        double f = (n - s[h - 1]) / (s[h] - s[h - 1]);
        return t[h - 1] + f * (t[h] - t[h - 1]);
    }
    *hint = 0;
    for (int i = 1; i < PLANT_ENV_POINTS; i++) {
        if (n > s[i - 1] && n <= s[i]) {
            *hint = i;
            break;
        }
    }
    return plant_env_torque_Nm(p, axle, speed_rpm);
}

double plant_env_torque_Nm(const plant_params_t *p, int axle, double speed_rpm)
{
    const double *t = axle == PLANT_AXLE_FRONT ? p->env_torque_front_Nm : p->env_torque_rear_Nm;
    const double *s = p->env_speed_rpm;
    double n = fabs(speed_rpm);
    if (n <= s[0]) {
        return t[0];
    }
    if (!(n <= s[PLANT_ENV_POINTS - 1])) {
        return 0.0;
    }
    /* The first breakpoint at or above n (the speeds rise strictly), by bisection. */
    int lo = 0;
    int hi = PLANT_ENV_POINTS - 1;
    while (hi - lo > 1) {
        const int mid = (lo + hi) / 2;
        if (n <= s[mid]) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    double f = (n - s[hi - 1]) / (s[hi] - s[hi - 1]);
    return t[hi - 1] + f * (t[hi] - t[hi - 1]);
}

static double cell_ocv(const plant_params_t *p, double soc)
{
    double x = clamp(soc, 0.0, 1.0) * (double)(PLANT_OCV_POINTS - 1);
    int i = (int)x;
    if (i >= PLANT_OCV_POINTS - 1) {
        return p->cell_ocv_V[PLANT_OCV_POINTS - 1];
    }
    double f = x - (double)i;
    return p->cell_ocv_V[i] + f * (p->cell_ocv_V[i + 1] - p->cell_ocv_V[i]);
}

/* The cell resistances' temperature factor exp(cell_r_activation_K (1/T - 1/T_ref)). */
static double r_temp_factor(const plant_params_t *p, double temp_C)
{
    double t_K = temp_C + PLANT_KELVIN_OFFSET;
    double t_ref_K = p->cell_r_ref_temp_C + PLANT_KELVIN_OFFSET;
    return exp(p->cell_r_activation_K * (1.0 / t_K - 1.0 / t_ref_K));
}

double plant_cell_resistance_ohm(const plant_params_t *p, double temp_C, double current_A)
{
    double r = current_A > 0.0 ? p->cell_r_charge_ohm : p->cell_r_discharge_ohm;
    return r * r_temp_factor(p, temp_C);
}

static bool r_memo_hit(const plant_t *pl)
{
    const plant_memo_t *mo = &pl->memo;
    return mo->r_valid && mo->r_temp_C == pl->battery_temp_C && mo->r_activation_K == pl->p->cell_r_activation_K &&
           mo->r_ref_temp_C == pl->p->cell_r_ref_temp_C;
}

/* r_temp_factor at the pack's temperature, kept for the next calls at it. */
static double pack_r_factor(plant_t *pl)
{
    plant_memo_t *mo = &pl->memo;
    if (!r_memo_hit(pl)) {
        mo->r_factor = r_temp_factor(pl->p, pl->battery_temp_C);
        mo->r_temp_C = pl->battery_temp_C;
        mo->r_activation_K = pl->p->cell_r_activation_K;
        mo->r_ref_temp_C = pl->p->cell_r_ref_temp_C;
        mo->r_valid = true;
    }
    return mo->r_factor;
}

/* Pack resistance (ohm) with the temperature factor r_factor, the product
 * in the order of plant_cell_resistance_ohm x series / parallel. */
static double pack_resistance_f(const plant_params_t *p, double r_factor, double current_A)
{
    double r = current_A > 0.0 ? p->cell_r_charge_ohm : p->cell_r_discharge_ohm;
    return r * r_factor * (double)p->cells_series / (double)p->cells_parallel;
}

static double pack_resistance(plant_t *pl, double current_A)
{
    return pack_resistance_f(pl->p, pack_r_factor(pl), current_A);
}

/* For a const plant: the memo if it holds this temperature, else computed. */
static double pack_r_factor_const(const plant_t *pl)
{
    return r_memo_hit(pl) ? pl->memo.r_factor : r_temp_factor(pl->p, pl->battery_temp_C);
}

double plant_charge_derate(const plant_params_t *p, double soc, double temp_C)
{
    double k_soc = clamp((p->charge_full_soc - soc) / (p->charge_full_soc - p->charge_taper_soc), 0.0, 1.0);
    double k_temp = clamp((temp_C - p->charge_temp_min_C) / (p->charge_temp_full_C - p->charge_temp_min_C), 0.0, 1.0);
    return k_soc * k_temp;
}

/* Copper + iron + mechanical loss (W) of axle a's PMSM at shaft torque
 * torque_Nm (> 0 with the rotation = motoring) and speed_radps, Yang 2020
 * eqs. 5-9 with the loss-minimising i_od of eq. 8 and L_d = L_q. The air-gap
 * torque is the shaft torque plus the mechanical drag P_M / w, so that
 * P_e = T w + P_cu + P_Fe + P_M in both quadrants. */
static double pmsm_loss_W(const plant_params_t *p, int a, double torque_Nm, double speed_radps)
{
    const double w = fabs(speed_radps);
    const double t_rel = speed_radps < 0.0 ? -torque_Nm : torque_Nm;
    const double pp = p->pmsm_pole_pairs[a];
    const double we = pp * w;
    const double rc = p->pmsm_r_c_ohm[a];
    const double l = p->pmsm_l_H[a];
    const double psi = p->pmsm_psi_Wb[a];
    const double rf = p->pmsm_r_f0_ohm[a] + p->pmsm_r_f_slope_ohm_per_radps[a] * we;
    const double p_m = p->pmsm_k_mech_W_per_rpm[a] * w * RPM_PER_RADPS;
    const double t_e = t_rel + (w > 0.0 ? p_m / w : 0.0);
    const double i_oq = t_e / (1.5 * pp * psi);
    const double i_od = -(psi * l * we * we * (rc + rf)) / (rc * rf * rf + we * we * l * l * (rc + rf));
    const double i_cd = -we * l * i_oq / rf;
    const double i_cq = we * (psi + l * i_od) / rf;
    const double i_d = i_od + i_cd;
    const double i_q = i_oq + i_cq;
    return 1.5 * rc * (i_d * i_d + i_q * i_q) + 1.5 * rf * (i_cd * i_cd + i_cq * i_cq) + p_m;
}

static double motor_loss_W(const plant_params_t *p, int a, double torque_Nm, double speed_radps)
{
    if (p->motor_loss_model == PLANT_LOSS_PMSM) {
        return pmsm_loss_W(p, a, torque_Nm, speed_radps);
    }
    double w = fabs(speed_radps);
    return p->motor_k_cu_W_per_Nm2 * torque_Nm * torque_Nm + p->motor_k_fe_W_per_radps15 * w * sqrt(w) +
           p->motor_k_mech_W_per_radps * w;
}

/* Wheel-side torque over motor-side torque x ratio of the front path: gear
 * and CVT efficiency in the direction of the power flow. The CVT efficiency
 * (eff_peak - drop ln(i)^2) T_in / (T_in + drag) is taken at the CVT input
 * (wheel side) torque, which in regen solves e T_in^2 = T_mi (T_in + drag)
 * for the motor-side torque T_mi = |T_m| i. */
static double cvt_efficiency(const plant_params_t *p)
{
    const double i = p->cvt_ratio;
    const double li = log(i);
    return p->cvt_eff_peak - (i < 1.0 ? p->cvt_drop_underdrive : p->cvt_drop_overdrive) * li * li;
}

/* cvt_efficiency, from the memo while the CVT's parameters are unchanged. */
static double cvt_efficiency_memo(plant_t *pl)
{
    const plant_params_t *p = pl->p;
    plant_memo_t *mo = &pl->memo;
    const double key[4] = {p->cvt_ratio, p->cvt_eff_peak, p->cvt_drop_underdrive, p->cvt_drop_overdrive};
    if (!(mo->cvt_valid && mo->cvt_key[0] == key[0] && mo->cvt_key[1] == key[1] && mo->cvt_key[2] == key[2] &&
          mo->cvt_key[3] == key[3])) {
        mo->cvt_e = cvt_efficiency(p);
        for (int k = 0; k < 4; k++) {
            mo->cvt_key[k] = key[k];
        }
        mo->cvt_valid = true;
    }
    return mo->cvt_e;
}

/* e: cvt_efficiency(p). */
static double front_path_factor(const plant_params_t *p, double e, double torque_Nm, bool motoring)
{
    const double i = p->cvt_ratio;
    const double t_mi = fabs(torque_Nm) * i;
    const double d = p->cvt_drag_torque_Nm;
    if (motoring) {
        return p->gear_eff * (t_mi > 0.0 ? e * t_mi / (t_mi + d) : e);
    }
    if (t_mi <= 0.0) {
        return 1.0 / (p->gear_eff * e);
    }
    const double t_in = (t_mi + sqrt(t_mi * t_mi + 4.0 * e * t_mi * d)) / (2.0 * e);
    return t_in / (t_mi * p->gear_eff);
}

/* DC current (A, + drawn) of an inverter whose motor side takes p_e_W, at
 * bus voltage v_V: root of k_cond I^2 + k_sw |I| - V I + P_e = 0 in the
 * cancellation-free form 2 P / (b + sqrt(b^2 - 4 k_cond P)). */
static inline double inverter_current_A(const plant_params_t *p, double p_e_W, double v_V)
{
    double b = p_e_W >= 0.0 ? v_V - p->inverter_k_sw_W_per_A : v_V + p->inverter_k_sw_W_per_A;
    if (p_e_W == 0.0) {
        return b > 0.0 ? p_e_W : 0.0; /* what the general form gives (its signed zero included), without the root */
    }
    double disc = b * b - 4.0 * p->inverter_k_cond_W_per_A2 * p_e_W;
    if (disc < 0.0) {
        disc = 0.0; /* more power than the bus can deliver: accounting keeps the balance */
    }
    double den = b + sqrt(disc);
    return den > 0.0 ? 2.0 * p_e_W / den : 0.0;
}

/* Largest regen shaft torque whose DC generating current stays within the
 * inverter limit at the present voltage, capped by the envelope. */
/* PMSM: the generating DC current grows with the braking torque up to the
 * maximum-power point; bisect the torque whose current meets the limit. */
static double regen_avail_pmsm(const plant_t *pl, int axle, double t_env, double i_max)
{
    const plant_params_t *p = pl->p;
    const double wm = pl->motor_speed_radps[axle];
    const double s = wm < 0.0 ? 1.0 : -1.0; /* torque sign that brakes */
    double lo = 0.0;
    double hi = t_env;
    if (-inverter_current_A(p, s * hi * wm + motor_loss_W(p, axle, s * hi, wm), pl->battery_voltage_V) <= i_max) {
        return t_env;
    }
    for (int k = 0; k < 40; k++) {
        double mid = 0.5 * (lo + hi);
        double i_gen = -inverter_current_A(p, s * mid * wm + motor_loss_W(p, axle, s * mid, wm), pl->battery_voltage_V);
        if (i_gen <= i_max) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

static double regen_avail(const plant_t *pl, int axle)
{
    const plant_params_t *p = pl->p;
    double w = fabs(pl->motor_speed_radps[axle]);
    double t_env = plant_env_torque_Nm(p, axle, w * RPM_PER_RADPS);
    double i_max = p->inverter_regen_current_max_A;
    if (w < 1e-6 || i_max <= 0.0) {
        return i_max <= 0.0 ? 0.0 : t_env;
    }
    if (p->motor_loss_model == PLANT_LOSS_PMSM) {
        return regen_avail_pmsm(pl, axle, t_env, i_max);
    }
    double p_elec = i_max * pl->battery_voltage_V + p->inverter_k_sw_W_per_A * i_max +
                    p->inverter_k_cond_W_per_A2 * i_max * i_max;
    double c = p->motor_k_fe_W_per_radps15 * w * sqrt(w) + p->motor_k_mech_W_per_radps * w + p_elec;
    double k = p->motor_k_cu_W_per_Nm2;
    double t_i;
    if (k <= 0.0) {
        t_i = c / w;
    } else {
        double disc = w * w - 4.0 * k * c;
        if (disc < 0.0) {
            return t_env; /* the motor cannot generate that much power: envelope rules */
        }
        t_i = (w - sqrt(disc)) / (2.0 * k);
    }
    return t_i < t_env ? t_i : t_env;
}

static double kinetic_rot_J(const plant_t *pl)
{
    double e = 0.0;
    for (int i = 0; i < PLANT_WHEELS; i++) {
        e += 0.5 * wheel_inertia(pl->p, i) * pl->w_radps[i] * pl->w_radps[i];
    }
    return e;
}

static bool params_ok(const plant_params_t *p)
{
    const double pos[] = {p->mass_kg, p->wheelbase_m, p->cg_to_front_m, p->cg_to_rear_m, p->gravity_mps2,
                          p->wheel_radius_m, p->wheel_inertia_kgm2, p->tyre_B, p->tyre_C,
                          p->gear_ratio_front, p->gear_ratio_rear, p->gear_eff, p->cell_capacity_Ah,
                          p->cell_r_charge_ohm, p->cell_r_discharge_ohm, p->abs_valve_tau_s,
                          p->abs_valve_apply_rate_kPa_per_s, p->abs_valve_release_rate_kPa_per_s, p->cell_v_charge_max, p->cell_heat_capacity_J_per_K};
    for (size_t i = 0; i < sizeof pos / sizeof pos[0]; i++) {
        if (!(pos[i] > 0.0) || !isfinite(pos[i])) {
            return false;
        }
    }
    const double nonneg[] = {p->cg_height_m, p->frontal_area_m2, p->drag_coeff, p->air_density_kgpm3,
                             p->rolling_coeff, p->motor_inertia_kgm2, p->motor_tau_s, p->hyd_tau_s,
                             p->hyd_rate_kPa_per_s, p->hyd_pressure_max_kPa, p->hyd_gain_front_N_per_kPa,
                             p->hyd_gain_rear_N_per_kPa, p->motor_k_cu_W_per_Nm2,
                             p->motor_k_fe_W_per_radps15, p->motor_k_mech_W_per_radps,
                             p->inverter_k_sw_W_per_A, p->inverter_k_cond_W_per_A2,
                             p->inverter_regen_current_max_A, p->cell_r_activation_K,
                             p->cell_conductance_W_per_K, p->tyre_fz_nominal_N, p->tyre_relax_length_m};
    for (size_t i = 0; i < sizeof nonneg / sizeof nonneg[0]; i++) {
        if (!(nonneg[i] >= 0.0) || !isfinite(nonneg[i])) {
            return false;
        }
    }
    const double finite[] = {p->tyre_mu_load_slope, p->tyre_k_load_slope, p->tyre_k_load_exp,
                             p->tyre_relax_load_slope, p->tyre_relax_load_exp};
    for (size_t i = 0; i < sizeof finite / sizeof finite[0]; i++) {
        if (!isfinite(finite[i])) {
            return false;
        }
    }
    if (p->motor_loss_model == PLANT_LOSS_PMSM) {
        for (int a = 0; a < PLANT_PMSM_AXLES; a++) {
            if (!(p->pmsm_pole_pairs[a] > 0.0 && p->pmsm_r_c_ohm[a] > 0.0 && p->pmsm_l_H[a] > 0.0 &&
                  p->pmsm_psi_Wb[a] > 0.0 && p->pmsm_r_f0_ohm[a] > 0.0 &&
                  p->pmsm_r_f_slope_ohm_per_radps[a] >= 0.0 && p->pmsm_k_mech_W_per_rpm[a] >= 0.0)) {
                return false;
            }
        }
    } else if (p->motor_loss_model != PLANT_LOSS_EMPIRICAL) {
        return false;
    }
    if (p->cvt_ratio != 0.0 &&
        !(p->cvt_ratio > 0.0 && p->cvt_eff_peak > 0.0 && p->cvt_eff_peak <= 1.0 &&
          p->cvt_drop_underdrive >= 0.0 && p->cvt_drop_overdrive >= 0.0 && p->cvt_drag_torque_Nm >= 0.0)) {
        return false;
    }
    if (!(p->charge_taper_soc > 0.0 && p->charge_taper_soc < p->charge_full_soc && p->charge_full_soc <= 1.0 &&
          p->charge_temp_full_C > p->charge_temp_min_C && isfinite(p->charge_temp_full_C) &&
          isfinite(p->charge_temp_min_C) && p->cell_r_ref_temp_C >= PLANT_BATTERY_TEMP_MIN_C &&
          p->cell_r_ref_temp_C <= PLANT_BATTERY_TEMP_MAX_C)) {
        return false;
    }
    for (int a = 0; a < PLANT_THERMAL_AXLES; a++) {
        if (!(p->motor_heat_capacity_J_per_K[a] > 0.0 && p->motor_thermal_resistance_K_per_W[a] > 0.0 &&
              isfinite(p->motor_heat_capacity_J_per_K[a]) && isfinite(p->motor_thermal_resistance_K_per_W[a]))) {
            return false;
        }
    }
    if (!(p->inverter_heat_capacity_J_per_K > 0.0 && p->inverter_thermal_resistance_K_per_W > 0.0 &&
          isfinite(p->inverter_heat_capacity_J_per_K) && isfinite(p->inverter_thermal_resistance_K_per_W) &&
          p->coolant_temp_C >= PLANT_MOTOR_TEMP_MIN_C && p->coolant_temp_C < p->motor_derate_start_C &&
          p->coolant_temp_C < p->inverter_derate_start_C && p->motor_derate_limit_C > p->motor_derate_start_C &&
          p->inverter_derate_limit_C > p->inverter_derate_start_C && isfinite(p->motor_derate_limit_C) &&
          isfinite(p->inverter_derate_limit_C))) {
        return false;
    }
    return p->gear_eff <= 1.0 && p->cells_series > 0 && p->cells_parallel > 0 &&
           (p->hyd_mode == PLANT_HYD_FIXED || p->hyd_mode == PLANT_HYD_INDEPENDENT);
}

static double thermal_factor(const plant_t *pl, int axle)
{
    const plant_params_t *p = pl->p;
    double fm = thermal_derate(pl->motor_temp_C[axle], p->motor_derate_start_C, p->motor_derate_limit_C);
    double fi = thermal_derate(pl->inverter_temp_C[axle], p->inverter_derate_start_C, p->inverter_derate_limit_C);
    return fm < fi ? fm : fi;
}

static void update_battery_report(plant_t *pl)
{
    const plant_params_t *p = pl->p;
    pl->battery_ocv_V = cell_ocv(p, pl->soc) * (double)p->cells_series;
    pl->battery_voltage_V = pl->battery_ocv_V + pl->battery_current_A * pack_resistance(pl, pl->battery_current_A);
    for (int a = 0; a < PLANT_AXLES; a++) {
        pl->thermal_derate[a] = thermal_factor(pl, a);
        pl->regen_avail_Nm[a] = regen_avail(pl, a) * pl->thermal_derate[a];
    }
}

int plant_init(plant_t *pl, const plant_params_t *p, double v0_mps, double soc0, double mu, double grade_pct)
{
    if (pl == NULL || p == NULL) {
        return PLANT_ERR_NULL;
    }
    if (!params_ok(p) || !(soc0 >= 0.0 && soc0 <= 1.0) || !(mu > 0.0) || !isfinite(mu) ||
        !isfinite(v0_mps) || !isfinite(grade_pct)) {
        return PLANT_ERR_PARAM;
    }
    *pl = (plant_t){0};
    pl->p = p;
    pl->substep_s = PLANT_SUBSTEP_S;
    pl->calm_substep_s = PLANT_CALM_SUBSTEP_S;
    for (int i = 0; i < PLANT_WHEELS; i++) {
        pl->mu[i] = mu;
        pl->w_radps[i] = v0_mps / p->wheel_radius_m;
    }
    pl->grade_rad = atan(grade_pct / 100.0);
    pl->v_mps = v0_mps;
    pl->soc = soc0;
    pl->battery_temp_C = PLANT_BATTERY_TEMP_DEFAULT_C;
    pl->ambient_temp_C = PLANT_BATTERY_TEMP_DEFAULT_C;
    for (int a = 0; a < PLANT_AXLES; a++) {
        pl->motor_speed_radps[a] = gear_ratio(p, a) * v0_mps / p->wheel_radius_m;
        pl->motor_torque_gain[a] = 1.0;
        pl->hyd_pressure_gain[a] = 1.0;
        pl->motor_temp_C[a] = p->coolant_temp_C;
        pl->inverter_temp_C[a] = p->coolant_temp_C;
    }
    double fz_total = p->mass_kg * p->gravity_mps2 * cos(pl->grade_rad);
    for (int i = 0; i < PLANT_WHEELS; i++) {
        double share = axle_of(i) == PLANT_AXLE_FRONT ? p->cg_to_rear_m : p->cg_to_front_m;
        pl->fz_N[i] = 0.5 * fz_total * share / p->wheelbase_m;
    }
    update_battery_report(pl);
    pl->e.ke_trans_init_J = 0.5 * p->mass_kg * v0_mps * v0_mps;
    pl->e.ke_rot_init_J = kinetic_rot_J(pl);
    pl->e.ke_trans_J = pl->e.ke_trans_init_J;
    pl->e.ke_rot_J = pl->e.ke_rot_init_J;
    return PLANT_OK;
}

/* Wheel spin update with the semi-implicit tyre and sticking friction brake.
 * Writes the new speed, the friction torque used and the effective tyre
 * force; returns true when the brake holds the wheel at 0. */
static bool wheel_update(double w, double t_drive, double t_brake_cap, double fx0, double k_w, double a_coef,
                         double r, double *w_new, double *t_fric, double *fx_eff)
{
    double s = w > 0.0 ? 1.0 : (w < 0.0 ? -1.0 : 0.0);
    double tf = s * t_brake_cap;
    double wn = w;
    bool solved = false;
    if (s != 0.0) {
        wn = w + (t_drive - tf - r * fx0) / a_coef;
        solved = wn * s >= 0.0;
    }
    bool held = false;
    if (!solved) {
        double need = t_drive - r * fx0 + a_coef * w; /* friction torque that holds the wheel at 0 */
        if (fabs(need) <= t_brake_cap) {
            wn = 0.0;
            tf = need;
            held = true;
        } else {
            tf = need > 0.0 ? t_brake_cap : -t_brake_cap;
            wn = w + (t_drive - tf - r * fx0) / a_coef;
        }
    }
    *w_new = wn;
    *t_fric = tf;
    *fx_eff = fx0 + k_w * (wn - w);
    return held;
}

typedef plant_substep_k_t substep_k_t;

/* The pressure circuit a (PLANT_AXLE_*) is asked for, kPa: its request
 * (the front one for both in PLANT_HYD_FIXED) through its gain fault, or the
 * driver's master-cylinder pressure in push-through; within 0..max. */
static double circuit_request_kPa(const plant_t *pl, const plant_cmd_t *cmd, int a)
{
    const plant_params_t *p = pl->p;
    const double req = p->hyd_mode == PLANT_HYD_FIXED ? cmd->hyd_pressure_req_kPa[0] : cmd->hyd_pressure_req_kPa[a];
    return cmd->hyd_push_through ? clamp(cmd->driver_mcp_kPa, 0.0, p->hyd_pressure_max_kPa)
                                 : clamp(req * pl->hyd_pressure_gain[a], 0.0, p->hyd_pressure_max_kPa);
}

static void substep(plant_t *pl, const plant_cmd_t *cmd, const substep_k_t *sk)
{
    const double dt = sk->dt;
    const plant_params_t *p = pl->p;
    plant_energy_t *e = &pl->e;
    const double r = p->wheel_radius_m;
    const double m = p->mass_kg;
    const double g = p->gravity_mps2;
    const double cos_t = sk->cos_t;
    const double sin_t = sk->sin_t;

    /* Hydraulics: first-order lag with a rate limit. Push-through opens the
     * isolation valves: the master cylinder feeds both circuits with the
     * driver's pressure, past the modulator (its gain faults do not apply),
     * and the calipers split the force at beta_b. */
    const double alpha_h = sk->alpha_h;
    for (int a = 0; a < PLANT_AXLES; a++) {
        const double req = circuit_request_kPa(pl, cmd, a);
        double dp = clamp((req - pl->hyd_pressure_kPa[a]) * alpha_h, -p->hyd_rate_kPa_per_s * dt,
                          p->hyd_rate_kPa_per_s * dt);
        pl->hyd_pressure_kPa[a] = clamp(pl->hyd_pressure_kPa[a] + dp, 0.0, p->hyd_pressure_max_kPa);
    }
    /* Wheel pressures through the ABS valves. A wheel under slip control
     * follows its cap with the valves' lag, never above its axle's circuit
     * (the inlet valve only admits the circuit's pressure); any other wheel
     * follows its circuit (inlet open). Either way the pressure moves at most
     * the valves' apply rate up and their release rate down per second: no
     * path (ABS entry or exit, push-through, a falling circuit) jumps. */
    double p_app[PLANT_WHEELS];
    const double up_max = p->abs_valve_apply_rate_kPa_per_s * dt;
    const double down_max = p->abs_valve_release_rate_kPa_per_s * dt;
    for (int i = 0; i < PLANT_WHEELS; i++) {
        const double p_axle = pl->hyd_pressure_kPa[axle_of(i)];
        const double p_old = pl->wheel_pressure_kPa[i];
        double p_new;
        if ((cmd->abs_active_mask & (1u << (unsigned)i)) != 0u) {
            double goal = fmin(clamp(cmd->abs_cap_kPa[i], 0.0, p->hyd_pressure_max_kPa), p_axle);
            p_new = p_old + clamp((goal - p_old) * sk->alpha_v, -down_max, up_max);
        } else {
            double dp = p_axle - p_old;
            /* Within the valves' rate the wheel is at its circuit exactly. */
            p_new = dp <= up_max && dp >= -down_max ? p_axle : p_old + clamp(dp, -down_max, up_max);
        }
        pl->wheel_pressure_kPa[i] = clamp(p_new, 0.0, p->hyd_pressure_max_kPa);
        p_app[i] = 0.5 * (p_old + pl->wheel_pressure_kPa[i]);
    }

    /* Motors: lag toward the request, clamped to the envelope and the inverter's regen limit. */
    const double alpha_m = sk->alpha_m;
    double t_axle_wheel[PLANT_AXLES];
    double factor[PLANT_AXLES];
    bool declutched[PLANT_AXLES];
    double t_app[PLANT_AXLES];
    double rotor_factor[PLANT_AXLES]; /* the gear's factor for the rotor's inertia torque, wheel side over motor side */
    for (int a = 0; a < PLANT_AXLES; a++) {
        double wm = pl->motor_speed_radps[a];
        double env = env_torque_hint_Nm(p, a, wm * RPM_PER_RADPS, &pl->memo.env_segment[a]);
        double req = clamp(cmd->motor_torque_req_Nm[a], -env, env);
        if (req * wm < 0.0 && fabs(req) > pl->regen_avail_Nm[a]) {
            req = req < 0.0 ? -pl->regen_avail_Nm[a] : pl->regen_avail_Nm[a];
        }
        req = clamp(req * pl->motor_torque_gain[a], -env, env);
        const double t_start = pl->motor_torque_Nm[a];
        double t = pl->motor_torque_Nm[a] + (req - pl->motor_torque_Nm[a]) * alpha_m;
        pl->motor_torque_Nm[a] = clamp(t, -env, env);
        /* A hot inverter limits its generating current whatever it is asked
         * (a motor gain fault included): regen stays within the derated envelope. */
        if (pl->thermal_derate[a] < 1.0 && pl->motor_torque_Nm[a] * wm < 0.0) {
            double cap = env * pl->thermal_derate[a];
            pl->motor_torque_Nm[a] = clamp(pl->motor_torque_Nm[a], -cap, cap);
        }
        /* The CVT path has a clutch (Yang 2020 Fig. 5): with no torque asked
         * and the torque decayed, it opens and the idle ISG and CVT cost nothing. */
        declutched[a] = a == PLANT_AXLE_FRONT && p->cvt_ratio > 0.0 && req == 0.0 &&
                        fabs(pl->motor_torque_Nm[a]) < PLANT_CLUTCH_OPEN_NM;
        if (declutched[a]) {
            pl->motor_torque_Nm[a] = 0.0;
        }
        /* Gear loss sides with the power flow: motoring loses on the way out, regen on the way in. */
        t_app[a] = 0.5 * (t_start + pl->motor_torque_Nm[a]);
        const bool motoring = t_app[a] * wm >= 0.0;
        if (a == PLANT_AXLE_FRONT && p->cvt_ratio > 0.0) {
            factor[a] = front_path_factor(p, cvt_efficiency_memo(pl), t_app[a], motoring);
        } else {
            factor[a] = motoring ? p->gear_eff : 1.0 / p->gear_eff;
        }
        t_axle_wheel[a] = t_app[a] * gear_ratio(p, a) * factor[a];
        /* The rotor sits on the motor side: the gear carries the motor's
         * torque less the rotor's inertia torque, t_app - J_m G dw/dt, and
         * that net torque's power direction sets the gear's efficiency for the
         * rotor's share (judged with the last substep's wheel acceleration).
         * The rotor's share passes the path's proportional efficiency, not the
         * CVT's drag, which front_path_factor already charges to the motor's
         * torque. An open clutch keeps the idle rotor geared, without loss. */
        const double t_net_Nm =
            t_app[a] - p->motor_inertia_kgm2 * gear_ratio(p, a) * pl->axle_wheel_accel_radps2[a];
        const double eff_lin = (a == PLANT_AXLE_FRONT && p->cvt_ratio > 0.0)
                                   ? p->gear_eff * cvt_efficiency_memo(pl) : p->gear_eff;
        rotor_factor[a] = declutched[a] ? 1.0 : (t_net_Nm * wm >= 0.0 ? eff_lin : 1.0 / eff_lin);
    }

    /* Normal loads with the last substep's acceleration (eq. 4, plus grade). */
    double fz_front = m * (g * cos_t * p->cg_to_rear_m - (pl->accel_mps2 + g * sin_t) * p->cg_height_m) /
                      p->wheelbase_m;
    fz_front = clamp(fz_front, 0.0, m * g * cos_t);
    double fz_axle[PLANT_AXLES] = {fz_front, m * g * cos_t - fz_front};

    double v = pl->v_mps;
    double vd = fabs(v) > PLANT_V_FLOOR_MPS ? fabs(v) : PLANT_V_FLOOR_MPS;
    double w_mid[PLANT_WHEELS];
    double fx_sum = 0.0;
    double d_ke_rot = 0.0; /* J over this substep */
    double t_drv[PLANT_WHEELS];
    /* The tyre force is linearised in the body speed too: each wheel is
     * first solved at the body speed v, then the body's change dv over the
     * substep is solved implicitly with the wheels' response to it (a free
     * wheel follows part of it, a held one none), and the wheels are solved
     * again with their tyre force at v + dv. Without this the slip lags the
     * body by a substep (a car braking at 2 m/s^2 in 5 ms substeps loses 15 %
     * of its slip loss) and, at low speed, the body's tyre feedback is
     * explicit. */
    double fx0_w[PLANT_WHEELS];
    double k_w_w[PLANT_WHEELS];
    double a_coef_w[PLANT_WHEELS];
    double cap_w[PLANT_WHEELS];
    double k[PLANT_WHEELS];
    double d_ke_rotor_J[PLANT_WHEELS];  /* the change of the wheel's half-rotor's kinetic energy */
    double fx1_sum_N = 0.0;
    double dfx_ddv_N_per_mps = 0.0; /* d(sum fx)/d(dv) with the wheels' response */
    /* The tyre at each axle's wheel load (both wheels of an axle carry half
     * of it): the force follows the transient slip k', which moves the share
     * lam of the way to the wheel's slip k over the substep, so the force's
     * sensitivity to the wheel's and the body's speed is lam times the slip's. */
    double peak_share[PLANT_AXLES];
    double b_load[PLANT_AXLES];
    double lam[PLANT_AXLES];
    for (int a = 0; a < PLANT_AXLES; a++) {
        tyre_at_load(p, pl->tyre_model, 0.5 * fz_axle[a], vd, dt, &peak_share[a], &b_load[a], &lam[a]);
    }
    for (int i = 0; i < PLANT_WHEELS; i++) {
        int a = axle_of(i);
        double w = pl->w_radps[i];
        double fz = 0.5 * fz_axle[a];
        double d = pl->mu[i] * fz * peak_share[a];
        k[i] = (w * r - v) / vd;
        const double k_tyre = lam[a] == 1.0 ? k[i] : pl->slip_tyre[i] + lam[a] * (k[i] - pl->slip_tyre[i]);
        double mf, mf_slope;
        magic_formula_memo(pl, i, k_tyre, b_load[a], &mf, &mf_slope);
        fx0_w[i] = d * mf;
        double k_w = d * mf_slope * lam[a] * r / vd;
        if (k_w < 0.0) {
            k_w = 0.0; /* past the peak the slope is destabilising: keep that part explicit */
        }
        k_w_w[i] = k_w;
        /* the wheel's inertia in its dynamics, the rotor's share behind the gear */
        const double jw_dyn_per_dt = sk->wheel_per_dt[i] + rotor_factor[a] * sk->rotor_per_dt[i];
        a_coef_w[i] = jw_dyn_per_dt + r * k_w;
        cap_w[i] = 0.5 * p_app[i] * hyd_gain(p, a) * r;
        t_drv[i] = 0.5 * t_axle_wheel[a];
        double wn, tf, fx;
        const bool held = wheel_update(w, t_drv[i], cap_w[i], fx0_w[i], k_w, a_coef_w[i], r, &wn, &tf, &fx);
        fx1_sum_N += fx;
        dfx_ddv_N_per_mps += (k_w / r) * (held ? 1.0 : jw_dyn_per_dt / a_coef_w[i]);
    }
    const double f_aero = 0.5 * p->air_density_kgpm3 * p->drag_coeff * p->frontal_area_m2 * v * fabs(v);
    const double f_roll = p->rolling_coeff * m * g * cos_t * clamp(v / PLANT_V_ROLL_MPS, -1.0, 1.0);
    const double f_grade = m * g * sin_t;
    const double dv_mps = (fx1_sum_N - f_aero - f_roll - f_grade) * dt / (m + dfx_ddv_N_per_mps * dt);
    double dw_sum[PLANT_AXLES] = {0.0, 0.0};
    for (int i = 0; i < PLANT_WHEELS; i++) {
        int a = axle_of(i);
        double w = pl->w_radps[i];
        double fz = 0.5 * fz_axle[a];
        double k_w = k_w_w[i];
        double jw = sk->jw[i];
        double wn, tf, fx;
        wheel_update(w, t_drv[i], cap_w[i], fx0_w[i] - (k_w / r) * dv_mps, k_w, a_coef_w[i], r, &wn, &tf, &fx);
        w_mid[i] = 0.5 * (w + wn);
        d_ke_rot += 0.5 * jw * (wn * wn - w * w);
        d_ke_rotor_J[i] = 0.5 * sk->rotor_per_dt[i] * dt * (wn * wn - w * w);
        dw_sum[a] += wn - w;
        pl->w_radps[i] = wn;
        pl->brake_torque_Nm[i] = tf;
        pl->fx_N[i] = fx;
        pl->fz_N[i] = fz;
        pl->slip[i] = k[i];
        fx_sum += fx;
        e->friction_brake_J += tf * w_mid[i] * dt;
    }

    /* Body: with the forces the wheels were solved with (dv again unless a
     * wheel changed between rolling and held in the second solve). */
    double acc = (fx_sum - f_aero - f_roll - f_grade) / m;
    double v_new = v + acc * dt;
    double v_mid = 0.5 * (v + v_new);
    pl->v_mps = v_new;
    pl->accel_mps2 = acc;
    pl->x_m += v_mid * dt;
    e->aero_J += f_aero * v_mid * dt;
    e->rolling_J += f_roll * v_mid * dt;
    e->grade_J += f_grade * v_mid * dt;
    for (int i = 0; i < PLANT_WHEELS; i++) {
        /* the patch force's work on the slip speed: the tyre's slip loss and
         * the change of its carcass's elastic energy (the relaxation's) */
        e->tyre_slip_J += pl->fx_N[i] * (r * w_mid[i] - v_mid) * dt;
        if (pl->tyre_model == PLANT_TYRE_MF52) {
            const double k_end = (pl->w_radps[i] * r - v_new) / vd;
            pl->slip_tyre[i] += lam[axle_of(i)] * (k_end - pl->slip_tyre[i]);
        }
    }
    const double w_patch = fx_sum * v_mid * dt;
    e->patch_braking_J += positive_part(-w_patch);
    e->wheel_braking_J += positive_part(-(w_patch + d_ke_rot));

    /* Motors, gears and inverters with the mid-substep motor speed. */
    double p_e[PLANT_AXLES];
    double motor_loss[PLANT_AXLES];
    for (int a = 0; a < PLANT_AXLES; a++) {
        double wm_mid = gear_ratio(p, a) * 0.5 * (w_mid[2 * a] + w_mid[2 * a + 1]);
        double t = t_app[a];
        double p_shaft = t * wm_mid;
        double loss = declutched[a] ? 0.0 : motor_loss_W(p, a, t, wm_mid);
        /* The motor's torque passes the gear with factor[a]; the rotor's
         * inertia torque with rotor_factor[a]: the wheels took the rotor's
         * kinetic energy change times rotor_factor, the rotor gave it once. */
        const double d_ke_rotor_axle_J = d_ke_rotor_J[2 * a] + d_ke_rotor_J[2 * a + 1];
        const double rotor_gear_loss_J = (rotor_factor[a] - 1.0) * d_ke_rotor_axle_J;
        e->gear_loss_J += p_shaft * (1.0 - factor[a]) * dt + rotor_gear_loss_J;
        e->rotor_gear_loss_J += rotor_gear_loss_J;
        pl->axle_wheel_accel_radps2[a] = 0.5 * dw_sum[a] / dt;
        e->motor_loss_J += loss * dt;
        motor_loss[a] = loss;
        p_e[a] = p_shaft + loss;
        pl->motor_power_W[a] = p_e[a];
        pl->motor_speed_radps[a] = gear_ratio(p, a) * 0.5 * (pl->w_radps[2 * a] + pl->w_radps[2 * a + 1]);
    }

    /* Battery: solve bus voltage and currents together. */
    double ocv = cell_ocv(p, pl->soc) * (double)p->cells_series;
    double v_bus = pl->battery_voltage_V;
    double i_inv[PLANT_AXLES] = {0.0, 0.0};
    double i_batt = 0.0;
    const double r_factor = pack_r_factor(pl);
    const double r_pack_charge_ohm = pack_resistance_f(p, r_factor, 1.0);
    const double r_pack_discharge_ohm = pack_resistance_f(p, r_factor, -1.0);
    for (int it = 0; it < BATTERY_ITERATIONS; it++) {
        i_batt = 0.0;
        for (int a = 0; a < PLANT_AXLES; a++) {
            i_inv[a] = inverter_current_A(p, p_e[a], v_bus);
            i_batt -= i_inv[a];
        }
        double v_next = ocv + i_batt * (i_batt > 0.0 ? r_pack_charge_ohm : r_pack_discharge_ohm);
        if (it == BATTERY_ITERATIONS - 1) {
            break; /* keep the voltage the currents were solved with: exact accounting */
        }
        if (same_bits(v_next, v_bus)) {
            break; /* a fixed point: every further iteration would give these same bits */
        }
        v_bus = v_next;
    }
    double p_term_in = v_bus * i_batt;
    double p_chem_in = ocv * i_batt;
    for (int a = 0; a < PLANT_AXLES; a++) {
        const double inv_loss_W = v_bus * i_inv[a] - p_e[a];
        e->inverter_loss_J += inv_loss_W * dt;
        pl->inverter_current_A[a] = i_inv[a];
        pl->motor_temp_C[a] = thermal_step_C(pl->motor_temp_C[a], motor_loss[a], p->coolant_temp_C,
                                             p->motor_thermal_resistance_K_per_W[a], sk->decay_motor[a]);
        pl->inverter_temp_C[a] = thermal_step_C(pl->inverter_temp_C[a], inv_loss_W, p->coolant_temp_C,
                                                p->inverter_thermal_resistance_K_per_W, sk->decay_inverter);
    }
    e->battery_loss_J += (p_term_in - p_chem_in) * dt;
    if (p_chem_in >= 0.0) {
        e->chem_in_J += p_chem_in * dt;
    } else {
        e->chem_out_J -= p_chem_in * dt;
    }
    e->terminal_in_J += p_term_in * dt;
    if (p_term_in > 0.0) {
        e->terminal_charge_J += p_term_in * dt;
    }
    pl->battery_current_A = i_batt;
    /* The clamp is a backstop: the BMS's acceptance is 0 at full, so only a
     * controller ignoring it could push the charge past 1. */
    pl->soc = clamp(pl->soc + i_batt * dt / (p->cell_capacity_Ah * 3600.0 * (double)p->cells_parallel), 0.0, 1.0);
    /* Lumped pack: all the I^2 R loss heats it, conductance to ambient cools it. */
    double cells = (double)p->cells_series * (double)p->cells_parallel;
    pl->battery_temp_C += ((p_term_in - p_chem_in) - cells * p->cell_conductance_W_per_K *
                           (pl->battery_temp_C - pl->ambient_temp_C)) * dt / (cells * p->cell_heat_capacity_J_per_K);
    pl->battery_voltage_V = v_bus;
    pl->time_s += dt;

    /* The actuators' force at the wheels: the brakes and the motor's torque
     * through the gear. The rotor's inertia torque, and the gear's loss on it
     * (e->rotor_gear_loss_J), are the wheel assembly's dynamics, as the
     * wheel's own inertia is. */
    for (int a = 0; a < PLANT_AXLES; a++) {
        double f = 0.0;
        for (int i = 2 * a; i < 2 * a + 2; i++) {
            f += (pl->brake_torque_Nm[i] - t_drv[i]) / r;
        }
        pl->axle_brake_force_N[a] = f;
    }
}

int plant_set_tyre_model(plant_t *pl, int model)
{
    if (pl == NULL || pl->p == NULL) {
        return PLANT_ERR_NULL;
    }
    if (model == PLANT_TYRE_MAGIC) {
        pl->tyre_model = model;
        return PLANT_OK;
    }
    if (model != PLANT_TYRE_MF52 || !(pl->p->tyre_fz_nominal_N > 0.0) || !(pl->p->tyre_relax_length_m > 0.0)) {
        return PLANT_ERR_PARAM;
    }
    pl->tyre_model = model;
    return PLANT_OK;
}

int plant_set_substep(plant_t *pl, double substep_s)
{
    if (pl == NULL) {
        return PLANT_ERR_NULL;
    }
    if (!(substep_s > 0.0 && substep_s <= PLANT_SUBSTEP_MAX_S)) {
        return PLANT_ERR_PARAM;
    }
    pl->substep_s = substep_s;
    pl->calm_substep_s = substep_s;
    return PLANT_OK;
}

/* The substep factors for substep dt, from the memo's slot (PLANT_MEMO_K_FINE
 * or PLANT_MEMO_K_CALM) while dt and the parameters they depend on are
 * unchanged. */
static const substep_k_t *substep_constants(plant_t *pl, double dt, int slot)
{
    const plant_params_t *p = pl->p;
    plant_memo_t *mo = &pl->memo;
    const double key[PLANT_MEMO_K_KEYS] = {dt,
                                           p->hyd_tau_s,
                                           p->abs_valve_tau_s,
                                           p->motor_tau_s,
                                           pl->grade_rad,
                                           p->motor_thermal_resistance_K_per_W[0],
                                           p->motor_heat_capacity_J_per_K[0],
                                           p->motor_thermal_resistance_K_per_W[1],
                                           p->motor_heat_capacity_J_per_K[1],
                                           p->inverter_thermal_resistance_K_per_W,
                                           p->inverter_heat_capacity_J_per_K,
                                           p->wheel_inertia_kgm2,
                                           p->motor_inertia_kgm2,
                                           p->gear_ratio_front,
                                           p->gear_ratio_rear};
    _Static_assert(PLANT_AXLES == 2, "one key pair per motor");
    bool hit = mo->k_valid[slot];
    for (int i = 0; i < PLANT_MEMO_K_KEYS && hit; i++) {
        hit = mo->k_key[slot][i] == key[i];
    }
    if (hit) {
        return &mo->k[slot];
    }
    substep_k_t *sk = &mo->k[slot];
    sk->dt = dt;
    sk->alpha_h = p->hyd_tau_s > 0.0 ? 1.0 - exp(-sk->dt / p->hyd_tau_s) : 1.0;
    sk->alpha_v = 1.0 - exp(-sk->dt / p->abs_valve_tau_s);
    sk->alpha_m = p->motor_tau_s > 0.0 ? 1.0 - exp(-sk->dt / p->motor_tau_s) : 1.0;
    sk->cos_t = cos(pl->grade_rad);
    sk->sin_t = sin(pl->grade_rad);
    for (int a = 0; a < PLANT_AXLES; a++) {
        sk->decay_motor[a] = thermal_decay(sk->dt, p->motor_thermal_resistance_K_per_W[a], p->motor_heat_capacity_J_per_K[a]);
    }
    sk->decay_inverter = thermal_decay(sk->dt, p->inverter_thermal_resistance_K_per_W, p->inverter_heat_capacity_J_per_K);
    for (int i = 0; i < PLANT_WHEELS; i++) {
        const double g_ratio = gear_ratio(p, axle_of(i));
        sk->jw[i] = wheel_inertia(p, i);
        sk->wheel_per_dt[i] = p->wheel_inertia_kgm2 / dt;
        sk->rotor_per_dt[i] = 0.5 * p->motor_inertia_kgm2 * g_ratio * g_ratio / dt;
    }
    for (int i = 0; i < PLANT_MEMO_K_KEYS; i++) {
        mo->k_key[slot][i] = key[i];
    }
    mo->k_valid[slot] = true;
    return sk;
}

/* The state's part of a calm tick: every wheel's slip within
 * PLANT_CALM_SLIP, no motor near the envelope's cut-off. */
static bool state_is_calm(const plant_t *pl)
{
    const double vd = fmax(fabs(pl->v_mps), PLANT_V_FLOOR_MPS);
    const double slip_speed_max_mps = PLANT_CALM_SLIP * vd; /* |w r - v| <= slip x vd, without a division */
    bool calm = true;
    for (int i = 0; i < PLANT_WHEELS; i++) {
        calm = calm && fabs(pl->w_radps[i] * pl->p->wheel_radius_m - pl->v_mps) <= slip_speed_max_mps &&
               (pl->tyre_model != PLANT_TYRE_MF52 || fabs(pl->slip_tyre[i]) <= PLANT_CALM_SLIP);
    }
    /* The envelope ends in a cut (no torque above its last speed): a motor
     * near it is a speed limiter, stepped finely. */
    const double rpm_max = PLANT_CALM_ENV_END_SHARE * pl->p->env_speed_rpm[PLANT_ENV_POINTS - 1];
    for (int a = 0; a < PLANT_AXLES; a++) {
        calm = calm && fabs(pl->motor_speed_radps[a]) * RPM_PER_RADPS <= rpm_max;
    }
    return calm;
}

bool plant_tick_is_calm(const plant_t *pl, const plant_cmd_t *cmd)
{
    if (cmd->abs_active_mask != 0u || !state_is_calm(pl)) {
        return false;
    }
    /* A brake being applied or released changes the wheels' torque faster
     * than their slip settles (a few ms): only settled hydraulics are calm. */
    bool settled = true;
    for (int a = 0; a < PLANT_AXLES; a++) {
        settled = settled && fabs(circuit_request_kPa(pl, cmd, a) - pl->hyd_pressure_kPa[a]) <= PLANT_CALM_DP_KPA;
    }
    for (int i = 0; i < PLANT_WHEELS; i++) {
        settled = settled && fabs(pl->wheel_pressure_kPa[i] - pl->hyd_pressure_kPa[axle_of(i)]) <= PLANT_CALM_DP_KPA;
    }
    return settled;
}

/* Advance dt_s in whole substeps of at most substep_s, with the factors of memo slot. */
static void substeps(plant_t *pl, const plant_cmd_t *cmd, double dt_s, double substep_s, int slot)
{
    const int n = (int)fmax(1.0, ceil(dt_s / substep_s - 1e-9));
    const substep_k_t *sk = substep_constants(pl, dt_s / (double)n, slot);
    for (int i = 0; i < n; i++) {
        substep(pl, cmd, sk);
    }
}

int plant_step(plant_t *pl, const plant_cmd_t *cmd, double dt_s)
{
    if (pl == NULL || cmd == NULL || pl->p == NULL) {
        return PLANT_ERR_NULL;
    }
    mf_memo_check_tyre(pl);
    bool done = false;
    if (pl->calm_substep_s > pl->substep_s && plant_tick_is_calm(pl, cmd)) {
        /* One calm substep, kept only if the tick ends calm too (a brake
         * applied hard enough to pass the slip limit within the tick, a motor
         * reaching its cut-off): else the tick is taken again finely. */
        const plant_t before = *pl; /* to roll back to */
        substeps(pl, cmd, dt_s, pl->calm_substep_s, PLANT_MEMO_K_CALM);
        done = state_is_calm(pl);
        if (!done) {
            *pl = before; /* memos included: they only ever hold what their keys give */
        }
    }
    if (!done) {
        substeps(pl, cmd, dt_s, pl->substep_s, PLANT_MEMO_K_FINE);
    }
    pl->e.ke_trans_J = 0.5 * pl->p->mass_kg * pl->v_mps * pl->v_mps;
    pl->e.ke_rot_J = kinetic_rot_J(pl);
    update_battery_report(pl);
    return PLANT_OK;
}

int plant_set_battery_temp(plant_t *pl, double temp_C)
{
    if (pl == NULL || pl->p == NULL) {
        return PLANT_ERR_NULL;
    }
    if (!(temp_C >= PLANT_BATTERY_TEMP_MIN_C && temp_C <= PLANT_BATTERY_TEMP_MAX_C)) {
        return PLANT_ERR_PARAM;
    }
    pl->battery_temp_C = temp_C;
    pl->ambient_temp_C = temp_C;
    update_battery_report(pl);
    return PLANT_OK;
}

int plant_set_motor_temp(plant_t *pl, double temp_C)
{
    if (pl == NULL || pl->p == NULL) {
        return PLANT_ERR_NULL;
    }
    if (!(temp_C >= PLANT_MOTOR_TEMP_MIN_C && temp_C <= PLANT_MOTOR_TEMP_MAX_C)) {
        return PLANT_ERR_PARAM;
    }
    for (int a = 0; a < PLANT_AXLES; a++) {
        pl->motor_temp_C[a] = temp_C;
        pl->inverter_temp_C[a] = temp_C;
    }
    update_battery_report(pl);
    return PLANT_OK;
}

void plant_bms_limits(const plant_t *pl, double *current_A, double *power_W)
{
    const plant_params_t *p = pl->p;
    double ocv_cell = cell_ocv(p, pl->soc);
    /* The current at which the cell reaches its charge cut-off, and the
     * derated current cap: whichever is lower. */
    const double r_factor = pack_r_factor_const(pl);
    double i_cell = (p->cell_v_charge_max - ocv_cell) / (p->cell_r_charge_ohm * r_factor);
    double i_cap = p->cell_charge_current_max_A * plant_charge_derate(p, pl->soc, pl->battery_temp_C);
    if (i_cell > i_cap) {
        i_cell = i_cap;
    }
    if (i_cell < 0.0) {
        i_cell = 0.0;
    }
    double i_pack = i_cell * (double)p->cells_parallel;
    double v_at_limit = pl->battery_ocv_V + i_pack * pack_resistance_f(p, r_factor, 1.0);
    *current_A = i_pack;
    *power_W = i_pack * v_at_limit;
}

double plant_motor_loss_W(const plant_params_t *p, int axle, double torque_Nm, double speed_radps)
{
    return motor_loss_W(p, axle, torque_Nm, speed_radps);
}

double plant_inverter_current_A(const plant_params_t *p, double p_e_W, double v_V)
{
    return inverter_current_A(p, p_e_W, v_V);
}

double plant_path_factor(const plant_params_t *p, int axle, double torque_Nm, bool motoring)
{
    if (axle == PLANT_AXLE_FRONT && p->cvt_ratio > 0.0) {
        return front_path_factor(p, cvt_efficiency(p), torque_Nm, motoring);
    }
    return motoring ? p->gear_eff : 1.0 / p->gear_eff;
}

double plant_regen_torque_for_wheel_Nm(const plant_params_t *p, int axle, double wheel_torque_Nm)
{
    const double tw = fabs(wheel_torque_Nm);
    if (axle == PLANT_AXLE_FRONT && p->cvt_ratio > 0.0) {
        /* Inverse of front_path_factor in regen: CVT input torque, then
         * e T_in^2 / (T_in + drag) at the motor side, / ratio. */
        const double i = p->cvt_ratio;
        const double li = log(i);
        const double e = p->cvt_eff_peak - (i < 1.0 ? p->cvt_drop_underdrive : p->cvt_drop_overdrive) * li * li;
        const double t_in = tw * p->gear_eff / (p->gear_ratio_front / i);
        return t_in > 0.0 ? e * t_in * t_in / (t_in + p->cvt_drag_torque_Nm) / i : 0.0;
    }
    return tw * p->gear_eff / gear_ratio(p, axle);
}

double plant_energy_residual_J(const plant_t *pl)
{
    const plant_energy_t *e = &pl->e;
    return e->ke_trans_init_J + e->ke_rot_init_J + e->chem_out_J - e->chem_in_J - e->battery_loss_J -
           e->inverter_loss_J - e->motor_loss_J - e->gear_loss_J - e->friction_brake_J - e->tyre_slip_J -
           e->aero_J - e->rolling_J - e->grade_J - e->ke_trans_J - e->ke_rot_J;
}

void plant_set_grade_pct(plant_t *pl, double grade_pct)
{
    pl->grade_rad = atan(grade_pct / 100.0);
}
