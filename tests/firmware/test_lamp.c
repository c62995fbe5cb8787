/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "lamp.h"
#include "unity.h"

/* Fixture: on at 1.0 m/s^2 (1390 N of regen), off below 0.7 m/s^2 (973 N). */
static brake_calib_t cal;

void setUp(void)
{
    cal = calib_fixture_ma2020();
}
void tearDown(void) {}

static brake_tick_t regen_tick(int32_t regen_N)
{
    brake_tick_t t = {0};
    t.reg_rear_N = regen_N;
    return t;
}

static void test_lamp_update_demand_gives_on(void)
{
    bool lit = false;
    brake_tick_t t = regen_tick(0);
    t.dem.z_q15 = 1;
    TEST_ASSERT_TRUE(lamp_update(&cal, &lit, &t));
    TEST_ASSERT_FALSE(lit);
}

static void test_lamp_update_strong_regen_gives_on(void)
{
    bool lit = false;
    const brake_tick_t t = regen_tick(1400);
    TEST_ASSERT_TRUE(lamp_update(&cal, &lit, &t));
    TEST_ASSERT_TRUE(lit);
}

static void test_lamp_update_between_thresholds_keeps(void)
{
    bool lit = true;
    const brake_tick_t t = regen_tick(1200);
    TEST_ASSERT_TRUE(lamp_update(&cal, &lit, &t));
    lit = false;
    TEST_ASSERT_FALSE(lamp_update(&cal, &lit, &t));
}

static void test_lamp_update_weak_regen_gives_off(void)
{
    bool lit = true;
    const brake_tick_t t = regen_tick(900);
    TEST_ASSERT_FALSE(lamp_update(&cal, &lit, &t));
    TEST_ASSERT_FALSE(lit);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_lamp_update_demand_gives_on);
    RUN_TEST(test_lamp_update_strong_regen_gives_on);
    RUN_TEST(test_lamp_update_between_thresholds_keeps);
    RUN_TEST(test_lamp_update_weak_regen_gives_off);
    return UNITY_END();
}
