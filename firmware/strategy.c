/* SPDX-License-Identifier: MIT */
#include "strategy.h"

#include <stddef.h>

#include "fxp.h"
#include "limit.h"
#include "mode.h"

int32_t strategy_q_rear_q15(const brake_calib_t *calib, int32_t speed_mmps, int32_t force_N)
{
    const int32_t q = fxp_interp2d_i32(calib->eff_q_speed_mmps, CALIB_Q_SPEED_POINTS, calib->eff_q_force_N,
                                       CALIB_Q_FORCE_POINTS, calib->eff_q_rear_q15, speed_mmps, force_N);
    return fxp_clamp_i32(q, 0, FXP_Q15_ONE);
}

/* Largest adhesion utilisation (Q15) of an axle at z by the R13-H
 * minimum-braking line: 0.20 + max(0, z - 0.10) / coeff. */
static int64_t r13h_k_max_q15(const brake_calib_t *calib, int32_t z)
{
    const int32_t coeff = fxp_max_i32((int32_t)calib->r13h_k_coeff_q15, 1);
    /* z <= 1.0, so over x 1.0 <= 2^30: a 32-bit division (called many
     * times a tick through the guard) */
    const int32_t over = fxp_clamp_i32(z - STRATEGY_R13H_Z_MIN_q15, 0, FXP_Q15_ONE);
    const int32_t above_q15 = (over * FXP_Q15_ONE) / coeff;
    return STRATEGY_R13H_K_MIN_q15 + (int64_t)above_q15;
}

int32_t strategy_front_max_N(const brake_calib_t *calib, int32_t z_q15)
{
    const int32_t z = fxp_clamp_i32(z_q15, 0, FXP_Q15_ONE);
    const int64_t s_q15 = distrib_curve_i_front_share_q15(calib, z);
    /* G k s: two Q15 factors, shifted out together (floor). */
    return fxp_sat_i32(((int64_t)calib->weight_N * r13h_k_max_q15(calib, z) * s_q15) >> (2 * FXP_Q15_SHIFT));
}

bool strategy_r13h_allowed(const brake_calib_t *calib)
{
    return calib->rear_limit == CALIB_REAR_LIMIT_R13H && calib->strategy == CALIB_STRATEGY_EFFICIENCY;
}

bool strategy_r13h_in_force(const brake_calib_t *calib, bool rear_curve_i)
{
    return !rear_curve_i && strategy_r13h_allowed(calib);
}

/* The planned line at z (z < 0.15), without the taper: G k (1 - s) less
 * the design margin; rear_load_q15 = 1 - s(z). */
static int32_t planned_line_N(const brake_calib_t *calib, int32_t z, int64_t rear_load_q15)
{
    const int32_t line_N = fxp_sat_i32(((int64_t)calib->weight_N * r13h_k_max_q15(calib, z) * rear_load_q15) >>
                                       (2 * FXP_Q15_SHIFT));
    /* Planned inside the line by STRATEGY_R13H_MARGIN_PERMILLE (rounded up),
     * so the applied rear stays within it despite the applied-force
     * observer's model of the actuators (applied.h). */
    int32_t margin_N;
    if (line_N <= (INT32_MAX - STRATEGY_PERMILLE) / STRATEGY_R13H_MARGIN_PERMILLE) {
        /* the same quotient in 32 bits (a division by a constant) */
        margin_N = ((line_N * STRATEGY_R13H_MARGIN_PERMILLE) + (STRATEGY_PERMILLE - 1)) / STRATEGY_PERMILLE;
    } else {
        margin_N = (int32_t)((((int64_t)line_N * STRATEGY_R13H_MARGIN_PERMILLE) + (STRATEGY_PERMILLE - 1)) /
                             STRATEGY_PERMILLE);
    }
    return line_N - margin_N;
}

int32_t strategy_rear_r13h_line_N(const brake_calib_t *calib, int32_t z_q15)
{
    const int32_t z = fxp_clamp_i32(z_q15, 0, FXP_Q15_ONE);
    if (!strategy_r13h_allowed(calib) || z >= STRATEGY_R13H_Z_ORDER_q15) {
        return 0;
    }
    return planned_line_N(calib, z, (int64_t)FXP_Q15_ONE - distrib_curve_i_front_share_q15(calib, z));
}

int32_t strategy_rear_r13h_max_N(const brake_calib_t *calib, int32_t z_q15)
{
    const int32_t z = fxp_clamp_i32(z_q15, 0, FXP_Q15_ONE);
    if (!strategy_r13h_allowed(calib) || z >= STRATEGY_R13H_Z_ORDER_q15 || z >= (int32_t)calib->r13h_z_end_q15) {
        return 0;
    }
    const int64_t rear_load_q15 = FXP_Q15_ONE - distrib_curve_i_front_share_q15(calib, z);
    const int32_t planned_N = planned_line_N(calib, z, rear_load_q15);
    /* From the line's knee (z 0.10) to the allowance's end the part above
     * curve I tapers linearly to nothing, so a strength that moves a little
     * (a hand-over's over-braking) moves the allowance a little: a cliff at
     * the end would cut the rear at once and hand it back, over and over. */
    const int32_t z_end = (int32_t)calib->r13h_z_end_q15;
    if (z <= STRATEGY_R13H_Z_MIN_q15) {
        return planned_N;
    }
    const int32_t curve_i_N = fxp_sat_i32(((int64_t)calib->weight_N * z * rear_load_q15) >> (2 * FXP_Q15_SHIFT));
    const int32_t above_N = fxp_clamp_i32(planned_N - curve_i_N, 0, STRATEGY_R13H_ABOVE_MAX_N);
    /* above_N < 2^16 and z_end - z < 2^15: a 32-bit product and division */
    return curve_i_N + ((above_N * (z_end - z)) / (z_end - STRATEGY_R13H_Z_MIN_q15));
}

int32_t strategy_fade_q15(const brake_calib_t *calib, int32_t z_q15)
{
    const int32_t z0 = calib->eff_z_fade_q15;
    const int32_t z1 = calib->z_emergency_on_q15;
    if (z_q15 <= z0) {
        return FXP_Q15_ONE;
    }
    if (z_q15 >= z1) {
        return 0;
    }
    return fxp_lerp_i32(z0, z1, FXP_Q15_ONE, 0, z_q15);
}

void strategy_ideal_motor_first(int32_t force_N, int32_t front_share_q15, int32_t reg_max_front_N,
                                int32_t reg_max_rear_N, distrib_t *out)
{
    if (out == NULL) {
        return;
    }
    *out = (distrib_t){0};
    const int32_t f = fxp_max_i32(force_N, 0);
    const int32_t s = fxp_clamp_i32(front_share_q15, 0, FXP_Q15_ONE);
    const int32_t f_ri = fxp_q15_mul_floor_pos(f, FXP_Q15_ONE - s);
    const int32_t f_fi = f - f_ri;
    out->curve_i_front_N = f_fi;
    out->curve_i_rear_N = f_ri;
    out->reg_front_N = fxp_clamp_i32(reg_max_front_N, 0, f_fi);
    out->reg_rear_N = fxp_clamp_i32(reg_max_rear_N, 0, f_ri);
    out->hyd_front_N = f_fi - out->reg_front_N;
    out->hyd_rear_N = f_ri - out->reg_rear_N;
    if (f == 0) {
        out->case_id = DISTRIB_CASE_ZERO;
    } else {
        out->case_id = (out->hyd_front_N + out->hyd_rear_N == 0) ? DISTRIB_CASE_1 : DISTRIB_CASE_2_1;
    }
}

/* Rear share of the planned hydraulic forces, rounded down (toward the
 * front); 0 when none is planned, so a slew gap is made up at the front. */
static int32_t hyd_rear_share_q15(const distrib_t *d)
{
    const int64_t sum = (int64_t)d->hyd_front_N + d->hyd_rear_N;
    if (sum <= 0) {
        return 0;
    }
    return (int32_t)(((int64_t)d->hyd_rear_N * FXP_Q15_ONE) / sum);
}

/* Yang 2020 eqs. 31-32 with the R13-H guard: rear = q F kept within
 * [F - front_max, rear_max] (rear_max wins if both cannot hold; rear_max is
 * F_RI, or the R13-H rear allowance if larger), each motor capped
 * by its availability with the shortfall moved to the other motor inside
 * its own guard, the rest hydraulic (front only when independent). */
static void efficiency_split(const brake_calib_t *c, int32_t z_q15, int32_t f, int32_t s, int32_t speed_mmps,
                             int32_t avail_f, int32_t avail_r, bool rear_curve_i, distrib_t *out)
{
    *out = (distrib_t){0};
    const int32_t f_ri = fxp_q15_mul_floor_pos(f, FXP_Q15_ONE - s);
    out->curve_i_front_N = f - f_ri;
    out->curve_i_rear_N = f_ri;
    const int32_t front_max = strategy_front_max_N(c, z_q15);
    const int32_t q = strategy_q_rear_q15(c, speed_mmps, f);
    const int32_t allowance = strategy_r13h_in_force(c, rear_curve_i) ? strategy_rear_r13h_max_N(c, z_q15) : 0;
    const int32_t rear_max = fxp_max_i32(f_ri, fxp_min_i32(f, allowance));
    int32_t rear = fxp_q15_mul_floor_pos(f, q);
    rear = fxp_max_i32(rear, fxp_max_i32(f - front_max, 0));
    rear = fxp_min_i32(rear, rear_max);
    const int32_t front = f - rear;

    int32_t reg_r = fxp_min_i32(rear, avail_r);
    int32_t reg_f = fxp_min_i32(front, avail_f);
    if (reg_f < front) {
        reg_r = fxp_min_i32(fxp_min_i32(reg_r + (front - reg_f), avail_r), rear_max);
    } else if (reg_r < rear) {
        reg_f = fxp_min_i32(fxp_min_i32(reg_f + (rear - reg_r), avail_f), fxp_max_i32(front, front_max));
    } else {
        /* both motors cover their axle: no shortfall to move */
    }
    out->reg_front_N = reg_f;
    out->reg_rear_N = reg_r;
    const int32_t h = f - reg_f - reg_r;
    if (c->hyd_mode == CALIB_HYD_INDEPENDENT) {
        out->hyd_front_N = h;
    } else {
        out->hyd_rear_N = fxp_q15_mul_floor_pos(h, FXP_Q15_ONE - (int32_t)c->beta_b_q15);
        out->hyd_front_N = h - out->hyd_rear_N;
    }
    out->case_id = (h == 0) ? DISTRIB_CASE_1 : DISTRIB_CASE_2_1;
    out->above_curve_i = (out->reg_rear_N + out->hyd_rear_N) > f_ri;
}

/* Curve I, motors first: per axle with independent hydraulics, the paper's
 * eqs. 7-20 with one circuit pressure. */
static void ideal_split(const brake_calib_t *c, int32_t f, int32_t s, int32_t avail_f, int32_t avail_r,
                        distrib_t *out)
{
    if (c->hyd_mode == CALIB_HYD_INDEPENDENT) {
        strategy_ideal_motor_first(f, s, avail_f, avail_r, out);
    } else {
        (void)distrib_split(f, s, avail_f, avail_r, c->beta_b_q15, out);
    }
}

int strategy_plan(const brake_calib_t *calib, int32_t z_q15, int32_t force_N, int32_t speed_mmps,
                  int32_t reg_max_front_N, int32_t reg_max_rear_N, strategy_plan_t *out)
{
    return strategy_plan_guarded(calib, z_q15, force_N, speed_mmps, reg_max_front_N, reg_max_rear_N, false, out);
}

int strategy_plan_guarded(const brake_calib_t *calib, int32_t z_q15, int32_t force_N, int32_t speed_mmps,
                          int32_t reg_max_front_N, int32_t reg_max_rear_N, bool rear_curve_i, strategy_plan_t *out)
{
    if (out == NULL) {
        return BRAKE_ERR_NULL;
    }
    *out = (strategy_plan_t){0};
    if (calib == NULL) {
        return BRAKE_ERR_NULL;
    }
    const int32_t f = fxp_max_i32(force_N, 0);
    const int32_t s = distrib_curve_i_front_share_q15(calib, z_q15);
    const int32_t avail_f = fxp_clamp_i32(reg_max_front_N, 0, f);
    const int32_t avail_r = fxp_clamp_i32(reg_max_rear_N, 0, f);
    const int32_t one_minus_beta = FXP_Q15_ONE - (int32_t)calib->beta_b_q15;
    switch (calib->strategy) {
    case CALIB_STRATEGY_CURVE_I:
        (void)distrib_split(f, s, avail_f, avail_r, calib->beta_b_q15, &out->split);
        out->hyd_rear_share_q15 = one_minus_beta;
        return BRAKE_OK;
    case CALIB_STRATEGY_IDEAL_MOTOR_FIRST:
        ideal_split(calib, f, s, avail_f, avail_r, &out->split);
        break;
    case CALIB_STRATEGY_EFFICIENCY:
        if (z_q15 <= (int32_t)calib->eff_z_split_q15) {
            efficiency_split(calib, z_q15, f, s, speed_mmps, avail_f, avail_r, rear_curve_i, &out->split);
        } else {
            const int32_t fade = strategy_fade_q15(calib, z_q15);
            ideal_split(calib, f, s, fxp_q15_mul_floor_pos(avail_f, fade), fxp_q15_mul_floor_pos(avail_r, fade), &out->split);
        }
        break;
    default:
        distrib_hydraulic_only(f, calib->beta_b_q15, &out->split);
        out->hyd_rear_share_q15 = one_minus_beta;
        return BRAKE_ERR_STRATEGY;
    }
    out->hyd_rear_share_q15 =
        (calib->hyd_mode == CALIB_HYD_INDEPENDENT) ? hyd_rear_share_q15(&out->split) : one_minus_beta;
    return BRAKE_OK;
}

void strategy_tick(const brake_calib_t *calib, brake_tick_t *t)
{
    /* Point C splits the hydraulics at beta_b, and so does emergency braking
     * on one circuit; with independent pressures emergency braking asks each
     * axle for its curve-I share, so that both can reach their adhesion
     * limit under the ABS (never above curve I). */
    t->hyd_rear_share_q15 = FXP_Q15_ONE - (int32_t)calib->beta_b_q15;
    if (t->mode == BRAKE_MODE_EMERGENCY && calib->hyd_mode == CALIB_HYD_INDEPENDENT && !t->safe_state) {
        t->hyd_rear_share_q15 = FXP_Q15_ONE - distrib_curve_i_front_share_q15(calib, t->dem.z_q15);
    }
    t->target_front_mNm = 0;
    t->target_rear_mNm = 0;
    /* The safe state brakes like point C: hydraulic only, at beta_b. */
    if (mode_regen_allowed(t->mode) && !t->safe_state) {
        strategy_plan_t plan;
        (void)strategy_plan_guarded(calib, t->dem.z_q15, t->dem.force_N, t->v_est_mmps, t->lim.force_front_N,
                                    t->lim.force_rear_N, t->rear_curve_i, &plan);
        t->hyd_rear_share_q15 = plan.hyd_rear_share_q15;
        t->target_front_mNm = fxp_min_i32(
            limit_torque_from_force_mNm(calib, plan.split.reg_front_N, LIMIT_AXLE_FRONT),
            t->lim.torque_front_mNm);
        t->target_rear_mNm = fxp_min_i32(
            limit_torque_from_force_mNm(calib, plan.split.reg_rear_N, LIMIT_AXLE_REAR),
            t->lim.torque_rear_mNm);
    }
}
