/* SPDX-License-Identifier: MIT */
#include "brake_ctrl.h"

#include <stddef.h>

#include "demand.h"
#include "distrib.h"
#include "fxp.h"
#include "limit.h"
#include "mode.h"
#include "strategy.h"

_Static_assert(CALIB_CURVE_I_POINTS >= 2, "curve I needs a segment");
_Static_assert(CALIB_ENV_POINTS >= 2, "envelope needs a segment");
_Static_assert(CALIB_DEMAND_POINTS >= 2, "demand map needs a segment");

/* A late tick may move the actuators by at most this much time's worth of
 * slew; a stalled caller must not unlock an unlimited step. */
#define BRAKE_DT_MAX_us 100000u

/* The hydraulic lead applies to regen ramps up to this multiple of the
 * regen slew per tick: the steepest low-speed fade (full torque over the
 * fade band at z = 0.7) is about 1.3x the slew for ma2020, a dropout step
 * is the whole regen force, 20x and more. */
#define BRAKE_LEAD_RAMP_SLEW_MULT 4

/* Upper bound of calib->hyd_lag_comp_us accepted by brake_ctrl_init(). */
#define BRAKE_LAG_COMP_MAX_us 200000u

/* Passes of the rear-regen trim to curve I (each cuts at least 1 N; two
 * suffice in practice, the rest is margin). */
#define BRAKE_TRIM_PASSES 4

/* In CALIB_HYD_FIXED, gain_front / (gain_front + gain_rear) may differ from
 * beta_b by at most this much (0.01 in Q15). */
#define BRAKE_BETA_GAIN_TOL_q15 328

/* Standard gravity, for deceleration estimates from force and weight. */
#define BRAKE_GRAVITY_mmps2 9807

/* mN per N and pedal travel full scale. */
#define MN_PER_N 1000
#define PEDAL_FULL_permille 1000

/* Wheel angular speed (mrad/s) times radius (um) is in nm/s. */
#define NMPS_PER_MMPS 1000000

/* Hydraulic command of one tick. */
typedef struct {
    int32_t p_front_kPa;
    int32_t p_rear_kPa;
    int32_t force_front_N; /* axle forces the pressures produce */
    int32_t force_rear_N;
} hyd_cmd_t;

static bool calib_share_ok(const uint16_t *v, size_t n)
{
    for (size_t i = 0u; i < n; i++) {
        if (v[i] > FXP_Q15_ONE) {
            return false;
        }
    }
    return true;
}

/* beta_b at or above curve I over normal braking, so that point C (and any
 * hydraulic make-up at beta_b) is never above curve I there: otherwise the
 * paper's split has no answer that meets the demand. */
static bool beta_below_curve_i_ok(const brake_calib_t *c)
{
    const int32_t beta = c->beta_b_q15;
    for (size_t i = 0u; i < CALIB_CURVE_I_POINTS; i++) {
        if (c->curve_i_z_q15[i] <= c->z_emergency_on_q15 &&
            (int32_t)c->curve_i_front_share_q15[i] > beta) {
            return false;
        }
    }
    return distrib_curve_i_front_share_q15(c, c->z_emergency_on_q15) <= beta;
}

/* The efficiency strategy's map and thresholds (only when it is selected,
 * so calibrations of the other strategies may leave them zero). */
static bool efficiency_calib_ok(const brake_calib_t *c)
{
    if (!fxp_is_increasing_i32(c->eff_q_speed_mmps, CALIB_Q_SPEED_POINTS) ||
        !fxp_is_increasing_i32(c->eff_q_force_N, CALIB_Q_FORCE_POINTS)) {
        return false;
    }
    for (size_t i = 0u; i < CALIB_Q_POINTS; i++) {
        if (c->eff_q_rear_q15[i] < 0 || c->eff_q_rear_q15[i] > FXP_Q15_ONE) {
            return false;
        }
    }
    return c->eff_z_split_q15 < c->eff_z_fade_q15 && c->eff_z_fade_q15 < c->z_emergency_on_q15 &&
           c->r13h_k_coeff_q15 > 0u && c->r13h_k_coeff_q15 <= FXP_Q15_ONE;
}

static bool calib_valid(const brake_calib_t *c)
{
    /* Forces stay below LIMIT_FORCE_MAX_N, so sums of a few never overflow. */
    if (c->tick_us == 0u || c->weight_N <= 0 || c->weight_N > LIMIT_FORCE_MAX_N ||
        c->wheel_radius_um <= 0 ||
        c->wheel_radius_um > LIMIT_RADIUS_MAX_um) {
        return false;
    }
    if (c->gear_ratio_front_milli <= 0 || c->gear_ratio_front_milli > LIMIT_RATIO_MAX_milli ||
        c->gear_ratio_rear_milli <= 0 || c->gear_ratio_rear_milli > LIMIT_RATIO_MAX_milli) {
        return false;
    }
    if (c->gear_eff_q15 == 0u || c->gear_eff_q15 > FXP_Q15_ONE || c->regen_chain_eff_q15 == 0u ||
        c->regen_chain_eff_q15 > FXP_Q15_ONE) {
        return false;
    }
    if (!fxp_is_increasing_u16(c->curve_i_z_q15, CALIB_CURVE_I_POINTS) ||
        !calib_share_ok(c->curve_i_z_q15, CALIB_CURVE_I_POINTS) ||
        !calib_share_ok(c->curve_i_front_share_q15, CALIB_CURVE_I_POINTS)) {
        return false;
    }
    /* Only the selected demand table has to be filled in. */
    if (c->demand_source == CALIB_DEMAND_SRC_MCP) {
        if (!fxp_is_increasing_i32(c->demand_mcp_kPa, CALIB_DEMAND_POINTS) ||
            !calib_share_ok(c->demand_mcp_z_q15, CALIB_DEMAND_POINTS)) {
            return false;
        }
    } else if (c->demand_source == CALIB_DEMAND_SRC_PEDAL) {
        if (!fxp_is_increasing_i32(c->demand_pedal_permille, CALIB_DEMAND_POINTS) ||
            !calib_share_ok(c->demand_pedal_z_q15, CALIB_DEMAND_POINTS)) {
            return false;
        }
    } else {
        return false;
    }
    if (c->z_emergency_on_q15 == 0u || c->z_emergency_on_q15 > FXP_Q15_ONE ||
        c->z_emergency_off_q15 > c->z_emergency_on_q15) {
        return false;
    }
    if (!fxp_is_increasing_i32(c->env_speed_rpm, CALIB_ENV_POINTS) || c->env_speed_rpm[0] < 0) {
        return false;
    }
    for (size_t i = 0u; i < CALIB_ENV_POINTS; i++) {
        if (c->env_torque_front_mNm[i] < 0 || c->env_torque_front_mNm[i] > LIMIT_TORQUE_MAX_mNm ||
            c->env_torque_rear_mNm[i] < 0 || c->env_torque_rear_mNm[i] > LIMIT_TORQUE_MAX_mNm) {
            return false;
        }
    }
    if (c->regen_cutoff_rpm < 0 || c->regen_cutoff_rpm >= c->regen_fade_start_rpm ||
        c->regen_torque_rate_mNm_per_s <= 0) {
        return false;
    }
    if (c->hyd_mode != CALIB_HYD_FIXED && c->hyd_mode != CALIB_HYD_INDEPENDENT) {
        return false;
    }
    if (c->beta_b_q15 == 0u || c->beta_b_q15 >= FXP_Q15_ONE || !beta_below_curve_i_ok(c)) {
        return false;
    }
    if (c->hyd_gain_front_mN_per_kPa <= 0 || c->hyd_gain_rear_mN_per_kPa <= 0 ||
        c->hyd_gain_front_mN_per_kPa > INT32_MAX - c->hyd_gain_rear_mN_per_kPa ||
        c->hyd_pressure_max_kPa <= 0 || c->hyd_pressure_rate_kPa_per_s <= 0) {
        return false;
    }
    const int64_t hyd_force_max_N = ((int64_t)c->hyd_pressure_max_kPa *
                                     ((int64_t)c->hyd_gain_front_mN_per_kPa +
                                      c->hyd_gain_rear_mN_per_kPa)) / MN_PER_N;
    if (hyd_force_max_N > LIMIT_FORCE_MAX_N) {
        return false;
    }
    if (c->hyd_mode == CALIB_HYD_FIXED) {
        /* One circuit pressure: the caliper gains are the real beta_b, and
         * the split is planned with beta_b_q15, so they must agree. */
        const int64_t g_sum = (int64_t)c->hyd_gain_front_mN_per_kPa + c->hyd_gain_rear_mN_per_kPa;
        int64_t err = (int64_t)c->hyd_gain_front_mN_per_kPa * FXP_Q15_ONE -
                      (int64_t)c->beta_b_q15 * g_sum;
        err = (err < 0) ? -err : err;
        if (err > g_sum * BRAKE_BETA_GAIN_TOL_q15) {
            return false;
        }
    }
    if (c->strategy != CALIB_STRATEGY_CURVE_I && c->strategy != CALIB_STRATEGY_EFFICIENCY &&
        c->strategy != CALIB_STRATEGY_IDEAL_MOTOR_FIRST) {
        return false;
    }
    if (c->strategy == CALIB_STRATEGY_EFFICIENCY && !efficiency_calib_ok(c)) {
        return false;
    }
    if (c->rear_limit != CALIB_REAR_LIMIT_CURVE_I && c->rear_limit != CALIB_REAR_LIMIT_R13H) {
        return false;
    }
    if (c->rear_limit == CALIB_REAR_LIMIT_R13H &&
        (c->r13h_k_coeff_q15 == 0u || c->r13h_k_coeff_q15 > FXP_Q15_ONE)) {
        return false;
    }
    if (c->lamp_off_decel_mmps2 < 0 || c->lamp_off_decel_mmps2 > c->lamp_on_decel_mmps2) {
        return false;
    }
    /* A lead longer than the slowest hydraulics anyone builds is a typo. */
    if (c->hyd_lag_comp_us > BRAKE_LAG_COMP_MAX_us) {
        return false;
    }
    return true;
}

int brake_ctrl_init(brake_ctrl_t *st, const brake_calib_t *calib)
{
    if (st == NULL) {
        return BRAKE_ERR_NULL;
    }
    *st = (brake_ctrl_t){0};
    st->mode = BRAKE_MODE_DRIVE;
    if (calib == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (!calib_valid(calib)) {
        return BRAKE_ERR_CALIB;
    }
    st->calib = calib;
    return BRAKE_OK;
}

static void safe_outputs(brake_outputs_t *out)
{
    *out = (brake_outputs_t){0};
    out->mode = BRAKE_MODE_DRIVE;
    out->diag_flags = BRAKE_DIAG_CALIB_INVALID;
}

/* a * b / c for a, b >= 0 and c > 0, rounded down or up; 64-bit product,
 * saturated. Used where the direction of rounding decides on which side of
 * curve I an axle force is counted. */
static int32_t muldiv_floor_pos(int32_t a, int32_t b, int32_t c)
{
    return fxp_sat_i32(((int64_t)a * (int64_t)b) / (int64_t)c);
}

static int32_t muldiv_ceil_pos(int32_t a, int32_t b, int32_t c)
{
    return fxp_sat_i32(((int64_t)a * (int64_t)b + (int64_t)c - 1) / (int64_t)c);
}

/* Hydraulic make-up of h_need_N. The slew limit acts on the equivalent
 * circuit pressure p = F / (gain_front + gain_rear), and in
 * CALIB_HYD_INDEPENDENT the force is split after the slew with the rear
 * share rear_share_q15 of the strategy's plan (1 - beta_b for curve_i, in
 * point C and in emergency), so a lagging pressure never shifts the split
 * toward the rear. The axle forces
 * reported are those the integer pressures produce with the calibrated
 * gains, rear rounded up and front down, so the curve-I accounting never
 * counts less rear force than the hardware gives. */
static void hyd_command(const brake_calib_t *c, const brake_ctrl_t *st, int32_t h_need_N,
                        uint32_t dt_us, bool apply_unlimited, int32_t regen_drop_N, int32_t lead_N,
                        int32_t rear_share_q15, hyd_cmd_t *h)
{
    const int32_t g_front = c->hyd_gain_front_mN_per_kPa;
    const int32_t g_rear = c->hyd_gain_rear_mN_per_kPa;
    const int32_t g_sum = g_front + g_rear;
    int32_t p_prev;
    if (c->hyd_mode == CALIB_HYD_FIXED) {
        p_prev = st->hyd_front_kPa;
    } else {
        p_prev = fxp_div64_round_sat((int64_t)st->hyd_front_kPa * g_front +
                                         (int64_t)st->hyd_rear_kPa * g_rear,
                                     g_sum);
    }
    const int32_t p_raw = fxp_muldiv_round_sat(fxp_sat_i32((int64_t)h_need_N + lead_N), MN_PER_N, g_sum);
    const int32_t p_target = fxp_clamp_i32(p_raw, 0, c->hyd_pressure_max_kPa);
    int32_t p;
    if (apply_unlimited && p_target > p_prev) {
        p = p_target;
    } else {
        p = limit_slew_pressure_kPa(c, p_prev, p_target, dt_us);
        if (p_target > p) {
            /* The apply ramp is for the driver's demand; regen that dropped
             * out since the last tick (fault, battery, fade) is taken over at
             * once, so losing it never leaves a deceleration hole. */
            const int32_t extra = fxp_sat_i32(
                ((int64_t)regen_drop_N * MN_PER_N + (int64_t)g_sum - 1) / (int64_t)g_sum);
            p = fxp_min_i32(p_target, fxp_sat_i32((int64_t)p + extra));
        }
    }
    if (c->hyd_mode == CALIB_HYD_FIXED) {
        h->p_front_kPa = p;
        h->p_rear_kPa = p;
    } else {
        distrib_t split;
        distrib_hydraulic_only(fxp_muldiv_round_sat(p, g_sum, MN_PER_N), FXP_Q15_ONE - rear_share_q15,
                               &split);
        h->p_front_kPa = fxp_min_i32(muldiv_ceil_pos(split.hyd_front_N, MN_PER_N, g_front),
                                     c->hyd_pressure_max_kPa);
        h->p_rear_kPa = fxp_min_i32(muldiv_floor_pos(split.hyd_rear_N, MN_PER_N, g_rear),
                                    c->hyd_pressure_max_kPa);
    }
    h->force_front_N = muldiv_floor_pos(h->p_front_kPa, g_front, MN_PER_N);
    h->force_rear_N = muldiv_ceil_pos(h->p_rear_kPa, g_rear, MN_PER_N);
}

static int32_t speed_est_mmps(const brake_calib_t *c, const brake_inputs_t *in)
{
    int32_t w_max = in->wheel_speed_mradps[0];
    for (size_t i = 1u; i < BRAKE_WHEELS; i++) {
        w_max = fxp_max_i32(w_max, in->wheel_speed_mradps[i]);
    }
    /* Braking slip makes wheels slower than the car, so the fastest wheel
     * is the best lower bound of the vehicle speed. */
    return fxp_div64_round_sat((int64_t)w_max * c->wheel_radius_um, NMPS_PER_MMPS);
}

static int32_t traction_mNm(int32_t accel_permille, int32_t envelope_mNm, bool fault)
{
    if (fault) {
        return 0;
    }
    const int32_t a = fxp_clamp_i32(accel_permille, 0, PEDAL_FULL_permille);
    return fxp_muldiv_round_sat(a, envelope_mNm, PEDAL_FULL_permille);
}

/* Lead of the hydraulic make-up while regen ramps out, N. A first-order
 * actuator tracking a ramp trails it by rate x lag; the hydraulics lag the
 * motors by hyd_lag_comp_us, so asking for the ramp's loss per tick times
 * lag/dt more lets the brakes arrive with the motor's loss. The loss per
 * tick is low-passed over the same lag (first order, unit DC gain, in mN so
 * small ramps keep their resolution), since a raw difference of quantised
 * speeds would make the pressure chatter. Only in normal braking and only
 * for ramps no steeper than BRAKE_LEAD_RAMP_SLEW_MULT times the regen slew:
 * a step (fault, battery, emergency) is taken over at once without a lead,
 * so a dropout never over-brakes. Updates st->regen_drop_filt_mN; result
 * 0 .. filtered loss x lag/dt, saturated. */
static int32_t hyd_lead_N(const brake_calib_t *c, brake_ctrl_t *st, uint8_t mode, int32_t regen_drop_N,
                          uint32_t dt_us)
{
    if (mode != BRAKE_MODE_NORMAL || c->hyd_lag_comp_us == 0u) {
        st->regen_drop_filt_mN = 0;
        return 0;
    }
    const int32_t slew_mNm = limit_slew_torque_mNm(c, 0, INT32_MAX, dt_us);
    const int32_t ramp_max_N = limit_force_from_torque_N(c, slew_mNm, c->gear_ratio_front_milli) +
                               limit_force_from_torque_N(c, slew_mNm, c->gear_ratio_rear_milli);
    const bool ramp = regen_drop_N > 0 && regen_drop_N <= BRAKE_LEAD_RAMP_SLEW_MULT * ramp_max_N;
    const int64_t x_mN = ramp ? (int64_t)regen_drop_N * MN_PER_N : 0;
    const int64_t f_mN = st->regen_drop_filt_mN;
    const int64_t den = (int64_t)c->hyd_lag_comp_us + (int64_t)dt_us;
    st->regen_drop_filt_mN = fxp_sat_i32(f_mN + ((x_mN - f_mN) * (int64_t)dt_us) / den);
    return fxp_sat_i32(((int64_t)st->regen_drop_filt_mN * (int64_t)c->hyd_lag_comp_us) /
                       ((int64_t)dt_us * MN_PER_N));
}

/* Braking strength of a total axle force, Q15, for the curve-I check. */
static int32_t z_of_force_q15(const brake_calib_t *c, int32_t force_N)
{
    return fxp_clamp_i32(fxp_muldiv_round_sat(force_N, FXP_Q15_ONE, c->weight_N), 0,
                         FXP_Q15_ONE);
}

int brake_ctrl_step(brake_ctrl_t *st, const brake_inputs_t *in, brake_outputs_t *out)
{
    if (out == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (st == NULL || in == NULL) {
        safe_outputs(out);
        return BRAKE_ERR_NULL;
    }
    if (st->calib == NULL) {
        safe_outputs(out);
        return BRAKE_ERR_CALIB;
    }
    const brake_calib_t *c = st->calib;
    *out = (brake_outputs_t){0};

    /* Unsigned subtraction gives the right interval across a wrap of now_us. */
    uint32_t dt_us = st->started ? (uint32_t)(in->now_us - st->last_us) : c->tick_us;
    if (dt_us > BRAKE_DT_MAX_us) {
        dt_us = BRAKE_DT_MAX_us;
    }
    st->started = true;
    st->last_us = in->now_us;

    demand_t dem;
    (void)demand_compute(c, in->master_cyl_pressure_kPa, in->brake_pedal_permille, &dem);
    const uint8_t mode = mode_next(c, st->mode, dem.z_q15);
    const int32_t ratio_f = c->gear_ratio_front_milli;
    const int32_t ratio_r = c->gear_ratio_rear_milli;

    limit_regen_t lim;
    (void)limit_regen(c, in->motor_speed_front_rpm, in->motor_speed_rear_rpm,
                       in->motor_regen_avail_front_mNm, in->motor_regen_avail_rear_mNm,
                       in->motor_fault_front, in->motor_fault_rear,
                       limit_battery_power_W(in->bms_charge_power_limit_W,
                                              in->bms_pack_voltage_mV,
                                              in->bms_charge_current_limit_mA),
                       &lim);

    int32_t target_f_mNm = 0;
    int32_t target_r_mNm = 0;
    const int32_t v_est_mmps = speed_est_mmps(c, in);
    /* Point C and emergency braking split the hydraulics at beta_b. */
    int32_t hyd_rear_share_q15 = FXP_Q15_ONE - (int32_t)c->beta_b_q15;
    if (mode_regen_allowed(mode)) {
        strategy_plan_t plan;
        (void)strategy_plan(c, dem.z_q15, dem.force_N, v_est_mmps, lim.force_front_N, lim.force_rear_N,
                            &plan);
        const distrib_t d = plan.split;
        hyd_rear_share_q15 = plan.hyd_rear_share_q15;
        target_f_mNm = fxp_min_i32(limit_torque_from_force_mNm(c, d.reg_front_N, ratio_f),
                                   lim.torque_front_mNm);
        target_r_mNm = fxp_min_i32(limit_torque_from_force_mNm(c, d.reg_rear_N, ratio_r),
                                   lim.torque_rear_mNm);
    }

    int32_t reg_f_mNm = 0;
    int32_t reg_r_mNm = 0;
    if (mode != BRAKE_MODE_EMERGENCY) {
        /* Ramps are for comfort only: what the motor cannot give now is
         * dropped at once and the hydraulic make-up below takes it over. */
        reg_f_mNm = fxp_min_i32(limit_slew_torque_mNm(c, st->regen_front_mNm, target_f_mNm, dt_us),
                                lim.torque_front_mNm);
        reg_r_mNm = fxp_min_i32(limit_slew_torque_mNm(c, st->regen_rear_mNm, target_r_mNm, dt_us),
                                lim.torque_rear_mNm);
    }
    const int32_t reg_f_N = limit_force_from_torque_N(c, reg_f_mNm, ratio_f);
    int32_t reg_r_N = limit_force_from_torque_N(c, reg_r_mNm, ratio_r);
    const int32_t reg_prev_N = limit_force_from_torque_N(c, st->regen_front_mNm, ratio_f) +
                               limit_force_from_torque_N(c, st->regen_rear_mNm, ratio_r);

    const bool apply_unlimited = mode_hyd_apply_unlimited(mode);
    const int32_t drop_N = fxp_max_i32(reg_prev_N - reg_f_N - reg_r_N, 0);
    const int32_t lead_N = hyd_lead_N(c, st, mode, drop_N, dt_us);
    hyd_cmd_t hyd;
    hyd_command(c, st, fxp_max_i32(dem.force_N - reg_f_N - reg_r_N, 0), dt_us, apply_unlimited,
                drop_N, lead_N, hyd_rear_share_q15, &hyd);
    int32_t front_N = reg_f_N + hyd.force_front_N;
    int32_t rear_N = reg_r_N + hyd.force_rear_N;

    /* While the ramps and the pressure slew are not settled, rear regen can
     * lead the front; trim it to curve I exactly (or, with rear_limit R13H
     * below z 0.15, to the larger R13-H rear allowance; no tolerance: the checker's
     * 1 N is left for actuator quantisation), judged at the stricter of the
     * demanded and the commanded braking strength, and let the hydraulic
     * make up the trimmed force. Adding hydraulic at beta_b moves the split
     * further below curve I and cannot raise the commanded strength above
     * the one judged here, except that the rounded-up rear share of the make-up
     * can step by 1 N: hence a few passes, each cutting at least 1 N. */
    const int32_t z_eval = fxp_max_i32(dem.z_q15, z_of_force_q15(c, front_N + rear_N));
    const int32_t share_eval_q15 = distrib_curve_i_front_share_q15(c, z_eval);
    /* The R13-H allowance grows with z: its stricter value is the smaller one. */
    const int32_t rear_r13h_N = fxp_min_i32(strategy_rear_r13h_max_N(c, dem.z_q15),
                                            strategy_rear_r13h_max_N(c, z_eval));
    for (int pass = 0; pass < BRAKE_TRIM_PASSES; pass++) {
        const int32_t rear_max_N = fxp_max_i32(distrib_rear_max_N(front_N, share_eval_q15, 0), rear_r13h_N);
        if (rear_N <= rear_max_N || reg_r_N <= 0) {
            break;
        }
        const int32_t keep_N = fxp_max_i32(reg_r_N - (rear_N - rear_max_N), 0);
        reg_r_mNm = fxp_min_i32(limit_torque_from_force_mNm(c, keep_N, ratio_r), reg_r_mNm);
        reg_r_N = limit_force_from_torque_N(c, reg_r_mNm, ratio_r);
        hyd_command(c, st, fxp_max_i32(dem.force_N - reg_f_N - reg_r_N, 0), dt_us,
                    apply_unlimited, fxp_max_i32(reg_prev_N - reg_f_N - reg_r_N, 0), lead_N,
                    hyd_rear_share_q15, &hyd);
        front_N = reg_f_N + hyd.force_front_N;
        rear_N = reg_r_N + hyd.force_rear_N;
    }

    uint32_t flags = 0u;
    if (distrib_rear_above_curve_i(dem.z_q15, front_N, rear_N, c) ||
        distrib_rear_above_curve_i(z_of_force_q15(c, front_N + rear_N), front_N, rear_N, c)) {
        flags |= BRAKE_DIAG_ABOVE_CURVE_I;
    }
    if (in->motor_fault_front) {
        flags |= BRAKE_DIAG_MOTOR_FRONT_FAULT;
    }
    if (in->motor_fault_rear) {
        flags |= BRAKE_DIAG_MOTOR_REAR_FAULT;
    }
    if ((dem.flags & DEMAND_SATURATED) != 0u) {
        flags |= BRAKE_DIAG_DEMAND_SATURATED;
    }
    /* Limit flags only mean something while regen is wanted. */
    if (mode == BRAKE_MODE_NORMAL) {
        if ((lim.flags & LIMIT_FLAG_BATTERY_LIMITED) != 0u) {
            flags |= BRAKE_DIAG_REGEN_BATTERY_LIMITED;
        }
        if ((lim.flags & LIMIT_FLAG_SPEED_FADE) != 0u) {
            flags |= BRAKE_DIAG_REGEN_SPEED_FADE;
        }
    }

    int32_t trac_f_mNm = 0;
    int32_t trac_r_mNm = 0;
    if (mode == BRAKE_MODE_DRIVE) {
        trac_f_mNm = traction_mNm(in->accel_pedal_permille,
                                  limit_envelope_front_mNm(c, in->motor_speed_front_rpm),
                                  in->motor_fault_front);
        trac_r_mNm = traction_mNm(in->accel_pedal_permille,
                                  limit_envelope_rear_mNm(c, in->motor_speed_rear_rpm),
                                  in->motor_fault_rear);
    }

    /* Stop lamp (R13-H): always with the pedal; for regen deceleration
     * a = F_regen g / G alone, on at lamp_on and off below lamp_off, so a
     * regen ramp-out after the pedal is released keeps it lit while it is
     * strong. */
    const int32_t regen_decel_mmps2 =
        fxp_muldiv_round_sat(reg_f_N + reg_r_N, BRAKE_GRAVITY_mmps2, c->weight_N);
    if (regen_decel_mmps2 >= c->lamp_on_decel_mmps2) {
        st->lamp_on = true;
    } else if (regen_decel_mmps2 < c->lamp_off_decel_mmps2) {
        st->lamp_on = false;
    }

    st->mode = mode;
    st->regen_front_mNm = reg_f_mNm;
    st->regen_rear_mNm = reg_r_mNm;
    st->hyd_front_kPa = hyd.p_front_kPa;
    st->hyd_rear_kPa = hyd.p_rear_kPa;

    out->motor_torque_front_mNm = trac_f_mNm - reg_f_mNm;
    out->motor_torque_rear_mNm = trac_r_mNm - reg_r_mNm;
    out->hyd_pressure_front_kPa = hyd.p_front_kPa;
    out->hyd_pressure_rear_kPa = hyd.p_rear_kPa;
    out->mode = mode;
    out->brake_lamp_on = (dem.z_q15 > 0) || st->lamp_on;
    out->z_q15 = dem.z_q15;
    out->force_demand_N = dem.force_N;
    out->force_regen_front_N = reg_f_N;
    out->force_regen_rear_N = reg_r_N;
    out->force_hyd_front_N = hyd.force_front_N;
    out->force_hyd_rear_N = hyd.force_rear_N;
    out->curve_i_front_share_q15 = distrib_curve_i_front_share_q15(c, dem.z_q15);
    out->speed_est_mmps = v_est_mmps;
    out->diag_flags = flags;
    return BRAKE_OK;
}
