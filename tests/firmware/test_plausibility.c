/* SPDX-License-Identifier: MIT */
/*
 * The plausibility limits of the monitors and the curve-I judge against
 * the physics they stand for (not against their own constants): a reading
 * no real wheel or force can produce must be caught.
 */
#include "../fakes/calib_fixture.h"
#include "fxp.h"
#include "guard.h"
#include "monitor.h"
#include "unity.h"

static brake_calib_t cal;
static monitor_state_t m;
static brake_inputs_t in;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    monitor_init(&m);
    in = (brake_inputs_t){0};
}
void tearDown(void) {}

static brake_tick_t tick(void)
{
    brake_tick_t t = {0};
    (void)demand_compute(&cal, in.master_cyl_pressure_kPa, in.brake_pedal_permille, &t.dem);
    monitor_step(&cal, &m, &in, &t);
    return t;
}

/* All four wheels at w_mradps, both motors at the speed their gear gives. */
static void rolling(int32_t w_mradps)
{
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.wheel_speed_mradps[i] = w_mradps;
    }
    in.motor_speed_front_rpm = fxp_muldiv_round_sat(w_mradps, cal.gear_ratio_front_milli, MONITOR_MRADPS_PER_RPM_MILLI);
    in.motor_speed_rear_rpm = fxp_muldiv_round_sat(w_mradps, cal.gear_ratio_rear_milli, MONITOR_MRADPS_PER_RPM_MILLI);
}

/* A car rolling at 4 rad/s (1.1 m/s on the fixture's 0.28 m tyre: above
 * the ABS's 0.5 m/s slip floor, so ABS still acts on that wheel) whose one
 * wheel reads 0 in the next 5 ms tick: 800 rad/s^2, 224 m/s^2 at the tyre,
 * over ten times what braking can do to a wheel. That is a dead sensor. */
static void test_monitor_step_wheel_drops_to_zero_at_walking_pace_lost(void)
{
    rolling(4000);
    brake_tick_t t = tick();
    TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask);
    in.wheel_speed_mradps[BRAKE_WHEEL_FR] = 0;
    t = tick();
    TEST_ASSERT_TRUE((t.diag_active_mask & DIAG_BIT(DIAG_ID_WHEEL_SPEED_LOST)) != 0u);
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_FR, t.wheel_ignore_mask & (1u << BRAKE_WHEEL_FR));
    TEST_ASSERT_TRUE(t.diag_off_front && t.diag_off_rear);
}

/* The same fall while the car stops for real: every wheel reaches 0
 * together from a crawl (0.3 rad/s, 0.08 m/s: a 5 ms tick at 1.6 m/s^2)
 * raises nothing. */
static void test_monitor_step_all_wheels_stop_together_no_fault(void)
{
    rolling(300);
    (void)tick();
    rolling(0);
    const brake_tick_t t = tick();
    TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask);
}

/* A z 0.35 stop on the fixture's 0.28 m tyre: 3.43 m/s^2 / 0.28 m x 5 ms
 * = 61 mrad/s less per tick on every wheel. */
#define Z035_mradps_PER_TICK 61
/* Ticks of 5 ms: a fault that changes the deceleration is detected within
 * 100 ms (the requirement). */
#define DETECT_100ms_TICKS 20

/* A stuck sensor whose output dithers by one LSB (quantisation of a
 * frozen value) is still frozen: during a z 0.35 stop it is excluded
 * within 100 ms of freezing. */
static void test_monitor_step_frozen_wheel_dithering_one_lsb_excluded_within_100ms(void)
{
    int32_t w = 60000;
    rolling(w);
    (void)tick();
    const int32_t frozen = w;
    int excluded_at = -1;
    for (int k = 1; k <= 3 * DETECT_100ms_TICKS && excluded_at < 0; k++) {
        w -= Z035_mradps_PER_TICK;
        rolling(w);
        in.wheel_speed_mradps[BRAKE_WHEEL_RL] = frozen + (k & 1);
        const brake_tick_t t = tick();
        if ((t.wheel_ignore_mask & (1u << BRAKE_WHEEL_RL)) != 0u) {
            excluded_at = k;
        }
    }
    TEST_ASSERT_TRUE(excluded_at > 0);
    TEST_ASSERT_LESS_OR_EQUAL_INT(DETECT_100ms_TICKS, excluded_at);
}

/* A sensor that reads moving but wrong (a constant 0.8 rad/s offset: 3 %
 * at this speed, a wrong tone wheel) is excluded within one full cycle of
 * the slowest ABS (4 Hz: 250 ms), so it steers at most one release and
 * re-apply; and not within half such a cycle (125 ms), the longest skew
 * transient of a wheel spinning back up under ABS. */
static void test_monitor_step_offset_wheel_excluded_between_half_and_one_abs_cycle(void)
{
    int32_t w = 30000;
    int excluded_at = -1;
    for (int k = 0; k <= 100 && excluded_at < 0; k++) {
        rolling(w);
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] = w + 800;
        const brake_tick_t t = tick();
        if ((t.wheel_ignore_mask & (1u << BRAKE_WHEEL_FL)) != 0u) {
            excluded_at = k;
        }
        w -= Z035_mradps_PER_TICK;
    }
    TEST_ASSERT_TRUE(excluded_at > 0);
    TEST_ASSERT_GREATER_THAN_INT(25, excluded_at);    /* 125 ms */
    TEST_ASSERT_LESS_OR_EQUAL_INT(50, excluded_at);   /* 250 ms */
}

/* The judge's rounding allowance: a judged force comes from a whole-kPa
 * pressure at up to 1.6 N/kPa (rear rounded up) plus the split's 1 N of
 * rounding, 2.6 N at most. A rear force 3 N above the limit is a real
 * excess and must be judged above; one within 2 N is rounding. */
static void test_guard_rear_above_excess_beyond_rounding_detected(void)
{
    const int32_t z = 11469; /* z 0.35 */
    for (int32_t front = 500; front <= 6000; front += 500) {
        const int32_t rear_max = guard_rear_max_N(&cal, front, z, z, false);
        TEST_ASSERT_TRUE(guard_rear_above(&cal, front, rear_max + 3, z, z, false));
        TEST_ASSERT_FALSE(guard_rear_above(&cal, front, rear_max + 2, z, z, false));
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_monitor_step_wheel_drops_to_zero_at_walking_pace_lost);
    RUN_TEST(test_monitor_step_all_wheels_stop_together_no_fault);
    RUN_TEST(test_guard_rear_above_excess_beyond_rounding_detected);
    RUN_TEST(test_monitor_step_frozen_wheel_dithering_one_lsb_excluded_within_100ms);
    RUN_TEST(test_monitor_step_offset_wheel_excluded_between_half_and_one_abs_cycle);
    return UNITY_END();
}
