/* SPDX-License-Identifier: MIT */
/* The stability guard of the rear allowance (stab.h): the fallback to curve
 * I and what raises it, its latch until the demand ends, and that it never
 * acts where there is no allowance to guard. */
#include "../fakes/calib_fixture.h"
#include "abs.h"
#include "stab.h"
#include "unity.h"

#define V_MMPS 20000 /* 72 km/h */

static brake_calib_t cal;
static stab_state_t st;
static brake_inputs_t in;
static brake_tick_t t;

/* A wheel speed (mrad/s) giving braking slip slip_q15 (> 0 deeper) at V_MMPS:
 * v_wheel = V (1 - slip), omega = v / r. */
static int32_t wheel_at(int32_t depth_q15)
{
    const int64_t v_mmps = ((int64_t)V_MMPS * (32768 - depth_q15)) / 32768;
    return (int32_t)((v_mmps * 1000000) / cal.wheel_radius_um);
}

static void wheels(int32_t fl, int32_t fr, int32_t rl, int32_t rr)
{
    in.wheel_speed_mradps[BRAKE_WHEEL_FL] = wheel_at(fl);
    in.wheel_speed_mradps[BRAKE_WHEEL_FR] = wheel_at(fr);
    in.wheel_speed_mradps[BRAKE_WHEEL_RL] = wheel_at(rl);
    in.wheel_speed_mradps[BRAKE_WHEEL_RR] = wheel_at(rr);
}

void setUp(void)
{
    cal = calib_fixture_ma2020();
    cal.strategy = CALIB_STRATEGY_EFFICIENCY;
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    st = (stab_state_t){0};
    in = (brake_inputs_t){0};
    t = (brake_tick_t){0};
    t.v_est_mmps = V_MMPS;
    t.dem.z_q15 = 3277; /* z 0.10 */
    wheels(0, 0, 0, 0);
}
void tearDown(void) {}

static void test_stab_tick_dry_rear_first_braking_keeps_the_allowance(void)
{
    /* Rear slip 0.014 over an unbraked front (a dry road's rear-alone
     * braking at about z 0.12, [tyre] curve): below the margin and the
     * low-adhesion slip. */
    wheels(0, 0, 459, 459);
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_FALSE(t.rear_curve_i);
}

static void test_stab_tick_rear_beyond_front_by_margin_falls_back_until_demand_ends(void)
{
    const int32_t front = 100;
    wheels(front, front, front + (int32_t)cal.stab_slip_margin_q15, 0);
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_FALSE(t.rear_curve_i); /* at the margin: not beyond it */
    wheels(front, front, 0, front + (int32_t)cal.stab_slip_margin_q15 + 40);
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_TRUE(t.rear_curve_i);
    /* The slips settle: still curve I for the rest of the stop. */
    wheels(0, 0, 0, 0);
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_TRUE(t.rear_curve_i);
    /* The demand ends: the next stop starts with the allowance. */
    t.dem.z_q15 = 0;
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_FALSE(t.rear_curve_i);
    t.dem.z_q15 = 3277;
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_FALSE(t.rear_curve_i);
}

static void test_stab_tick_any_wheel_past_low_adhesion_slip_falls_back(void)
{
    /* The front slipping as deep (no rear excess) on a slippery road. */
    const int32_t deep = (int32_t)cal.stab_slip_low_mu_q15 + 40;
    wheels(deep, 0, deep, deep);
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_TRUE(t.rear_curve_i);
}

static void test_stab_tick_abs_diag_or_untrusted_wheel_falls_back(void)
{
    t.abs_prev_mask = 1u << BRAKE_WHEEL_FL;
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_TRUE(t.rear_curve_i);
    setUp();
    t.diag_active_mask = 1u;
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_TRUE(t.rear_curve_i);
    setUp();
    t.wheel_ignore_mask = 1u << BRAKE_WHEEL_RR;
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_TRUE(t.rear_curve_i);
}

static void test_stab_tick_no_allowance_or_crawling_never_acts(void)
{
    wheels(0, 0, 5000, 5000); /* a rear far beyond the front */
    cal.strategy = CALIB_STRATEGY_CURVE_I;
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_FALSE(t.rear_curve_i);
    cal.strategy = CALIB_STRATEGY_EFFICIENCY;
    cal.rear_limit = CALIB_REAR_LIMIT_CURVE_I;
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_FALSE(t.rear_curve_i);
    /* Below the slip floor the slips are not judged (as the ABS's). */
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    t.v_est_mmps = ABS_V_FLOOR_mmps - 1;
    stab_tick(&cal, &st, &in, &t);
    TEST_ASSERT_FALSE(t.rear_curve_i);
    stab_tick(NULL, &st, &in, &t); /* harmless */
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_stab_tick_dry_rear_first_braking_keeps_the_allowance);
    RUN_TEST(test_stab_tick_rear_beyond_front_by_margin_falls_back_until_demand_ends);
    RUN_TEST(test_stab_tick_any_wheel_past_low_adhesion_slip_falls_back);
    RUN_TEST(test_stab_tick_abs_diag_or_untrusted_wheel_falls_back);
    RUN_TEST(test_stab_tick_no_allowance_or_crawling_never_acts);
    return UNITY_END();
}
