/* SPDX-License-Identifier: MIT */
#include "limit.h"

#include <stddef.h>

#include "fxp.h"

/* Unit conversions: 1 s = 1e6 us; 1 W = 1e6 mV mA; 1 Nm = 1000 mNm. */
#define US_PER_S 1000000
#define UW_PER_W 1000000
#define MNM_PER_NM 1000
#define MS_PER_S 1000

static int32_t clamp_mag(int32_t x, int32_t max_mag)
{
    return fxp_clamp_i32(x, -max_mag, max_mag);
}

static int32_t envelope_mNm(const brake_calib_t *calib, const int32_t *torque_mNm,
                            int32_t speed_rpm)
{
    /* The envelope is symmetric in direction: the same peak torque in
     * reverse, so the table is only defined for positive speeds. */
    const int32_t n = fxp_abs_sat_i32(speed_rpm);
    return fxp_interp1d_i32(calib->env_speed_rpm, torque_mNm, CALIB_ENV_POINTS, n);
}

int32_t limit_envelope_front_mNm(const brake_calib_t *calib, int32_t speed_rpm)
{
    return envelope_mNm(calib, calib->env_torque_front_mNm, speed_rpm);
}

int32_t limit_envelope_rear_mNm(const brake_calib_t *calib, int32_t speed_rpm)
{
    return envelope_mNm(calib, calib->env_torque_rear_mNm, speed_rpm);
}

int32_t limit_fade_q15(const brake_calib_t *calib, int32_t speed_rpm)
{
    /* Signed speed on purpose: a reversing car gets no regen, because a
     * negative (regen) torque request would then push it backwards. */
    if (speed_rpm <= calib->regen_cutoff_rpm) {
        return 0;
    }
    return fxp_lerp_i32(calib->regen_cutoff_rpm, calib->regen_fade_start_rpm, 0, FXP_Q15_ONE,
                        speed_rpm);
}

int32_t limit_shaft_power_W(int32_t torque_mNm, int32_t speed_rpm)
{
    const int64_t t = fxp_abs_sat_i32(clamp_mag(torque_mNm, LIMIT_TORQUE_MAX_mNm));
    const int64_t n = fxp_abs_sat_i32(clamp_mag(speed_rpm, LIMIT_SPEED_MAX_rpm));
    return fxp_div64_round_sat(t * n * LIMIT_RPM_TO_RADPS_NUM,
                               (int64_t)LIMIT_RPM_TO_RADPS_DEN * MNM_PER_NM);
}

int32_t limit_battery_power_W(int32_t bms_charge_power_limit_W,
                               int32_t bms_pack_voltage_mV, int32_t bms_charge_current_limit_mA)
{
    const int64_t p_bms = fxp_max_i32(bms_charge_power_limit_W, 0);
    const int64_t v = fxp_max_i32(bms_pack_voltage_mV, 0);
    const int64_t i = fxp_max_i32(bms_charge_current_limit_mA, 0);
    /* Truncate the V*I product so the battery is never asked for more. */
    const int64_t p_vi = (v * i) / UW_PER_W;
    return fxp_sat_i32((p_bms < p_vi) ? p_bms : p_vi);
}

/* The axle's gear ratio (milli), clamped to LIMIT_RATIO_MAX_milli. */
static int64_t axle_ratio_milli(const brake_calib_t *calib, int axle)
{
    return fxp_clamp_i32(axle == LIMIT_AXLE_FRONT ? calib->gear_ratio_front_milli : calib->gear_ratio_rear_milli, 0,
                         LIMIT_RATIO_MAX_milli);
}

/* The axle's path efficiency in regen (Q15). */
static int64_t axle_eff_q15(const brake_calib_t *calib, int axle)
{
    return axle == LIMIT_AXLE_FRONT ? (int64_t)calib->regen_eff_front_q15 : (int64_t)calib->gear_eff_q15;
}

int32_t limit_force_from_torque_N(const brake_calib_t *calib, int32_t torque_mNm, int axle)
{
    const int64_t t = clamp_mag(torque_mNm, LIMIT_TORQUE_MAX_mNm);
    const int64_t ratio = axle_ratio_milli(calib, axle);
    const int64_t r = fxp_clamp_i32(calib->wheel_radius_um, 0, LIMIT_RADIUS_MAX_um);
    const int64_t eff = axle_eff_q15(calib, axle);
    /* |num| <= 1e7 * 1e5 * 2^15 < 2^55 */
    return fxp_div64_round_sat(t * ratio * FXP_Q15_ONE, eff * r);
}

int32_t limit_torque_from_force_mNm(const brake_calib_t *calib, int32_t force_N, int axle)
{
    const int64_t f = clamp_mag(force_N, LIMIT_FORCE_MAX_N);
    const int64_t ratio = axle_ratio_milli(calib, axle);
    const int64_t r = fxp_clamp_i32(calib->wheel_radius_um, 0, LIMIT_RADIUS_MAX_um);
    const int64_t eff = axle_eff_q15(calib, axle);
    /* |num| <= 1e6 * 2e6 * 2^16 < 2^57 */
    return fxp_div64_round_sat(f * r * eff, (int64_t)FXP_Q15_ONE * ratio);
}

/* Available torque of one motor before the battery limit. */
static int32_t motor_avail_mNm(int32_t envelope_mNm, int32_t inverter_mNm, int32_t fade_q15,
                               bool fault)
{
    if (fault) {
        return 0;
    }
    const int32_t inv = fxp_clamp_i32(inverter_mNm, 0, LIMIT_TORQUE_MAX_mNm);
    const int32_t env = fxp_clamp_i32(envelope_mNm, 0, LIMIT_TORQUE_MAX_mNm);
    return fxp_q15_mul_sat(fxp_min_i32(env, inv), fade_q15);
}

int limit_regen(const brake_calib_t *calib, int32_t speed_front_rpm, int32_t speed_rear_rpm,
                 int32_t avail_front_mNm, int32_t avail_rear_mNm, bool fault_front, bool fault_rear,
                 int32_t battery_power_W, limit_regen_t *out)
{
    if (out == NULL) {
        return BRAKE_ERR_NULL;
    }
    *out = (limit_regen_t){0};
    if (calib == NULL) {
        return BRAKE_ERR_NULL;
    }

    out->fade_front_q15 = limit_fade_q15(calib, speed_front_rpm);
    out->fade_rear_q15 = limit_fade_q15(calib, speed_rear_rpm);
    if (fault_front) {
        out->flags |= LIMIT_FLAG_FAULT_FRONT;
    }
    if (fault_rear) {
        out->flags |= LIMIT_FLAG_FAULT_REAR;
    }
    if ((!fault_front && out->fade_front_q15 < FXP_Q15_ONE) ||
        (!fault_rear && out->fade_rear_q15 < FXP_Q15_ONE)) {
        out->flags |= LIMIT_FLAG_SPEED_FADE;
    }

    int32_t tf = motor_avail_mNm(limit_envelope_front_mNm(calib, speed_front_rpm),
                                 avail_front_mNm, out->fade_front_q15, fault_front);
    int32_t tr = motor_avail_mNm(limit_envelope_rear_mNm(calib, speed_rear_rpm), avail_rear_mNm,
                                 out->fade_rear_q15, fault_rear);

    /* One common factor keeps the front/rear regen ratio the envelope gave,
     * so the battery limit alone never moves the split toward the rear. */
    const int64_t p_sum = (int64_t)limit_shaft_power_W(tf, speed_front_rpm) +
                          (int64_t)limit_shaft_power_W(tr, speed_rear_rpm);
    const int64_t eff = (calib->regen_chain_eff_q15 > 0u) ? (int64_t)calib->regen_chain_eff_q15 : (int64_t)1;
    const int64_t p_allowed = ((int64_t)fxp_max_i32(battery_power_W, 0) * FXP_Q15_ONE) / eff;
    out->battery_scale_q15 = FXP_Q15_ONE;
    if (p_sum > p_allowed) {
        /* Truncating division (all operands >= 0): never above the limit. */
        tf = (int32_t)(((int64_t)tf * p_allowed) / p_sum);
        tr = (int32_t)(((int64_t)tr * p_allowed) / p_sum);
        out->battery_scale_q15 = (int32_t)((p_allowed * FXP_Q15_ONE) / p_sum);
        out->flags |= LIMIT_FLAG_BATTERY_LIMITED;
    }

    out->torque_front_mNm = tf;
    out->torque_rear_mNm = tr;
    out->force_front_N = limit_force_from_torque_N(calib, tf, LIMIT_AXLE_FRONT);
    out->force_rear_N = limit_force_from_torque_N(calib, tr, LIMIT_AXLE_REAR);
    return BRAKE_OK;
}

int32_t limit_step_for_dt(int32_t rate_per_s, uint32_t dt_us)
{
    if (rate_per_s <= 0) {
        return 0;
    }
    return fxp_div64_round_sat((int64_t)rate_per_s * (int64_t)dt_us, US_PER_S);
}

int32_t limit_rampout_ms_mmps2_per_rpm(const brake_calib_t *calib, int32_t gear_ratio_milli)
{
    if (gear_ratio_milli <= 0) {
        return 0;
    }
    const int64_t r = fxp_clamp_i32(calib->wheel_radius_um, 0, LIMIT_RADIUS_MAX_um);
    const int64_t ratio = fxp_min_i32(gear_ratio_milli, LIMIT_RATIO_MAX_milli);
    /* t = dn (NUM / DEN) r / (ratio a): with r in um, the ratio in milli
     * and a in mm/s^2 the powers of ten cancel, and x 1000 gives ms:
     * k = 1000 NUM r_um / (DEN ratio_milli); num <= 1000 x 355 x 2e6 < 2^40 */
    const int64_t k = ((int64_t)MS_PER_S * LIMIT_RPM_TO_RADPS_NUM * r) / ((int64_t)LIMIT_RPM_TO_RADPS_DEN * ratio);
    return fxp_max_i32(fxp_sat_i32(k), 1);
}

int32_t limit_rampout_cap_mNm(const brake_calib_t *calib, int32_t rampout_ms_mmps2_per_rpm, int32_t speed_rpm,
                              int32_t decel_mmps2)
{
    if (decel_mmps2 <= 0 || rampout_ms_mmps2_per_rpm <= 0) {
        return LIMIT_TORQUE_MAX_mNm;
    }
    if (speed_rpm <= calib->regen_cutoff_rpm) {
        return 0;
    }
    const int32_t a = fxp_min_i32(decel_mmps2, LIMIT_RAMPOUT_DECEL_MAX_mmps2);
    const int64_t dn_k = (int64_t)fxp_min_i32(speed_rpm - calib->regen_cutoff_rpm, LIMIT_SPEED_MAX_rpm) * rampout_ms_mmps2_per_rpm;
    if (dn_k >= (int64_t)a * LIMIT_RAMPOUT_T_MAX_ms) {
        return LIMIT_TORQUE_MAX_mNm;
    }
    /* dn_k < a t_max <= 3e8: a 32-bit division */
    const int32_t t_ms = (int32_t)dn_k / a;
    const int32_t rate_mNm_per_ms = fxp_max_i32(calib->regen_torque_rate_mNm_per_s, 0) / MS_PER_S;
    return fxp_min_i32(fxp_sat_i32((int64_t)t_ms * rate_mNm_per_ms), LIMIT_TORQUE_MAX_mNm);
}

int32_t limit_slew_torque_mNm(const brake_calib_t *calib, int32_t cur_mNm, int32_t target_mNm,
                               uint32_t dt_us)
{
    return fxp_slew_i32(cur_mNm, target_mNm,
                        limit_step_for_dt(calib->regen_torque_rate_mNm_per_s, dt_us));
}

int32_t limit_slew_pressure_kPa(const brake_calib_t *calib, int32_t cur_kPa, int32_t target_kPa,
                                 uint32_t dt_us)
{
    return fxp_slew_i32(cur_kPa, target_kPa,
                        limit_step_for_dt(calib->hyd_pressure_rate_kPa_per_s, dt_us));
}
