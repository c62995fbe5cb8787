/* SPDX-License-Identifier: MIT */
/* Unit tests of diag.c (debounce, heal, latching, counters, reactions) and of
 * the diagnostics' reactions inside brake_ctrl_step on the ma2020 fixture. */
#include "diag.h"

#include "brake_ctrl.h"
#include "calib_fixture.h"
#include "fake_car.h"
#include "fxp.h"
#include "torque_mon.h"
#include "unity.h"
#define MOTOR_TAU_us 10000u /* the motors' torque lag: calib_fixture.c's and both vehicles' motor_tau_us */

#define TICK_us 5000u

static diag_t d;
static brake_calib_t cal;
static brake_ctrl_t st;
static brake_inputs_t in;
static brake_outputs_t out;

/* The car the tests drive: it starts at 60 km/h and slows as braked
 * (fake_car.h). */
static brake_inputs_t car;
static bool car_started;

void setUp(void)
{
    diag_init(&d);
    cal = calib_fixture_ma2020();
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
    in = (brake_inputs_t){0};
    car = (brake_inputs_t){0};
    car_started = false;
}

void tearDown(void) {}

#define BIT(id) ((uint32_t)(1u << (id)))

static void test_diag_table_ids_equal_their_index(void)
{
    for (unsigned i = 0u; i < DIAG_ID_COUNT; i++) {
        TEST_ASSERT_EQUAL_UINT8(i, diag_table[i].id);
        TEST_ASSERT_TRUE(diag_table[i].debounce_ticks >= 1u);
        /* a fault that heals needs a heal time */
        TEST_ASSERT_TRUE(diag_table[i].latched || diag_table[i].heal_ticks >= 1u);
    }
}

static void test_diag_update_demand_implausible_after_4_ticks_latched_counted_once(void)
{
    for (int k = 0; k < 3; k++) {
        TEST_ASSERT_EQUAL_UINT32(0u, diag_update(&d, BIT(DIAG_ID_DEMAND_IMPLAUSIBLE)));
    }
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_DEMAND_IMPLAUSIBLE), diag_update(&d, BIT(DIAG_ID_DEMAND_IMPLAUSIBLE)));
    for (int k = 0; k < 100; k++) {
        (void)diag_update(&d, 0u);
    }
    /* latched: stays until diag_init */
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_DEMAND_IMPLAUSIBLE), d.active_mask);
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_DEMAND_IMPLAUSIBLE), d.latched_mask);
    TEST_ASSERT_EQUAL_UINT16(1u, d.occurrences[DIAG_ID_DEMAND_IMPLAUSIBLE]);
}

static void test_diag_update_inverter_heals_after_20_ticks_counts_each_edge(void)
{
    (void)diag_update(&d, BIT(DIAG_ID_INV_FRONT));
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_INV_FRONT), d.active_mask);
    for (int k = 0; k < 19; k++) {
        (void)diag_update(&d, 0u);
    }
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_INV_FRONT), d.active_mask); /* 19 < 20 */
    (void)diag_update(&d, 0u);
    TEST_ASSERT_EQUAL_UINT32(0u, d.active_mask);
    (void)diag_update(&d, BIT(DIAG_ID_INV_FRONT));
    TEST_ASSERT_EQUAL_UINT16(2u, d.occurrences[DIAG_ID_INV_FRONT]);
    TEST_ASSERT_EQUAL_UINT32(0u, d.latched_mask);
}

static void test_diag_update_interrupted_condition_restarts_debounce(void)
{
    (void)diag_update(&d, BIT(DIAG_ID_DEMAND_IMPLAUSIBLE));
    (void)diag_update(&d, BIT(DIAG_ID_DEMAND_IMPLAUSIBLE));
    (void)diag_update(&d, 0u);
    for (int k = 0; k < 3; k++) {
        TEST_ASSERT_EQUAL_UINT32(0u, diag_update(&d, BIT(DIAG_ID_DEMAND_IMPLAUSIBLE)));
    }
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_DEMAND_IMPLAUSIBLE), diag_update(&d, BIT(DIAG_ID_DEMAND_IMPLAUSIBLE)));
}

static void test_diag_update_occurrences_saturate_never_wrap(void)
{
    d.occurrences[DIAG_ID_INV_REAR] = UINT16_MAX;
    (void)diag_update(&d, BIT(DIAG_ID_INV_REAR));
    TEST_ASSERT_EQUAL_UINT16(UINT16_MAX, d.occurrences[DIAG_ID_INV_REAR]);
    TEST_ASSERT_EQUAL_UINT32(0u, diag_update(NULL, UINT32_MAX));
}

static void test_diag_reactions_or_of_active_faults(void)
{
    TEST_ASSERT_EQUAL_UINT8(DIAG_REACT_NONE, diag_reactions(0u));
    TEST_ASSERT_EQUAL_UINT8(DIAG_REACT_REGEN_OFF_FRONT | DIAG_REACT_REGEN_OFF_REAR,
                            diag_reactions(BIT(DIAG_ID_INV_FRONT) | BIT(DIAG_ID_INV_REAR)));
    TEST_ASSERT_EQUAL_UINT8(DIAG_REACT_SAFE_STATE | DIAG_REACT_TRACTION_OFF | DIAG_REACT_PUSH_THROUGH,
                            diag_reactions(BIT(DIAG_ID_DEMAND_LOST)));
    TEST_ASSERT_EQUAL_UINT8(DIAG_REACT_SAFE_STATE, diag_reactions(BIT(DIAG_ID_DEMAND_IMPLAUSIBLE)));
    /* An outvoted source is left out by the vote itself: no actuator reaction. */
    TEST_ASSERT_EQUAL_UINT8(DIAG_REACT_NONE, diag_reactions(BIT(DIAG_ID_DEMAND_SENSOR)));
}

/* Healthy car (from 60 km/h), z 0.2 on both pedal sensors (fixture maps:
 * 2100 kPa and 300 permille), ample battery. */
static void healthy(void)
{
    const uint32_t now = in.now_us;
    const int32_t tq_front_mNm = in.motor_torque_actual_front_mNm; /* the inverters' state, step() moves it */
    const int32_t tq_rear_mNm = in.motor_torque_actual_rear_mNm;
    in = (brake_inputs_t){0};
    in.now_us = now;
    in.motor_torque_actual_front_mNm = tq_front_mNm;
    in.motor_torque_actual_rear_mNm = tq_rear_mNm;
    in.master_cyl_pressure_kPa = 100 + 2000;
    in.brake_pedal_permille = 300;
    in.brake_pedal_b_permille = 300;
    if (!car_started) {
        car_started = true;
        const int32_t w = fxp_muldiv_round_sat(16667, 1000000, CALIB_FIXTURE_RADIUS_um);
        for (int i = 0; i < BRAKE_WHEELS; i++) {
            car.wheel_speed_mradps[i] = w;
        }
        const int32_t rpm = fxp_muldiv_round_sat(w, 60 * CALIB_FIXTURE_RATIO_milli, 6283 * 1000);
        car.motor_speed_front_rpm = rpm;
        car.motor_speed_rear_rpm = rpm;
    }
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.wheel_speed_mradps[i] = car.wheel_speed_mradps[i];
    }
    in.motor_speed_front_rpm = car.motor_speed_front_rpm;
    in.motor_speed_rear_rpm = car.motor_speed_rear_rpm;
    in.accel_long_mmps2 = car.accel_long_mmps2;
    in.motor_regen_avail_front_mNm = 200000;
    in.motor_regen_avail_rear_mNm = 200000;
    in.bms_charge_power_limit_W = 100000;
    in.bms_charge_current_limit_mA = 500000;
    in.bms_pack_voltage_mV = 144000;
    in.bms_soc_permille = 400;
}

static void step(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_step(&st, &in, &out));
    in.now_us += TICK_us;
    fake_car_follow(&cal, &out, TICK_us, &car);
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.wheel_speed_mradps[i] = car.wheel_speed_mradps[i];
    }
    in.motor_speed_front_rpm = car.motor_speed_front_rpm;
    in.motor_speed_rear_rpm = car.motor_speed_rear_rpm;
    in.accel_long_mmps2 = car.accel_long_mmps2;
    /* Healthy inverters: they deliver their requests with the response the
     * torque monitor expects (torque_mon.h). */
    in.motor_torque_actual_front_mNm = torque_mon_lag_mNm(in.motor_torque_actual_front_mNm, out.motor_torque_front_mNm, MOTOR_TAU_us, TICK_us);
    in.motor_torque_actual_rear_mNm = torque_mon_lag_mNm(in.motor_torque_actual_rear_mNm, out.motor_torque_rear_mNm, MOTOR_TAU_us, TICK_us);
}

static void test_brake_ctrl_step_curve_i_self_check_latches_safe_state(void)
{
    healthy();
    for (int k = 0; k < 100; k++) {
        step();
    }
    TEST_ASSERT_TRUE(out.force_regen_front_N + out.force_regen_rear_N > 0);
    TEST_ASSERT_EQUAL_UINT32(0u, out.diag_active_mask);
    /* No valid calibration lets the controller command above curve I, so the
     * self-check's input is forced here (white box). */
    st.monitor.self_check_failed = true;
    step();
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_CURVE_I), out.diag_latched_mask);
    for (int k = 0; k < 200; k++) {
        healthy();
        step();
    }
    /* Safe state: hydraulic only (the bridge has handed over), split at beta_b. */
    TEST_ASSERT_TRUE(out.force_regen_front_N + out.force_regen_rear_N <= 2);
    TEST_ASSERT_INT32_WITHIN(3, out.force_demand_N, out.force_hyd_front_N + out.force_hyd_rear_N);
    TEST_ASSERT_EQUAL_INT32(out.hyd_pressure_front_kPa, out.hyd_pressure_rear_kPa); /* fixed: one circuit */
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_CURVE_I), out.diag_active_mask);
}

static void test_brake_ctrl_step_mcp_reads_zero_outvoted_by_pedals_demand_kept(void)
{
    healthy();
    for (int k = 0; k < 100; k++) {
        step();
    }
    const int32_t demand = out.force_demand_N;
    TEST_ASSERT_TRUE(demand > 0);
    /* The pressure sensor fails to 0: both pedal sensors outvote it from the
     * first tick, so the demand never dips (the pedal map gives z 0.2 within
     * one Q15 step of the MCP map: weight / 32768 + 1 N); after the 4-tick
     * debounce it is reported and excluded, no safe state. */
    for (int k = 0; k < 4; k++) {
        healthy();
        in.master_cyl_pressure_kPa = 0;
        step();
        TEST_ASSERT_INT32_WITHIN(CALIB_FIXTURE_WEIGHT_N / 32768 + 1, demand, out.force_demand_N);
        TEST_ASSERT_EQUAL_UINT32((k < 3) ? 0u : BIT(DIAG_ID_DEMAND_SENSOR), out.diag_active_mask);
    }
    TEST_ASSERT_EQUAL_UINT8(1u << VOTE_SRC_MCP, out.demand_excluded_mask);
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_NORMAL, out.mode);
    TEST_ASSERT_TRUE(out.force_regen_front_N + out.force_regen_rear_N > 0); /* regen goes on */
}

static void test_brake_ctrl_step_wheel_dropout_excluded_from_reference(void)
{
    healthy();
    for (int k = 0; k < 50; k++) {
        step();
    }
    const int32_t v = out.speed_est_mmps;
    healthy();
    in.wheel_speed_mradps[BRAKE_WHEEL_FL] = 0; /* 16.7 m/s to 0 in one tick: a dropout */
    const int32_t v_fr = fxp_muldiv_round_sat(in.wheel_speed_mradps[BRAKE_WHEEL_FR], CALIB_FIXTURE_RADIUS_um, 1000000);
    step();
    TEST_ASSERT_TRUE((out.diag_active_mask & BIT(DIAG_ID_WHEEL_SPEED_LOST)) != 0u);
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_FL, st.monitor.wheel_lost_mask);
    TEST_ASSERT_EQUAL_UINT8(0u, out.abs_active_mask); /* no slip control on a wheel without speed */
    /* The reference is the other wheels' speed (the car slows meanwhile),
     * not the lost one's 0. */
    TEST_ASSERT_INT32_WITHIN(5, v_fr, out.speed_est_mmps);
    TEST_ASSERT_TRUE(v - out.speed_est_mmps < 20); /* one tick of a z 0.2 stop: 10 mm/s */
    /* Back and plausible: heals after 40 ticks. */
    for (int k = 0; k < 41; k++) {
        healthy();
        step();
    }
    TEST_ASSERT_EQUAL_UINT32(0u, out.diag_active_mask & BIT(DIAG_ID_WHEEL_SPEED_LOST));
}

static void test_brake_ctrl_step_slow_wheel_is_no_dropout(void)
{
    /* A wheel slowing to 0 over many ticks (locking) is slip, not a lost sensor. */
    healthy();
    step();
    const int32_t w0 = in.wheel_speed_mradps[BRAKE_WHEEL_FL];
    for (int k = 1; k <= 40; k++) {
        healthy();
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] = w0 - (w0 * k) / 40;
        step();
    }
    TEST_ASSERT_EQUAL_UINT32(0u, out.diag_active_mask & BIT(DIAG_ID_WHEEL_SPEED_LOST));
}

static void test_diag_table_wheel_implausible_latched_speed_fallback_regen_off(void)
{
    const diag_def_t *def = &diag_table[DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE];
    TEST_ASSERT_TRUE(def->latched);
    TEST_ASSERT_EQUAL_UINT8(DIAG_SEV_DEGRADED, def->severity);
    TEST_ASSERT_EQUAL_UINT8(diag_table[DIAG_ID_WHEEL_SPEED_LOST].reaction, def->reaction);
    (void)diag_update(&d, BIT(DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE));
    for (int k = 0; k < 100; k++) {
        (void)diag_update(&d, 0u);
    }
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE), d.active_mask);
    TEST_ASSERT_EQUAL_UINT32(BIT(DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE), d.latched_mask);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_diag_table_ids_equal_their_index);
    RUN_TEST(test_diag_update_demand_implausible_after_4_ticks_latched_counted_once);
    RUN_TEST(test_diag_update_inverter_heals_after_20_ticks_counts_each_edge);
    RUN_TEST(test_diag_update_interrupted_condition_restarts_debounce);
    RUN_TEST(test_diag_update_occurrences_saturate_never_wrap);
    RUN_TEST(test_diag_reactions_or_of_active_faults);
    RUN_TEST(test_brake_ctrl_step_curve_i_self_check_latches_safe_state);
    RUN_TEST(test_brake_ctrl_step_mcp_reads_zero_outvoted_by_pedals_demand_kept);
    RUN_TEST(test_brake_ctrl_step_wheel_dropout_excluded_from_reference);
    RUN_TEST(test_brake_ctrl_step_slow_wheel_is_no_dropout);
    RUN_TEST(test_diag_table_wheel_implausible_latched_speed_fallback_regen_off);
    return UNITY_END();
}
