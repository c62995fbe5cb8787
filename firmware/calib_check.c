/* SPDX-License-Identifier: MIT */
#include "calib_check.h"

#include <stdbool.h>
#include <stddef.h>

#include "abs.h"
#include "distrib.h"
#include "fxp.h"
#include "limit.h"
#include "strategy.h"

_Static_assert(CALIB_CURVE_I_POINTS >= 2, "curve I needs a segment");
_Static_assert(CALIB_ENV_POINTS >= 2, "envelope needs a segment");
_Static_assert(CALIB_DEMAND_POINTS >= 2, "demand map needs a segment");

#define CALIB_CHECK_MN_PER_N 1000

/* The CRC covers every byte before crc32, and crc32 is the struct's last
 * bytes (no trailing padding), so the generator's layout ends there too. */
#define CALIB_CHECK_CRC_BYTES ((uint32_t)offsetof(brake_calib_t, crc32))
_Static_assert(offsetof(brake_calib_t, crc32) + sizeof(uint32_t) == sizeof(brake_calib_t),
               "crc32 must be the last member of brake_calib_t");
#define CALIB_CHECK_CRC_INIT 0xFFFFFFFFu
_Static_assert(sizeof(brake_calib_t) <= 65535u, "length_bytes holds the struct's size");

/* CRC-32 a nibble at a time: a 16-entry table (64 bytes of flash) instead
 * of 1 KiB, two lookups per byte. Entry i is the CRC register after shifting
 * the 4 bits i out through the reflected polynomial 0xEDB88320. */
static uint32_t crc_update(uint32_t crc, const uint8_t *p, uint32_t n)
{
    static const uint32_t crc_nibble[16] = {
        0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u, 0x4DB26158u, 0x5005713Cu,
        0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu, 0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu,
    };
    uint32_t c = crc;
    for (uint32_t i = 0u; i < n; i++) {
        c ^= p[i];
        c = (c >> 4) ^ crc_nibble[c & 15u];
        c = (c >> 4) ^ crc_nibble[c & 15u];
    }
    return c;
}

/* The calibration as the bytes the CRC covers (a character-type view of an
 * object, which C and MISRA rule 11.3 allow for any object). */
static const uint8_t *calib_bytes(const brake_calib_t *calib)
{
    return (const uint8_t *)calib;
}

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

/* The byte offset of member m of brake_calib_t: how a refusal names the field. */
#define CALIB_AT(m) ((uint32_t)offsetof(brake_calib_t, m))

/* The efficiency strategy's map and thresholds (only when it is selected,
 * so calibrations of the other strategies may leave them zero): the first
 * member refused, or CALIB_CHECK_FIELD_NONE. */
static uint32_t efficiency_first_bad(const brake_calib_t *c)
{
    if (!fxp_is_increasing_i32(c->eff_q_speed_mmps, CALIB_Q_SPEED_POINTS)) {
        return CALIB_AT(eff_q_speed_mmps);
    }
    if (!fxp_is_increasing_i32(c->eff_q_force_N, CALIB_Q_FORCE_POINTS)) {
        return CALIB_AT(eff_q_force_N);
    }
    for (size_t i = 0u; i < CALIB_Q_POINTS; i++) {
        if (c->eff_q_rear_q15[i] < 0 || c->eff_q_rear_q15[i] > FXP_Q15_ONE) {
            return CALIB_AT(eff_q_rear_q15);
        }
    }
    if (c->eff_z_split_q15 >= c->eff_z_fade_q15) {
        return CALIB_AT(eff_z_split_q15);
    }
    if (c->eff_z_fade_q15 >= c->z_emergency_on_q15) {
        return CALIB_AT(eff_z_fade_q15);
    }
    if (c->r13h_k_coeff_q15 == 0u || c->r13h_k_coeff_q15 > FXP_Q15_ONE) {
        return CALIB_AT(r13h_k_coeff_q15);
    }
    return CALIB_CHECK_FIELD_NONE;
}

/* The first member that makes c unusable, as its offset (CALIB_AT), or
 * CALIB_CHECK_FIELD_NONE. Where a rule relates two members, the one named
 * is the one the rule bounds by the other. */
static uint32_t calib_first_bad(const brake_calib_t *c)
{
    /* Forces stay below LIMIT_FORCE_MAX_N, so sums of a few never overflow. */
    if (c->tick_us < CALIB_CHECK_TICK_MIN_us || c->tick_us > CALIB_CHECK_TICK_MAX_us) {
        return CALIB_AT(tick_us);
    }
    if (c->weight_N <= 0 || c->weight_N > LIMIT_FORCE_MAX_N) {
        return CALIB_AT(weight_N);
    }
    if (c->wheel_radius_um <= 0 || c->wheel_radius_um > LIMIT_RADIUS_MAX_um) {
        return CALIB_AT(wheel_radius_um);
    }
    if (c->gear_ratio_front_milli <= 0 || c->gear_ratio_front_milli > LIMIT_RATIO_MAX_milli) {
        return CALIB_AT(gear_ratio_front_milli);
    }
    if (c->gear_ratio_rear_milli <= 0 || c->gear_ratio_rear_milli > LIMIT_RATIO_MAX_milli) {
        return CALIB_AT(gear_ratio_rear_milli);
    }
    if (c->gear_eff_q15 == 0u || c->gear_eff_q15 > FXP_Q15_ONE) {
        return CALIB_AT(gear_eff_q15);
    }
    if (c->regen_eff_front_q15 == 0u || c->regen_eff_front_q15 > c->gear_eff_q15) {
        return CALIB_AT(regen_eff_front_q15); /* a CVT only adds losses to the gear's */
    }
    if (c->regen_chain_eff_q15 == 0u || c->regen_chain_eff_q15 > FXP_Q15_ONE) {
        return CALIB_AT(regen_chain_eff_q15);
    }
    if (!fxp_is_increasing_u16(c->curve_i_z_q15, CALIB_CURVE_I_POINTS) ||
        !calib_share_ok(c->curve_i_z_q15, CALIB_CURVE_I_POINTS)) {
        return CALIB_AT(curve_i_z_q15);
    }
    if (!calib_share_ok(c->curve_i_front_share_q15, CALIB_CURVE_I_POINTS)) {
        return CALIB_AT(curve_i_front_share_q15);
    }
    /* Both demand tables: the vote (vote.h) reads every source whichever
     * one the calibration prefers. */
    if (c->demand_source != CALIB_DEMAND_SRC_MCP && c->demand_source != CALIB_DEMAND_SRC_PEDAL) {
        return CALIB_AT(demand_source);
    }
    if (!fxp_is_increasing_i32(c->demand_mcp_kPa, CALIB_DEMAND_POINTS)) {
        return CALIB_AT(demand_mcp_kPa);
    }
    if (!calib_share_ok(c->demand_mcp_z_q15, CALIB_DEMAND_POINTS)) {
        return CALIB_AT(demand_mcp_z_q15);
    }
    if (!fxp_is_increasing_i32(c->demand_pedal_permille, CALIB_DEMAND_POINTS)) {
        return CALIB_AT(demand_pedal_permille);
    }
    if (!calib_share_ok(c->demand_pedal_z_q15, CALIB_DEMAND_POINTS)) {
        return CALIB_AT(demand_pedal_z_q15);
    }
    if (c->z_emergency_on_q15 == 0u || c->z_emergency_on_q15 > FXP_Q15_ONE) {
        return CALIB_AT(z_emergency_on_q15);
    }
    if (c->z_emergency_off_q15 > c->z_emergency_on_q15) {
        return CALIB_AT(z_emergency_off_q15);
    }
    if (!fxp_is_increasing_i32(c->env_speed_rpm, CALIB_ENV_POINTS) || c->env_speed_rpm[0] < 0) {
        return CALIB_AT(env_speed_rpm);
    }
    for (size_t i = 0u; i < CALIB_ENV_POINTS; i++) {
        if (c->env_torque_front_mNm[i] < 0 || c->env_torque_front_mNm[i] > LIMIT_TORQUE_MAX_mNm) {
            return CALIB_AT(env_torque_front_mNm);
        }
        if (c->env_torque_rear_mNm[i] < 0 || c->env_torque_rear_mNm[i] > LIMIT_TORQUE_MAX_mNm) {
            return CALIB_AT(env_torque_rear_mNm);
        }
    }
    if (c->regen_cutoff_rpm < 0) {
        return CALIB_AT(regen_cutoff_rpm);
    }
    if (c->regen_cutoff_rpm >= c->regen_fade_start_rpm) {
        return CALIB_AT(regen_fade_start_rpm);
    }
    if (c->regen_torque_rate_mNm_per_s <= 0) {
        return CALIB_AT(regen_torque_rate_mNm_per_s);
    }
    if (c->hyd_mode != CALIB_HYD_FIXED && c->hyd_mode != CALIB_HYD_INDEPENDENT) {
        return CALIB_AT(hyd_mode);
    }
    if (c->hyd_feedback != CALIB_HYD_FEEDBACK_NONE && c->hyd_feedback != CALIB_HYD_FEEDBACK_CIRCUIT) {
        return CALIB_AT(hyd_feedback);
    }
    if (c->beta_b_q15 == 0u || c->beta_b_q15 >= FXP_Q15_ONE || !beta_below_curve_i_ok(c)) {
        return CALIB_AT(beta_b_q15);
    }
    if (c->hyd_gain_front_mN_per_kPa <= 0) {
        return CALIB_AT(hyd_gain_front_mN_per_kPa);
    }
    if (c->hyd_gain_rear_mN_per_kPa <= 0 || c->hyd_gain_front_mN_per_kPa > INT32_MAX - c->hyd_gain_rear_mN_per_kPa) {
        return CALIB_AT(hyd_gain_rear_mN_per_kPa);
    }
    if (c->hyd_pressure_rate_kPa_per_s <= 0) {
        return CALIB_AT(hyd_pressure_rate_kPa_per_s);
    }
    if (c->hyd_pressure_max_kPa <= 0) {
        return CALIB_AT(hyd_pressure_max_kPa);
    }
    const int64_t hyd_force_max_N = ((int64_t)c->hyd_pressure_max_kPa *
                                     ((int64_t)c->hyd_gain_front_mN_per_kPa +
                                      c->hyd_gain_rear_mN_per_kPa)) / CALIB_CHECK_MN_PER_N;
    if (hyd_force_max_N > LIMIT_FORCE_MAX_N) {
        return CALIB_AT(hyd_pressure_max_kPa);
    }
    if (c->hyd_mode == CALIB_HYD_FIXED) {
        /* One circuit pressure: the caliper gains are the real beta_b, and
         * the split is planned with beta_b_q15, so they must agree. */
        const int64_t g_sum = (int64_t)c->hyd_gain_front_mN_per_kPa + c->hyd_gain_rear_mN_per_kPa;
        int64_t err = (int64_t)c->hyd_gain_front_mN_per_kPa * FXP_Q15_ONE -
                      (int64_t)c->beta_b_q15 * g_sum;
        err = (err < 0) ? -err : err;
        if (err > g_sum * CALIB_CHECK_BETA_GAIN_TOL_q15) {
            return CALIB_AT(hyd_gain_rear_mN_per_kPa);
        }
    }
    if (c->strategy != CALIB_STRATEGY_CURVE_I && c->strategy != CALIB_STRATEGY_EFFICIENCY &&
        c->strategy != CALIB_STRATEGY_IDEAL_MOTOR_FIRST) {
        return CALIB_AT(strategy);
    }
    if (c->strategy == CALIB_STRATEGY_EFFICIENCY) {
        const uint32_t eff_at = efficiency_first_bad(c);
        if (eff_at != CALIB_CHECK_FIELD_NONE) {
            return eff_at;
        }
    }
    if (c->rear_limit != CALIB_REAR_LIMIT_CURVE_I && c->rear_limit != CALIB_REAR_LIMIT_R13H) {
        return CALIB_AT(rear_limit);
    }
    if (c->rear_limit == CALIB_REAR_LIMIT_R13H) {
        if (c->r13h_k_coeff_q15 == 0u || c->r13h_k_coeff_q15 > FXP_Q15_ONE) {
            return CALIB_AT(r13h_k_coeff_q15);
        }
        if (c->r13h_z_end_q15 == 0u || c->r13h_z_end_q15 > STRATEGY_R13H_Z_ORDER_q15) {
            return CALIB_AT(r13h_z_end_q15);
        }
        /* The stability guard of the allowance (stab.h): a margin and a
         * low-adhesion slip inside the tyre's working range. */
        if (c->stab_slip_margin_q15 == 0u || c->stab_slip_margin_q15 > CALIB_CHECK_ABS_SLIP_MAX_q15) {
            return CALIB_AT(stab_slip_margin_q15);
        }
        if (c->stab_slip_low_mu_q15 == 0u || c->stab_slip_low_mu_q15 > CALIB_CHECK_ABS_SLIP_MAX_q15) {
            return CALIB_AT(stab_slip_low_mu_q15);
        }
    }
    if (c->lamp_off_decel_mmps2 < 0 || c->lamp_off_decel_mmps2 > c->lamp_on_decel_mmps2) {
        return CALIB_AT(lamp_off_decel_mmps2);
    }
    /* A lead longer than the slowest hydraulics anyone builds is a typo. */
    if (c->hyd_lag_comp_us > CALIB_CHECK_LAG_MAX_us) {
        return CALIB_AT(hyd_lag_comp_us);
    }
    if (c->hyd_tau_us > CALIB_CHECK_LAG_MAX_us) {
        return CALIB_AT(hyd_tau_us);
    }
    if (c->motor_tau_us > CALIB_CHECK_LAG_MAX_us) {
        return CALIB_AT(motor_tau_us);
    }
    if (c->abs_predict_us > CALIB_CHECK_LAG_MAX_us) {
        return CALIB_AT(abs_predict_us);
    }
    /* A hold of a lost demand longer than the fault-tolerant interval of a
     * driver who starts or stops braking is no longer a bridge over a short
     * outage (pushthru.h). */
    if (c->demand_hold_us > CALIB_CHECK_DEMAND_HOLD_MAX_us) {
        return CALIB_AT(demand_hold_us);
    }
    /* ABS: a band inside the target, slips of at most 0.5, positive rates. */
    if (c->abs_slip_target_q15 == 0u || c->abs_slip_target_q15 > CALIB_CHECK_ABS_SLIP_MAX_q15) {
        return CALIB_AT(abs_slip_target_q15);
    }
    if (c->abs_slip_band_q15 >= c->abs_slip_target_q15) {
        return CALIB_AT(abs_slip_band_q15);
    }
    if (c->abs_slip_on_q15 > CALIB_CHECK_ABS_SLIP_MAX_q15) {
        return CALIB_AT(abs_slip_on_q15);
    }
    if (c->abs_dump_rate_kPa_per_s <= 0) {
        return CALIB_AT(abs_dump_rate_kPa_per_s);
    }
    if (c->abs_build_rate_kPa_per_s <= 0) {
        return CALIB_AT(abs_build_rate_kPa_per_s);
    }
    if (c->abs_speed_min_mmps < 0) {
        return CALIB_AT(abs_speed_min_mmps);
    }
    if (c->abs_decel_max_mmps2 <= 0) {
        return CALIB_AT(abs_decel_max_mmps2);
    }
    /* Every cap, the maximum pressure of inactive wheels included, is a whole
     * number of CAN steps (VCU_ABS_REQ: 12 bits of ABS_CAP_STEP_kPa). */
    if (c->hyd_pressure_max_kPa > ABS_CAP_MAX_kPa || (c->hyd_pressure_max_kPa % ABS_CAP_STEP_kPa) != 0) {
        return CALIB_AT(hyd_pressure_max_kPa);
    }
    return CALIB_CHECK_FIELD_NONE;
}

brake_err_t calib_check_field(const brake_calib_t *calib, uint32_t *field_offset)
{
    uint32_t at = CALIB_CHECK_FIELD_NONE;
    brake_err_t rc = BRAKE_ERR_NULL;
    if (calib != NULL) {
        at = calib_first_bad(calib);
        rc = (at == CALIB_CHECK_FIELD_NONE) ? BRAKE_OK : BRAKE_ERR_CALIB;
    }
    if (field_offset != NULL) {
        *field_offset = at;
    }
    return rc;
}

brake_err_t calib_check(const brake_calib_t *calib)
{
    return calib_check_field(calib, NULL);
}

uint8_t calib_check_image(const brake_calib_t *calib)
{
    if (calib == NULL) {
        return CALIB_IMAGE_MAGIC;
    }
    if (calib->magic != CALIB_MAGIC) {
        return CALIB_IMAGE_MAGIC;
    }
    if (calib->layout_version != CALIB_LAYOUT_VERSION) {
        return CALIB_IMAGE_LAYOUT;
    }
    if (calib->length_bytes != (uint16_t)sizeof(brake_calib_t)) {
        return CALIB_IMAGE_LENGTH;
    }
    return (calib_check_crc(calib) == BRAKE_OK) ? CALIB_IMAGE_OK : CALIB_IMAGE_CRC;
}

uint32_t calib_check_crc32(const brake_calib_t *calib)
{
    if (calib == NULL) {
        return 0u;
    }
    return ~crc_update(CALIB_CHECK_CRC_INIT, calib_bytes(calib), CALIB_CHECK_CRC_BYTES);
}

brake_err_t calib_check_crc(const brake_calib_t *calib)
{
    if (calib == NULL) {
        return BRAKE_ERR_NULL;
    }
    return (calib_check_crc32(calib) == calib->crc32) ? BRAKE_OK : BRAKE_ERR_CALIB;
}

void calib_check_scan_init(calib_check_scan_t *s)
{
    if (s != NULL) {
        s->offset_bytes = 0u;
        s->crc = CALIB_CHECK_CRC_INIT;
        s->passes = 0u;
    }
}

brake_err_t calib_check_scan_step(calib_check_scan_t *s, const brake_calib_t *calib)
{
    if (s == NULL || calib == NULL) {
        return BRAKE_ERR_NULL;
    }
    /* A corrupted offset restarts the scan rather than reading past the image. */
    const uint32_t at = (s->offset_bytes < CALIB_CHECK_CRC_BYTES) ? s->offset_bytes : 0u;
    const uint32_t left = CALIB_CHECK_CRC_BYTES - at;
    const uint32_t n = (left < CALIB_CHECK_SCAN_CHUNK_BYTES) ? left : CALIB_CHECK_SCAN_CHUNK_BYTES;
    const uint32_t crc = crc_update((at == 0u) ? CALIB_CHECK_CRC_INIT : s->crc, &calib_bytes(calib)[at], n);
    if (at + n < CALIB_CHECK_CRC_BYTES) {
        s->offset_bytes = at + n;
        s->crc = crc;
        return BRAKE_OK;
    }
    s->offset_bytes = 0u;
    s->crc = CALIB_CHECK_CRC_INIT;
    if (~crc != calib->crc32) {
        return BRAKE_ERR_CALIB;
    }
    s->passes++;
    return BRAKE_OK;
}
