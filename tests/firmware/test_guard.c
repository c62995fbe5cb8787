/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "guard.h"
#include "limit.h"
#include "strategy.h"
#include "unity.h"

/* Fixture curve I: front share 0.5 at z 0, 17121/32768 at z 0.10. */
static brake_calib_t cal;

void setUp(void)
{
    cal = calib_fixture_ma2020();
}
void tearDown(void) {}

static void test_guard_z_of_force_q15_weight_gives_one(void)
{
    TEST_ASSERT_EQUAL_INT32(32768, guard_z_of_force_q15(&cal, CALIB_FIXTURE_WEIGHT_N));
    TEST_ASSERT_EQUAL_INT32(32768, guard_z_of_force_q15(&cal, 2 * CALIB_FIXTURE_WEIGHT_N));
    TEST_ASSERT_EQUAL_INT32(0, guard_z_of_force_q15(&cal, -100));
}

static void test_guard_rear_max_N_curve_i_at_zero_gives_front(void)
{
    TEST_ASSERT_EQUAL_INT32(1000, guard_rear_max_N(&cal, 1000, 0, 0, false));
}

static void test_guard_rear_max_N_two_strengths_gives_higher(void)
{
    /* floor(1000 (32768 - 17121) / 17121) = 913 */
    TEST_ASSERT_EQUAL_INT32(913, guard_rear_max_N(&cal, 1000, 0, 3277, false));
    TEST_ASSERT_EQUAL_INT32(913, guard_rear_max_N(&cal, 1000, 3277, 0, false));
}

static void test_guard_rear_max_N_r13h_allowance_raises_limit(void)
{
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    cal.strategy = CALIB_STRATEGY_EFFICIENCY;
    cal.r13h_k_coeff_q15 = 22938;
    const int32_t r13h_N = strategy_rear_r13h_max_N(&cal, 1638);
    TEST_ASSERT_TRUE(r13h_N > 0);
    TEST_ASSERT_EQUAL_INT32(r13h_N, guard_rear_max_N(&cal, 0, 1638, 1638, false));
    /* At 0.15 and above only curve I is left. */
    TEST_ASSERT_EQUAL_INT32(0, guard_rear_max_N(&cal, 0, 1638, 4915, false));
    /* The stability guard's fallback takes it away. */
    TEST_ASSERT_EQUAL_INT32(0, guard_rear_max_N(&cal, 0, 1638, 1638, true));
    TEST_ASSERT_FALSE(guard_rear_above(&cal, 0, r13h_N, 1638, 1638, false));
    TEST_ASSERT_TRUE(guard_rear_above(&cal, 0, r13h_N, 1638, 1638, true));
    TEST_ASSERT_EQUAL_INT32(r13h_N, guard_rear_excess_N(&cal, 0, r13h_N, 1638, 1638, true));
    cal.rear_limit = CALIB_REAR_LIMIT_CURVE_I;
    TEST_ASSERT_EQUAL_INT32(0, guard_rear_max_N(&cal, 0, 1638, 1638, false));
}

static void test_guard_rear_max_N_r13h_for_curve_i_strategies_curve_i_only(void)
{
    /* curve_i and ideal_motor_first keep curve I as a hard limit whatever
     * rear_limit says. */
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    cal.r13h_k_coeff_q15 = 22938;
    const uint8_t strategies[2] = {CALIB_STRATEGY_CURVE_I, CALIB_STRATEGY_IDEAL_MOTOR_FIRST};
    for (unsigned i = 0u; i < 2u; i++) {
        cal.strategy = strategies[i];
        TEST_ASSERT_FALSE(strategy_r13h_allowed(&cal));
        TEST_ASSERT_EQUAL_INT32(0, strategy_rear_r13h_max_N(&cal, 1638));
        TEST_ASSERT_EQUAL_INT32(0, guard_rear_max_N(&cal, 0, 1638, 1638, false));
    }
    cal.strategy = CALIB_STRATEGY_EFFICIENCY;
    TEST_ASSERT_TRUE(strategy_r13h_allowed(&cal));
}

static void test_guard_rear_above_within_tolerance_false(void)
{
    TEST_ASSERT_FALSE(guard_rear_above(&cal, 1000, 1000 + GUARD_TOL_N, 0, 0, false));
    TEST_ASSERT_TRUE(guard_rear_above(&cal, 1000, 1000 + GUARD_TOL_N + 1, 0, 0, false));
}

static void test_guard_rear_above_agrees_with_rear_max_N_everywhere(void)
{
    cal.r13h_k_coeff_q15 = 22938;
    for (int lim = 0; lim < 2; lim++) {
        cal.rear_limit = (uint8_t)((lim == 0) ? CALIB_REAR_LIMIT_CURVE_I : CALIB_REAR_LIMIT_R13H);
        cal.strategy = CALIB_STRATEGY_EFFICIENCY;
        for (int32_t z = 0; z <= 32768; z += 1024) {
            for (int32_t front = 0; front <= 9000; front += 450) {
                const int32_t z_cmd = (z * 3) / 4;
                const int32_t rear_max = guard_rear_max_N(&cal, front, z, z_cmd, false);
                TEST_ASSERT_FALSE(guard_rear_above(&cal, front, rear_max + GUARD_TOL_N, z, z_cmd, false));
                TEST_ASSERT_TRUE(guard_rear_above(&cal, front, rear_max + GUARD_TOL_N + 1, z, z_cmd, false));
            }
        }
    }
}

static void test_guard_rear_excess_N_above_gives_distance_below_zero(void)
{
    TEST_ASSERT_EQUAL_INT32(10, guard_rear_excess_N(&cal, 1000, 1010, 0, 0, false));
    TEST_ASSERT_EQUAL_INT32(0, guard_rear_excess_N(&cal, 1000, 1000, 0, 0, false));
    TEST_ASSERT_EQUAL_INT32(0, guard_rear_excess_N(&cal, 1000, 900, 0, 3277, false));
    TEST_ASSERT_EQUAL_INT32(87, guard_rear_excess_N(&cal, 1000, 1000, 0, 3277, false));
}

static brake_tick_t tick_with_rear_regen(int32_t reg_rear_N)
{
    brake_tick_t t = {0};
    t.hyd_front_N = 1000;
    t.hyd_rear_N = 500;
    t.reg_rear_mNm = limit_torque_from_force_mNm(&cal, reg_rear_N, LIMIT_AXLE_REAR);
    t.reg_rear_N = limit_force_from_torque_N(&cal, t.reg_rear_mNm, LIMIT_AXLE_REAR);
    return t;
}

static void test_guard_trim_rear_regen_above_cuts_to_limit(void)
{
    brake_tick_t t = tick_with_rear_regen(800);
    TEST_ASSERT_TRUE(guard_trim_rear_regen(&cal, &t, 0));
    TEST_ASSERT_TRUE(brake_tick_rear_N(&t) <= guard_rear_max_N(&cal, brake_tick_front_N(&t), 0, 0, false));
    TEST_ASSERT_TRUE(t.reg_rear_N >= 450);
    TEST_ASSERT_EQUAL_INT32(limit_force_from_torque_N(&cal, t.reg_rear_mNm, LIMIT_AXLE_REAR), t.reg_rear_N);
}

static void test_guard_trim_rear_regen_below_limit_leaves_regen(void)
{
    brake_tick_t t = tick_with_rear_regen(300);
    const int32_t before_mNm = t.reg_rear_mNm;
    TEST_ASSERT_FALSE(guard_trim_rear_regen(&cal, &t, 0));
    TEST_ASSERT_EQUAL_INT32(before_mNm, t.reg_rear_mNm);
}

static void test_guard_trim_rear_regen_no_rear_regen_false(void)
{
    brake_tick_t t = {0};
    t.hyd_front_N = 100;
    t.hyd_rear_N = 500;
    TEST_ASSERT_FALSE(guard_trim_rear_regen(&cal, &t, 0));
    TEST_ASSERT_EQUAL_INT32(500, brake_tick_rear_N(&t));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_guard_z_of_force_q15_weight_gives_one);
    RUN_TEST(test_guard_rear_max_N_curve_i_at_zero_gives_front);
    RUN_TEST(test_guard_rear_max_N_two_strengths_gives_higher);
    RUN_TEST(test_guard_rear_max_N_r13h_allowance_raises_limit);
    RUN_TEST(test_guard_rear_max_N_r13h_for_curve_i_strategies_curve_i_only);
    RUN_TEST(test_guard_rear_above_within_tolerance_false);
    RUN_TEST(test_guard_rear_above_agrees_with_rear_max_N_everywhere);
    RUN_TEST(test_guard_rear_excess_N_above_gives_distance_below_zero);
    RUN_TEST(test_guard_trim_rear_regen_above_cuts_to_limit);
    RUN_TEST(test_guard_trim_rear_regen_below_limit_leaves_regen);
    RUN_TEST(test_guard_trim_rear_regen_no_rear_regen_false);
    return UNITY_END();
}
