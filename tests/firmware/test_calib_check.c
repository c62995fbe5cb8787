/* SPDX-License-Identifier: MIT */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "../fakes/calib_fixture.h"
#include "abs.h"
#include "calib_check.h"
#include "unity.h"

static brake_calib_t cal;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    cal.crc32 = calib_check_crc32(&cal);
}
void tearDown(void) {}

static void test_calib_check_fixture_gives_ok(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check(&cal));
}

static void test_calib_check_null_gives_err_null(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, calib_check(NULL));
}

static void test_calib_check_gains_off_beta_gives_err_calib(void)
{
    cal.hyd_gain_rear_mN_per_kPa = 600; /* 1270 / 1870 = 0.68, beta_b 0.75 */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check(&cal));
    cal.hyd_mode = CALIB_HYD_INDEPENDENT; /* two pressures: the gains need not match */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check(&cal));
}

static void test_calib_check_hyd_feedback_unknown_gives_err_calib(void)
{
    cal.hyd_feedback = CALIB_HYD_FEEDBACK_CIRCUIT;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check(&cal));
    cal.hyd_feedback = CALIB_HYD_FEEDBACK_CIRCUIT + 1u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check(&cal));
}

static void test_calib_check_lag_above_max_gives_err_calib(void)
{
    cal.hyd_lag_comp_us = CALIB_CHECK_LAG_MAX_us + 1u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check(&cal));
}

static void test_calib_check_demand_hold_boundary(void)
{
    cal.demand_hold_us = CALIB_CHECK_DEMAND_HOLD_MAX_us;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check(&cal));
    cal.demand_hold_us = 0u;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check(&cal));
    cal.demand_hold_us = CALIB_CHECK_DEMAND_HOLD_MAX_us + 1u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check(&cal));
}

static void test_calib_check_motor_tau_above_max_gives_err_calib(void)
{
    cal.motor_tau_us = CALIB_CHECK_LAG_MAX_us;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check(&cal));
    cal.motor_tau_us = CALIB_CHECK_LAG_MAX_us + 1u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check(&cal));
}

static void test_calib_check_abs_slip_above_max_gives_err_calib(void)
{
    cal.abs_slip_on_q15 = CALIB_CHECK_ABS_SLIP_MAX_q15 + 1u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check(&cal));
}

static void test_calib_check_pressure_not_cap_step_gives_err_calib(void)
{
    cal.hyd_pressure_max_kPa = 16000 + ABS_CAP_STEP_kPa / 2;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check(&cal));
}

static void test_calib_check_unknown_rear_limit_gives_err_calib(void)
{
    cal.rear_limit = 7u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check(&cal));
}

/* ---------------------------------------------------------------- CRC */

static void test_calib_check_crc32_known_bytes_gives_zlib_crc(void)
{
    /* The published check value of CRC-32/IEEE ("123456789" -> 0xCBF43926),
     * as the first bytes of a zeroed calibration: the rest of the covered
     * bytes are zeros, which the textbook bitwise algorithm below carries on. */
    static brake_calib_t z;
    (void)memset(&z, 0, sizeof z);
    (void)memcpy(&z, "123456789", 9u);
    const uint32_t n = (uint32_t)offsetof(brake_calib_t, crc32);
    TEST_ASSERT_TRUE(n > 9u);
    /* zlib.crc32(b"123456789" + bytes(n - 9)): the check value extended
     * bitwise over the zero bytes (not the nibble table under test) */
    uint32_t want = ~0xCBF43926u;
    for (uint32_t i = 9u; i < n; i++) {
        for (int b = 0; b < 8; b++) {
            want = ((want & 1u) != 0u) ? ((want >> 1) ^ 0xEDB88320u) : (want >> 1);
        }
    }
    want = ~want;
    TEST_ASSERT_EQUAL_HEX32(want, calib_check_crc32(&z));
}

static void test_calib_check_crc_fixture_sealed_gives_ok(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check_crc(&cal));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, calib_check_crc(NULL));
    TEST_ASSERT_EQUAL_HEX32(0u, calib_check_crc32(NULL));
}

static void test_calib_check_crc_any_one_byte_flipped_gives_err_calib(void)
{
    const size_t n = offsetof(brake_calib_t, crc32) + sizeof cal.crc32;
    for (size_t i = 0u; i < n; i++) {
        brake_calib_t c = cal;
        ((uint8_t *)&c)[i] ^= 0x01u;
        TEST_ASSERT_EQUAL_INT_MESSAGE(BRAKE_ERR_CALIB, calib_check_crc(&c), "a flipped byte went unnoticed");
    }
}

/* Scan steps until a whole image is done; returns the last result. */
static int scan_whole(calib_check_scan_t *s, const brake_calib_t *c, uint32_t *steps)
{
    const uint32_t n = (uint32_t)offsetof(brake_calib_t, crc32);
    const uint32_t per_image = (n + CALIB_CHECK_SCAN_CHUNK_BYTES - 1u) / CALIB_CHECK_SCAN_CHUNK_BYTES;
    int rc = BRAKE_OK;
    for (uint32_t k = 0u; k < per_image; k++) {
        rc = calib_check_scan_step(s, c);
        (*steps)++;
    }
    return rc;
}

static void test_calib_check_scan_good_image_ok_every_step_pass_counted(void)
{
    calib_check_scan_t s;
    calib_check_scan_init(&s);
    uint32_t steps = 0u;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, scan_whole(&s, &cal, &steps));
    TEST_ASSERT_EQUAL_UINT32(1u, s.passes);
    TEST_ASSERT_EQUAL_UINT32(0u, s.offset_bytes); /* starts over */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, scan_whole(&s, &cal, &steps));
    TEST_ASSERT_EQUAL_UINT32(2u, s.passes);
}

static void test_calib_check_scan_flipped_byte_err_calib_at_end_of_image(void)
{
    calib_check_scan_t s;
    calib_check_scan_init(&s);
    ((uint8_t *)&cal)[offsetof(brake_calib_t, hyd_gain_rear_mN_per_kPa)] ^= 0x80u;
    const uint32_t n = (uint32_t)offsetof(brake_calib_t, crc32);
    const uint32_t per_image = (n + CALIB_CHECK_SCAN_CHUNK_BYTES - 1u) / CALIB_CHECK_SCAN_CHUNK_BYTES;
    for (uint32_t k = 0u; k + 1u < per_image; k++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check_scan_step(&s, &cal)); /* not known before the end */
    }
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check_scan_step(&s, &cal));
    TEST_ASSERT_EQUAL_UINT32(0u, s.passes);
}

static void test_calib_check_scan_corrupted_offset_restarts_never_reads_past(void)
{
    calib_check_scan_t s;
    calib_check_scan_init(&s);
    s.offset_bytes = 0xFFFFFFF0u;
    uint32_t steps = 0u;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, scan_whole(&s, &cal, &steps)); /* restarted at 0: a whole good image */
    TEST_ASSERT_EQUAL_UINT32(1u, s.passes);
}

static void test_calib_check_scan_null_gives_err_null(void)
{
    calib_check_scan_t s;
    calib_check_scan_init(&s);
    calib_check_scan_init(NULL);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, calib_check_scan_step(NULL, &cal));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, calib_check_scan_step(&s, NULL));
}


/* ------------------------------------------- the refused member, by offset */

static void test_calib_check_field_fixture_gives_ok_field_none(void)
{
    uint32_t at = 0u;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check_field(&cal, &at));
    TEST_ASSERT_EQUAL_UINT32(CALIB_CHECK_FIELD_NONE, at);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check_field(&cal, NULL));
}

static void test_calib_check_field_null_gives_err_null_field_none(void)
{
    uint32_t at = 0u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, calib_check_field(NULL, &at));
    TEST_ASSERT_EQUAL_UINT32(CALIB_CHECK_FIELD_NONE, at);
}

/* beta_b 0.55 below the fixture's curve-I front share at z_emergency_on
 * (0.5 + 0.225 x 0.70 = 0.6575): the hydraulic line would brake the rear
 * above curve I. The gains are made to agree, so only beta_b is wrong. */
static void test_calib_check_field_beta_below_curve_i_names_beta_b(void)
{
    cal.beta_b_q15 = 18022u; /* 0.55 */
    cal.hyd_gain_rear_mN_per_kPa = 1039; /* 1270 / (1270 + 1039) = 0.550 */
    uint32_t at = 0u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check_field(&cal, &at));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)offsetof(brake_calib_t, beta_b_q15), at);
    cal.beta_b_q15 = 21627u; /* 0.66: just above 0.6575 */
    cal.hyd_gain_rear_mN_per_kPa = 654; /* 1270 / 1924 = 0.660 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check_field(&cal, &at));
}

/* The tick: 1 ms .. 50 ms, both ends included. */
static void test_calib_check_field_tick_outside_1_to_50ms_names_tick(void)
{
    const uint32_t bad[] = {0u, CALIB_CHECK_TICK_MIN_us - 1u, CALIB_CHECK_TICK_MAX_us + 1u, 4000000000u};
    for (size_t i = 0u; i < sizeof bad / sizeof bad[0]; i++) {
        cal.tick_us = bad[i];
        uint32_t at = 0u;
        TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check_field(&cal, &at));
        TEST_ASSERT_EQUAL_UINT32((uint32_t)offsetof(brake_calib_t, tick_us), at);
    }
    cal.tick_us = CALIB_CHECK_TICK_MIN_us;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check(&cal));
    cal.tick_us = CALIB_CHECK_TICK_MAX_us;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check(&cal));
}

static void test_calib_check_field_lag_and_pressure_name_their_member(void)
{
    uint32_t at = 0u;
    cal.hyd_tau_us = CALIB_CHECK_LAG_MAX_us + 1u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check_field(&cal, &at));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)offsetof(brake_calib_t, hyd_tau_us), at);
    cal = calib_fixture_ma2020();
    cal.hyd_pressure_max_kPa = 16002; /* not a whole ABS_CAP_STEP_kPa */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check_field(&cal, &at));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)offsetof(brake_calib_t, hyd_pressure_max_kPa), at);
}

/* ----------------------------------------------- the start-up image check */

static void test_calib_check_image_fixture_sealed_gives_ok(void)
{
    TEST_ASSERT_EQUAL_UINT8(CALIB_IMAGE_OK, calib_check_image(&cal));
}

static void test_calib_check_image_header_faults_named_before_crc(void)
{
    TEST_ASSERT_EQUAL_UINT8(CALIB_IMAGE_MAGIC, calib_check_image(NULL));
    brake_calib_t c = cal;
    c.magic ^= 1u;
    TEST_ASSERT_EQUAL_UINT8(CALIB_IMAGE_MAGIC, calib_check_image(&c));
    c = cal;
    c.layout_version = (uint16_t)(CALIB_LAYOUT_VERSION + 1u);
    TEST_ASSERT_EQUAL_UINT8(CALIB_IMAGE_LAYOUT, calib_check_image(&c));
    c.crc32 = calib_check_crc32(&c); /* a sealed image of another layout is still refused */
    TEST_ASSERT_EQUAL_UINT8(CALIB_IMAGE_LAYOUT, calib_check_image(&c));
    c = cal;
    c.length_bytes = (uint16_t)(sizeof(brake_calib_t) - 4u);
    c.crc32 = calib_check_crc32(&c);
    TEST_ASSERT_EQUAL_UINT8(CALIB_IMAGE_LENGTH, calib_check_image(&c));
    c = cal;
    ((uint8_t *)&c)[offsetof(brake_calib_t, beta_b_q15)] ^= 0x04u;
    TEST_ASSERT_EQUAL_UINT8(CALIB_IMAGE_CRC, calib_check_image(&c));
}


/* Each rule names the member it bounds: one bad value at a time on the
 * fixture, the offset calib_check_field reports against offsetof. */
#define BAD_CASES 27u
static uint32_t bad_case(brake_calib_t *c, unsigned k)
{
    const uint16_t k_07_q15 = 22938u; /* R13-H coefficient 0.7 (M1) */
    switch (k) {
    case 0u: c->weight_N = 0; return (uint32_t)offsetof(brake_calib_t, weight_N);
    case 1u: c->wheel_radius_um = 0; return (uint32_t)offsetof(brake_calib_t, wheel_radius_um);
    case 2u: c->gear_ratio_front_milli = 0; return (uint32_t)offsetof(brake_calib_t, gear_ratio_front_milli);
    case 3u: c->gear_ratio_rear_milli = 0; return (uint32_t)offsetof(brake_calib_t, gear_ratio_rear_milli);
    case 4u: c->gear_eff_q15 = 0u; return (uint32_t)offsetof(brake_calib_t, gear_eff_q15);
    case 5u: c->regen_chain_eff_q15 = 0u; return (uint32_t)offsetof(brake_calib_t, regen_chain_eff_q15);
    case 6u: c->demand_mcp_z_q15[3] = 40000u; return (uint32_t)offsetof(brake_calib_t, demand_mcp_z_q15);
    case 7u: c->demand_pedal_z_q15[3] = 40000u; return (uint32_t)offsetof(brake_calib_t, demand_pedal_z_q15);
    case 8u: c->env_torque_front_mNm[2] = -1; return (uint32_t)offsetof(brake_calib_t, env_torque_front_mNm);
    case 9u: c->env_torque_rear_mNm[2] = -1; return (uint32_t)offsetof(brake_calib_t, env_torque_rear_mNm);
    case 10u: c->regen_cutoff_rpm = -1; return (uint32_t)offsetof(brake_calib_t, regen_cutoff_rpm);
    case 11u: c->regen_fade_start_rpm = c->regen_cutoff_rpm; return (uint32_t)offsetof(brake_calib_t, regen_fade_start_rpm);
    case 12u: c->hyd_gain_rear_mN_per_kPa = 0; return (uint32_t)offsetof(brake_calib_t, hyd_gain_rear_mN_per_kPa);
    case 13u:
        c->rear_limit = CALIB_REAR_LIMIT_R13H;
        c->r13h_k_coeff_q15 = 0u;
        return (uint32_t)offsetof(brake_calib_t, r13h_k_coeff_q15);
    case 14u:
        c->rear_limit = CALIB_REAR_LIMIT_R13H;
        c->r13h_k_coeff_q15 = k_07_q15;
        c->r13h_z_end_q15 = 0u;
        return (uint32_t)offsetof(brake_calib_t, r13h_z_end_q15);
    case 15u:
        c->rear_limit = CALIB_REAR_LIMIT_R13H;
        c->r13h_k_coeff_q15 = k_07_q15;
        c->stab_slip_margin_q15 = 0u;
        return (uint32_t)offsetof(brake_calib_t, stab_slip_margin_q15);
    case 16u:
        c->rear_limit = CALIB_REAR_LIMIT_R13H;
        c->r13h_k_coeff_q15 = k_07_q15;
        c->stab_slip_low_mu_q15 = 0u;
        return (uint32_t)offsetof(brake_calib_t, stab_slip_low_mu_q15);
    case 17u: c->hyd_lag_comp_us = CALIB_CHECK_LAG_MAX_us + 1u; return (uint32_t)offsetof(brake_calib_t, hyd_lag_comp_us);
    case 18u: c->motor_tau_us = CALIB_CHECK_LAG_MAX_us + 1u; return (uint32_t)offsetof(brake_calib_t, motor_tau_us);
    case 19u: c->abs_predict_us = CALIB_CHECK_LAG_MAX_us + 1u; return (uint32_t)offsetof(brake_calib_t, abs_predict_us);
    case 20u: c->demand_hold_us = CALIB_CHECK_DEMAND_HOLD_MAX_us + 1u; return (uint32_t)offsetof(brake_calib_t, demand_hold_us);
    case 21u: c->abs_slip_target_q15 = 0u; return (uint32_t)offsetof(brake_calib_t, abs_slip_target_q15);
    case 22u: c->abs_slip_band_q15 = c->abs_slip_target_q15; return (uint32_t)offsetof(brake_calib_t, abs_slip_band_q15);
    case 23u: c->abs_dump_rate_kPa_per_s = 0; return (uint32_t)offsetof(brake_calib_t, abs_dump_rate_kPa_per_s);
    case 24u: c->abs_build_rate_kPa_per_s = 0; return (uint32_t)offsetof(brake_calib_t, abs_build_rate_kPa_per_s);
    case 25u: c->abs_speed_min_mmps = -1; return (uint32_t)offsetof(brake_calib_t, abs_speed_min_mmps);
    default: c->abs_decel_max_mmps2 = 0; return (uint32_t)offsetof(brake_calib_t, abs_decel_max_mmps2);
    }
}

static void test_calib_check_field_each_rule_names_its_member(void)
{
    for (unsigned k = 0u; k < BAD_CASES; k++) {
        brake_calib_t c = calib_fixture_ma2020();
        const uint32_t want = bad_case(&c, k);
        uint32_t at = CALIB_CHECK_FIELD_NONE;
        TEST_ASSERT_EQUAL_INT_MESSAGE(BRAKE_ERR_CALIB, calib_check_field(&c, &at), "case refused");
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(want, at, "case names its member");
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_calib_check_fixture_gives_ok);
    RUN_TEST(test_calib_check_null_gives_err_null);
    RUN_TEST(test_calib_check_gains_off_beta_gives_err_calib);
    RUN_TEST(test_calib_check_hyd_feedback_unknown_gives_err_calib);
    RUN_TEST(test_calib_check_lag_above_max_gives_err_calib);
    RUN_TEST(test_calib_check_demand_hold_boundary);
    RUN_TEST(test_calib_check_motor_tau_above_max_gives_err_calib);
    RUN_TEST(test_calib_check_abs_slip_above_max_gives_err_calib);
    RUN_TEST(test_calib_check_pressure_not_cap_step_gives_err_calib);
    RUN_TEST(test_calib_check_unknown_rear_limit_gives_err_calib);
    RUN_TEST(test_calib_check_crc32_known_bytes_gives_zlib_crc);
    RUN_TEST(test_calib_check_crc_fixture_sealed_gives_ok);
    RUN_TEST(test_calib_check_crc_any_one_byte_flipped_gives_err_calib);
    RUN_TEST(test_calib_check_scan_good_image_ok_every_step_pass_counted);
    RUN_TEST(test_calib_check_scan_flipped_byte_err_calib_at_end_of_image);
    RUN_TEST(test_calib_check_scan_corrupted_offset_restarts_never_reads_past);
    RUN_TEST(test_calib_check_scan_null_gives_err_null);
    RUN_TEST(test_calib_check_field_fixture_gives_ok_field_none);
    RUN_TEST(test_calib_check_field_null_gives_err_null_field_none);
    RUN_TEST(test_calib_check_field_beta_below_curve_i_names_beta_b);
    RUN_TEST(test_calib_check_field_tick_outside_1_to_50ms_names_tick);
    RUN_TEST(test_calib_check_field_lag_and_pressure_name_their_member);
    RUN_TEST(test_calib_check_image_fixture_sealed_gives_ok);
    RUN_TEST(test_calib_check_image_header_faults_named_before_crc);
    RUN_TEST(test_calib_check_field_each_rule_names_its_member);
    return UNITY_END();
}
