/* SPDX-License-Identifier: MIT */
#include "applied.h"

#include "fxp.h"
#include "guard.h"
#include "strategy.h"
#include "limit.h"
#include "mode.h"

#define APPLIED_MN_PER_N 1000
#define APPLIED_PA_PER_KPA 1000
#define APPLIED_US_PER_S 1000000
/* 999 Pa times a gain up to this stays within int32_t. */
#define APPLIED_GAIN_SPLIT_MAX (INT32_MAX / (APPLIED_PA_PER_KPA - 1))

int32_t applied_alpha_q15(uint32_t tau_us, uint32_t dt_us)
{
    const fxp_lag_t l = fxp_lag(tau_us, dt_us);
    if (l.den == 0) {
        return 0;
    }
    return fxp_sat_i32((l.num * FXP_Q15_ONE) / l.den);
}

/* x + (u - x) alpha, rounded toward u so the model never stalls short of
 * its command. */
static int32_t lag_step(int32_t x, int32_t u, int32_t alpha_q15)
{
    const int64_t d = ((int64_t)u - (int64_t)x) * alpha_q15;
    const int64_t step = (d >= 0) ? ((d + FXP_Q15_ONE - 1) / FXP_Q15_ONE) : -((-d + FXP_Q15_ONE - 1) / FXP_Q15_ONE);
    return fxp_sat_i32((int64_t)x + step);
}

/* The hydraulic unit's pressure rate over dt_us (Pa). */
static int32_t rate_Pa(const brake_calib_t *c, uint32_t dt_us)
{
    return fxp_sat_i32(((int64_t)c->hyd_pressure_rate_kPa_per_s * APPLIED_PA_PER_KPA * (int64_t)dt_us) /
                       APPLIED_US_PER_S);
}

/* The pressure lag (step factor alpha_q15) with the rate limit rate_Pa. */
static int32_t pressure_step_Pa(int32_t p_Pa, int32_t cmd_kPa, int32_t alpha_q15, int32_t step_Pa)
{
    const int32_t target_Pa = fxp_sat_i32((int64_t)fxp_max_i32(cmd_kPa, 0) * APPLIED_PA_PER_KPA);
    const int32_t next_Pa = lag_step(p_Pa, target_Pa, alpha_q15);
    return fxp_clamp_i32(next_Pa, fxp_sat_i32((int64_t)p_Pa - step_Pa), fxp_sat_i32((int64_t)p_Pa + step_Pa));
}

static int32_t motor_step_mN(int32_t f_mN, int32_t cmd_N, int32_t alpha_q15)
{
    return lag_step(f_mN, fxp_sat_i32((int64_t)cmd_N * APPLIED_MN_PER_N), alpha_q15);
}

applied_consts_t applied_consts(const brake_calib_t *calib)
{
    applied_consts_t k;
    k.alpha_motor_q15 = applied_alpha_q15(calib->motor_tau_us, calib->tick_us);
    k.alpha_hyd_q15 = applied_alpha_q15(calib->hyd_tau_us, calib->tick_us);
    k.rate_Pa = rate_Pa(calib, calib->tick_us);
    return k;
}

/* p_Pa * gain / 1000, truncated. The trim passes call it up to 20 times a
 * tick: for the non-negative pressures and gains of a calibration it splits
 * p_Pa into kPa and Pa, so the only division is a 32-bit one (a 64-bit
 * division is a library call on the Cortex-M4), with the same result. */
static int64_t hyd_mN(int32_t p_Pa, int32_t gain_mN_per_kPa)
{
    if (p_Pa >= 0 && gain_mN_per_kPa >= 0 && gain_mN_per_kPa <= APPLIED_GAIN_SPLIT_MAX) {
        const int32_t kPa = p_Pa / APPLIED_PA_PER_KPA;
        const int32_t rest_Pa = p_Pa % APPLIED_PA_PER_KPA;
        const int32_t rest_mN = (rest_Pa * gain_mN_per_kPa) / APPLIED_PA_PER_KPA;
        return ((int64_t)kPa * gain_mN_per_kPa) + rest_mN;
    }
    return ((int64_t)p_Pa * gain_mN_per_kPa) / APPLIED_PA_PER_KPA;
}

/* mN to N, rounded half away from zero; a 32-bit division when it fits. */
static int32_t mN_to_N(int64_t mN)
{
    if (mN >= INT32_MIN && mN <= INT32_MAX) {
        return fxp_div_round_sat((int32_t)mN, APPLIED_MN_PER_N);
    }
    return fxp_div64_round_sat(mN, APPLIED_MN_PER_N);
}

void applied_advance(const brake_calib_t *calib, applied_state_t *a, uint32_t dt_us)
{
    const int32_t alpha_motor_q15 = applied_alpha_q15(calib->motor_tau_us, dt_us);
    const int32_t alpha_hyd_q15 = applied_alpha_q15(calib->hyd_tau_us, dt_us);
    const int32_t step_Pa = rate_Pa(calib, dt_us);
    a->motor_front_mN = motor_step_mN(a->motor_front_mN, a->cmd_motor_front_N, alpha_motor_q15);
    a->motor_rear_mN = motor_step_mN(a->motor_rear_mN, a->cmd_motor_rear_N, alpha_motor_q15);
    a->p_front_Pa = pressure_step_Pa(a->p_front_Pa, a->cmd_p_front_kPa, alpha_hyd_q15, step_Pa);
    a->p_rear_Pa = pressure_step_Pa(a->p_rear_Pa, a->cmd_p_rear_kPa, alpha_hyd_q15, step_Pa);
}

/* The regen of a shaft torque (regen < 0) as a positive torque, 0 for drive. */
static int32_t regen_of_mNm(int32_t torque_mNm)
{
    return fxp_max_i32(-fxp_max_i32(torque_mNm, -INT32_MAX), 0);
}

/* The regen tyre force (mN) a reported shaft torque gives (regen < 0). */
static int32_t reported_regen_mN(const brake_calib_t *calib, int32_t torque_mNm, int axle)
{
    const int32_t regen_mNm = regen_of_mNm(torque_mNm);
    return fxp_sat_i32((int64_t)limit_force_from_torque_N(calib, regen_mNm, axle) * APPLIED_MN_PER_N);
}

void applied_measure(const brake_calib_t *calib, applied_state_t *a, const brake_inputs_t *in,
                     int32_t rear_request_model_mNm)
{
    const uint8_t lost = in->inputs_lost_mask;
    if (!in->motor_fault_front && (lost & BRAKE_LOST_INV_FRONT) == 0u &&
        in->motor_torque_actual_front_mNm != BRAKE_TORQUE_UNKNOWN_mNm) {
        a->motor_front_mN = fxp_min_i32(a->motor_front_mN, reported_regen_mN(calib, in->motor_torque_actual_front_mNm,
                                                                             LIMIT_AXLE_FRONT));
    }
    a->rear_not_following = false;
    const int32_t prev_mNm = a->rear_request_model_prev_mNm;
    a->rear_request_model_prev_mNm = rear_request_model_mNm;
    if (!in->motor_fault_rear && (lost & BRAKE_LOST_INV_REAR) == 0u &&
        in->motor_torque_actual_rear_mNm != BRAKE_TORQUE_UNKNOWN_mNm) {
        /* Regen as positive torque: the report against the larger of the
         * requests' responses now and a tick ago (a frame may be late). */
        const int64_t rep_mNm = -(int64_t)in->motor_torque_actual_rear_mNm;
        const int32_t model_regen_mNm = regen_of_mNm(fxp_min_i32(rear_request_model_mNm, prev_mNm));
        const int32_t tol_mNm =
            fxp_max_i32(APPLIED_FOLLOW_ABS_mNm, fxp_q15_mul_sat(model_regen_mNm, APPLIED_FOLLOW_REL_q15));
        const int64_t allowed_mNm = (int64_t)model_regen_mNm + tol_mNm;
        a->rear_not_following = rep_mNm > allowed_mNm;
        a->motor_rear_mN = fxp_max_i32(a->motor_rear_mN, reported_regen_mN(calib, in->motor_torque_actual_rear_mNm,
                                                                           LIMIT_AXLE_REAR));
    }
}

applied_forces_t applied_predict(const brake_calib_t *calib, const applied_state_t *a, const applied_consts_t *k,
                                 const brake_tick_t *t)
{
    const int32_t mf = motor_step_mN(a->motor_front_mN, t->reg_front_N, k->alpha_motor_q15);
    /* A rear that is not following keeps at least what it reports. */
    const int32_t mr_step = motor_step_mN(a->motor_rear_mN, t->reg_rear_N, k->alpha_motor_q15);
    const int32_t mr = a->rear_not_following ? fxp_max_i32(mr_step, a->motor_rear_mN) : mr_step;
    const int32_t pf = pressure_step_Pa(a->p_front_Pa, t->p_front_kPa, k->alpha_hyd_q15, k->rate_Pa);
    const int32_t pr = pressure_step_Pa(a->p_rear_Pa, t->p_rear_kPa, k->alpha_hyd_q15, k->rate_Pa);
    applied_forces_t f;
    f.front_N = mN_to_N((int64_t)mf + hyd_mN(pf, calib->hyd_gain_front_mN_per_kPa));
    f.rear_N = mN_to_N((int64_t)mr + hyd_mN(pr, calib->hyd_gain_rear_mN_per_kPa));
    return f;
}

bool applied_trim_rear_regen(const brake_calib_t *calib, const applied_state_t *a, const applied_consts_t *k,
                             brake_tick_t *t)
{
    if (t->mode == BRAKE_MODE_DRIVE || t->reg_rear_N <= 0) {
        return false;
    }
    /* Curve I at the highest of the demanded, the predicted and the
     * commanded strength (its front share grows with z); the R13-H allowance
     * (not monotonic in z) at the lower of the commanded one and the others,
     * as the commanded trim judges it. */
    const applied_forces_t f = applied_predict(calib, a, k, t);
    const int32_t z_app_q15 = guard_z_of_force_q15(calib, f.front_N + f.rear_N);
    const int32_t z_pred_q15 = fxp_max_i32(t->dem.z_q15, z_app_q15);
    int32_t z_cmd_q15 = guard_z_of_force_q15(calib, brake_tick_front_N(t) + brake_tick_rear_N(t));
    /* With the R13-H allowance (which grows with z) the lowest strength
     * counts: the predicted applied one when the front's hydraulics still
     * build. */
    if (strategy_r13h_in_force(calib, t->rear_curve_i)) {
        z_cmd_q15 = fxp_min_i32(z_cmd_q15, z_app_q15);
    }
    const int32_t excess_N = guard_rear_excess_N(calib, f.front_N, f.rear_N, z_pred_q15, z_cmd_q15, t->rear_curve_i);
    if (excess_N <= 0) {
        return false;
    }
    /* The predicted rear moves by alpha of a command change: cut the
     * command by excess / alpha, rounded up. */
    const int32_t alpha_q15 = fxp_max_i32(k->alpha_motor_q15, 1);
    int32_t cut_N;
    if (excess_N <= (INT32_MAX - FXP_Q15_ONE) / FXP_Q15_ONE) {
        /* a 32-bit division with the same result */
        cut_N = ((excess_N * FXP_Q15_ONE) + alpha_q15 - 1) / alpha_q15;
    } else {
        cut_N = fxp_sat_i32(((int64_t)excess_N * FXP_Q15_ONE + alpha_q15 - 1) / alpha_q15);
    }
    /* A rear that is not following does not come down with a smaller
     * request: its whole request goes. */
    const int32_t keep_N = a->rear_not_following ? 0 : fxp_max_i32(t->reg_rear_N - cut_N, 0);
    t->reg_rear_mNm = fxp_min_i32(limit_torque_from_force_mNm(calib, keep_N, LIMIT_AXLE_REAR), t->reg_rear_mNm);
    t->reg_rear_N = limit_force_from_torque_N(calib, t->reg_rear_mNm, LIMIT_AXLE_REAR);
    return true;
}

applied_total_t applied_total(const brake_calib_t *calib, const applied_state_t *a)
{
    /* Each tick, for a monitor with a band of tens of percent: the pressure
     * in whole kPa (at most 2 N less per circuit) and 32-bit divisions by
     * constants, which need no division routine on the target. */
    const int32_t pf_kPa = fxp_max_i32(a->p_front_Pa, 0) / APPLIED_PA_PER_KPA;
    const int32_t pr_kPa = fxp_max_i32(a->p_rear_Pa, 0) / APPLIED_PA_PER_KPA;
    const int32_t hf_mN = fxp_sat_i32((int64_t)pf_kPa * calib->hyd_gain_front_mN_per_kPa);
    const int32_t hr_mN = fxp_sat_i32((int64_t)pr_kPa * calib->hyd_gain_rear_mN_per_kPa);
    const int32_t mf_N = a->motor_front_mN / APPLIED_MN_PER_N;
    const int32_t mr_N = a->motor_rear_mN / APPLIED_MN_PER_N;
    const int32_t hf_N = hf_mN / APPLIED_MN_PER_N;
    const int32_t hr_N = hr_mN / APPLIED_MN_PER_N;
    applied_total_t f;
    f.motor_N = fxp_sat_i32((int64_t)mf_N + (int64_t)mr_N);
    f.hyd_N = fxp_sat_i32((int64_t)hf_N + (int64_t)hr_N);
    return f;
}

void applied_commit(applied_state_t *a, const brake_tick_t *t)
{
    a->cmd_motor_front_N = t->reg_front_N;
    a->cmd_motor_rear_N = t->reg_rear_N;
    a->cmd_p_front_kPa = t->p_front_kPa;
    a->cmd_p_rear_kPa = t->p_rear_kPa;
}
