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
static regen_state_t st;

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
    regen_init(&cal, &st);
}
void tearDown(void) {}

static void test_regen_available_healthy_gives_envelope(void)
{
    brake_tick_t t = {0};
    regen_available(&cal, &st, &in, &t);
    TEST_ASSERT_EQUAL_INT32(95500, t.lim.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(95500, t.lim.torque_rear_mNm);
    TEST_ASSERT_TRUE(t.lim.force_front_N > 0);
}

static void test_regen_available_abs_front_or_diag_rear_gives_zero(void)
{
    brake_tick_t t = {0};
    t.abs_prev_mask = 1u << BRAKE_WHEEL_FR;
    t.diag_off_rear = true;
    regen_available(&cal, &st, &in, &t);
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
    const regen_state_t r = {.front_mNm = 10000, .rear_mNm = 20500, .dem_prev_N = 20000};
    brake_tick_t t = planned_tick(BRAKE_MODE_NORMAL);
    regen_slew(&cal, &r, &t);
    TEST_ASSERT_EQUAL_INT32(11500, t.reg_front_mNm);
    TEST_ASSERT_EQUAL_INT32(20000, t.reg_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(10000, t.prev_front_mNm);
    TEST_ASSERT_EQUAL_INT32(limit_force_from_torque_N(&cal, 11500, LIMIT_AXLE_FRONT), t.reg_front_N);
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
    const regen_state_t r = {.front_mNm = 10000, .rear_mNm = 0, .dem_prev_N = 0};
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
    const int32_t full_N = limit_force_from_torque_N(&cal, 50000, LIMIT_AXLE_FRONT) +
                           limit_force_from_torque_N(&cal, 20000, LIMIT_AXLE_REAR);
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


/* ma2020 fixture: 0.280 m wheel, 5.46:1 both axles, cut-off 500 rpm, slew
 * 300 Nm/s. k = 1000 x (2 pi / 60) x 280000 um / 5460 milli = 5370 ms mm/s^2
 * per rpm, to the rounding of 355 / 3390 (2 pi / 60 within 0.01 %). */
static void test_regen_init_rampout_k_from_wheel_and_ratio(void)
{
    TEST_ASSERT_INT32_WITHIN(2, 5370, st.rampout_front_ms_mmps2_per_rpm);
    TEST_ASSERT_EQUAL_INT32(st.rampout_front_ms_mmps2_per_rpm, st.rampout_rear_ms_mmps2_per_rpm);
    TEST_ASSERT_EQUAL_INT32(0, st.front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, st.dem_prev_N);
}

/* 500 rpm above the cut-off at z 0.9 (8826 mm/s^2): 500 x 5370 / 8826 =
 * 304 ms to the cut-off, at 300 mNm/ms 91.3 Nm: the envelope's 95.5 Nm is
 * capped there (the fixture's fade is 1 from 800 rpm), the flag says so. */
static void test_regen_available_near_cutoff_decelerating_caps_to_rampout(void)
{
    brake_tick_t t = {0};
    in.motor_speed_front_rpm = 1000;
    in.motor_speed_rear_rpm = 1000;
    t.dem.z_q15 = 29491; /* 0.90 */
    t.accel_mmps2 = BRAKE_ACCEL_UNKNOWN_mmps2;
    regen_available(&cal, &st, &in, &t);
    const int32_t t_ms = (500 * st.rampout_front_ms_mmps2_per_rpm) / 8826;
    TEST_ASSERT_EQUAL_INT32(t_ms * 300, t.lim.torque_front_mNm);
    TEST_ASSERT_INT32_WITHIN(300, 91300, t.lim.torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(limit_force_from_torque_N(&cal, t.lim.torque_front_mNm, LIMIT_AXLE_FRONT),
                            t.lim.force_front_N);
    TEST_ASSERT_TRUE((t.lim.flags & LIMIT_FLAG_SPEED_FADE) != 0u);
    /* the accelerometer showing more deceleration (2 g) caps harder */
    brake_tick_t u = t;
    u.accel_mmps2 = -19614;
    regen_available(&cal, &st, &in, &u);
    TEST_ASSERT_INT32_WITHIN(300, 41000, u.lim.torque_rear_mNm);
}

/* No braking demand and no deceleration: nothing to ramp out against, the
 * envelope stands; far from the cut-off the cap does not bind either. */
static void test_regen_available_not_decelerating_or_fast_no_cap(void)
{
    brake_tick_t t = {0};
    in.motor_speed_front_rpm = 1000;
    in.motor_speed_rear_rpm = 1000;
    t.accel_mmps2 = 0;
    regen_available(&cal, &st, &in, &t);
    TEST_ASSERT_EQUAL_INT32(95500, t.lim.torque_front_mNm);
    TEST_ASSERT_TRUE((t.lim.flags & LIMIT_FLAG_SPEED_FADE) == 0u);
    brake_tick_t u = {0};
    u.dem.z_q15 = 29491;
    in.motor_speed_front_rpm = 2000;
    in.motor_speed_rear_rpm = 2000; /* 1500 rpm: 913 ms, 274 Nm to ramp out */
    regen_available(&cal, &st, &in, &u);
    TEST_ASSERT_EQUAL_INT32(limit_envelope_front_mNm(&cal, 2000), u.lim.torque_front_mNm);
}

static void test_limit_rampout_cap_mNm_edges(void)
{
    const int32_t k = st.rampout_front_ms_mmps2_per_rpm;
    TEST_ASSERT_EQUAL_INT32(0, limit_rampout_cap_mNm(&cal, k, 500, 1000));
    TEST_ASSERT_EQUAL_INT32(0, limit_rampout_cap_mNm(&cal, k, -900, 1000));
    TEST_ASSERT_EQUAL_INT32(LIMIT_TORQUE_MAX_mNm, limit_rampout_cap_mNm(&cal, k, 600, 0));
    TEST_ASSERT_EQUAL_INT32(LIMIT_TORQUE_MAX_mNm, limit_rampout_cap_mNm(&cal, k, 600, -3000));
    TEST_ASSERT_EQUAL_INT32(LIMIT_TORQUE_MAX_mNm, limit_rampout_cap_mNm(&cal, 0, 600, 1000));
    /* past 10 s to the cut-off: no cap; just inside: rate x time */
    const int32_t dn_10s = (LIMIT_RAMPOUT_T_MAX_ms * 1000) / k; /* at 1 m/s^2 */
    TEST_ASSERT_EQUAL_INT32(LIMIT_TORQUE_MAX_mNm, limit_rampout_cap_mNm(&cal, k, 500 + dn_10s + 1, 1000));
    TEST_ASSERT_EQUAL_INT32(((dn_10s - 1) * k / 1000) * 300, limit_rampout_cap_mNm(&cal, k, 500 + dn_10s - 1, 1000));
    /* decelerations past 3 g count as 3 g */
    TEST_ASSERT_EQUAL_INT32(limit_rampout_cap_mNm(&cal, k, 700, LIMIT_RAMPOUT_DECEL_MAX_mmps2),
                            limit_rampout_cap_mNm(&cal, k, 700, INT32_MAX));
    TEST_ASSERT_EQUAL_INT32(0, limit_rampout_ms_mmps2_per_rpm(&cal, 0));
}

/* The demand rises by 1000 N in a tick (1000 to 2000 N); regen follows
 * that rise at once (its share per axle by the targets' forces: equal
 * ratios, 50 : 20) on top of the 1500 mNm slew step. */
static void test_regen_slew_demand_rise_followed_beyond_slew(void)
{
    regen_state_t r = {.front_mNm = 0, .rear_mNm = 0, .dem_prev_N = 1000};
    brake_tick_t t = planned_tick(BRAKE_MODE_NORMAL);
    t.dem.force_N = 2000;
    regen_slew(&cal, &r, &t);
    const int32_t f_share = limit_torque_from_force_mNm(&cal, (1000 * 50) / 70, LIMIT_AXLE_FRONT);
    const int32_t r_share = limit_torque_from_force_mNm(&cal, 1000 - (1000 * 50) / 70, LIMIT_AXLE_REAR);
    TEST_ASSERT_EQUAL_INT32(1500 + f_share, t.reg_front_mNm);
    TEST_ASSERT_EQUAL_INT32(1500 + r_share, t.reg_rear_mNm);
    TEST_ASSERT_TRUE(t.reg_front_mNm > 10000);
    /* the same targets with the demand steady: the slew step only */
    r.dem_prev_N = 2000;
    brake_tick_t u = planned_tick(BRAKE_MODE_NORMAL);
    u.dem.force_N = 2000;
    regen_slew(&cal, &r, &u);
    TEST_ASSERT_EQUAL_INT32(1500, u.reg_front_mNm);
    TEST_ASSERT_EQUAL_INT32(1500, u.reg_rear_mNm);
    /* a falling demand is no reason to rise faster */
    r.dem_prev_N = 3000;
    regen_slew(&cal, &r, &u);
    TEST_ASSERT_EQUAL_INT32(1500, u.reg_front_mNm);
}

static void test_regen_commit_keeps_demand(void)
{
    regen_state_t r = {0};
    brake_tick_t t = {0};
    t.dem.force_N = 4321;
    regen_commit(&r, &t);
    TEST_ASSERT_EQUAL_INT32(4321, r.dem_prev_N);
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
    RUN_TEST(test_regen_init_rampout_k_from_wheel_and_ratio);
    RUN_TEST(test_regen_available_near_cutoff_decelerating_caps_to_rampout);
    RUN_TEST(test_regen_available_not_decelerating_or_fast_no_cap);
    RUN_TEST(test_limit_rampout_cap_mNm_edges);
    RUN_TEST(test_regen_slew_demand_rise_followed_beyond_slew);
    RUN_TEST(test_regen_commit_keeps_demand);
    return UNITY_END();
}
