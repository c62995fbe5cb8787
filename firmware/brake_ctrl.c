/* SPDX-License-Identifier: MIT */
#include "brake_ctrl.h"

#include <stddef.h>

#include "abs.h"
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
/* ABS slips above 0.5 are past any tyre's optimum: a calibration typo. */
#define BRAKE_ABS_SLIP_MAX_q15 16384u
/* Diagnostics (diag.h). Pedal travel and pressure may differ by 0.05 in z
 * (the pedal simulator's lag and the two maps' breakpoints); a wheel that
 * falls by 3.3 rad/s in one 5 ms tick (~200 m/s^2 on a 0.3 m tyre, ten times
 * what braking can do to a wheel) while another turns faster than 3 rad/s
 * (~1 m/s) has lost its sensor. */
#define BRAKE_PEDAL_DISAGREE_q15 1638
#define BRAKE_SELF_CHECK_TOL_N 2   /* whole-kPa pressures of <= 1.6 N/kPa gains, plus rounding */
#define BRAKE_WHEEL_JUMP_mradps 3300
#define BRAKE_WHEEL_MOVING_mradps 3000
_Static_assert(ABS_WHEELS == BRAKE_WHEELS, "abs.h and brake_ctrl.h share the wheel order");
#define BRAKE_ABS_FRONT_MASK ((1u << BRAKE_WHEEL_FL) | (1u << BRAKE_WHEEL_FR))
#define BRAKE_ABS_REAR_MASK ((1u << BRAKE_WHEEL_RL) | (1u << BRAKE_WHEEL_RR))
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
    if (c->hyd_lag_comp_us > BRAKE_LAG_COMP_MAX_us || c->hyd_tau_us > BRAKE_LAG_COMP_MAX_us ||
        c->abs_predict_us > BRAKE_LAG_COMP_MAX_us) {
        return false;
    }
    /* ABS: a band inside the target, slips of at most 0.5, positive rates. */
    if (c->abs_slip_target_q15 == 0u || c->abs_slip_target_q15 > BRAKE_ABS_SLIP_MAX_q15 ||
        c->abs_slip_band_q15 >= c->abs_slip_target_q15 || c->abs_slip_on_q15 > BRAKE_ABS_SLIP_MAX_q15 ||
        c->abs_dump_rate_kPa_per_s <= 0 || c->abs_build_rate_kPa_per_s <= 0 || c->abs_speed_min_mmps < 0 ||
        c->abs_decel_max_mmps2 <= 0) {
        return false;
    }
    /* Every cap, the maximum pressure of inactive wheels included, is a whole
     * number of CAN steps (VCU_ABS_REQ: 12 bits of ABS_CAP_STEP_kPa). */
    if (c->hyd_pressure_max_kPa > ABS_CAP_MAX_kPa || (c->hyd_pressure_max_kPa % ABS_CAP_STEP_kPa) != 0) {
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
    abs_init(&st->abs);
    diag_init(&st->diag);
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
    if (dt_us == 0u) {
        /* A repeated time (allowed: time must only not go backwards): no
         * new sample, no lead. */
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

/* Cut the rear regen by excess_N (> 0; not below 0): torque *reg_mNm and
 * the tyre force *reg_N it gives (the curve-I trims). */
static void trim_rear_regen(const brake_calib_t *c, int32_t excess_N, int32_t *reg_mNm, int32_t *reg_N)
{
    const int32_t ratio_r = c->gear_ratio_rear_milli;
    const int32_t keep_N = fxp_max_i32(*reg_N - excess_N, 0);
    *reg_mNm = fxp_min_i32(limit_torque_from_force_mNm(c, keep_N, ratio_r), *reg_mNm);
    *reg_N = limit_force_from_torque_N(c, *reg_mNm, ratio_r);
}

/* Hydraulic braking force (N) of the ABS's model of the wheel pressures
 * (abs.h): each wheel has half its axle's gain. */
static int32_t hyd_model_N(const brake_calib_t *c, const abs_state_t *a)
{
    int64_t mN = 0;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        const int32_t gain = (i < BRAKE_WHEEL_RL) ? c->hyd_gain_front_mN_per_kPa : c->hyd_gain_rear_mN_per_kPa;
        mN += (int64_t)a->p_est_kPa[i] * gain;
    }
    return fxp_sat_i32(mN / (2 * MN_PER_N));
}

/* Diagnostic monitors of one tick (diag.h): raise each fault's condition,
 * update the debounce, and apply the demand fallback to *dem. Keeps the
 * wheel dropout state in st. Returns the active fault mask, their
 * reactions in *react. */
static uint16_t diag_monitors(const brake_calib_t *c, brake_ctrl_t *st, const brake_inputs_t *in, demand_t *dem,
                              uint8_t *react)
{
    const uint8_t lost = in->inputs_lost_mask;
    uint16_t cond = 0u;
    if ((lost & BRAKE_LOST_DEMAND) != 0u) {
        cond |= (uint16_t)(1u << DIAG_ID_DEMAND_LOST);
    }
    /* Both pedal sensors, whichever the calibration brakes on. */
    demand_t d_mcp;
    demand_t d_pedal;
    (void)demand_compute_source(c, CALIB_DEMAND_SRC_MCP, in->master_cyl_pressure_kPa, in->brake_pedal_permille,
                                &d_mcp);
    (void)demand_compute_source(c, CALIB_DEMAND_SRC_PEDAL, in->master_cyl_pressure_kPa, in->brake_pedal_permille,
                                &d_pedal);
    const int32_t dz = d_mcp.z_q15 - d_pedal.z_q15;
    if ((lost & BRAKE_LOST_DEMAND) == 0u && (dz > BRAKE_PEDAL_DISAGREE_q15 || -dz > BRAKE_PEDAL_DISAGREE_q15)) {
        cond |= (uint16_t)(1u << DIAG_ID_PEDAL_DISAGREE);
    }
    /* Wheel speed dropout: a wheel falls to zero from above BRAKE_WHEEL_JUMP
     * in one tick (no wheel decelerates that fast) while another still
     * turns; it stays lost while it reads zero. A timed-out frame loses
     * its pair. */
    int32_t w_max = 0;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        w_max = fxp_max_i32(w_max, in->wheel_speed_mradps[i]);
    }
    uint8_t wl = 0u;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        const uint8_t bit = (uint8_t)(1u << i);
        const int32_t w = in->wheel_speed_mradps[i];
        const bool zero = w <= 0 && w_max > BRAKE_WHEEL_MOVING_mradps;
        const bool jump = st->started && (int64_t)st->wheel_prev_mradps[i] - w > BRAKE_WHEEL_JUMP_mradps;
        if (zero && (jump || (st->wheel_lost_mask & bit) != 0u)) {
            wl |= bit;
        }
        st->wheel_prev_mradps[i] = w;
    }
    if ((lost & BRAKE_LOST_WHEELS_FRONT) != 0u) {
        wl |= (uint8_t)((1u << BRAKE_WHEEL_FL) | (1u << BRAKE_WHEEL_FR));
    }
    if ((lost & BRAKE_LOST_WHEELS_REAR) != 0u) {
        wl |= (uint8_t)((1u << BRAKE_WHEEL_RL) | (1u << BRAKE_WHEEL_RR));
    }
    st->wheel_lost_mask = wl;
    if (wl != 0u) {
        cond |= (uint16_t)(1u << DIAG_ID_WHEEL_SPEED_LOST);
    }
    if (in->motor_fault_front || (lost & BRAKE_LOST_INV_FRONT) != 0u) {
        cond |= (uint16_t)(1u << DIAG_ID_INV_FRONT);
    }
    if (in->motor_fault_rear || (lost & BRAKE_LOST_INV_REAR) != 0u) {
        cond |= (uint16_t)(1u << DIAG_ID_INV_REAR);
    }
    if ((lost & BRAKE_LOST_BMS) != 0u) {
        cond |= (uint16_t)(1u << DIAG_ID_BMS_LOST);
    }
    if ((lost & BRAKE_LOST_ACCEL) != 0u) {
        cond |= (uint16_t)(1u << DIAG_ID_ACCEL_LOST);
    }
    if (st->above_curve_i_prev) {
        cond |= (uint16_t)(1u << DIAG_ID_CURVE_I);
    }
    const uint16_t active = diag_update(&st->diag, cond);
    *react = diag_reactions(active);
    if ((*react & DIAG_REACT_DEMAND_FALLBACK) != 0u) {
        /* The larger of the two sensors (on a tie the pedal travel's). */
        const demand_t *hi = (d_mcp.z_q15 > d_pedal.z_q15) ? &d_mcp : &d_pedal;
        if (hi->z_q15 > dem->z_q15) {
            *dem = *hi;
        }
    }
    return active;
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
    uint8_t react = DIAG_REACT_NONE;
    const uint16_t diag_mask = diag_monitors(c, st, in, &dem, &react);
    const bool safe_state = (react & DIAG_REACT_SAFE_STATE) != 0u;
    /* Regen taken out of an axle by the diagnostics (the safe state: both). */
    const bool diag_off_f = safe_state || (react & DIAG_REACT_REGEN_OFF_FRONT) != 0u;
    const bool diag_off_r = safe_state || (react & DIAG_REACT_REGEN_OFF_REAR) != 0u;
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
    const uint8_t wheel_ignore = ((react & DIAG_REACT_SPEED_FALLBACK) != 0u) ? st->wheel_lost_mask : 0u;
    const int32_t v_est_mmps =
        abs_speed_ref_update(c, &st->abs, in->wheel_speed_mradps, wheel_ignore, in->accel_long_mmps2, dt_us);
    /* So does a wheel under slip control, at once (the motor would work
     * against the valves through the differential); the hydraulic make-up
     * takes it over. */
    if (diag_off_f || (st->abs.active_mask & BRAKE_ABS_FRONT_MASK) != 0u) {
        lim.torque_front_mNm = 0;
        lim.force_front_N = 0;
    }
    if (diag_off_r || (st->abs.active_mask & BRAKE_ABS_REAR_MASK) != 0u) {
        lim.torque_rear_mNm = 0;
        lim.force_rear_N = 0;
    }
    /* Point C splits the hydraulics at beta_b, and so does emergency braking
     * on one circuit; with independent pressures emergency braking asks each
     * axle for its curve-I share, so that both can reach their adhesion
     * limit under the ABS (never above curve I). */
    int32_t hyd_rear_share_q15 = FXP_Q15_ONE - (int32_t)c->beta_b_q15;
    if (mode == BRAKE_MODE_EMERGENCY && c->hyd_mode == CALIB_HYD_INDEPENDENT && !safe_state) {
        hyd_rear_share_q15 = FXP_Q15_ONE - distrib_curve_i_front_share_q15(c, dem.z_q15);
    }
    /* The safe state brakes like point C: hydraulic only, at beta_b. */
    if (mode_regen_allowed(mode) && !safe_state) {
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

    /* Rear motor lost: the front keeps at most the regen it had, and the
     * hydraulics take the lost part; ramping the front in while the
     * hydraulics release would overlap them by their 30 ms of extra lag and
     * over-brake. (Front lost: the rear cannot take more anyway, curve I.) */
    if ((diag_mask & (1u << DIAG_ID_INV_REAR)) != 0u) {
        target_f_mNm = fxp_min_i32(target_f_mNm, st->regen_front_mNm);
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
    const int32_t reg_prev_N = limit_force_from_torque_N(c, st->regen_front_mNm, ratio_f) +
                               limit_force_from_torque_N(c, st->regen_rear_mNm, ratio_r);
    int32_t reg_f_N = limit_force_from_torque_N(c, reg_f_mNm, ratio_f);
    int32_t reg_r_N = limit_force_from_torque_N(c, reg_r_mNm, ratio_r);

    const bool apply_unlimited = mode_hyd_apply_unlimited(mode);
    const int32_t drop_N = fxp_max_i32(reg_prev_N - reg_f_N - reg_r_N, 0);
    /* A diagnostic regen cut hands over through the bridge below (its own
     * model of the hydraulics), not through the ramp-out lead. */
    const int32_t lead_N = hyd_lead_N(c, st, (diag_off_f || diag_off_r) ? BRAKE_MODE_DRIVE : mode, drop_N, dt_us);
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
        trim_rear_regen(c, rear_N - rear_max_N, &reg_r_mNm, &reg_r_N);
        hyd_command(c, st, fxp_max_i32(dem.force_N - reg_f_N - reg_r_N, 0), dt_us,
                    apply_unlimited, fxp_max_i32(reg_prev_N - reg_f_N - reg_r_N, 0), lead_N,
                    hyd_rear_share_q15, &hyd);
        front_N = reg_f_N + hyd.force_front_N;
        rear_N = reg_r_N + hyd.force_rear_N;
    }
    /* With independent pressures and no rear regen left to trim, the rear
     * hydraulic split of the plan (made at the demanded strength) can sit a
     * few N above curve I at the commanded one, which the ramp-out lead
     * raises: move that much rear pressure to the front. */
    for (int pass = 0; pass < BRAKE_TRIM_PASSES && c->hyd_mode == CALIB_HYD_INDEPENDENT; pass++) {
        const int32_t z_now = fxp_max_i32(dem.z_q15, z_of_force_q15(c, front_N + rear_N));
        const int32_t rear_max_N = fxp_max_i32(
            distrib_rear_max_N(front_N, distrib_curve_i_front_share_q15(c, z_now), 0), rear_r13h_N);
        if (rear_N <= rear_max_N || hyd.p_rear_kPa <= 0) {
            break;
        }
        const int32_t dp_r = muldiv_ceil_pos(rear_N - rear_max_N, MN_PER_N, c->hyd_gain_rear_mN_per_kPa);
        const int32_t f_rear_old = hyd.force_rear_N;
        hyd.p_rear_kPa = fxp_max_i32(hyd.p_rear_kPa - dp_r, 0);
        hyd.force_rear_N = muldiv_ceil_pos(hyd.p_rear_kPa, c->hyd_gain_rear_mN_per_kPa, MN_PER_N);
        const int32_t moved_N = f_rear_old - hyd.force_rear_N;
        hyd.p_front_kPa = fxp_min_i32(
            hyd.p_front_kPa + muldiv_ceil_pos(moved_N, MN_PER_N, c->hyd_gain_front_mN_per_kPa),
            c->hyd_pressure_max_kPa);
        hyd.force_front_N = muldiv_floor_pos(hyd.p_front_kPa, c->hyd_gain_front_mN_per_kPa, MN_PER_N);
        front_N = reg_f_N + hyd.force_front_N;
        rear_N = reg_r_N + hyd.force_rear_N;
    }

    /* Front wheels under slip control cannot take more: with one circuit
     * pressure the rear then gets only beta_b's share of what the front can
     * use. Let the circuit rise until the rear has its curve-I share of the
     * demand (the front stays capped by its valves), as electronic brake
     * force distribution does. Only raises the pressure, so the commanded
     * split moves further below curve I. */
    if (c->hyd_mode == CALIB_HYD_FIXED && (st->abs.active_mask & BRAKE_ABS_FRONT_MASK) != 0u &&
        (st->abs.active_mask & BRAKE_ABS_REAR_MASK) == 0u && mode != BRAKE_MODE_DRIVE) {
        const int32_t rear_share_N = dem.force_N - muldiv_ceil_pos(dem.force_N, share_eval_q15, FXP_Q15_ONE);
        const int32_t need_N = fxp_max_i32(rear_share_N - reg_r_N, 0);
        const int32_t p_need = fxp_min_i32(muldiv_ceil_pos(need_N, MN_PER_N, c->hyd_gain_rear_mN_per_kPa),
                                           c->hyd_pressure_max_kPa);
        if (p_need > hyd.p_front_kPa) {
            const int32_t p = mode_hyd_apply_unlimited(mode)
                                  ? p_need
                                  : fxp_min_i32(p_need, limit_slew_pressure_kPa(c, st->hyd_front_kPa, p_need, dt_us));
            hyd.p_front_kPa = fxp_max_i32(hyd.p_front_kPa, p);
            hyd.p_rear_kPa = hyd.p_front_kPa;
            hyd.force_front_N = muldiv_floor_pos(hyd.p_front_kPa, c->hyd_gain_front_mN_per_kPa, MN_PER_N);
            hyd.force_rear_N = muldiv_ceil_pos(hyd.p_rear_kPa, c->hyd_gain_rear_mN_per_kPa, MN_PER_N);
            front_N = reg_f_N + hyd.force_front_N;
            rear_N = reg_r_N + hyd.force_rear_N;
        }
    }

    /* ABS: each wheel's request is its axle's pressure; the caps go out
     * beside them. */
    abs_in_t abs_in = {.braking = dem.z_q15 > 0, .accel_long_mmps2 = in->accel_long_mmps2, .ignore_mask = wheel_ignore};
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        abs_in.wheel_speed_mradps[i] = in->wheel_speed_mradps[i];
        abs_in.p_req_kPa[i] = (i < BRAKE_WHEEL_RL) ? hyd.p_front_kPa : hyd.p_rear_kPa;
    }
    abs_out_t abs_out;
    (void)abs_step(c, &st->abs, &abs_in, dt_us, &abs_out);

    /* Handover bridge: when the diagnostics take regen out of a healthy
     * motor (battery, demand or speed information lost: the motor itself
     * still works), the hydraulics are asked for the whole demand at once
     * above, and the motor keeps braking what the hydraulics have not yet
     * built (the ABS's model of the wheel pressures), never more than it gave
     * the tick before, so the handover has no deceleration hole of the
     * hydraulics' 40 ms lag. The bridge only shrinks, on each axle in the
     * split it had, so the commanded distribution moves toward beta_b. */
    const bool off_f = diag_off_f && !in->motor_fault_front;
    const bool off_r = diag_off_r && !in->motor_fault_rear;
    if ((off_f || off_r) && mode != BRAKE_MODE_EMERGENCY && abs_out.active_mask == 0u) {
        const int32_t gap_N = fxp_max_i32(dem.force_N - hyd_model_N(c, &st->abs), 0);
        const int32_t prev_f_mNm = off_f ? st->regen_front_mNm : 0;
        const int32_t prev_r_mNm = off_r ? st->regen_rear_mNm : 0;
        const int32_t prev_f_N = limit_force_from_torque_N(c, prev_f_mNm, ratio_f);
        const int32_t prev_r_N = limit_force_from_torque_N(c, prev_r_mNm, ratio_r);
        const int32_t prev_N = prev_f_N + prev_r_N;
        if (prev_N > 0 && gap_N > 0) {
            const int32_t k_q15 = (gap_N >= prev_N) ? FXP_Q15_ONE : fxp_muldiv_round_sat(gap_N, FXP_Q15_ONE, prev_N);
            const int32_t bf_mNm = (int32_t)(((int64_t)prev_f_mNm * k_q15) >> FXP_Q15_SHIFT);
            const int32_t br_mNm = (int32_t)(((int64_t)prev_r_mNm * k_q15) >> FXP_Q15_SHIFT);
            reg_f_mNm = fxp_max_i32(reg_f_mNm, bf_mNm);
            reg_r_mNm = fxp_max_i32(reg_r_mNm, br_mNm);
            const int32_t new_f_N = limit_force_from_torque_N(c, reg_f_mNm, ratio_f);
            const int32_t new_r_N = limit_force_from_torque_N(c, reg_r_mNm, ratio_r);
            front_N += new_f_N - reg_f_N;
            rear_N += new_r_N - reg_r_N;
            reg_f_N = new_f_N;
            reg_r_N = new_r_N;
            /* The bridge is regen of an earlier split: never let it put the
             * rear above curve I at this tick's strength (as the trim), judged
             * at the strength of the total with the bridge (the stricter: a
             * cut only lowers it). */
            const int32_t z_bridge = fxp_max_i32(z_eval, z_of_force_q15(c, front_N + rear_N));
            const int32_t rear_max_N = fxp_max_i32(
                distrib_rear_max_N(front_N, distrib_curve_i_front_share_q15(c, z_bridge), 0), rear_r13h_N);
            if (rear_N > rear_max_N && reg_r_N > 0) {
                const int32_t before_N = reg_r_N;
                trim_rear_regen(c, rear_N - rear_max_N, &reg_r_mNm, &reg_r_N);
                rear_N += reg_r_N - before_N;
            }
        }
    }

    uint32_t flags = 0u;
    if (abs_out.active_mask != 0u) {
        flags |= BRAKE_DIAG_ABS_ACTIVE;
    }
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
    } else {
        /* between the thresholds: keep (hysteresis) */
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
    out->abs_active_mask = abs_out.active_mask;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        out->abs_cap_kPa[i] = abs_out.cap_kPa[i];
    }
    /* Self-check for the diagnostics (a latched safe state): the rear above
     * curve I at the demanded braking strength (the strategy's yardstick, as
     * the SIL judges it) and above the R13-H room of the calibration's rear
     * limit, by more than the pressure quantisation. BRAKE_DIAG_ABOVE_CURVE_I
     * is stricter (exact, also at the commanded strength, which a hydraulic
     * lead raises) and only reported. */
    st->above_curve_i_prev =
        rear_N > fxp_max_i32(distrib_rear_max_N(front_N, distrib_curve_i_front_share_q15(c, dem.z_q15), 0),
                             strategy_rear_r13h_max_N(c, dem.z_q15)) +
                     BRAKE_SELF_CHECK_TOL_N;
    out->diag_active_mask = st->diag.active_mask;
    out->diag_latched_mask = st->diag.latched_mask;
    out->diag_occ_id = st->diag_occ_next;
    out->diag_occ_count = st->diag.occurrences[st->diag_occ_next];
    st->diag_occ_next = (uint8_t)((st->diag_occ_next + 1u) % DIAG_ID_COUNT);
    return BRAKE_OK;
}
