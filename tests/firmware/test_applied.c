/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "applied.h"
#include "guard.h"
#include "hyd.h"
#include "limit.h"
#include "mode.h"
#include "unity.h"

/* Fixture: 5 ms tick, motor lag 10 ms, hydraulic lag 40 ms, 40000 kPa/s,
 * gains 1270 / 423 mN/kPa, one circuit. */
static brake_calib_t cal;
static applied_state_t a;
static applied_consts_t kc;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    a = (applied_state_t){0};
    kc = applied_consts(&cal);
}
void tearDown(void) {}

/* 1 - exp(-dt / tau) in Q15, rounded down, for the two lags of the fixture:
 * 1 - exp(-0.5) = 0.39347, 1 - exp(-0.125) = 0.11750. */
#define EXACT_MOTOR_ALPHA_q15 12893
#define EXACT_HYD_ALPHA_q15 3850

static void test_applied_alpha_q15_bilinear_not_below_exact(void)
{
    TEST_ASSERT_EQUAL_INT32(13107, applied_alpha_q15(10000u, 5000u)); /* 2 x 5 / 25 = 0.4 */
    TEST_ASSERT_TRUE(applied_alpha_q15(10000u, 5000u) >= EXACT_MOTOR_ALPHA_q15);
    TEST_ASSERT_EQUAL_INT32(3855, applied_alpha_q15(40000u, 5000u)); /* 10 / 85 */
    TEST_ASSERT_TRUE(applied_alpha_q15(40000u, 5000u) >= EXACT_HYD_ALPHA_q15);
    TEST_ASSERT_EQUAL_INT32(32768, applied_alpha_q15(0u, 5000u));
    TEST_ASSERT_EQUAL_INT32(0, applied_alpha_q15(10000u, 0u)); /* a repeated time: no step */
    TEST_ASSERT_EQUAL_INT32(0, applied_alpha_q15(0u, 0u));
}

static void test_applied_advance_motor_lag_reaches_command(void)
{
    a.cmd_motor_front_N = 1000;
    applied_advance(&cal, &a, 5000u);
    /* 1000 N x 0.4 = 399.994 N in Q15, rounded toward the command. */
    TEST_ASSERT_EQUAL_INT32(399994, a.motor_front_mN);
    for (int k = 0; k < 200; k++) {
        applied_advance(&cal, &a, 5000u);
    }
    TEST_ASSERT_EQUAL_INT32(1000000, a.motor_front_mN);
    TEST_ASSERT_EQUAL_INT32(0, a.motor_rear_mN);
}

static void test_applied_advance_pressure_step_rate_limited(void)
{
    a.cmd_p_front_kPa = 10000;
    applied_advance(&cal, &a, 5000u);
    /* The lag alone would give 1176 kPa; the unit builds 40000 kPa/s x 5 ms. */
    TEST_ASSERT_EQUAL_INT32(200000, a.p_front_Pa);
    a.cmd_p_front_kPa = 0;
    applied_advance(&cal, &a, 5000u);
    TEST_ASSERT_EQUAL_INT32(176470, a.p_front_Pa); /* 200 kPa x (1 - 3855 / 32768) = 176.471 kPa, the step rounded toward 0 */
}

/* The observer settled at front regen 1000 N and rear regen 850 N (rear
 * within curve I at the total's z 0.136: 1000 x 0.469 / 0.531 = 883 N);
 * this tick moves the front regen to the hydraulics. */
/* A rear request model that allows any report (1000 Nm of regen). */
#define ANY_REAR_MODEL_mNm (-1000000)

static brake_tick_t handover_tick(void)
{
    a.motor_front_mN = 1000000;
    a.motor_rear_mN = 850000;
    a.cmd_motor_front_N = 1000;
    a.cmd_motor_rear_N = 850;
    brake_tick_t t = {0};
    t.dt_us = 5000u;
    t.mode = BRAKE_MODE_NORMAL;
    t.dem.z_q15 = 3277;
    t.dem.force_N = 1850;
    t.reg_rear_mNm = limit_torque_from_force_mNm(&cal, 850, LIMIT_AXLE_REAR);
    t.reg_rear_N = limit_force_from_torque_N(&cal, t.reg_rear_mNm, LIMIT_AXLE_REAR);
    t.p_front_kPa = 800;
    t.p_rear_kPa = 800;
    return t;
}

/* A front motor giving less and a rear motor giving more than the model:
 * the reported torque wins on that side only; a faulty or silent inverter's
 * report is not used. */
static void test_applied_measure_front_lower_rear_higher_taken(void)
{
    a.motor_front_mN = 1000000;
    a.motor_rear_mN = 500000;
    brake_inputs_t in = {0};
    const int32_t t_front_mNm = limit_torque_from_force_mNm(&cal, 600, LIMIT_AXLE_FRONT);
    const int32_t t_rear_mNm = limit_torque_from_force_mNm(&cal, 800, LIMIT_AXLE_REAR);
    in.motor_torque_actual_front_mNm = -t_front_mNm;
    in.motor_torque_actual_rear_mNm = -t_rear_mNm;
    applied_measure(&cal, &a, &in, ANY_REAR_MODEL_mNm);
    TEST_ASSERT_INT32_WITHIN(2000, 600000, a.motor_front_mN);
    TEST_ASSERT_INT32_WITHIN(2000, 800000, a.motor_rear_mN);
    /* Reports the other way round change nothing. */
    in.motor_torque_actual_front_mNm = -2 * t_front_mNm;
    in.motor_torque_actual_rear_mNm = 0;
    const applied_state_t before = a;
    applied_measure(&cal, &a, &in, ANY_REAR_MODEL_mNm);
    TEST_ASSERT_EQUAL_INT32(before.motor_front_mN, a.motor_front_mN);
    TEST_ASSERT_EQUAL_INT32(before.motor_rear_mN, a.motor_rear_mN);
    /* An untrusted inverter's report is ignored. */
    in.motor_torque_actual_front_mNm = 0;
    in.motor_torque_actual_rear_mNm = -4 * t_rear_mNm;
    in.motor_fault_front = true;
    in.inputs_lost_mask = BRAKE_LOST_INV_REAR;
    applied_measure(&cal, &a, &in, ANY_REAR_MODEL_mNm);
    TEST_ASSERT_EQUAL_INT32(before.motor_front_mN, a.motor_front_mN);
    TEST_ASSERT_EQUAL_INT32(before.motor_rear_mN, a.motor_rear_mN);
}

static void test_applied_trim_rear_regen_handover_cuts_to_guard(void)
{
    brake_tick_t t = handover_tick();
    const applied_forces_t before = applied_predict(&cal, &a, &kc, &t);
    TEST_ASSERT_TRUE(guard_rear_excess_N(&cal, before.front_N, before.rear_N, t.dem.z_q15,
                                         guard_z_of_force_q15(&cal, before.front_N + before.rear_N), false) > 0);
    TEST_ASSERT_TRUE(applied_trim_rear_regen(&cal, &a, &kc, &t));
    TEST_ASSERT_TRUE(t.reg_rear_N < 850 && t.reg_rear_N >= 0);
    TEST_ASSERT_EQUAL_INT32(t.reg_rear_N, limit_force_from_torque_N(&cal, t.reg_rear_mNm, LIMIT_AXLE_REAR));
    const applied_forces_t after = applied_predict(&cal, &a, &kc, &t);
    TEST_ASSERT_EQUAL_INT32(0, guard_rear_excess_N(&cal, after.front_N, after.rear_N, t.dem.z_q15,
                                                   guard_z_of_force_q15(&cal, after.front_N + after.rear_N), false));
    /* The cut is no deeper than the excess over alpha plus a newton of rounding. */
    const applied_forces_t f = before;
    const int32_t excess = guard_rear_excess_N(&cal, f.front_N, f.rear_N, t.dem.z_q15,
                                               guard_z_of_force_q15(&cal, f.front_N + f.rear_N), false);
    TEST_ASSERT_TRUE(850 - t.reg_rear_N <= (excess * 32768 + 13106) / 13107 + 1);
}

static void test_applied_trim_rear_regen_settled_within_guard_no_cut(void)
{
    brake_tick_t t = handover_tick();
    t.reg_front_N = 1000; /* the front regen stays: nothing to wait for */
    t.p_front_kPa = 0;
    t.p_rear_kPa = 0;
    const int32_t mNm = t.reg_rear_mNm;
    TEST_ASSERT_FALSE(applied_trim_rear_regen(&cal, &a, &kc, &t));
    TEST_ASSERT_EQUAL_INT32(mNm, t.reg_rear_mNm);
}

static void test_applied_trim_rear_regen_drive_mode_no_cut(void)
{
    brake_tick_t t = handover_tick();
    t.mode = BRAKE_MODE_DRIVE;
    TEST_ASSERT_FALSE(applied_trim_rear_regen(&cal, &a, &kc, &t));
    TEST_ASSERT_EQUAL_INT32(850, t.reg_rear_N);
}

static void test_applied_commit_keeps_final_commands(void)
{
    brake_tick_t t = handover_tick();
    t.reg_front_N = 12;
    applied_commit(&a, &t);
    TEST_ASSERT_EQUAL_INT32(12, a.cmd_motor_front_N);
    TEST_ASSERT_EQUAL_INT32(t.reg_rear_N, a.cmd_motor_rear_N);
    TEST_ASSERT_EQUAL_INT32(800, a.cmd_p_front_kPa);
    TEST_ASSERT_EQUAL_INT32(800, a.cmd_p_rear_kPa);
}

/* hyd_step with the observer: the rear regen waits for the applied front
 * (deeper than the commanded guard alone cuts it) and the make-up takes
 * over what it cut, so the commanded total still meets the demand. */
static void test_hyd_step_with_observer_handover_rear_regen_made_up(void)
{
    brake_tick_t t0 = handover_tick();
    t0.p_front_kPa = 0;
    t0.p_rear_kPa = 0;
    t0.prev_front_mNm = limit_torque_from_force_mNm(&cal, 1000, LIMIT_AXLE_FRONT);
    t0.prev_rear_mNm = t0.reg_rear_mNm;
    t0.hyd_rear_share_q15 = 8192;
    brake_tick_t t1 = t0;
    hyd_state_t h0 = {0};
    hyd_state_t h1 = {0};
    hyd_step(&cal, &h0, NULL, &t0);
    hyd_step(&cal, &h1, &a, &t1);
    TEST_ASSERT_TRUE(t1.reg_rear_N < t0.reg_rear_N);
    TEST_ASSERT_TRUE(t1.p_front_kPa > t0.p_front_kPa);
    TEST_ASSERT_TRUE(brake_tick_front_N(&t1) + brake_tick_rear_N(&t1) >= t1.dem.force_N - 1);
    const applied_forces_t f = applied_predict(&cal, &a, &kc, &t1);
    TEST_ASSERT_EQUAL_INT32(0, guard_rear_excess_N(&cal, f.front_N, f.rear_N, t1.dem.z_q15,
                                                   guard_z_of_force_q15(&cal, f.front_N + f.rear_N), false));
}

/* A rear reporting more regen than both this and the last tick's request
 * model allow (beyond the inverter's accuracy: 5 % or 5 Nm, the larger) is
 * not following; within it, or a tick late behind a falling request, it is. */
static void test_applied_measure_rear_above_its_requests_not_following(void)
{
    brake_inputs_t in = {0};
    in.motor_torque_actual_rear_mNm = -55000 - APPLIED_FOLLOW_ABS_mNm;
    applied_measure(&cal, &a, &in, -55000);
    applied_measure(&cal, &a, &in, -55000);
    TEST_ASSERT_FALSE(a.rear_not_following); /* at the accuracy's edge: a healthy inverter may do it */
    in.motor_torque_actual_rear_mNm = -55000 - APPLIED_FOLLOW_ABS_mNm - 1;
    applied_measure(&cal, &a, &in, -55000);
    TEST_ASSERT_TRUE(a.rear_not_following);
    /* At 200 Nm the relative 5 % (10 Nm) is the larger. */
    in.motor_torque_actual_rear_mNm = -209000;
    applied_measure(&cal, &a, &in, -200000);
    applied_measure(&cal, &a, &in, -200000);
    TEST_ASSERT_FALSE(a.rear_not_following);
    in.motor_torque_actual_rear_mNm = -211000;
    applied_measure(&cal, &a, &in, -200000);
    TEST_ASSERT_TRUE(a.rear_not_following);
    /* The request fell by 10 Nm this tick: a frame a tick old still shows the last one. */
    applied_measure(&cal, &a, &in, -60000);
    in.motor_torque_actual_rear_mNm = -60000;
    applied_measure(&cal, &a, &in, -50000);
    TEST_ASSERT_FALSE(a.rear_not_following);
    /* An untrusted inverter's report says nothing. */
    in.motor_torque_actual_rear_mNm = -90000;
    in.motor_fault_rear = true;
    applied_measure(&cal, &a, &in, -50000);
    TEST_ASSERT_FALSE(a.rear_not_following);
}

/* A rear that is not following keeps its reported force in the prediction,
 * so a smaller request would not bring it down: the trim takes the whole
 * rear regen request out. */
static void test_applied_trim_rear_regen_not_following_cuts_all(void)
{
    brake_tick_t t = handover_tick();
    a.rear_not_following = true;
    TEST_ASSERT_TRUE(applied_trim_rear_regen(&cal, &a, &kc, &t));
    TEST_ASSERT_EQUAL_INT32(0, t.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_rear_mNm);
    const applied_forces_t held = applied_predict(&cal, &a, &kc, &t);
    TEST_ASSERT_TRUE(held.rear_N >= a.motor_rear_mN / 1000); /* the prediction did not let it come down */
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_applied_alpha_q15_bilinear_not_below_exact);
    RUN_TEST(test_applied_advance_motor_lag_reaches_command);
    RUN_TEST(test_applied_advance_pressure_step_rate_limited);
    RUN_TEST(test_applied_measure_front_lower_rear_higher_taken);
    RUN_TEST(test_applied_trim_rear_regen_handover_cuts_to_guard);
    RUN_TEST(test_applied_trim_rear_regen_settled_within_guard_no_cut);
    RUN_TEST(test_applied_trim_rear_regen_drive_mode_no_cut);
    RUN_TEST(test_applied_commit_keeps_final_commands);
    RUN_TEST(test_applied_measure_rear_above_its_requests_not_following);
    RUN_TEST(test_applied_trim_rear_regen_not_following_cuts_all);
    RUN_TEST(test_hyd_step_with_observer_handover_rear_regen_made_up);
    return UNITY_END();
}
