/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "fxp.h"
#include "monitor.h"
#include "vote.h"
#include "unity.h"

#define BIT(id) ((uint32_t)(1u << (id)))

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
    brake_tick_t t = {.dt_us = 5000u}; /* one tick of the fixture */
    (void)demand_compute(&cal, in.master_cyl_pressure_kPa, in.brake_pedal_permille, &t.dem);
    monitor_step(&cal, &m, &in, &t);
    return t;
}

/* All four wheels at w_mradps and both motors at the speed their gear
 * gives (rounded to the rpm), as an open differential has it. */
static void rolling(int32_t w_mradps)
{
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.wheel_speed_mradps[i] = w_mradps;
    }
    in.motor_speed_front_rpm = fxp_muldiv_round_sat(w_mradps, cal.gear_ratio_front_milli, MONITOR_MRADPS_PER_RPM_MILLI);
    in.motor_speed_rear_rpm = fxp_muldiv_round_sat(w_mradps, cal.gear_ratio_rear_milli, MONITOR_MRADPS_PER_RPM_MILLI);
}

/* The car decelerates by 150 mrad/s per tick (a z 0.35 stop is ~60): a
 * frozen wheel's residual passes MONITOR_AXLE_RESIDUAL (500) at the 4th
 * tick (450 + 19 of rpm rounding < 500 < 600 - 19). */
#define DECEL_mradps_PER_TICK 150
#define FROZEN_RES_TICK 4

static void test_monitor_step_frozen_wheel_flagged_after_debounce_not_before(void)
{
    int32_t w = 60000;
    rolling(w);
    (void)tick();
    const int32_t frozen = w;
    brake_tick_t t = {0};
    const int flag_tick = FROZEN_RES_TICK + (int)MONITOR_FROZEN_TICKS - 1;
    for (int k = 1; k < flag_tick; k++) {
        w -= DECEL_mradps_PER_TICK;
        rolling(w);
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] = frozen;
        t = tick();
        TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask);
        TEST_ASSERT_EQUAL_UINT8(0u, t.wheel_ignore_mask);
    }
    w -= DECEL_mradps_PER_TICK;
    rolling(w);
    in.wheel_speed_mradps[BRAKE_WHEEL_FL] = frozen;
    t = tick();
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE), t.diag_active_mask);
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_FL, t.wheel_ignore_mask);
    TEST_ASSERT_TRUE(t.diag_off_front);
    TEST_ASSERT_TRUE(t.diag_off_rear);
    TEST_ASSERT_FALSE(t.safe_state);
}

static void test_monitor_step_implausible_wheel_latched_until_init(void)
{
    int32_t w = 60000;
    rolling(w);
    (void)tick();
    const int32_t frozen = w;
    for (int k = 0; k < 20; k++) {
        w -= DECEL_mradps_PER_TICK;
        rolling(w);
        in.wheel_speed_mradps[BRAKE_WHEEL_RR] = frozen;
        (void)tick();
    }
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_RR, m.wheel_implausible_mask);
    /* Plausible again (the car speeds up through the frozen value): still out. */
    brake_tick_t t = {0};
    for (int k = 0; k < 200; k++) {
        rolling(frozen);
        t = tick();
    }
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_RR, t.wheel_ignore_mask);
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE), m.diag.latched_mask);
    TEST_ASSERT_EQUAL_UINT16(1u, m.diag.occurrences[DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE]);
    monitor_init(&m);
    t = tick();
    TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask);
    TEST_ASSERT_EQUAL_UINT8(0u, t.wheel_ignore_mask);
}

/* ABS cycling of the front left wheel: down to 30 % slip in 8 ticks, held
 * still at the bottom for 10 ticks (it does not move at all), back in 8.
 * The front motor follows the differential's mean one tick late (the
 * skew of an inverter frame a period older than the wheel frame): the
 * residual passes MONITOR_AXLE_RESIDUAL on the ramps, but not while the
 * wheel is still, and never for MONITOR_IMPLAUSIBLE_TICKS. */
static void test_monitor_step_slipping_wheel_under_abs_not_flagged(void)
{
    int32_t v = 60000;
    int32_t mean_prev = v;
    brake_tick_t t = {0};
    for (int k = 0; k < 400; k++) {
        v -= 30;
        const int32_t depth = (v * 3) / 10;
        const int phase = k % 26;
        int32_t fl = in.wheel_speed_mradps[BRAKE_WHEEL_FL];
        if (phase < 8) {
            fl = v - (depth * phase) / 8;
        } else if (phase >= 18) {
            fl = v - (depth * (26 - phase)) / 8;
        } else {
            /* held by the ABS at the bottom */
        }
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] = fl;
        in.wheel_speed_mradps[BRAKE_WHEEL_FR] = v;
        in.wheel_speed_mradps[BRAKE_WHEEL_RL] = v;
        in.wheel_speed_mradps[BRAKE_WHEEL_RR] = v;
        in.motor_speed_front_rpm =
            fxp_muldiv_round_sat(mean_prev, cal.gear_ratio_front_milli, MONITOR_MRADPS_PER_RPM_MILLI);
        in.motor_speed_rear_rpm = fxp_muldiv_round_sat(v, cal.gear_ratio_rear_milli, MONITOR_MRADPS_PER_RPM_MILLI);
        mean_prev = (fl + v) / 2;
        t = tick();
        TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask);
    }
    TEST_ASSERT_EQUAL_UINT8(0u, m.wheel_implausible_mask);
}

/* A wheel reading 800 mrad/s high but moving with the car is no frozen
 * wheel: it takes MONITOR_IMPLAUSIBLE_TICKS. */
static void test_monitor_step_offset_wheel_flagged_after_long_debounce(void)
{
    int32_t w = 60000;
    for (unsigned k = 1u; k < MONITOR_IMPLAUSIBLE_TICKS; k++) {
        w -= DECEL_mradps_PER_TICK;
        rolling(w);
        in.wheel_speed_mradps[BRAKE_WHEEL_RL] = w + 800;
        (void)tick();
        TEST_ASSERT_EQUAL_UINT8(0u, m.wheel_implausible_mask);
    }
    rolling(w - DECEL_mradps_PER_TICK);
    in.wheel_speed_mradps[BRAKE_WHEEL_RL] = w - DECEL_mradps_PER_TICK + 800;
    (void)tick();
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_RL, m.wheel_implausible_mask);
}

/* Accelerating with the front right sensor frozen: it reads low, the
 * residual is negative, the lower wheel is the suspect. */
static void test_monitor_step_wheel_frozen_low_while_accelerating_flagged(void)
{
    int32_t w = 20000;
    rolling(w);
    (void)tick();
    const int32_t frozen = w;
    for (int k = 0; k < 20; k++) {
        w += DECEL_mradps_PER_TICK;
        rolling(w);
        in.wheel_speed_mradps[BRAKE_WHEEL_FR] = frozen;
        (void)tick();
    }
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_FR, m.wheel_implausible_mask);
}

/* No trusted motor speed (inverter fault or silent), no fresh wheel
 * frame, or a motor speed off for both wheels alike: no wheel can be
 * blamed. */
static void test_monitor_step_untrusted_or_common_motor_speed_blames_no_wheel(void)
{
    int32_t w = 60000;
    rolling(w);
    (void)tick();
    const int32_t frozen = w;
    for (int k = 0; k < 20; k++) {
        w -= DECEL_mradps_PER_TICK;
        rolling(w);
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] = frozen;
        in.wheel_speed_mradps[BRAKE_WHEEL_RL] = frozen;
        in.motor_fault_front = true;
        in.inputs_lost_mask = BRAKE_LOST_INV_REAR;
        (void)tick();
    }
    TEST_ASSERT_EQUAL_UINT8(0u, m.wheel_implausible_mask);
    /* Held speeds of a timed-out wheel frame: WHEEL_SPEED_LOST's, not this. */
    in.motor_fault_front = false;
    for (int k = 0; k < 20; k++) {
        w -= DECEL_mradps_PER_TICK;
        rolling(w);
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] = frozen;
        in.wheel_speed_mradps[BRAKE_WHEEL_RL] = frozen;
        in.inputs_lost_mask = BRAKE_LOST_WHEELS_FRONT | BRAKE_LOST_WHEELS_REAR;
        (void)tick();
    }
    TEST_ASSERT_EQUAL_UINT8(0u, m.wheel_implausible_mask);
    monitor_init(&m);
    in = (brake_inputs_t){0};
    for (int k = 0; k < 60; k++) {
        w -= DECEL_mradps_PER_TICK;
        rolling(w);
        in.motor_speed_front_rpm = 0; /* both front wheels 60 rad/s off it */
        (void)tick();
    }
    TEST_ASSERT_EQUAL_UINT8(0u, m.wheel_implausible_mask);
}

static void test_monitor_step_healthy_gives_no_fault(void)
{
    const brake_tick_t t = tick();
    TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask);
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

/* A lost wheel that reads again stays out of the speed reference until
 * WHEEL_SPEED_LOST has healed (40 ticks of plausible readings), not only
 * while it reads 0. */
static void test_monitor_step_lost_wheel_back_ignored_until_healed(void)
{
    rolling(50000);
    (void)tick();
    in.wheel_speed_mradps[BRAKE_WHEEL_FL] = 0;
    brake_tick_t t = tick();
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_FL, t.wheel_ignore_mask);
    rolling(50000); /* the sensor is back */
    const uint16_t heal = diag_table[DIAG_ID_WHEEL_SPEED_LOST].heal_ticks;
    for (uint16_t k = 1u; k < heal; k++) {
        t = tick();
        TEST_ASSERT_EQUAL_UINT8(0u, m.wheel_lost_mask);
        TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_FL, t.wheel_ignore_mask);
    }
    t = tick();
    TEST_ASSERT_EQUAL(0u, t.diag_active_mask & DIAG_BIT(DIAG_ID_WHEEL_SPEED_LOST));
    TEST_ASSERT_EQUAL_UINT8(0u, t.wheel_ignore_mask);
}

static void test_monitor_step_lost_wheel_frame_loses_pair(void)
{
    in.inputs_lost_mask = BRAKE_LOST_WHEELS_FRONT;
    (void)tick();
    TEST_ASSERT_EQUAL_UINT8(BRAKE_WHEELS_FRONT_MASK, m.wheel_lost_mask);
}

/* The vote's verdicts (vote.h) as the demand stage leaves them in t. */
static brake_tick_t tick_vote(uint8_t excluded_mask, bool implausible)
{
    brake_tick_t t = {0};
    t.demand_excluded_mask = excluded_mask;
    t.demand_implausible = implausible;
    monitor_step(&cal, &m, &in, &t);
    return t;
}

static void test_monitor_step_demand_source_excluded_raises_demand_sensor_at_once_no_cut(void)
{
    const brake_tick_t t = tick_vote(1u << VOTE_SRC_PEDAL_A, false);
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_DEMAND_SENSOR), t.diag_active_mask);
    TEST_ASSERT_FALSE(t.safe_state);
    TEST_ASSERT_FALSE(t.diag_off_front);
    TEST_ASSERT_FALSE(t.diag_off_rear);
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_DEMAND_SENSOR), m.diag.latched_mask);
}

static void test_monitor_step_demand_implausible_after_debounce_safe_state_latched(void)
{
    brake_tick_t t = {0};
    for (unsigned k = 1u; k < VOTE_DEBOUNCE_TICKS; k++) {
        t = tick_vote(0u, true);
        TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask);
        TEST_ASSERT_FALSE(t.safe_state);
    }
    t = tick_vote(0u, true);
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_DEMAND_IMPLAUSIBLE), t.diag_active_mask);
    TEST_ASSERT_TRUE(t.safe_state);
    TEST_ASSERT_TRUE(t.diag_off_front && t.diag_off_rear);
    /* The sources agreeing again does not clear it (two sensors were wrong). */
    for (int k = 0; k < 100; k++) {
        t = tick_vote(0u, false);
    }
    TEST_ASSERT_TRUE(t.safe_state);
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

/* Front motor asked for 40 Nm of regen (settled) but giving none: the
 * torque fault is active on the 4th tick in a row, not the 3rd, takes the
 * front regen out and stays latched when the torque is right again. */
static void test_monitor_step_torque_front_debounced_4_ticks_latched_regen_off(void)
{
    brake_outputs_t out = {0};
    in.motor_regen_avail_front_mNm = 90000;
    in.motor_regen_avail_rear_mNm = 90000;
    out.motor_torque_front_mNm = -40000;
    for (int k = 0; k < 20; k++) { /* the motor follows, the model settles on the request */
        in.motor_torque_actual_front_mNm = m.torque.model_mNm[0];
        brake_tick_t t = tick();
        monitor_report(&m, false, &out);
        TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask);
    }
    in.motor_torque_actual_front_mNm = 0;
    for (int k = 0; k < 3; k++) {
        brake_tick_t t = tick();
        monitor_report(&m, false, &out);
        TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask & BIT(DIAG_ID_TORQUE_FRONT));
        TEST_ASSERT_FALSE(t.diag_off_front);
    }
    brake_tick_t t = tick();
    monitor_report(&m, false, &out);
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_TORQUE_FRONT), t.diag_active_mask);
    TEST_ASSERT_TRUE(t.diag_off_front);
    TEST_ASSERT_FALSE(t.diag_off_rear);
    TEST_ASSERT_FALSE(t.safe_state);
    in.motor_torque_actual_front_mNm = -40000;
    for (int k = 0; k < 100; k++) {
        t = tick();
        monitor_report(&m, false, &out);
    }
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_TORQUE_FRONT), t.diag_active_mask);
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_TORQUE_FRONT), m.diag.latched_mask);
    TEST_ASSERT_TRUE(t.diag_off_front);
    monitor_init(&m);
    t = tick();
    TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask);
}

/* Rear motor driving 50 % harder than asked: DIAG_ID_TORQUE_REAR, regen
 * off the rear only; a deviation of 3 ticks that ends heals nothing up. */
static void test_monitor_step_torque_rear_over_drive_flagged_short_blip_not(void)
{
    brake_outputs_t out = {0};
    out.motor_torque_rear_mNm = 60000;
    for (int k = 0; k < 20; k++) {
        in.motor_torque_actual_rear_mNm = m.torque.model_mNm[1];
        TEST_ASSERT_EQUAL_UINT32(0u, tick().diag_active_mask);
        monitor_report(&m, false, &out);
    }
    for (int r = 0; r < 2; r++) {
        in.motor_torque_actual_rear_mNm = 90000;
        for (int k = 0; k < 3; k++) {
            TEST_ASSERT_EQUAL_UINT32(0u, tick().diag_active_mask);
            monitor_report(&m, false, &out);
        }
        in.motor_torque_actual_rear_mNm = 60000;
        TEST_ASSERT_EQUAL_UINT32(0u, tick().diag_active_mask);
        monitor_report(&m, false, &out);
    }
    in.motor_torque_actual_rear_mNm = 90000;
    brake_tick_t t = {0};
    for (int k = 0; k < 4; k++) {
        t = tick();
        monitor_report(&m, false, &out);
    }
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_TORQUE_REAR), t.diag_active_mask);
    TEST_ASSERT_TRUE(t.diag_off_rear);
    TEST_ASSERT_FALSE(t.diag_off_front);
}

/* Settle the circuit-pressure model on out's requests, the ESC measuring
 * what the model predicts. */
static void settle_pressures(brake_outputs_t *out)
{
    for (int k = 0; k < 100; k++) {
        in.hyd_circuit_front_kPa = m.hyd.model_kPa[0];
        in.hyd_circuit_rear_kPa = m.hyd.model_kPa[1];
        TEST_ASSERT_EQUAL_UINT32(0u, tick().diag_active_mask);
        monitor_report(&m, false, out);
    }
}

/* 2000 kPa asked, the front circuit builds half: DIAG_ID_HYD_PRESSURE on
 * the 4th tick in a row, not the 3rd, with the safe state and push-through
 * at once (no hold: push_through_armed stays off); latched when the
 * pressure is right again, until init. */
static void test_monitor_step_hyd_pressure_debounced_4_ticks_push_through_now_latched(void)
{
    cal.hyd_feedback = CALIB_HYD_FEEDBACK_CIRCUIT;
    brake_outputs_t out = {0};
    out.hyd_pressure_front_kPa = 2000;
    out.hyd_pressure_rear_kPa = 2000;
    settle_pressures(&out);
    in.hyd_circuit_front_kPa = 1000;
    for (int k = 0; k < 3; k++) {
        brake_tick_t t = tick();
        monitor_report(&m, false, &out);
        TEST_ASSERT_EQUAL_UINT32(0u, t.diag_active_mask);
        TEST_ASSERT_FALSE(t.push_through_now);
        TEST_ASSERT_FALSE(t.safe_state);
    }
    brake_tick_t t = tick();
    monitor_report(&m, false, &out);
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_HYD_PRESSURE), t.diag_active_mask);
    TEST_ASSERT_TRUE(t.safe_state);
    TEST_ASSERT_TRUE(t.push_through_now);
    TEST_ASSERT_FALSE(t.push_through_armed);
    TEST_ASSERT_TRUE(t.diag_off_front && t.diag_off_rear);
    in.hyd_circuit_front_kPa = 2000;
    for (int k = 0; k < 100; k++) {
        t = tick();
        monitor_report(&m, false, &out);
    }
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_HYD_PRESSURE), t.diag_active_mask);
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_HYD_PRESSURE), m.diag.latched_mask);
    TEST_ASSERT_TRUE(t.push_through_now);
    monitor_init(&m);
    TEST_ASSERT_EQUAL_UINT32(0u, tick().diag_active_mask);
}

/* The rear circuit at 1.5 times its request for 3 ticks, then right again,
 * twice: nothing; for 4 ticks: the fault. */
static void test_monitor_step_hyd_pressure_rear_over_short_blip_not_flagged(void)
{
    cal.hyd_feedback = CALIB_HYD_FEEDBACK_CIRCUIT;
    cal.hyd_mode = CALIB_HYD_INDEPENDENT;
    brake_outputs_t out = {0};
    out.hyd_pressure_front_kPa = 1500;
    out.hyd_pressure_rear_kPa = 2000;
    settle_pressures(&out);
    for (int r = 0; r < 2; r++) {
        in.hyd_circuit_rear_kPa = 3000;
        for (int k = 0; k < 3; k++) {
            TEST_ASSERT_EQUAL_UINT32(0u, tick().diag_active_mask);
            monitor_report(&m, false, &out);
        }
        in.hyd_circuit_rear_kPa = 2000;
        TEST_ASSERT_EQUAL_UINT32(0u, tick().diag_active_mask);
        monitor_report(&m, false, &out);
    }
    in.hyd_circuit_rear_kPa = 3000;
    brake_tick_t t = {0};
    for (int k = 0; k < 4; k++) {
        t = tick();
        monitor_report(&m, false, &out);
    }
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_HYD_PRESSURE), t.diag_active_mask);
}

static void test_monitor_step_each_exec_fault_raises_exec_latched_safe_state(void)
{
    const uint8_t bits[] = {BRAKE_EXEC_TICK_OVERRUN, BRAKE_EXEC_CALIB_CRC};
    for (size_t i = 0u; i < sizeof bits; i++) {
        setUp();
        rolling(20000);
        in.exec_fault_mask = bits[i];
        brake_tick_t t = tick();
        TEST_ASSERT_EQUAL_HEX32(BIT(DIAG_ID_EXEC), t.diag_active_mask); /* at once */
        TEST_ASSERT_TRUE(t.safe_state && t.diag_off_front && t.diag_off_rear);
        in.exec_fault_mask = 0u;
        for (int k = 0; k < 1000; k++) {
            t = tick();
        }
        TEST_ASSERT_EQUAL_HEX32(BIT(DIAG_ID_EXEC), t.diag_active_mask & BIT(DIAG_ID_EXEC)); /* latched */
        TEST_ASSERT_TRUE(t.safe_state);
    }
}

static void test_monitor_step_each_bus_fault_raises_can_bus_regen_off_heals(void)
{
    const uint8_t bits[] = {BRAKE_EXEC_RX_OVERFLOW, BRAKE_EXEC_BUS_OFF, BRAKE_EXEC_TX_ERROR};
    for (size_t i = 0u; i < sizeof bits; i++) {
        setUp();
        rolling(20000);
        in.exec_fault_mask = bits[i];
        brake_tick_t t = tick();
        TEST_ASSERT_EQUAL_HEX32(BIT(DIAG_ID_CAN_BUS), t.diag_active_mask);
        TEST_ASSERT_TRUE(t.diag_off_front && t.diag_off_rear);
        TEST_ASSERT_FALSE(t.safe_state);
        in.exec_fault_mask = 0u;
        for (uint16_t k = 1u; k < diag_table[DIAG_ID_CAN_BUS].heal_ticks; k++) {
            t = tick();
            TEST_ASSERT_TRUE(t.diag_off_front && t.diag_off_rear);
        }
        t = tick();
        TEST_ASSERT_EQUAL_HEX32(0u, t.diag_active_mask);
        TEST_ASSERT_FALSE(t.diag_off_front || t.diag_off_rear);
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_monitor_step_healthy_gives_no_fault);
    RUN_TEST(test_monitor_step_each_exec_fault_raises_exec_latched_safe_state);
    RUN_TEST(test_monitor_step_each_bus_fault_raises_can_bus_regen_off_heals);
    RUN_TEST(test_monitor_step_inverter_lost_cuts_its_axle);
    RUN_TEST(test_monitor_step_wheel_jump_to_zero_marks_lost);
    RUN_TEST(test_monitor_step_lost_wheel_frame_loses_pair);
    RUN_TEST(test_monitor_step_lost_wheel_back_ignored_until_healed);
    RUN_TEST(test_monitor_step_demand_source_excluded_raises_demand_sensor_at_once_no_cut);
    RUN_TEST(test_monitor_step_demand_implausible_after_debounce_safe_state_latched);
    RUN_TEST(test_monitor_report_rotates_counter_and_keeps_verdict);
    RUN_TEST(test_monitor_step_frozen_wheel_flagged_after_debounce_not_before);
    RUN_TEST(test_monitor_step_implausible_wheel_latched_until_init);
    RUN_TEST(test_monitor_step_slipping_wheel_under_abs_not_flagged);
    RUN_TEST(test_monitor_step_offset_wheel_flagged_after_long_debounce);
    RUN_TEST(test_monitor_step_wheel_frozen_low_while_accelerating_flagged);
    RUN_TEST(test_monitor_step_untrusted_or_common_motor_speed_blames_no_wheel);
    RUN_TEST(test_monitor_step_torque_front_debounced_4_ticks_latched_regen_off);
    RUN_TEST(test_monitor_step_torque_rear_over_drive_flagged_short_blip_not);
    RUN_TEST(test_monitor_step_hyd_pressure_debounced_4_ticks_push_through_now_latched);
    RUN_TEST(test_monitor_step_hyd_pressure_rear_over_short_blip_not_flagged);
    return UNITY_END();
}
