/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "mode.h"
#include "unity.h"

/* Fixture: emergency on at 0.70 (22938), off below 0.65 (21299). */
static brake_calib_t cal;

void setUp(void)
{
    cal = calib_fixture_ma2020();
}
void tearDown(void) {}

static void test_mode_next_zero_demand_gives_drive(void)
{
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_DRIVE, mode_next(&cal, BRAKE_MODE_DRIVE, 0));
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_DRIVE, mode_next(&cal, BRAKE_MODE_NORMAL, 0));
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_DRIVE, mode_next(&cal, BRAKE_MODE_EMERGENCY, 0));
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_DRIVE, mode_next(&cal, BRAKE_MODE_NORMAL, -5));
}

static void test_mode_next_below_on_gives_normal(void)
{
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_NORMAL, mode_next(&cal, BRAKE_MODE_DRIVE, 1));
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_NORMAL, mode_next(&cal, BRAKE_MODE_NORMAL, 22937));
}

static void test_mode_next_at_on_gives_emergency(void)
{
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_EMERGENCY, mode_next(&cal, BRAKE_MODE_NORMAL, 22938));
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_EMERGENCY, mode_next(&cal, BRAKE_MODE_DRIVE, 32768));
}

static void test_mode_next_emergency_between_off_and_on_stays(void)
{
    /* hysteresis: 0.67 stays emergency, 0.65 itself too, 0.6499 leaves */
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_EMERGENCY, mode_next(&cal, BRAKE_MODE_EMERGENCY, 21955));
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_EMERGENCY, mode_next(&cal, BRAKE_MODE_EMERGENCY, 21299));
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_NORMAL, mode_next(&cal, BRAKE_MODE_EMERGENCY, 21298));
    /* entering from below the band does not latch emergency */
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_NORMAL, mode_next(&cal, BRAKE_MODE_NORMAL, 21955));
}

static void test_mode_next_unknown_previous_acts_as_drive(void)
{
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_NORMAL, mode_next(&cal, 99u, 21955));
}

static void test_mode_regen_allowed_normal_only(void)
{
    TEST_ASSERT_FALSE(mode_regen_allowed(BRAKE_MODE_DRIVE));
    TEST_ASSERT_TRUE(mode_regen_allowed(BRAKE_MODE_NORMAL));
    TEST_ASSERT_FALSE(mode_regen_allowed(BRAKE_MODE_EMERGENCY));
}

static void test_mode_hyd_apply_unlimited_emergency_only(void)
{
    TEST_ASSERT_FALSE(mode_hyd_apply_unlimited(BRAKE_MODE_DRIVE));
    TEST_ASSERT_FALSE(mode_hyd_apply_unlimited(BRAKE_MODE_NORMAL));
    TEST_ASSERT_TRUE(mode_hyd_apply_unlimited(BRAKE_MODE_EMERGENCY));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_mode_next_zero_demand_gives_drive);
    RUN_TEST(test_mode_next_below_on_gives_normal);
    RUN_TEST(test_mode_next_at_on_gives_emergency);
    RUN_TEST(test_mode_next_emergency_between_off_and_on_stays);
    RUN_TEST(test_mode_next_unknown_previous_acts_as_drive);
    RUN_TEST(test_mode_regen_allowed_normal_only);
    RUN_TEST(test_mode_hyd_apply_unlimited_emergency_only);
    return UNITY_END();
}
