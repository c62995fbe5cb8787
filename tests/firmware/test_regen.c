/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "diag.h"
#include "limit.h"
#include "mode.h"
#include "regen.h"
#include "unity.h"

/* Fixture: regen slew 300000 mNm/s, 1500 mNm per 5 ms tick. */
static brake_calib_t cal;
static brake_inputs_t in;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    in = (brake_inputs_t){0};
    in.motor_speed_front_rpm = 1500;
    in.motor_speed_rear_rpm = 1500;
    in.motor_regen_avail_front_mNm = 200000;
    in.motor_regen_avail_rear_mNm = 200000;
    in.bms_charge_power_limit_W = 100000;
    in.bms_charge_current_limit_mA = 500000;
    in.bms_pack_voltage_mV = 144000;
}
void tearDown(void) {}

static void test_regen_available_healthy_gives_envelope(void)
{
    brake_tick_t t = {0};
    regen_available(&cal, &in, &t);
    TEST_ASSERT_EQUAL_INT32(95500, t.lim.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(95500, t.lim.torque_rear_mNm);
    TEST_ASSERT_TRUE(t.lim.force_front_N > 0);
}

static void test_regen_available_abs_front_or_diag_rear_gives_zero(void)
{
    brake_tick_t t = {0};
    t.abs_prev_mask = 1u << BRAKE_WHEEL_FR;
    t.diag_off_rear = true;
    regen_available(&cal, &in, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.lim.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, t.lim.force_front_N);
    TEST_ASSERT_EQUAL_INT32(0, t.lim.torque_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(0, t.lim.force_rear_N);
}

static brake_tick_t planned_tick(uint8_t mode)
{
    brake_tick_t t = {0};
    t.dt_us = 5000u;
    t.mode = mode;
    t.lim.torque_front_mNm = 95500;
    t.lim.torque_rear_mNm = 95500;
    t.target_front_mNm = 50000;
    t.target_rear_mNm = 20000;
    t.dem.force_N = 20000; /* far above what the regen gives: the cap to the demand does not act */
    return t;
}

static void test_regen_slew_normal_moves_by_slew(void)
{
    const regen_state_t r = {.front_mNm = 10000, .rear_mNm = 20500};
    brake_tick_t t = planned_tick(BRAKE_MODE_NORMAL);
    regen_slew(&cal, &r, &t);
    TEST_ASSERT_EQUAL_INT32(11500, t.reg_front_mNm);
    TEST_ASSERT_EQUAL_INT32(20000, t.reg_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(10000, t.prev_front_mNm);
    TEST_ASSERT_EQUAL_INT32(limit_force_from_torque_N(&cal, 11500, cal.gear_ratio_front_milli), t.reg_front_N);
}

static void test_regen_slew_emergency_gives_zero(void)
{
    const regen_state_t r = {.front_mNm = 40000, .rear_mNm = 20000};
    brake_tick_t t = planned_tick(BRAKE_MODE_EMERGENCY);
    regen_slew(&cal, &r, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_rear_N);
}

static void test_regen_slew_rear_inverter_fault_front_never_rises(void)
{
    const regen_state_t r = {.front_mNm = 10000, .rear_mNm = 0};
    brake_tick_t t = planned_tick(BRAKE_MODE_NORMAL);
    t.diag_active_mask = 1u << DIAG_ID_INV_REAR;
    regen_slew(&cal, &r, &t);
    TEST_ASSERT_EQUAL_INT32(10000, t.reg_front_mNm);
}

static void test_regen_slew_less_available_drops_at_once(void)
{
    const regen_state_t r = {.front_mNm = 50000, .rear_mNm = 0};
    brake_tick_t t = planned_tick(BRAKE_MODE_NORMAL);
    t.lim.torque_front_mNm = 30000;
    regen_slew(&cal, &r, &t);
    TEST_ASSERT_EQUAL_INT32(30000, t.reg_front_mNm);
}

/* A released pedal: the slew would keep regen the driver no longer asks
 * for; it is cut to the demand at once, both axles by one factor. */
static void test_regen_slew_regen_above_demand_cut_to_demand(void)
{
    const regen_state_t r = {.front_mNm = 50000, .rear_mNm = 20000};
    brake_tick_t t = planned_tick(BRAKE_MODE_NORMAL);
    const int32_t full_N = limit_force_from_torque_N(&cal, 50000, cal.gear_ratio_front_milli) +
                           limit_force_from_torque_N(&cal, 20000, cal.gear_ratio_rear_milli);
    t.dem.force_N = full_N / 2;
    regen_slew(&cal, &r, &t);
    TEST_ASSERT_TRUE(t.reg_front_N + t.reg_rear_N <= t.dem.force_N);
    TEST_ASSERT_TRUE(t.reg_front_N + t.reg_rear_N >= t.dem.force_N - 2); /* floors of the factor */
    /* one factor on both axles: their torques keep the 5 : 2 of before, to
     * the rounding of the Q15 factor (0.1 %) */
    TEST_ASSERT_INT32_WITHIN(25, 25000, t.reg_front_mNm);
    TEST_ASSERT_INT32_WITHIN(10, 10000, t.reg_rear_mNm);
    t = planned_tick(BRAKE_MODE_NORMAL);
    t.dem.force_N = 0;
    regen_slew(&cal, &r, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_rear_mNm);
}

static void test_regen_commit_keeps_commanded_torques(void)
{
    regen_state_t r = {0};
    brake_tick_t t = {0};
    t.reg_front_mNm = 123;
    t.reg_rear_mNm = 456;
    regen_commit(&r, &t);
    TEST_ASSERT_EQUAL_INT32(123, r.front_mNm);
    TEST_ASSERT_EQUAL_INT32(456, r.rear_mNm);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_regen_available_healthy_gives_envelope);
    RUN_TEST(test_regen_available_abs_front_or_diag_rear_gives_zero);
    RUN_TEST(test_regen_slew_normal_moves_by_slew);
    RUN_TEST(test_regen_slew_emergency_gives_zero);
    RUN_TEST(test_regen_slew_rear_inverter_fault_front_never_rises);
    RUN_TEST(test_regen_slew_less_available_drops_at_once);
    RUN_TEST(test_regen_slew_regen_above_demand_cut_to_demand);
    RUN_TEST(test_regen_commit_keeps_commanded_torques);
    return UNITY_END();
}
