/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "hyd.h"
#include "mode.h"
#include "unity.h"

/* Fixture: gains 1270 / 423 mN/kPa, slew 40000 kPa/s (200 kPa per 5 ms). */
static brake_calib_t cal;
static hyd_state_t h;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    h = (hyd_state_t){0};
}
void tearDown(void) {}

static void test_hyd_force_N_rounding_as_asked(void)
{
    TEST_ASSERT_EQUAL_INT32(0, hyd_force_N(2, 423, HYD_ROUND_DOWN));
    TEST_ASSERT_EQUAL_INT32(1, hyd_force_N(2, 423, HYD_ROUND_UP));
    TEST_ASSERT_EQUAL_INT32(1, hyd_force_N(2, 423, HYD_ROUND_NEAREST));
    TEST_ASSERT_EQUAL_INT32(0, hyd_force_N(1, 423, HYD_ROUND_NEAREST));
    TEST_ASSERT_EQUAL_INT32(1270, hyd_force_N(1000, 1270, HYD_ROUND_UP));
}

static void test_hyd_pressure_kPa_rounding_as_asked(void)
{
    TEST_ASSERT_EQUAL_INT32(2, hyd_pressure_kPa(1, 423, HYD_ROUND_DOWN));
    TEST_ASSERT_EQUAL_INT32(3, hyd_pressure_kPa(1, 423, HYD_ROUND_UP));
    TEST_ASSERT_EQUAL_INT32(2, hyd_pressure_kPa(1, 423, HYD_ROUND_NEAREST));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, hyd_pressure_kPa(INT32_MAX, 1, HYD_ROUND_UP));
}

static void test_hyd_model_N_half_gain_per_wheel(void)
{
    const int32_t p[BRAKE_WHEELS] = {1000, 1000, 1000, 1000};
    TEST_ASSERT_EQUAL_INT32(1693, hyd_model_N(&cal, p));
    const int32_t front_only[BRAKE_WHEELS] = {1000, 0, 0, 0};
    TEST_ASSERT_EQUAL_INT32(635, hyd_model_N(&cal, front_only));
}

static void test_hyd_lead_N_outside_normal_zero_resets_filter(void)
{
    h.regen_drop_filt_mN = 5000;
    TEST_ASSERT_EQUAL_INT32(0, hyd_lead_N(&cal, &h, BRAKE_MODE_DRIVE, 10, 5000u));
    TEST_ASSERT_EQUAL_INT32(0, h.regen_drop_filt_mN);
}

static void test_hyd_lead_N_ramp_gives_positive_lead(void)
{
    int32_t lead = 0;
    for (int k = 0; k < 20; k++) {
        lead = hyd_lead_N(&cal, &h, BRAKE_MODE_NORMAL, 20, 5000u);
    }
    /* Settles toward 20 N x 30 ms / 5 ms = 120 N. */
    TEST_ASSERT_TRUE(lead > 60 && lead <= 120);
    TEST_ASSERT_EQUAL_INT32(lead, hyd_lead_N(&cal, &h, BRAKE_MODE_NORMAL, 20, 0u) + lead);
}

static brake_tick_t demand_tick(uint8_t mode, int32_t force_N)
{
    brake_tick_t t = {0};
    t.dt_us = 5000u;
    t.mode = mode;
    t.dem.force_N = force_N;
    t.dem.z_q15 = 3277;
    t.hyd_rear_share_q15 = 8192;
    return t;
}

static void test_hyd_step_fixed_normal_slews_pressure(void)
{
    brake_tick_t t = demand_tick(BRAKE_MODE_NORMAL, 5000);
    hyd_step(&cal, &h, NULL, &t);
    TEST_ASSERT_EQUAL_INT32(200, t.p_front_kPa);
    TEST_ASSERT_EQUAL_INT32(200, t.p_rear_kPa);
    TEST_ASSERT_EQUAL_INT32(254, t.hyd_front_N); /* 200 x 1.270, down */
    TEST_ASSERT_EQUAL_INT32(85, t.hyd_rear_N);   /* 200 x 0.423 = 84.6, up */
    TEST_ASSERT_EQUAL_INT32(200, h.p_front_kPa);
}

static void test_hyd_step_emergency_applies_unlimited(void)
{
    brake_tick_t t = demand_tick(BRAKE_MODE_EMERGENCY, 5000);
    hyd_step(&cal, &h, NULL, &t);
    TEST_ASSERT_EQUAL_INT32(2953, t.p_front_kPa); /* 5000 N / 1.693 N/kPa */
}

static void test_hyd_step_independent_split_by_plan_share(void)
{
    cal.hyd_mode = CALIB_HYD_INDEPENDENT;
    brake_tick_t t = demand_tick(BRAKE_MODE_EMERGENCY, 5000);
    hyd_step(&cal, &h, NULL, &t);
    /* Circuit 2953 kPa = 4999 N; rear share 0.25: 1249 N (2952 kPa, down), front 3750 N (2953 kPa, up). */
    TEST_ASSERT_EQUAL_INT32(2953, t.p_front_kPa);
    TEST_ASSERT_EQUAL_INT32(2952, t.p_rear_kPa);
    TEST_ASSERT_EQUAL_INT32(1249, t.hyd_rear_N); /* 2952 x 0.423 = 1248.7, up */
}

static void test_hyd_step_regen_dropout_taken_over_at_once(void)
{
    brake_tick_t t = demand_tick(BRAKE_MODE_NORMAL, 2000);
    t.prev_front_mNm = 95000; /* ~1900 N of regen the tick before, gone now */
    hyd_step(&cal, &h, NULL, &t);
    TEST_ASSERT_TRUE(t.p_front_kPa > 1000);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_hyd_force_N_rounding_as_asked);
    RUN_TEST(test_hyd_pressure_kPa_rounding_as_asked);
    RUN_TEST(test_hyd_model_N_half_gain_per_wheel);
    RUN_TEST(test_hyd_lead_N_outside_normal_zero_resets_filter);
    RUN_TEST(test_hyd_lead_N_ramp_gives_positive_lead);
    RUN_TEST(test_hyd_step_fixed_normal_slews_pressure);
    RUN_TEST(test_hyd_step_emergency_applies_unlimited);
    RUN_TEST(test_hyd_step_independent_split_by_plan_share);
    RUN_TEST(test_hyd_step_regen_dropout_taken_over_at_once);
    return UNITY_END();
}
