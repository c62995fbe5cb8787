/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "pushthru.h"
#include "unity.h"

#define TICK_US 5000u

static brake_calib_t cal;
static pushthru_state_t st;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    pushthru_init(&st);
}
void tearDown(void) {}

/* Ticks of a timed-out demand until push-through, the first one included. */
static uint32_t ticks_to_push_through(uint32_t limit)
{
    for (uint32_t k = 0u; k < limit; k++) {
        if (pushthru_due(&cal, &st, true, true, TICK_US)) {
            return k;
        }
    }
    return UINT32_MAX;
}

static void test_pushthru_due_hold_boundary_push_through_at_hold(void)
{
    /* The first timed-out tick is time 0: the hold covers demand_hold_us
     * (20 ticks of 5 ms at 0.1 s), push-through on the tick that reaches it. */
    TEST_ASSERT_EQUAL_UINT32(100000u, cal.demand_hold_us);
    TEST_ASSERT_EQUAL_UINT32(cal.demand_hold_us / TICK_US, ticks_to_push_through(1000u));
    TEST_ASSERT_EQUAL_UINT32(cal.demand_hold_us, st.lost_us);
    TEST_ASSERT_TRUE(pushthru_due(&cal, &st, true, true, TICK_US));
}

static void test_pushthru_due_hold_one_us_short_keeps_holding(void)
{
    cal.demand_hold_us = 3u * TICK_US + 1u;
    TEST_ASSERT_FALSE(pushthru_due(&cal, &st, true, true, TICK_US));
    for (int k = 0; k < 3; k++) {
        TEST_ASSERT_FALSE(pushthru_due(&cal, &st, true, true, TICK_US));
    }
    TEST_ASSERT_TRUE(pushthru_due(&cal, &st, true, true, TICK_US));
}

static void test_pushthru_due_zero_hold_push_through_at_once(void)
{
    cal.demand_hold_us = 0u;
    TEST_ASSERT_TRUE(pushthru_due(&cal, &st, true, true, TICK_US));
}

static void test_pushthru_due_not_armed_never_and_resets(void)
{
    TEST_ASSERT_FALSE(pushthru_due(&cal, &st, false, true, TICK_US));
    (void)ticks_to_push_through(1000u);
    /* DEMAND_LOST healed: the next loss holds the whole time again. */
    TEST_ASSERT_FALSE(pushthru_due(&cal, &st, false, false, TICK_US));
    TEST_ASSERT_EQUAL_UINT32(cal.demand_hold_us / TICK_US, ticks_to_push_through(1000u));
}

static void test_pushthru_due_frames_back_before_hold_no_push_through(void)
{
    for (int k = 0; k < 5; k++) {
        TEST_ASSERT_FALSE(pushthru_due(&cal, &st, true, true, TICK_US));
    }
    /* Frames back, DEMAND_LOST healing: the hold does not run on. */
    for (int k = 0; k < 100; k++) {
        TEST_ASSERT_FALSE(pushthru_due(&cal, &st, true, false, TICK_US));
    }
}

static void test_pushthru_due_frames_back_after_hold_stays_until_healed(void)
{
    (void)ticks_to_push_through(1000u);
    for (int k = 0; k < 40; k++) {
        TEST_ASSERT_TRUE(pushthru_due(&cal, &st, true, false, TICK_US));
    }
    TEST_ASSERT_FALSE(pushthru_due(&cal, &st, false, false, TICK_US));
}

static void test_pushthru_due_long_loss_saturates(void)
{
    (void)pushthru_due(&cal, &st, true, true, TICK_US);
    st.lost_us = UINT32_MAX - 1u;
    TEST_ASSERT_TRUE(pushthru_due(&cal, &st, true, true, TICK_US));
    TEST_ASSERT_EQUAL_UINT32(UINT32_MAX, st.lost_us);
}

static void test_pushthru_tick_push_through_zeroes_requests(void)
{
    cal.demand_hold_us = 0u;
    brake_inputs_t in = {0};
    in.inputs_lost_mask = BRAKE_LOST_DEMAND;
    brake_tick_t t = {0};
    t.dt_us = TICK_US;
    t.push_through_armed = true;
    t.p_front_kPa = 2000;
    t.p_rear_kPa = 2000;
    t.hyd_front_N = 2500;
    t.hyd_rear_N = 800;
    t.reg_rear_mNm = 5;
    t.reg_rear_N = 5;
    in.master_cyl_pressure_kPa = 3600;
    hyd_state_t h = {.p_front_kPa = 2000, .p_rear_kPa = 2000, .regen_drop_filt_mN = 7};
    pushthru_tick(&cal, &st, &h, &in, &t);
    TEST_ASSERT_TRUE(t.push_through);
    TEST_ASSERT_EQUAL_INT32(0, t.p_front_kPa + t.p_rear_kPa + t.hyd_front_N + t.hyd_rear_N);
    TEST_ASSERT_EQUAL_INT32(0, t.reg_front_mNm + t.reg_rear_mNm + t.reg_front_N + t.reg_rear_N);
    /* The slew state is the circuits' pressure: the master cylinder's. */
    TEST_ASSERT_EQUAL_INT32(3600, h.p_front_kPa);
    TEST_ASSERT_EQUAL_INT32(3600, h.p_rear_kPa);
    TEST_ASSERT_EQUAL_INT32(0, h.regen_drop_filt_mN);
    in.master_cyl_pressure_kPa = cal.hyd_pressure_max_kPa + 1;
    pushthru_tick(&cal, &st, &h, &in, &t);
    TEST_ASSERT_EQUAL_INT32(cal.hyd_pressure_max_kPa, h.p_front_kPa);
}

static void test_pushthru_tick_holding_keeps_requests(void)
{
    brake_inputs_t in = {0};
    in.inputs_lost_mask = BRAKE_LOST_DEMAND;
    brake_tick_t t = {0};
    t.dt_us = TICK_US;
    t.push_through_armed = true;
    t.p_front_kPa = 2000;
    t.hyd_front_N = 2500;
    hyd_state_t h = {.p_front_kPa = 2000};
    pushthru_tick(&cal, &st, &h, &in, &t);
    TEST_ASSERT_FALSE(t.push_through);
    TEST_ASSERT_EQUAL_INT32(2000, t.p_front_kPa);
    TEST_ASSERT_EQUAL_INT32(2500, t.hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(2000, h.p_front_kPa);
}

/* A modulator fault (DIAG_REACT_PUSH_THROUGH_NOW) pushes through at once
 * with the demand valid and no hold running; it ends with the fault. */
static void test_pushthru_tick_push_through_now_at_once_without_hold(void)
{
    brake_inputs_t in = {0};
    brake_tick_t t = {0};
    t.dt_us = TICK_US;
    t.push_through_now = true;
    t.p_front_kPa = 2000;
    t.hyd_front_N = 2500;
    t.reg_front_N = 300;
    in.master_cyl_pressure_kPa = 3600;
    hyd_state_t h = {.p_front_kPa = 2000};
    pushthru_tick(&cal, &st, &h, &in, &t);
    TEST_ASSERT_TRUE(t.push_through);
    TEST_ASSERT_EQUAL_INT32(0, t.p_front_kPa + t.hyd_front_N + t.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(3600, h.p_front_kPa);
    TEST_ASSERT_FALSE(st.timing);
    t.push_through_now = false;
    t.p_front_kPa = 2000;
    pushthru_tick(&cal, &st, &h, &in, &t);
    TEST_ASSERT_FALSE(t.push_through);
    TEST_ASSERT_EQUAL_INT32(2000, t.p_front_kPa);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_pushthru_due_hold_boundary_push_through_at_hold);
    RUN_TEST(test_pushthru_due_hold_one_us_short_keeps_holding);
    RUN_TEST(test_pushthru_due_zero_hold_push_through_at_once);
    RUN_TEST(test_pushthru_due_not_armed_never_and_resets);
    RUN_TEST(test_pushthru_due_frames_back_before_hold_no_push_through);
    RUN_TEST(test_pushthru_due_frames_back_after_hold_stays_until_healed);
    RUN_TEST(test_pushthru_due_long_loss_saturates);
    RUN_TEST(test_pushthru_tick_push_through_zeroes_requests);
    RUN_TEST(test_pushthru_tick_holding_keeps_requests);
    RUN_TEST(test_pushthru_tick_push_through_now_at_once_without_hold);
    return UNITY_END();
}
