/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "monitor.h"
#include "unity.h"

#define BIT(id) ((uint16_t)(1u << (id)))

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

static void test_monitor_step_healthy_gives_no_fault(void)
{
    const brake_tick_t t = tick();
    TEST_ASSERT_EQUAL_UINT16(0u, t.diag_active_mask);
    TEST_ASSERT_FALSE(t.safe_state);
    TEST_ASSERT_FALSE(t.diag_off_front);
    TEST_ASSERT_FALSE(t.diag_off_rear);
    TEST_ASSERT_EQUAL_UINT8(0u, t.wheel_ignore_mask);
}

static void test_monitor_step_inverter_lost_cuts_its_axle(void)
{
    in.inputs_lost_mask = BRAKE_LOST_INV_REAR;
    brake_tick_t t = {0};
    for (int k = 0; k < 100 && (t.diag_active_mask & BIT(DIAG_ID_INV_REAR)) == 0u; k++) {
        t = tick();
    }
    TEST_ASSERT_TRUE((t.diag_active_mask & BIT(DIAG_ID_INV_REAR)) != 0u);
    TEST_ASSERT_TRUE(t.diag_off_rear);
}

static void test_monitor_step_wheel_jump_to_zero_marks_lost(void)
{
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.wheel_speed_mradps[i] = 50000;
    }
    (void)tick();
    in.wheel_speed_mradps[BRAKE_WHEEL_RR] = 0;
    (void)tick();
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_RR, m.wheel_lost_mask);
    /* Still zero next tick: still lost. */
    (void)tick();
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_RR, m.wheel_lost_mask);
}

static void test_monitor_step_lost_wheel_frame_loses_pair(void)
{
    in.inputs_lost_mask = BRAKE_LOST_WHEELS_FRONT;
    (void)tick();
    TEST_ASSERT_EQUAL_UINT8(BRAKE_WHEELS_FRONT_MASK, m.wheel_lost_mask);
}

static void test_monitor_step_pressure_zero_falls_back_to_pedal(void)
{
    in.master_cyl_pressure_kPa = 0;
    in.brake_pedal_permille = 400; /* z 0.30 on the pedal map */
    brake_tick_t t = {0};
    for (int k = 0; k < 100 && (t.diag_active_mask & BIT(DIAG_ID_PEDAL_DISAGREE)) == 0u; k++) {
        t = tick();
    }
    TEST_ASSERT_TRUE((t.diag_active_mask & BIT(DIAG_ID_PEDAL_DISAGREE)) != 0u);
    TEST_ASSERT_EQUAL_INT32(9830, t.dem.z_q15);
}

static void test_monitor_report_rotates_counter_and_keeps_verdict(void)
{
    brake_outputs_t out = {0};
    monitor_report(&m, true, &out);
    TEST_ASSERT_EQUAL_UINT8(0u, out.diag_occ_id);
    TEST_ASSERT_TRUE(m.self_check_failed);
    monitor_report(&m, false, &out);
    TEST_ASSERT_EQUAL_UINT8(1u, out.diag_occ_id);
    TEST_ASSERT_FALSE(m.self_check_failed);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_monitor_step_healthy_gives_no_fault);
    RUN_TEST(test_monitor_step_inverter_lost_cuts_its_axle);
    RUN_TEST(test_monitor_step_wheel_jump_to_zero_marks_lost);
    RUN_TEST(test_monitor_step_lost_wheel_frame_loses_pair);
    RUN_TEST(test_monitor_step_pressure_zero_falls_back_to_pedal);
    RUN_TEST(test_monitor_report_rotates_counter_and_keeps_verdict);
    return UNITY_END();
}
