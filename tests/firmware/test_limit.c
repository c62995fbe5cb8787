/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "fxp.h"
#include "limit.h"
#include "unity.h"

static brake_calib_t cal;

void setUp(void)
{
    cal = calib_fixture_ma2020();
}
void tearDown(void) {}

static void test_limit_envelope_front_mNm_breakpoints_and_between(void)
{
    TEST_ASSERT_EQUAL_INT32(95500, limit_envelope_front_mNm(&cal, 0));
    TEST_ASSERT_EQUAL_INT32(95500, limit_envelope_front_mNm(&cal, 2000));
    /* 2125 rpm: 95500 - 10617 / 2 = 95500 - 5308.5, step rounded to 5309 */
    TEST_ASSERT_EQUAL_INT32(90191, limit_envelope_front_mNm(&cal, 2125));
    TEST_ASSERT_EQUAL_INT32(28648, limit_envelope_rear_mNm(&cal, 5000));
}

static void test_limit_envelope_front_mNm_beyond_and_negative_uses_abs_clamped(void)
{
    TEST_ASSERT_EQUAL_INT32(28648, limit_envelope_front_mNm(&cal, 9000));
    TEST_ASSERT_EQUAL_INT32(95500, limit_envelope_front_mNm(&cal, -2000));
    TEST_ASSERT_EQUAL_INT32(50930, limit_envelope_rear_mNm(&cal, -3750));
    TEST_ASSERT_EQUAL_INT32(28648, limit_envelope_front_mNm(&cal, INT32_MIN));
}

static void test_limit_fade_q15_cutoff_mid_full(void)
{
    TEST_ASSERT_EQUAL_INT32(0, limit_fade_q15(&cal, 500));
    TEST_ASSERT_EQUAL_INT32(0, limit_fade_q15(&cal, 400));
    /* 650 rpm: (650 - 500) / (800 - 500) = 0.5 */
    TEST_ASSERT_EQUAL_INT32(16384, limit_fade_q15(&cal, 650));
    TEST_ASSERT_EQUAL_INT32(FXP_Q15_ONE, limit_fade_q15(&cal, 800));
    TEST_ASSERT_EQUAL_INT32(FXP_Q15_ONE, limit_fade_q15(&cal, 4000));
    /* 501 rpm: 32768 / 300 = 109.2 -> 109 */
    TEST_ASSERT_EQUAL_INT32(109, limit_fade_q15(&cal, 501));
}

static void test_limit_fade_q15_reversing_gives_zero(void)
{
    TEST_ASSERT_EQUAL_INT32(0, limit_fade_q15(&cal, -2000));
    TEST_ASSERT_EQUAL_INT32(0, limit_fade_q15(&cal, INT32_MIN));
}

static void test_limit_force_from_torque_N_peak_torque_hand_value(void)
{
    /* 95.5 Nm * 5.46 / (0.97 * 0.280 m): 95500 * 5460 * 32768 / (31785 *
     * 280000) = 1919.84 -> 1920 N */
    TEST_ASSERT_EQUAL_INT32(1920, limit_force_from_torque_N(&cal, 95500, LIMIT_AXLE_FRONT));
    /* 10 Nm -> 201.03 -> 201 N; sign kept */
    TEST_ASSERT_EQUAL_INT32(201, limit_force_from_torque_N(&cal, 10000, LIMIT_AXLE_REAR));
    TEST_ASSERT_EQUAL_INT32(-201, limit_force_from_torque_N(&cal, -10000, LIMIT_AXLE_REAR));
    TEST_ASSERT_EQUAL_INT32(0, limit_force_from_torque_N(&cal, 0, LIMIT_AXLE_FRONT));
}

static void test_limit_torque_from_force_mNm_hand_value_and_round_trip(void)
{
    /* 2000 N * 0.280 m * 0.97 / 5.46: 2000 * 280000 * 31785 / (32768 * 5460)
     * = 99487.3 -> 99487 mNm */
    TEST_ASSERT_EQUAL_INT32(99487, limit_torque_from_force_mNm(&cal, 2000, LIMIT_AXLE_FRONT));
    /* 1920 N -> 95507.8 -> 95508 mNm */
    TEST_ASSERT_EQUAL_INT32(95508, limit_torque_from_force_mNm(&cal, 1920, LIMIT_AXLE_FRONT));
    for (int32_t f = 0; f <= 3000; f += 7) {
        const int32_t t = limit_torque_from_force_mNm(&cal, f, LIMIT_AXLE_FRONT);
        TEST_ASSERT_EQUAL_INT32(f, limit_force_from_torque_N(&cal, t, LIMIT_AXLE_FRONT));
    }
}

static void test_limit_force_from_torque_N_extreme_inputs_no_overflow(void)
{
    cal.gear_ratio_front_milli = INT32_MAX;
    const int32_t f = limit_force_from_torque_N(&cal, INT32_MAX, LIMIT_AXLE_FRONT);
    TEST_ASSERT_TRUE(f > 0);
    const int32_t t = limit_torque_from_force_mNm(&cal, INT32_MIN, LIMIT_AXLE_REAR);
    TEST_ASSERT_TRUE(t < 0);
}

/* A front path with a CVT loses more than the gear alone: the same regen
 * torque brakes the front wheels harder, by gear_eff / regen_eff_front, and
 * the rear keeps the gear's efficiency. */
static void test_limit_force_from_torque_N_front_path_eff_front_only(void)
{
    cal.regen_eff_front_q15 = 29403u; /* 0.97 x a CVT at 0.925 (tables/yang2020.toml) */
    /* 95.5 Nm * 5.46 / (0.8973 * 0.280 m): 95500 * 5460 * 32768 / (29403 * 280000) = 2075.4 -> 2075 N */
    TEST_ASSERT_EQUAL_INT32(2075, limit_force_from_torque_N(&cal, 95500, LIMIT_AXLE_FRONT));
    TEST_ASSERT_EQUAL_INT32(1920, limit_force_from_torque_N(&cal, 95500, LIMIT_AXLE_REAR));
    /* and a front force needs less motor torque: 2000 * 280000 * 29403 / (32768 * 5460) = 92031.6 */
    TEST_ASSERT_EQUAL_INT32(92032, limit_torque_from_force_mNm(&cal, 2000, LIMIT_AXLE_FRONT));
    TEST_ASSERT_EQUAL_INT32(99487, limit_torque_from_force_mNm(&cal, 2000, LIMIT_AXLE_REAR));
}

static void test_limit_shaft_power_W_rated_point_hand_value(void)
{
    /* 95.5 Nm * 2000 rpm * 2 pi / 60 = 20001.5 W -> 20001 */
    TEST_ASSERT_EQUAL_INT32(20001, limit_shaft_power_W(95500, 2000));
    TEST_ASSERT_EQUAL_INT32(20001, limit_shaft_power_W(-95500, -2000));
    TEST_ASSERT_EQUAL_INT32(0, limit_shaft_power_W(95500, 0));
}

static void test_limit_battery_power_W_min_of_power_and_vi(void)
{
    /* 144 V * 100 A = 14.4 kW below the 20 kW BMS limit */
    TEST_ASSERT_EQUAL_INT32(14400, limit_battery_power_W(20000, 144000, 100000));
    TEST_ASSERT_EQUAL_INT32(20000, limit_battery_power_W(20000, 144000, 200000));
    TEST_ASSERT_EQUAL_INT32(0, limit_battery_power_W(-5, 144000, 200000));
    TEST_ASSERT_EQUAL_INT32(0, limit_battery_power_W(20000, 144000, -1));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, limit_battery_power_W(INT32_MAX, INT32_MAX, INT32_MAX));
}

static void test_limit_regen_ample_battery_gives_envelope(void)
{
    limit_regen_t l;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK,
                          limit_regen(&cal, 2000, 2000, 100000, 100000, false, false, 100000, &l));
    TEST_ASSERT_EQUAL_INT32(95500, l.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(95500, l.torque_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(1920, l.force_front_N);
    TEST_ASSERT_EQUAL_INT32(1920, l.force_rear_N);
    TEST_ASSERT_EQUAL_INT32(FXP_Q15_ONE, l.battery_scale_q15);
    TEST_ASSERT_EQUAL_UINT32(0u, l.flags);
}

static void test_limit_regen_inverter_lower_takes_min(void)
{
    limit_regen_t l;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK,
                          limit_regen(&cal, 2000, 2000, 30000, -5, false, false, 100000, &l));
    TEST_ASSERT_EQUAL_INT32(30000, l.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, l.torque_rear_mNm);
}

static void test_limit_regen_fault_gives_zero_and_flag(void)
{
    limit_regen_t l;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK,
                          limit_regen(&cal, 2000, 2000, 100000, 100000, true, false, 100000, &l));
    TEST_ASSERT_EQUAL_INT32(0, l.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, l.force_front_N);
    TEST_ASSERT_EQUAL_INT32(95500, l.torque_rear_mNm);
    TEST_ASSERT_EQUAL_UINT32(LIMIT_FLAG_FAULT_FRONT, l.flags);
}

static void test_limit_regen_fade_band_scales_and_flags(void)
{
    limit_regen_t l;
    /* motor speeds 500 / 650 / 800 rpm: fade 0, 0.5, 1 of 95.5 Nm */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK,
                          limit_regen(&cal, 650, 500, 100000, 100000, false, false, 100000, &l));
    TEST_ASSERT_EQUAL_INT32(47750, l.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, l.torque_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(16384, l.fade_front_q15);
    TEST_ASSERT_TRUE((l.flags & LIMIT_FLAG_SPEED_FADE) != 0u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK,
                          limit_regen(&cal, 800, 800, 100000, 100000, false, false, 100000, &l));
    TEST_ASSERT_EQUAL_INT32(95500, l.torque_front_mNm);
    TEST_ASSERT_EQUAL_UINT32(0u, l.flags);
}

static void test_limit_regen_battery_short_scales_both_equally(void)
{
    limit_regen_t l;
    /* 20 kW battery / 0.95 chain = 21052 W shaft; envelopes 2 x 20001 W =
     * 40002 W; each torque 95500 * 21052 / 40002 = 50259.1 -> 50259 mNm;
     * factor 21052 * 32768 / 40002 = 17244.9 -> 17244 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK,
                          limit_regen(&cal, 2000, 2000, 100000, 100000, false, false, 20000, &l));
    TEST_ASSERT_EQUAL_INT32(50259, l.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(50259, l.torque_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(17244, l.battery_scale_q15);
    TEST_ASSERT_EQUAL_UINT32(LIMIT_FLAG_BATTERY_LIMITED, l.flags);
    const int32_t p = limit_shaft_power_W(l.torque_front_mNm, 2000) +
                      limit_shaft_power_W(l.torque_rear_mNm, 2000);
    TEST_ASSERT_TRUE(p <= 21052);
}

static void test_limit_regen_battery_zero_gives_no_regen(void)
{
    limit_regen_t l;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK,
                          limit_regen(&cal, 2000, 2000, 100000, 100000, false, false, 0, &l));
    TEST_ASSERT_EQUAL_INT32(0, l.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, l.torque_rear_mNm);
    TEST_ASSERT_EQUAL_UINT32(LIMIT_FLAG_BATTERY_LIMITED, l.flags);
}

static void test_limit_regen_null_returns_error(void)
{
    limit_regen_t l;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL,
                          limit_regen(NULL, 2000, 2000, 1, 1, false, false, 1, &l));
    TEST_ASSERT_EQUAL_INT32(0, l.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL,
                          limit_regen(&cal, 2000, 2000, 1, 1, false, false, 1, NULL));
}

static void test_limit_step_for_dt_tick_and_rounding(void)
{
    TEST_ASSERT_EQUAL_INT32(1500, limit_step_for_dt(300000, 5000)); /* 300 Nm/s * 5 ms */
    TEST_ASSERT_EQUAL_INT32(200, limit_step_for_dt(40000, 5000));   /* 40 MPa/s * 5 ms */
    TEST_ASSERT_EQUAL_INT32(1, limit_step_for_dt(1, 500000));       /* 0.5 -> 1 */
    TEST_ASSERT_EQUAL_INT32(0, limit_step_for_dt(1, 499999));
    TEST_ASSERT_EQUAL_INT32(0, limit_step_for_dt(300000, 0));
    TEST_ASSERT_EQUAL_INT32(0, limit_step_for_dt(-300000, 5000));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, limit_step_for_dt(INT32_MAX, UINT32_MAX));
}

static void test_limit_slew_torque_mNm_limits_per_tick(void)
{
    TEST_ASSERT_EQUAL_INT32(1500, limit_slew_torque_mNm(&cal, 0, 95500, 5000));
    TEST_ASSERT_EQUAL_INT32(94000, limit_slew_torque_mNm(&cal, 95500, 0, 5000));
    TEST_ASSERT_EQUAL_INT32(3000, limit_slew_torque_mNm(&cal, 0, 95500, 10000));
    TEST_ASSERT_EQUAL_INT32(700, limit_slew_torque_mNm(&cal, 0, 700, 5000));
}

static void test_limit_slew_pressure_kPa_limits_apply_and_release(void)
{
    TEST_ASSERT_EQUAL_INT32(1200, limit_slew_pressure_kPa(&cal, 1000, 5000, 5000));
    TEST_ASSERT_EQUAL_INT32(800, limit_slew_pressure_kPa(&cal, 1000, 0, 5000));
    TEST_ASSERT_EQUAL_INT32(1100, limit_slew_pressure_kPa(&cal, 1000, 1100, 5000));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_limit_envelope_front_mNm_breakpoints_and_between);
    RUN_TEST(test_limit_envelope_front_mNm_beyond_and_negative_uses_abs_clamped);
    RUN_TEST(test_limit_fade_q15_cutoff_mid_full);
    RUN_TEST(test_limit_fade_q15_reversing_gives_zero);
    RUN_TEST(test_limit_force_from_torque_N_peak_torque_hand_value);
    RUN_TEST(test_limit_torque_from_force_mNm_hand_value_and_round_trip);
    RUN_TEST(test_limit_force_from_torque_N_extreme_inputs_no_overflow);
    RUN_TEST(test_limit_force_from_torque_N_front_path_eff_front_only);
    RUN_TEST(test_limit_shaft_power_W_rated_point_hand_value);
    RUN_TEST(test_limit_battery_power_W_min_of_power_and_vi);
    RUN_TEST(test_limit_regen_ample_battery_gives_envelope);
    RUN_TEST(test_limit_regen_inverter_lower_takes_min);
    RUN_TEST(test_limit_regen_fault_gives_zero_and_flag);
    RUN_TEST(test_limit_regen_fade_band_scales_and_flags);
    RUN_TEST(test_limit_regen_battery_short_scales_both_equally);
    RUN_TEST(test_limit_regen_battery_zero_gives_no_regen);
    RUN_TEST(test_limit_regen_null_returns_error);
    RUN_TEST(test_limit_step_for_dt_tick_and_rounding);
    RUN_TEST(test_limit_slew_torque_mNm_limits_per_tick);
    RUN_TEST(test_limit_slew_pressure_kPa_limits_apply_and_release);
    return UNITY_END();
}
