/* SPDX-License-Identifier: MIT */
/* distrib, strategy, limit, fxp: the guard paths (NULL, empty tables, zero
 * demand, negative totals, a zero chain efficiency) the module tests do not
 * reach, each with its hand-computed result. */
#include <string.h>

#include "../fakes/calib_fixture.h"
#include "distrib.h"
#include "fxp.h"
#include "limit.h"
#include "strategy.h"
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

static void test_distrib_hydraulic_only_null_out_returns(void)
{
    distrib_hydraulic_only(1000, 24576, NULL); /* must not write anywhere */
    distrib_t d;
    distrib_hydraulic_only(1000, 24576, &d);
    TEST_ASSERT_EQUAL_INT32(250, d.hyd_rear_N); /* floor(1000 * 0.25) */
    TEST_ASSERT_EQUAL_INT32(750, d.hyd_front_N);
}

static void test_distrib_curve_i_null_calib_returns_err_null_out_zeroed(void)
{
    distrib_t d;
    memset(&d, 0x5A, sizeof d);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, distrib_curve_i(NULL, 3277, 1000, 100, 100, 24576, &d));
    TEST_ASSERT_EQUAL_INT32(0, d.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(0, d.hyd_rear_N);
    TEST_ASSERT_EQUAL_UINT8(DISTRIB_CASE_ZERO, d.case_id);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, distrib_curve_i(NULL, 3277, 1000, 100, 100, 24576, NULL));
}

static void test_distrib_rear_above_curve_i_negative_total_taken_as_zero(void)
{
    const brake_calib_t c = calib_fixture_ma2020();
    /* total -950 N counts as 0: the rear allowance is DISTRIB_CURVE_I_TOL_N (1 N) */
    TEST_ASSERT_TRUE(distrib_rear_above_curve_i(0, -1000, 50, &c));
    TEST_ASSERT_FALSE(distrib_rear_above_curve_i(0, -1000, 1, &c));
    TEST_ASSERT_FALSE(distrib_rear_above_curve_i(0, -1000, -500, &c));
}

static void test_fxp_interp1d_u16_tables_empty_or_single_return_0_or_the_point(void)
{
    const int32_t xs32[1] = {100};
    const uint16_t xs16[1] = {100};
    const uint16_t ys[1] = {7u};
    TEST_ASSERT_EQUAL_INT32(0, fxp_interp1d_i32_u16(xs32, ys, 0u, 500));
    TEST_ASSERT_EQUAL_INT32(7, fxp_interp1d_i32_u16(xs32, ys, 1u, 500));
    TEST_ASSERT_EQUAL_INT32(0, fxp_interp1d_u16(xs16, ys, 0u, 500));
    TEST_ASSERT_EQUAL_INT32(7, fxp_interp1d_u16(xs16, ys, 1u, 500));
}

static void test_fxp_interp2d_i32_empty_axis_returns_0(void)
{
    const int32_t xs[2] = {0, 10};
    const int32_t ys[2] = {0, 10};
    const int32_t zs[4] = {5, 5, 5, 5};
    TEST_ASSERT_EQUAL_INT32(5, fxp_interp2d_i32(xs, 2u, ys, 2u, zs, 3, 3));
    TEST_ASSERT_EQUAL_INT32(0, fxp_interp2d_i32(xs, 2u, ys, 0u, zs, 3, 3));
    TEST_ASSERT_EQUAL_INT32(0, fxp_interp2d_i32(xs, 0u, ys, 2u, zs, 3, 3));
}

static void test_strategy_ideal_motor_first_zero_or_covered_demand_cases(void)
{
    distrib_t d;
    strategy_ideal_motor_first(1000, 16384, 1000, 1000, NULL); /* must not write anywhere */
    strategy_ideal_motor_first(0, 16384, 1000, 1000, &d);
    TEST_ASSERT_EQUAL_UINT8(DISTRIB_CASE_ZERO, d.case_id);
    TEST_ASSERT_EQUAL_INT32(0, d.reg_front_N + d.reg_rear_N + d.hyd_front_N + d.hyd_rear_N);
    /* s = 0.5: 500 N per axle, both motors cover it, no hydraulic */
    strategy_ideal_motor_first(1000, 16384, 1000, 1000, &d);
    TEST_ASSERT_EQUAL_UINT8(DISTRIB_CASE_1, d.case_id);
    TEST_ASSERT_EQUAL_INT32(500, d.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(500, d.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(0, d.hyd_front_N + d.hyd_rear_N);
}

static void test_strategy_plan_independent_no_hydraulic_rear_share_0(void)
{
    brake_calib_t c = calib_fixture_ma2020();
    c.strategy = CALIB_STRATEGY_IDEAL_MOTOR_FIRST;
    c.hyd_mode = CALIB_HYD_INDEPENDENT;
    strategy_plan_t p;
    /* z 0.1: s = 17121, rear = floor(1000 * 15647 / 32768) = 477, front 523 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&c, 3277, 1000, 10000, 1000, 1000, &p));
    TEST_ASSERT_EQUAL_INT32(523, p.split.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(477, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(0, p.hyd_rear_share_q15);
    /* no regen: all hydraulic, rear share floor(477 * 32768 / 1000) = 15630 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&c, 3277, 1000, 10000, 0, 0, &p));
    TEST_ASSERT_EQUAL_INT32(477, p.split.hyd_rear_N);
    TEST_ASSERT_EQUAL_INT32(15630, p.hyd_rear_share_q15);
}

static void test_limit_regen_zero_chain_efficiency_not_battery_limited(void)
{
    brake_calib_t c = calib_fixture_ma2020();
    limit_regen_t out;
    /* 63.662 Nm at 3000 rpm is 20 kW per motor: 1 kW limits both */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, limit_regen(&c, 3000, 3000, 95500, 95500, false, false, 1000, &out));
    TEST_ASSERT_TRUE((out.flags & LIMIT_FLAG_BATTERY_LIMITED) != 0u);
    /* a zero efficiency is taken as 1/32768: the allowance (32.8 MW) never binds */
    c.regen_chain_eff_q15 = 0u;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, limit_regen(&c, 3000, 3000, 95500, 95500, false, false, 1000, &out));
    TEST_ASSERT_TRUE((out.flags & LIMIT_FLAG_BATTERY_LIMITED) == 0u);
    TEST_ASSERT_EQUAL_INT32(FXP_Q15_ONE, out.battery_scale_q15);
    TEST_ASSERT_EQUAL_INT32(63662, out.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(63662, out.torque_rear_mNm);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_distrib_hydraulic_only_null_out_returns);
    RUN_TEST(test_distrib_curve_i_null_calib_returns_err_null_out_zeroed);
    RUN_TEST(test_distrib_rear_above_curve_i_negative_total_taken_as_zero);
    RUN_TEST(test_fxp_interp1d_u16_tables_empty_or_single_return_0_or_the_point);
    RUN_TEST(test_fxp_interp2d_i32_empty_axis_returns_0);
    RUN_TEST(test_strategy_ideal_motor_first_zero_or_covered_demand_cases);
    RUN_TEST(test_strategy_plan_independent_no_hydraulic_rear_share_0);
    RUN_TEST(test_limit_regen_zero_chain_efficiency_not_battery_limited);
    return UNITY_END();
}
