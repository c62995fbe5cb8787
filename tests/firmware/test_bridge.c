/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "bridge.h"
#include "hyd.h"
#include "limit.h"
#include "mode.h"
#include "unity.h"

static brake_calib_t cal;
static brake_inputs_t in;
static abs_state_t abs_st;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    in = (brake_inputs_t){0};
    abs_init(&abs_st);
}
void tearDown(void) {}

/* Front regen cut by the diagnostics this tick; 50 Nm (about 1000 N) the
 * tick before; demand 3000 N. */
static brake_tick_t cut_tick(void)
{
    brake_tick_t t = {0};
    t.mode = BRAKE_MODE_NORMAL;
    t.dem.force_N = 3000;
    t.dem.z_q15 = 7211;
    t.z_eval_q15 = 7211;
    t.diag_off_front = true;
    t.prev_front_mNm = 50000;
    return t;
}

static void test_bridge_apply_no_pressure_yet_keeps_last_torque(void)
{
    brake_tick_t t = cut_tick();
    bridge_apply(&cal, &in, &abs_st, &t);
    TEST_ASSERT_EQUAL_INT32(50000, t.reg_front_mNm);
    TEST_ASSERT_EQUAL_INT32(limit_force_from_torque_N(&cal, 50000, LIMIT_AXLE_FRONT), t.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_rear_mNm);
}

static void test_bridge_apply_pressure_built_shrinks_bridge(void)
{
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        abs_st.p_est_kPa[i] = 1500; /* about 2540 N modelled */
    }
    brake_tick_t t = cut_tick();
    bridge_apply(&cal, &in, &abs_st, &t);
    TEST_ASSERT_TRUE(t.reg_front_mNm > 0 && t.reg_front_mNm < 50000);
}

/* The hydraulics, asked in whole kPa, leave less than one kPa of both
 * circuits' force to the demand: the bridge ends instead of keeping that
 * newton of regen for the rest of the stop. */
static void test_bridge_apply_gap_within_one_kpa_ends_bridge(void)
{
    const int32_t step_N = (cal.hyd_gain_front_mN_per_kPa + cal.hyd_gain_rear_mN_per_kPa + 999) / 1000;
    brake_tick_t t = cut_tick();
    const int32_t built_N = hyd_model_N(&cal, abs_st.p_est_kPa);
    t.dem.force_N = built_N + step_N; /* within the rounding of one kPa */
    bridge_apply(&cal, &in, &abs_st, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_front_mNm);
    t = cut_tick();
    t.dem.force_N = built_N + step_N + 1; /* beyond it: bridged */
    bridge_apply(&cal, &in, &abs_st, &t);
    TEST_ASSERT_TRUE(t.reg_front_mNm > 0);
}

static void test_bridge_apply_faulty_motor_gives_nothing(void)
{
    in.motor_fault_front = true;
    brake_tick_t t = cut_tick();
    bridge_apply(&cal, &in, &abs_st, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_front_mNm);
}

static void test_bridge_apply_emergency_or_abs_gives_nothing(void)
{
    brake_tick_t t = cut_tick();
    t.mode = BRAKE_MODE_EMERGENCY;
    bridge_apply(&cal, &in, &abs_st, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_front_mNm);
    t = cut_tick();
    t.abs_active_mask = 1u << BRAKE_WHEEL_RL;
    bridge_apply(&cal, &in, &abs_st, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_front_mNm);
}

static void test_bridge_apply_rear_bridge_trimmed_to_guard(void)
{
    brake_tick_t t = cut_tick();
    t.diag_off_front = false;
    t.diag_off_rear = true;
    t.prev_front_mNm = 0;
    t.prev_rear_mNm = 50000;
    bridge_apply(&cal, &in, &abs_st, &t);
    /* No front force at all: curve I allows no rear. */
    TEST_ASSERT_EQUAL_INT32(0, t.reg_rear_N);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_bridge_apply_no_pressure_yet_keeps_last_torque);
    RUN_TEST(test_bridge_apply_pressure_built_shrinks_bridge);
    RUN_TEST(test_bridge_apply_faulty_motor_gives_nothing);
    RUN_TEST(test_bridge_apply_gap_within_one_kpa_ends_bridge);
    RUN_TEST(test_bridge_apply_emergency_or_abs_gives_nothing);
    RUN_TEST(test_bridge_apply_rear_bridge_trimmed_to_guard);
    return UNITY_END();
}
