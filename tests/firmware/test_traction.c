/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "mode.h"
#include "traction.h"
#include "unity.h"

static brake_calib_t cal;

void setUp(void)
{
    cal = calib_fixture_ma2020();
}
void tearDown(void) {}

static void test_traction_torque_mNm_half_pedal_gives_half(void)
{
    TEST_ASSERT_EQUAL_INT32(47750, traction_torque_mNm(500, 95500, false));
}

static void test_traction_torque_mNm_out_of_range_pedal_clamped(void)
{
    TEST_ASSERT_EQUAL_INT32(95500, traction_torque_mNm(1500, 95500, false));
    TEST_ASSERT_EQUAL_INT32(0, traction_torque_mNm(-10, 95500, false));
}

static void test_traction_torque_mNm_fault_gives_zero(void)
{
    TEST_ASSERT_EQUAL_INT32(0, traction_torque_mNm(1000, 95500, true));
}

static void test_traction_tick_braking_gives_zero(void)
{
    brake_inputs_t in = {0};
    in.accel_pedal_permille = 1000;
    brake_tick_t t = {0};
    t.mode = BRAKE_MODE_NORMAL;
    t.trac_front_mNm = 7;
    traction_tick(&cal, &in, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.trac_front_mNm);
    t.mode = BRAKE_MODE_DRIVE;
    in.motor_fault_rear = true;
    traction_tick(&cal, &in, &t);
    TEST_ASSERT_EQUAL_INT32(95500, t.trac_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, t.trac_rear_mNm);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_traction_torque_mNm_half_pedal_gives_half);
    RUN_TEST(test_traction_torque_mNm_out_of_range_pedal_clamped);
    RUN_TEST(test_traction_torque_mNm_fault_gives_zero);
    RUN_TEST(test_traction_tick_braking_gives_zero);
    return UNITY_END();
}
