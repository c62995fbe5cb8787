/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "abs.h"
#include "calib_check.h"
#include "unity.h"

static brake_calib_t cal;

void setUp(void)
{
    cal = calib_fixture_ma2020();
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

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_calib_check_fixture_gives_ok);
    RUN_TEST(test_calib_check_null_gives_err_null);
    RUN_TEST(test_calib_check_gains_off_beta_gives_err_calib);
    RUN_TEST(test_calib_check_lag_above_max_gives_err_calib);
    RUN_TEST(test_calib_check_demand_hold_boundary);
    RUN_TEST(test_calib_check_motor_tau_above_max_gives_err_calib);
    RUN_TEST(test_calib_check_abs_slip_above_max_gives_err_calib);
    RUN_TEST(test_calib_check_pressure_not_cap_step_gives_err_calib);
    RUN_TEST(test_calib_check_unknown_rear_limit_gives_err_calib);
    return UNITY_END();
}
