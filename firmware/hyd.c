/* SPDX-License-Identifier: MIT */
#include "hyd.h"

#include <stddef.h>

#include "applied.h"
#include "distrib.h"
#include "guard.h"
#include "limit.h"
#include "mode.h"

/* a * b / c rounded up for a, b >= 0 and c > 0; 64-bit product, saturated. */
static int32_t muldiv_ceil_pos(int32_t a, int32_t b, int32_t c)
{
    return fxp_sat_i32(((int64_t)a * (int64_t)b + (int64_t)c - 1) / (int64_t)c);
}

int32_t hyd_model_N(const brake_calib_t *calib, const int32_t p_kPa[BRAKE_WHEELS])
{
    int64_t mN = 0;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        const int32_t gain = (i < BRAKE_WHEEL_RL) ? calib->hyd_gain_front_mN_per_kPa : calib->hyd_gain_rear_mN_per_kPa;
        mN += (int64_t)p_kPa[i] * gain;
    }
    return fxp_sat_i32(mN / (2 * HYD_MN_PER_N));
}

/* A first-order actuator tracking a ramp trails it by rate x lag; the
 * hydraulics lag the motors by hyd_lag_comp_us, so asking for the ramp's
 * loss per tick times lag/dt more lets the brakes arrive with the motor's
 * loss. The loss per tick is low-passed over the same lag (first order,
 * unit DC gain, in mN so small ramps keep their resolution), since a raw
 * difference of quantised speeds would make the pressure chatter. A step
 * (fault, battery, emergency) is taken over at once without a lead, so a
 * dropout never over-brakes. */
int32_t hyd_lead_N(const brake_calib_t *calib, hyd_state_t *h, uint8_t mode, int32_t regen_drop_N,
                   uint32_t dt_us)
{
    if (mode != BRAKE_MODE_NORMAL || calib->hyd_lag_comp_us == 0u) {
        h->regen_drop_filt_mN = 0;
        return 0;
    }
    if (dt_us == 0u) {
        /* A repeated time (allowed: time must only not go backwards): no
         * new sample, no lead. */
        return 0;
    }
    bool ramp = false;
    if (regen_drop_N > 0) {
        /* the slew's force per tick, only when there is a drop to judge */
        const int32_t slew_mNm = limit_slew_torque_mNm(calib, 0, INT32_MAX, dt_us);
        const int32_t ramp_max_N = limit_force_from_torque_N(calib, slew_mNm, LIMIT_AXLE_FRONT) +
                                   limit_force_from_torque_N(calib, slew_mNm, LIMIT_AXLE_REAR);
        ramp = regen_drop_N <= HYD_LEAD_RAMP_SLEW_MULT * ramp_max_N;
    }
    const int64_t x_mN = ramp ? (int64_t)regen_drop_N * HYD_MN_PER_N : 0;
    const int64_t f_mN = h->regen_drop_filt_mN;
    const int64_t den = (int64_t)calib->hyd_lag_comp_us + (int64_t)dt_us;
    h->regen_drop_filt_mN = fxp_sat_i32(f_mN + ((x_mN - f_mN) * (int64_t)dt_us) / den);
    return fxp_sat_i32(((int64_t)h->regen_drop_filt_mN * (int64_t)calib->hyd_lag_comp_us) /
                       ((int64_t)dt_us * HYD_MN_PER_N));
}

static void set_pressures(const brake_calib_t *c, brake_tick_t *t, int32_t p_front_kPa, int32_t p_rear_kPa)
{
    t->p_front_kPa = p_front_kPa;
    t->p_rear_kPa = p_rear_kPa;
    t->hyd_front_N = hyd_force_N(p_front_kPa, c->hyd_gain_front_mN_per_kPa, HYD_ROUND_DOWN);
    t->hyd_rear_N = hyd_force_N(p_rear_kPa, c->hyd_gain_rear_mN_per_kPa, HYD_ROUND_UP);
}

/* Make-up of what the regen leaves of the demand. The slew limit acts on
 * the equivalent circuit pressure p = F / (gain_front + gain_rear), and in
 * CALIB_HYD_INDEPENDENT the force is split after the slew with the plan's
 * rear share, so a lagging pressure never shifts the split toward the rear.
 * The axle forces are those the integer pressures produce, rear rounded up
 * and front down, so the curve-I accounting never counts less rear force
 * than the hardware gives. */
static void make_up(const brake_calib_t *c, const hyd_state_t *h, brake_tick_t *t, int32_t regen_prev_N)
{
    const int32_t g_front = c->hyd_gain_front_mN_per_kPa;
    const int32_t g_rear = c->hyd_gain_rear_mN_per_kPa;
    const int32_t g_sum = g_front + g_rear;
    const int32_t reg_N = t->reg_front_N + t->reg_rear_N;
    const int32_t p_prev = (c->hyd_mode == CALIB_HYD_FIXED)
                               ? h->p_front_kPa
                               : fxp_div64_round_sat((int64_t)h->p_front_kPa * g_front +
                                                         (int64_t)h->p_rear_kPa * g_rear,
                                                     g_sum);
    const int32_t need_N = fxp_max_i32(t->dem.force_N - reg_N, 0);
    const int32_t p_target = fxp_clamp_i32(
        hyd_pressure_kPa(fxp_sat_i32((int64_t)need_N + t->lead_N), g_sum, HYD_ROUND_NEAREST), 0,
        c->hyd_pressure_max_kPa);
    int32_t p;
    if (mode_hyd_apply_unlimited(t->mode) && p_target > p_prev) {
        p = p_target;
    } else {
        p = limit_slew_pressure_kPa(c, p_prev, p_target, t->dt_us);
        if (p_target > p) {
            /* The apply ramp is for the driver's demand; regen that dropped
             * out since the last tick (fault, battery, fade) is taken over at
             * once, so losing it never leaves a deceleration hole. */
            const int32_t extra = hyd_pressure_kPa(
                fxp_max_i32(fxp_min_i32(regen_prev_N, t->dem.force_N) - reg_N, 0), g_sum, HYD_ROUND_UP);
            p = fxp_min_i32(p_target, fxp_sat_i32((int64_t)p + extra));
        }
    }
    if (c->hyd_mode == CALIB_HYD_FIXED) {
        set_pressures(c, t, p, p);
    } else {
        distrib_t split;
        distrib_hydraulic_only(hyd_force_N(p, g_sum, HYD_ROUND_NEAREST), FXP_Q15_ONE - t->hyd_rear_share_q15,
                               &split);
        set_pressures(c, t,
                      fxp_min_i32(hyd_pressure_kPa(split.hyd_front_N, g_front, HYD_ROUND_UP), c->hyd_pressure_max_kPa),
                      fxp_min_i32(hyd_pressure_kPa(split.hyd_rear_N, g_rear, HYD_ROUND_DOWN), c->hyd_pressure_max_kPa));
    }
}

/* With independent pressures and no rear regen left to trim, the rear
 * hydraulic split of the plan (made at the demanded strength) can sit a few
 * N above the guard at the commanded one, which the ramp-out lead raises:
 * move that much rear pressure to the front. */
static void shift_rear_to_front(const brake_calib_t *c, brake_tick_t *t)
{
    for (int pass = 0; pass < HYD_TRIM_PASSES; pass++) {
        const int32_t front_N = brake_tick_front_N(t);
        const int32_t rear_N = brake_tick_rear_N(t);
        const int32_t excess_N =
            guard_rear_excess_N(c, front_N, rear_N, t->dem.z_q15, guard_z_of_force_q15(c, front_N + rear_N),
                                t->rear_curve_i);
        if (excess_N <= 0 || t->p_rear_kPa <= 0) {
            break;
        }
        const int32_t dp_r = hyd_pressure_kPa(excess_N, c->hyd_gain_rear_mN_per_kPa, HYD_ROUND_UP);
        const int32_t f_rear_old = t->hyd_rear_N;
        const int32_t p_rear = fxp_max_i32(t->p_rear_kPa - dp_r, 0);
        const int32_t moved_N = f_rear_old - hyd_force_N(p_rear, c->hyd_gain_rear_mN_per_kPa, HYD_ROUND_UP);
        const int32_t p_front = fxp_min_i32(
            t->p_front_kPa + hyd_pressure_kPa(moved_N, c->hyd_gain_front_mN_per_kPa, HYD_ROUND_UP),
            c->hyd_pressure_max_kPa);
        set_pressures(c, t, p_front, p_rear);
    }
}

/* Front wheels under slip control cannot take more: with one circuit
 * pressure the rear then gets only beta_b's share of what the front can
 * use. Let the circuit rise until the rear has its curve-I share of the
 * demand (the front stays capped by its valves), as electronic brake force
 * distribution does. Only raises the pressure, so the commanded split moves
 * further below curve I. */
static void brake_force_distribution(const brake_calib_t *c, const hyd_state_t *h, brake_tick_t *t)
{
    if (c->hyd_mode != CALIB_HYD_FIXED || (t->abs_prev_mask & BRAKE_WHEELS_FRONT_MASK) == 0u ||
        (t->abs_prev_mask & BRAKE_WHEELS_REAR_MASK) != 0u || t->mode == BRAKE_MODE_DRIVE) {
        return;
    }
    const int32_t share_q15 = distrib_curve_i_front_share_q15(c, t->z_eval_q15);
    const int32_t rear_share_N = t->dem.force_N - muldiv_ceil_pos(t->dem.force_N, share_q15, FXP_Q15_ONE);
    const int32_t need_N = fxp_max_i32(rear_share_N - t->reg_rear_N, 0);
    const int32_t p_need = fxp_min_i32(hyd_pressure_kPa(need_N, c->hyd_gain_rear_mN_per_kPa, HYD_ROUND_UP),
                                       c->hyd_pressure_max_kPa);
    if (p_need > t->p_front_kPa) {
        const int32_t p = mode_hyd_apply_unlimited(t->mode)
                              ? p_need
                              : fxp_min_i32(p_need, limit_slew_pressure_kPa(c, h->p_front_kPa, p_need, t->dt_us));
        const int32_t p_circuit = fxp_max_i32(t->p_front_kPa, p);
        set_pressures(c, t, p_circuit, p_circuit);
    }
}

void hyd_step(const brake_calib_t *calib, hyd_state_t *h, const applied_state_t *applied, brake_tick_t *t)
{
    const int32_t regen_prev_N = limit_force_from_torque_N(calib, t->prev_front_mNm, LIMIT_AXLE_FRONT) +
                                 limit_force_from_torque_N(calib, t->prev_rear_mNm, LIMIT_AXLE_REAR);
    /* Only regen the demand still asks for needs the hydraulics' lead: a
     * regen drop that follows a falling demand (a released pedal) is not
     * taken over. */
    const int32_t drop_N =
        fxp_max_i32(fxp_min_i32(regen_prev_N, t->dem.force_N) - t->reg_front_N - t->reg_rear_N, 0);
    /* A diagnostic regen cut hands over through the bridge (its own model
     * of the hydraulics), not through the ramp-out lead. */
    const uint8_t lead_mode = (t->diag_off_front || t->diag_off_rear) ? BRAKE_MODE_DRIVE : t->mode;
    t->lead_N = hyd_lead_N(calib, h, lead_mode, drop_N, t->dt_us);
    make_up(calib, h, t, regen_prev_N);
    /* The applied front trails its command while regen moves to the
     * slower hydraulics: hold the rear regen back until the force the
     * observer predicts for the rear is within the guard at the front the
     * actuators will have delivered; the make-up takes over the cut. */
    if (applied != NULL) {
        const applied_consts_t k = applied_consts(calib);
        for (int pass = 0; pass < HYD_TRIM_PASSES && applied_trim_rear_regen(calib, applied, &k, t); pass++) {
            make_up(calib, h, t, regen_prev_N);
        }
    }
    /* While the ramps and the pressure slew are not settled, rear regen can
     * lead the front: trim it to the guard exactly (the judges' tolerance is
     * left for actuator quantisation), judged at the stricter of the
     * demanded and the commanded strength, and let the hydraulics make up
     * the trimmed force. Make-up at beta_b moves the split further below
     * curve I, except that its rounded-up rear share can step by 1 N: hence
     * a few passes, each cutting at least 1 N. */
    t->z_eval_q15 = fxp_max_i32(t->dem.z_q15, guard_z_of_force_q15(calib, brake_tick_front_N(t) + brake_tick_rear_N(t)));
    for (int pass = 0; pass < HYD_TRIM_PASSES && guard_trim_rear_regen(calib, t, t->z_eval_q15); pass++) {
        make_up(calib, h, t, regen_prev_N);
    }
    if (calib->hyd_mode == CALIB_HYD_INDEPENDENT) {
        shift_rear_to_front(calib, t);
    }
    brake_force_distribution(calib, h, t);
    h->p_front_kPa = t->p_front_kPa;
    h->p_rear_kPa = t->p_rear_kPa;
}
