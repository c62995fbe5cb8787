/* SPDX-License-Identifier: MIT */
#include "torque_mon.h"
#include "unity.h"
#define MOTOR_TAU_us 10000u /* the motors' torque lag: calib_fixture.c's and both vehicles' motor_tau_us */

static torque_mon_t s;
static brake_inputs_t in;

void setUp(void)
{
    torque_mon_init(&s);
    in = (brake_inputs_t){0};
}
void tearDown(void) {}

/* Hand-computed: 2 dt / (2 tau + dt) = 10 / 25 of the gap at dt = 5 ms. */
static void test_torque_mon_lag_mNm_half_tau_step_moves_two_fifths(void)
{
    TEST_ASSERT_EQUAL_INT32(40000, torque_mon_lag_mNm(0, 100000, MOTOR_TAU_us, 5000u));
    TEST_ASSERT_EQUAL_INT32(-40000, torque_mon_lag_mNm(0, -100000, MOTOR_TAU_us, 5000u));
    TEST_ASSERT_EQUAL_INT32(70000, torque_mon_lag_mNm(100000, 25000, MOTOR_TAU_us, 5000u));
}

static void test_torque_mon_lag_mNm_long_tick_never_overshoots(void)
{
    TEST_ASSERT_EQUAL_INT32(0, torque_mon_lag_mNm(0, 0, MOTOR_TAU_us, 5000u));
    const int32_t y = torque_mon_lag_mNm(0, 100000, MOTOR_TAU_us, 1000000u);
    TEST_ASSERT_EQUAL_INT32(100000, y);
    TEST_ASSERT_EQUAL_INT32(100000, torque_mon_lag_mNm(0, 100000, MOTOR_TAU_us, 20000u)); /* dt = 2 tau: alpha 1 */
    TEST_ASSERT_EQUAL_INT32(66667, torque_mon_lag_mNm(0, 100000, MOTOR_TAU_us, 10000u)); /* dt = tau: 2/3 */
    TEST_ASSERT_EQUAL_INT32(5, torque_mon_lag_mNm(5, 5, MOTOR_TAU_us, 0u));
}

/* Regen -50 Nm asked: band 5 Nm + 10 % of 50 Nm = 10 Nm either way. */
static void test_torque_mon_deviates_regen_band_boundary_exact(void)
{
    TEST_ASSERT_FALSE(torque_mon_deviates(-50000, -50000, -40000, 100000)); /* less regen, at the band */
    TEST_ASSERT_TRUE(torque_mon_deviates(-50000, -50000, -39999, 100000));
    TEST_ASSERT_FALSE(torque_mon_deviates(-50000, -50000, -60000, 100000)); /* more regen, at the band */
    TEST_ASSERT_TRUE(torque_mon_deviates(-50000, -50000, -60001, 100000));
}

/* Between the two predictions (a frame late) is in; order does not matter. */
static void test_torque_mon_deviates_between_predictions_in_either_order(void)
{
    TEST_ASSERT_FALSE(torque_mon_deviates(0, -40000, -20000, 100000));
    TEST_ASSERT_FALSE(torque_mon_deviates(-40000, 0, 0, 100000));
    TEST_ASSERT_FALSE(torque_mon_deviates(-40000, 0, -44000, 100000));
    TEST_ASSERT_TRUE(torque_mon_deviates(-40000, 0, -49001, 100000)); /* band 5 + 4 Nm below -40 Nm */
}

/* The inverter has only 20 Nm of regen: the prediction is -20 Nm, band 7 Nm. */
static void test_torque_mon_deviates_regen_limited_by_available(void)
{
    TEST_ASSERT_FALSE(torque_mon_deviates(-50000, -50000, -20000, 20000));
    TEST_ASSERT_FALSE(torque_mon_deviates(-50000, -50000, -13000, 20000));
    TEST_ASSERT_TRUE(torque_mon_deviates(-50000, -50000, -12999, 20000));
    TEST_ASSERT_TRUE(torque_mon_deviates(-50000, -50000, -27001, 20000)); /* more than it has */
    TEST_ASSERT_TRUE(torque_mon_deviates(-50000, -50000, -40000, -5)); /* none available: none expected */
}

/* Drive +50 Nm asked: anything from none to 60 Nm is in; more drive is out,
 * and so is braking beyond the band. */
static void test_torque_mon_deviates_drive_less_accepted_more_flagged(void)
{
    TEST_ASSERT_FALSE(torque_mon_deviates(50000, 50000, 0, 0));
    TEST_ASSERT_FALSE(torque_mon_deviates(50000, 50000, 60000, 0));
    TEST_ASSERT_TRUE(torque_mon_deviates(50000, 50000, 60001, 0));
    TEST_ASSERT_FALSE(torque_mon_deviates(50000, 50000, -10000, 0));
    TEST_ASSERT_TRUE(torque_mon_deviates(50000, 50000, -10001, 0));
}

static void test_torque_mon_deviates_nothing_asked_absolute_band_only(void)
{
    TEST_ASSERT_FALSE(torque_mon_deviates(0, 0, 5000, 0));
    TEST_ASSERT_TRUE(torque_mon_deviates(0, 0, 5001, 0));
    TEST_ASSERT_FALSE(torque_mon_deviates(0, 0, -5000, 0));
    TEST_ASSERT_TRUE(torque_mon_deviates(0, 0, -5001, 0));
}

/* Requests of last tick through the model: -50 Nm asked gives -20 Nm now. */
static void test_torque_mon_check_follows_committed_request(void)
{
    torque_mon_commit(&s, -50000, 30000);
    in.motor_regen_avail_front_mNm = 100000;
    in.motor_regen_avail_rear_mNm = 100000;
    in.motor_torque_actual_front_mNm = -20000;
    in.motor_torque_actual_rear_mNm = 12000;
    TEST_ASSERT_EQUAL_UINT8(0u, torque_mon_check(&s, &in, MOTOR_TAU_us, 5000u));
    TEST_ASSERT_EQUAL_INT32(-20000, s.model_mNm[0]);
    TEST_ASSERT_EQUAL_INT32(12000, s.model_mNm[1]);
    /* Next tick: front gives half its prediction, rear twice its. */
    in.motor_torque_actual_front_mNm = -10000; /* predictions -20 .. -32 Nm, band 8.2 Nm */
    in.motor_torque_actual_rear_mNm = 39000;   /* predictions 12 .. 19.2 Nm, band 6.9 Nm */
    TEST_ASSERT_EQUAL_UINT8(TORQUE_MON_FRONT | TORQUE_MON_REAR, torque_mon_check(&s, &in, MOTOR_TAU_us, 5000u));
}

/* A faulty or silent inverter is not judged (DIAG_ID_INV_* has it), but its
 * model keeps following the requests. */
static void test_torque_mon_check_unknown_torque_not_judged(void)
{
    torque_mon_commit(&s, -80000, -80000);
    in.motor_regen_avail_front_mNm = 100000;
    in.motor_regen_avail_rear_mNm = 100000;
    in.motor_torque_actual_front_mNm = BRAKE_TORQUE_UNKNOWN_mNm;
    in.motor_torque_actual_rear_mNm = 40000; /* driving while regen was asked: judged */
    TEST_ASSERT_EQUAL_UINT8(TORQUE_MON_REAR, torque_mon_check(&s, &in, MOTOR_TAU_us, 5000u));
}

static void test_torque_mon_check_faulty_or_lost_inverter_not_judged(void)
{
    torque_mon_commit(&s, -50000, -50000);
    in.motor_torque_actual_front_mNm = 90000;
    in.motor_torque_actual_rear_mNm = 90000;
    in.motor_fault_front = true;
    in.inputs_lost_mask = BRAKE_LOST_INV_REAR;
    TEST_ASSERT_EQUAL_UINT8(0u, torque_mon_check(&s, &in, MOTOR_TAU_us, 5000u));
    TEST_ASSERT_EQUAL_INT32(-20000, s.model_mNm[0]);
    in.motor_fault_front = false;
    TEST_ASSERT_EQUAL_UINT8(TORQUE_MON_FRONT, torque_mon_check(&s, &in, MOTOR_TAU_us, 5000u));
    in.inputs_lost_mask = 0u;
    TEST_ASSERT_EQUAL_UINT8(TORQUE_MON_FRONT | TORQUE_MON_REAR, torque_mon_check(&s, &in, MOTOR_TAU_us, 5000u));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_torque_mon_lag_mNm_half_tau_step_moves_two_fifths);
    RUN_TEST(test_torque_mon_lag_mNm_long_tick_never_overshoots);
    RUN_TEST(test_torque_mon_deviates_regen_band_boundary_exact);
    RUN_TEST(test_torque_mon_deviates_between_predictions_in_either_order);
    RUN_TEST(test_torque_mon_deviates_regen_limited_by_available);
    RUN_TEST(test_torque_mon_deviates_drive_less_accepted_more_flagged);
    RUN_TEST(test_torque_mon_deviates_nothing_asked_absolute_band_only);
    RUN_TEST(test_torque_mon_check_follows_committed_request);
    RUN_TEST(test_torque_mon_check_unknown_torque_not_judged);
    RUN_TEST(test_torque_mon_check_faulty_or_lost_inverter_not_judged);
    return UNITY_END();
}
