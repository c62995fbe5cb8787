/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "torque_mon.h"
#include "diag.h"
#include "mode.h"
#include "traction.h"
#include "unity.h"
#define MOTOR_TAU_us 10000u /* the motors' torque lag: calib_fixture.c's and both vehicles' motor_tau_us */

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

static void test_traction_demand_lost_lost_input_or_diag_active_gives_true(void)
{
    brake_inputs_t in = {0};
    TEST_ASSERT_FALSE(traction_demand_lost(&in, 0u));
    /* Other lost inputs and other faults leave traction to the driver. */
    in.inputs_lost_mask = (uint8_t)(BRAKE_LOST_BMS | BRAKE_LOST_ACCEL);
    TEST_ASSERT_FALSE(traction_demand_lost(&in, DIAG_BIT(DIAG_ID_BMS_LOST)));
    in.inputs_lost_mask = BRAKE_LOST_DEMAND;
    TEST_ASSERT_TRUE(traction_demand_lost(&in, 0u));
    in.inputs_lost_mask = BRAKE_LOST_DEMAND_OVERDUE;
    TEST_ASSERT_TRUE(traction_demand_lost(&in, 0u));
    in.inputs_lost_mask = 0u;
    TEST_ASSERT_TRUE(traction_demand_lost(&in, DIAG_BIT(DIAG_ID_DEMAND_LOST)));
}

static void test_traction_tick_demand_overdue_gives_zero(void)
{
    brake_inputs_t in = {0};
    in.accel_pedal_permille = 800;
    in.inputs_lost_mask = BRAKE_LOST_DEMAND_OVERDUE;
    brake_tick_t t = {0};
    t.mode = BRAKE_MODE_DRIVE;
    traction_tick(&cal, &in, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.trac_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, t.trac_rear_mNm);
    /* The next frame came in time: the driver's traction again. */
    in.inputs_lost_mask = 0u;
    traction_tick(&cal, &in, &t);
    TEST_ASSERT_EQUAL_INT32(76400, t.trac_front_mNm);
}

static void test_traction_tick_demand_lost_held_pedal_gives_zero(void)
{
    brake_inputs_t in = {0};
    in.accel_pedal_permille = 800; /* the held accelerator of the last DRIVER_DEMAND frame */
    in.inputs_lost_mask = BRAKE_LOST_DEMAND;
    brake_tick_t t = {0};
    t.mode = BRAKE_MODE_DRIVE;
    t.trac_front_mNm = 7;
    t.trac_rear_mNm = 7;
    traction_tick(&cal, &in, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.trac_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, t.trac_rear_mNm);
}

static void test_traction_tick_demand_overdue_driving_model_takes_torque_to_zero(void)
{
    /* The inverters still deliver 60 Nm (the monitor's model) when the frame
     * is overdue: one tick of the opposite request brings the model to 0. */
    brake_inputs_t in = {0};
    in.accel_pedal_permille = 800;
    in.inputs_lost_mask = BRAKE_LOST_DEMAND_OVERDUE;
    in.motor_speed_front_rpm = 1000; /* below base speed: the envelope is the peak torque */
    in.motor_speed_rear_rpm = 1000;
    brake_tick_t t = {0};
    t.mode = BRAKE_MODE_DRIVE;
    t.dt_us = 5000u;
    t.motor_model_front_mNm = 60000;
    t.motor_model_rear_mNm = -20000; /* braking torque is the brake side's: no request */
    traction_tick(&cal, &in, &t);
    TEST_ASSERT_LESS_THAN_INT32(0, t.trac_front_mNm);
    TEST_ASSERT_INT32_WITHIN(1, 0, torque_mon_lag_mNm(60000, t.trac_front_mNm, MOTOR_TAU_us, 5000u));
    TEST_ASSERT_EQUAL_INT32(0, t.trac_rear_mNm);
}

static void test_traction_zeroing_mNm_bounded_by_envelope(void)
{
    TEST_ASSERT_EQUAL_INT32(-90000, traction_zeroing_mNm(60000, MOTOR_TAU_us, 5000u, 200000)); /* 1.5 x at dt = tau / 2 */
    TEST_ASSERT_EQUAL_INT32(-50000, traction_zeroing_mNm(60000, MOTOR_TAU_us, 5000u, 50000));
    TEST_ASSERT_EQUAL_INT32(0, traction_zeroing_mNm(0, MOTOR_TAU_us, 5000u, 50000));
    TEST_ASSERT_EQUAL_INT32(0, traction_zeroing_mNm(60000, MOTOR_TAU_us, 20000u, 50000)); /* dt >= 2 tau: the lag settles in one tick */
}

static void test_traction_tick_frames_back_diag_not_healed_gives_zero(void)
{
    brake_inputs_t in = {0};
    in.accel_pedal_permille = 800;
    brake_tick_t t = {0};
    t.mode = BRAKE_MODE_DRIVE;
    /* Frames are back (no lost input) but DEMAND_LOST is still active. */
    t.diag_active_mask = (uint32_t)(1u << DIAG_ID_DEMAND_LOST);
    traction_tick(&cal, &in, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.trac_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, t.trac_rear_mNm);
    /* Healed: the pedal's share of the envelope again (0.8 x 95.5 Nm). */
    t.diag_active_mask = 0u;
    traction_tick(&cal, &in, &t);
    TEST_ASSERT_EQUAL_INT32(76400, t.trac_front_mNm);
    TEST_ASSERT_TRUE(t.trac_rear_mNm > 0);
}

/* A motor that failed the torque monitor drives no more; the other does. */
static void test_traction_tick_torque_fault_axle_gives_zero(void)
{
    brake_inputs_t in = {0};
    in.accel_pedal_permille = 1000;
    brake_tick_t t = {0};
    t.mode = BRAKE_MODE_DRIVE;
    t.diag_active_mask = DIAG_BIT(DIAG_ID_TORQUE_FRONT);
    traction_tick(&cal, &in, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.trac_front_mNm);
    TEST_ASSERT_EQUAL_INT32(95500, t.trac_rear_mNm);
    t.diag_active_mask = DIAG_BIT(DIAG_ID_TORQUE_REAR);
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
    RUN_TEST(test_traction_demand_lost_lost_input_or_diag_active_gives_true);
    RUN_TEST(test_traction_tick_demand_lost_held_pedal_gives_zero);
    RUN_TEST(test_traction_tick_demand_overdue_gives_zero);
    RUN_TEST(test_traction_tick_demand_overdue_driving_model_takes_torque_to_zero);
    RUN_TEST(test_traction_zeroing_mNm_bounded_by_envelope);
    RUN_TEST(test_traction_tick_frames_back_diag_not_healed_gives_zero);
    RUN_TEST(test_traction_tick_torque_fault_axle_gives_zero);
    return UNITY_END();
}
