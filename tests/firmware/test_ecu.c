/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "../fakes/fake_car.h"
#include "diag.h"
#include "ecu.h"
#include "fxp.h"
#include "hyd_mon.h"
#include "torque_mon.h"
#include "unity.h"
#define MOTOR_TAU_us 10000u /* the motors' torque lag: calib_fixture.c's and both vehicles' motor_tau_us */

#define TICK_US 5000u

static brake_calib_t cal;
static ecu_t ecu;
static brake_inputs_t sent;
static uint8_t counter[CAN_MSGS_RX_COUNT];
static brake_outputs_t out;
static hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
static uint32_t now;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_init(&ecu, &cal));
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        counter[i] = 0u;
    }
    now = 0u;
    sent = fake_car_braking_60kmh(); /* 60 km/h, z about 0.2, healthy motors and battery */
}
void tearDown(void) {}

static void send(unsigned idx)
{
    hal_can_frame_t f;
    (void)can_msgs_pack_rx(idx, &sent, counter[idx], &f);
    counter[idx] = e2e_counter_next(counter[idx]);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&ecu, &f, now));
}

/* One tick: every received message except those in skip_mask, then the step. */
static void tick(uint32_t skip_mask)
{
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        if ((skip_mask & (1u << i)) == 0u) {
            send(i);
        }
    }
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&ecu, now, &out, tx));
    now += TICK_US;
    /* The car slows as braked (the deceleration monitor checks it). */
    fake_car_follow(&cal, &out, TICK_US, &sent);
    /* Healthy inverters deliver their requests with the response the torque
     * monitor expects (torque_mon.h). */
    sent.motor_torque_actual_front_mNm = torque_mon_lag_mNm(sent.motor_torque_actual_front_mNm, out.motor_torque_front_mNm, MOTOR_TAU_us, TICK_US);
    sent.motor_torque_actual_rear_mNm = torque_mon_lag_mNm(sent.motor_torque_actual_rear_mNm, out.motor_torque_rear_mNm, MOTOR_TAU_us, TICK_US);
}

static int32_t total_N(const brake_outputs_t *o)
{
    return o->force_regen_front_N + o->force_regen_rear_N + o->force_hyd_front_N + o->force_hyd_rear_N;
}

static void test_ecu_init_null_or_bad_calib_returns_error(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, ecu_init(NULL, &cal));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, ecu_init(&ecu, NULL));
    cal.beta_b_q15 = 40000;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, ecu_init(&ecu, &cal));
}

static void test_ecu_inputs_before_any_frame_regen_off_and_limits_zero(void)
{
    brake_inputs_t in;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_inputs(&ecu, 0u, &in));
    TEST_ASSERT_TRUE(in.motor_fault_front);
    TEST_ASSERT_TRUE(in.motor_fault_rear);
    TEST_ASSERT_EQUAL_INT32(0, in.bms_charge_power_limit_W);
    TEST_ASSERT_EQUAL_INT32(0, in.master_cyl_pressure_kPa);
    TEST_ASSERT_EQUAL_HEX16(0x1FFu, ecu.timeout_mask); /* all nine received messages */
    /* No accelerometer: the ABS reference may fall at abs_decel_max. */
    TEST_ASSERT_EQUAL_INT32(ECU_ACCEL_UNKNOWN_mmps2, in.accel_long_mmps2);
}

static void test_ecu_inputs_all_frames_valid_equals_sent(void)
{
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        send(i);
    }
    brake_inputs_t in;
    (void)ecu_inputs(&ecu, 1234u, &in);
    TEST_ASSERT_EQUAL_UINT32(1234u, in.now_us);
    TEST_ASSERT_EQUAL_INT32(sent.master_cyl_pressure_kPa, in.master_cyl_pressure_kPa);
    TEST_ASSERT_EQUAL_INT32_ARRAY(sent.wheel_speed_mradps, in.wheel_speed_mradps, BRAKE_WHEELS);
    TEST_ASSERT_EQUAL_INT32(sent.motor_regen_avail_rear_mNm, in.motor_regen_avail_rear_mNm);
    TEST_ASSERT_FALSE(in.motor_fault_front);
    TEST_ASSERT_EQUAL_INT32(sent.bms_soc_permille, in.bms_soc_permille);
    TEST_ASSERT_EQUAL_HEX16(0u, ecu.timeout_mask);
}

/* A step without a new inverter status frame (late on a loaded link) reports
 * that axle's delivered torque unknown: the torque monitor must not judge
 * an old value against a new request. */
static void test_ecu_inputs_no_new_inverter_frame_torque_unknown(void)
{
    sent.motor_torque_actual_front_mNm = -20224;
    sent.motor_torque_actual_rear_mNm = -10240;
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        send(i);
    }
    brake_inputs_t in;
    (void)ecu_inputs(&ecu, 1000u, &in);
    TEST_ASSERT_EQUAL_INT32(-20224, in.motor_torque_actual_front_mNm);
    TEST_ASSERT_EQUAL_INT32(-10240, in.motor_torque_actual_rear_mNm);
    send(CAN_MSGS_RX_INV_REAR_STATUS);
    (void)ecu_inputs(&ecu, 6000u, &in);
    TEST_ASSERT_EQUAL_INT32(BRAKE_TORQUE_UNKNOWN_mNm, in.motor_torque_actual_front_mNm);
    TEST_ASSERT_EQUAL_INT32(-10240, in.motor_torque_actual_rear_mNm);
    TEST_ASSERT_EQUAL_HEX16(0u, ecu.timeout_mask);
}

/* The circuit pressures are judged only in the tick their frame came: a
 * step without a new ESC_HYD_PRESSURE frame reports both unknown. */
static void test_ecu_inputs_no_new_pressure_frame_pressures_unknown(void)
{
    sent.hyd_circuit_front_kPa = 1500;
    sent.hyd_circuit_rear_kPa = 1400;
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        send(i);
    }
    brake_inputs_t in;
    (void)ecu_inputs(&ecu, 1000u, &in);
    TEST_ASSERT_EQUAL_INT32(1500, in.hyd_circuit_front_kPa);
    TEST_ASSERT_EQUAL_INT32(1400, in.hyd_circuit_rear_kPa);
    send(CAN_MSGS_RX_INV_REAR_STATUS);
    (void)ecu_inputs(&ecu, 6000u, &in);
    TEST_ASSERT_EQUAL_INT32(BRAKE_PRESSURE_UNKNOWN_kPa, in.hyd_circuit_front_kPa);
    TEST_ASSERT_EQUAL_INT32(BRAKE_PRESSURE_UNKNOWN_kPa, in.hyd_circuit_rear_kPa);
}

/* ESC_HYD_PRESSURE stops: it times out after E2E_TIMEOUT_PERIODS like every
 * message (counted, its bit in the timeout mask), the pressures stay
 * unknown, and no other input is taken for lost (the message only monitors
 * the modulator). */
static void test_ecu_step_pressure_timeout_unknown_counted_nothing_lost(void)
{
    const uint32_t skip = 1u << CAN_MSGS_RX_ESC_HYD_PRESSURE;
    for (int k = 0; k < 10; k++) {
        tick(0u);
    }
    for (uint32_t k = 1u; k < E2E_TIMEOUT_PERIODS; k++) {
        tick(skip);
        TEST_ASSERT_EQUAL_HEX16(0u, ecu.timeout_mask);
    }
    tick(skip);
    TEST_ASSERT_EQUAL_HEX16(skip, ecu.timeout_mask);
    TEST_ASSERT_EQUAL_UINT32(1u, ecu.counters.timeouts);
    brake_inputs_t in;
    (void)ecu_inputs(&ecu, now, &in);
    TEST_ASSERT_EQUAL_INT32(BRAKE_PRESSURE_UNKNOWN_kPa, in.hyd_circuit_front_kPa);
    TEST_ASSERT_EQUAL_INT32(BRAKE_PRESSURE_UNKNOWN_kPa, in.hyd_circuit_rear_kPa);
    TEST_ASSERT_EQUAL_HEX8(0u, in.inputs_lost_mask);
    TEST_ASSERT_EQUAL_HEX32(0u, out.diag_active_mask);
}

/* Over the bus, on a vehicle whose ESC reports its circuits: pressures that
 * follow the requests raise nothing; half the requested pressure from then
 * on is DIAG_ID_HYD_PRESSURE, and VCU_HYD_REQ pushes the driver's pressure
 * through with no regen (the request is 0: the valves are open). */
static void test_ecu_step_pressure_half_of_request_push_through(void)
{
    cal.hyd_feedback = CALIB_HYD_FEEDBACK_CIRCUIT;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_init(&ecu, &cal));
    /* No regen: the hydraulics brake the whole z 0.2. */
    sent.motor_regen_avail_front_mNm = 0;
    sent.motor_regen_avail_rear_mNm = 0;
    int32_t model_kPa = 0;
    for (int k = 0; k < 100; k++) {
        sent.hyd_circuit_front_kPa = model_kPa;
        sent.hyd_circuit_rear_kPa = model_kPa;
        tick(0u);
        model_kPa = hyd_mon_lag_kPa(&cal, model_kPa, out.hyd_pressure_front_kPa, TICK_US);
    }
    TEST_ASSERT_EQUAL_HEX32(0u, out.diag_active_mask);
    TEST_ASSERT_GREATER_THAN_INT32(2 * (HYD_MON_BAND_ABS_kPa + HYD_MON_BAND_ABS_kPa / 2), out.hyd_pressure_front_kPa);
    TEST_ASSERT_FALSE(out.hyd_push_through);
    for (uint16_t k = 0u; k < diag_table[DIAG_ID_HYD_PRESSURE].debounce_ticks; k++) {
        sent.hyd_circuit_front_kPa = out.hyd_pressure_front_kPa / 2;
        tick(0u);
    }
    TEST_ASSERT_EQUAL_HEX32(DIAG_BIT(DIAG_ID_HYD_PRESSURE), out.diag_active_mask);
    TEST_ASSERT_TRUE(out.hyd_push_through);
    TEST_ASSERT_EQUAL_INT32(0, out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_rear_mNm);
}

static void test_ecu_rx_frame_unknown_id_counted(void)
{
    hal_can_frame_t f = {.id = 0x7FFu, .dlc = 8u};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_UNKNOWN_ID, ecu_rx_frame(&ecu, &f, 0u));
    f.id = CAN_MSGS_ID_VCU_STATUS; /* our own transmit ID is not received */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_UNKNOWN_ID, ecu_rx_frame(&ecu, &f, 0u));
    TEST_ASSERT_EQUAL_UINT32(2u, ecu.unknown_ids);
}

static void test_ecu_rx_frame_bad_crc_dropped_last_value_held(void)
{
    tick(0u);
    hal_can_frame_t f;
    sent.bms_charge_power_limit_W = 1;
    (void)can_msgs_pack_rx(CAN_MSGS_RX_BMS_LIMITS, &sent, counter[CAN_MSGS_RX_BMS_LIMITS], &f);
    f.data[3] ^= 0x10u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_E2E_CRC, ecu_rx_frame(&ecu, &f, now));
    f.data[3] ^= 0x10u;
    f.dlc = 6u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_DLC, ecu_rx_frame(&ecu, &f, now));
    brake_inputs_t in;
    (void)ecu_inputs(&ecu, now, &in);
    TEST_ASSERT_EQUAL_INT32(100000, in.bms_charge_power_limit_W);
    (void)ecu_step(&ecu, now, &out, tx);
    can_msgs_e2e_counters_t c;
    (void)can_msgs_unpack_tx(CAN_MSGS_TX_VCU_E2E_COUNTERS, &tx[CAN_MSGS_TX_VCU_E2E_COUNTERS], &out, &c);
    TEST_ASSERT_EQUAL_UINT32(1u, c.crc_errors);
    TEST_ASSERT_EQUAL_UINT32(1u, c.dlc_errors);
}

static void test_ecu_rx_frame_repeated_counter_counted(void)
{
    hal_can_frame_t f;
    (void)can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &sent, 3u, &f);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&ecu, &f, 0u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_E2E_REPEATED, ecu_rx_frame(&ecu, &f, TICK_US));
    TEST_ASSERT_EQUAL_UINT32(1u, ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND].repeated_errors);
}

static void test_ecu_step_inverter_front_timeout_regen_front_off_no_hole(void)
{
    for (int k = 0; k < 100; k++) {
        tick(0u);
    }
    TEST_ASSERT_TRUE(out.force_regen_front_N > 0);
    TEST_ASSERT_INT32_WITHIN(1, out.force_demand_N, total_N(&out));
    const int32_t regen_before = out.force_regen_front_N;
    /* Frames stop: three missed periods keep the last values... */
    for (unsigned k = 0u; k < E2E_TIMEOUT_PERIODS - 1u; k++) {
        tick(1u << CAN_MSGS_RX_INV_FRONT_STATUS);
        TEST_ASSERT_EQUAL_INT32(regen_before, out.force_regen_front_N);
    }
    /* ...the fourth times out: regen front off at once, hydraulic covers. */
    tick(1u << CAN_MSGS_RX_INV_FRONT_STATUS);
    TEST_ASSERT_EQUAL_HEX16(1u << CAN_MSGS_RX_INV_FRONT_STATUS, ecu.timeout_mask);
    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N);
    TEST_ASSERT_TRUE(out.force_regen_rear_N > 0);
    TEST_ASSERT_INT32_WITHIN(1, out.force_demand_N, total_N(&out));
    TEST_ASSERT_TRUE((out.diag_flags & BRAKE_DIAG_MOTOR_FRONT_FAULT) != 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, ecu.rx[CAN_MSGS_RX_INV_FRONT_STATUS].timeouts);
    /* Frames back: regen may return. */
    for (int k = 0; k < 100; k++) {
        tick(0u);
    }
    TEST_ASSERT_TRUE(out.force_regen_front_N > 0);
    TEST_ASSERT_EQUAL_HEX16(0u, ecu.timeout_mask);
}

static void test_ecu_step_bms_timeout_all_regen_off_no_hole(void)
{
    for (int k = 0; k < 100; k++) {
        tick(0u);
    }
    const uint32_t skip = 1u << CAN_MSGS_RX_BMS_LIMITS;
    int32_t regen_prev = out.force_regen_front_N + out.force_regen_rear_N;
    TEST_ASSERT_TRUE(regen_prev > 0);
    for (unsigned k = 0u; k < E2E_TIMEOUT_PERIODS + 100u; k++) {
        tick(skip);
        const int32_t regen = out.force_regen_front_N + out.force_regen_rear_N;
        if (k + 1u < E2E_TIMEOUT_PERIODS) {
            /* below the timeout: last values held, nothing changes */
            TEST_ASSERT_INT32_WITHIN(1, out.force_demand_N, total_N(&out));
        } else {
            /* timed out (BMS_LOST): the hydraulics are asked for the whole
             * demand at once, and regen only bridges what the modelled
             * pressure has not built yet, never growing (diag.h handover) */
            TEST_ASSERT_INT32_WITHIN(1, out.force_demand_N, out.force_hyd_front_N + out.force_hyd_rear_N);
            TEST_ASSERT_TRUE(regen <= regen_prev);
            TEST_ASSERT_TRUE((out.diag_active_mask & (1u << DIAG_ID_BMS_LOST)) != 0u);
        }
        regen_prev = regen;
    }
    /* 100 ticks = 12 hydraulic lags later: handed over (1 N of rounding per axle) */
    TEST_ASSERT_TRUE(out.force_regen_front_N + out.force_regen_rear_N <= 2);
    TEST_ASSERT_TRUE(out.force_demand_N > 0);
}

static void test_ecu_step_wheel_speed_timeout_both_motors_off(void)
{
    for (int k = 0; k < 100; k++) {
        tick(0u);
    }
    const int32_t regen_before = out.force_regen_front_N + out.force_regen_rear_N;
    for (unsigned k = 0u; k < E2E_TIMEOUT_PERIODS; k++) {
        tick(1u << CAN_MSGS_RX_WHEEL_SPEEDS_R);
    }
    /* Timed out: WHEEL_SPEED_LOST takes regen out through the handover
     * bridge: the hydraulics cover the demand, regen no more than before. */
    TEST_ASSERT_TRUE((out.diag_active_mask & (1u << DIAG_ID_WHEEL_SPEED_LOST)) != 0u);
    TEST_ASSERT_INT32_WITHIN(1, out.force_demand_N, out.force_hyd_front_N + out.force_hyd_rear_N);
    TEST_ASSERT_TRUE(out.force_regen_front_N + out.force_regen_rear_N <= regen_before);
    for (int k = 0; k < 100; k++) {
        tick(1u << CAN_MSGS_RX_WHEEL_SPEEDS_R);
    }
    TEST_ASSERT_TRUE(out.force_regen_front_N + out.force_regen_rear_N <= 2);
}

static int32_t drive_mNm(const brake_outputs_t *o)
{
    return fxp_max_i32(o->motor_torque_front_mNm, 0) + fxp_max_i32(o->motor_torque_rear_mNm, 0);
}

static void test_ecu_step_demand_timeout_traction_zero_until_healed(void)
{
    /* Accelerating: no brake demand, 80 % accelerator. */
    sent.master_cyl_pressure_kPa = 0;
    sent.brake_pedal_permille = 0;
    sent.brake_pedal_b_permille = 0;
    sent.accel_pedal_permille = 800;
    const uint32_t skip = 1u << CAN_MSGS_RX_DRIVER_DEMAND;
    for (int k = 0; k < 100; k++) {
        tick(0u);
    }
    TEST_ASSERT_TRUE(out.motor_torque_front_mNm > 0 && out.motor_torque_rear_mNm > 0);
    /* One period without a frame (a frame can come just after the tick)
     * keeps the driver's traction... */
    tick(skip);
    TEST_ASSERT_TRUE(drive_mNm(&out) > 0);
    /* ...a missing frame (overdue, two periods) cuts it before the timeout,
     * so the inverters' lag has decayed when the timeout comes... */
    for (unsigned k = ECU_DEMAND_OVERDUE_PERIODS; k < E2E_TIMEOUT_PERIODS; k++) {
        tick(skip);
        TEST_ASSERT_EQUAL_HEX16(0u, ecu.timeout_mask);
        TEST_ASSERT_EQUAL_INT32(0, drive_mNm(&out));
    }
    /* ...and the timeout keeps it cut. */
    tick(skip);
    TEST_ASSERT_EQUAL_HEX16(skip, ecu.timeout_mask);
    TEST_ASSERT_EQUAL_INT32(0, drive_mNm(&out));
    /* A flapping link (one frame back, then lost again) gives no pulse. */
    tick(0u);
    TEST_ASSERT_EQUAL_INT32(0, drive_mNm(&out));
    for (unsigned k = 0u; k < 10u; k++) {
        tick(skip);
        TEST_ASSERT_EQUAL_INT32(0, drive_mNm(&out));
    }
    /* Frames back: no traction until DEMAND_LOST has healed (40 ticks). */
    const uint16_t heal = diag_table[DIAG_ID_DEMAND_LOST].heal_ticks;
    for (uint16_t k = 0u; k + 1u < heal; k++) {
        tick(0u);
        TEST_ASSERT_EQUAL_INT32(0, drive_mNm(&out));
    }
    tick(0u);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)(out.diag_active_mask & (1u << DIAG_ID_DEMAND_LOST)));
    TEST_ASSERT_TRUE(out.motor_torque_front_mNm > 0 && out.motor_torque_rear_mNm > 0);
}

static void test_ecu_inputs_one_demand_frame_lost_overdue_until_next_frame(void)
{
    const uint32_t skip = 1u << CAN_MSGS_RX_DRIVER_DEMAND;
    brake_inputs_t in;
    for (int k = 0; k < 10; k++) {
        tick(0u);
    }
    tick(skip);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_inputs(&ecu, now, &in));
    TEST_ASSERT_EQUAL_HEX8(BRAKE_LOST_DEMAND_OVERDUE, in.inputs_lost_mask);
    /* The next frame ends it: one lost frame is tolerated, no timeout. */
    send(CAN_MSGS_RX_DRIVER_DEMAND);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_inputs(&ecu, now, &in));
    TEST_ASSERT_EQUAL_HEX8(0u, in.inputs_lost_mask);
    TEST_ASSERT_EQUAL_UINT32(0u, ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND].timeouts);
}

/* VCU_HYD_REQ as the hydraulic unit reads it. */
static brake_outputs_t hyd_req_sent(void)
{
    brake_outputs_t o = {0};
    can_msgs_e2e_counters_t c;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_unpack_tx(CAN_MSGS_TX_VCU_HYD_REQ, &tx[CAN_MSGS_TX_VCU_HYD_REQ], &o, &c));
    return o;
}

static void test_ecu_step_demand_timeout_braking_held_then_push_through(void)
{
    const uint32_t skip = 1u << CAN_MSGS_RX_DRIVER_DEMAND;
    for (int k = 0; k < 100; k++) {
        tick(0u);
    }
    const int32_t demand_N = out.force_demand_N;
    TEST_ASSERT_TRUE(demand_N > 0);
    TEST_ASSERT_FALSE(out.hyd_push_through);
    while (ecu.timeout_mask == 0u) {
        tick(skip);
    }
    /* From the timeout tick the last demand is held (regen handed over to
     * the hydraulics through the bridge, which overlaps them: the commanded
     * total is never below the demand by more than the 1 N of ecu.h)... */
    const uint32_t hold_ticks = cal.demand_hold_us / TICK_US;
    for (uint32_t k = 0u; k < hold_ticks; k++) {
        TEST_ASSERT_FALSE(out.hyd_push_through);
        TEST_ASSERT_EQUAL_INT32(demand_N, out.force_demand_N);
        TEST_ASSERT_TRUE(total_N(&out) >= demand_N - 1);
        TEST_ASSERT_FALSE(hyd_req_sent().hyd_push_through);
        tick(skip);
    }
    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
    /* ...demand_hold_us after it, push-through: the VCU asks for nothing. */
    for (int k = 0; k < 50; k++) {
        TEST_ASSERT_TRUE(out.hyd_push_through);
        TEST_ASSERT_EQUAL_INT32(0, out.hyd_pressure_front_kPa);
        TEST_ASSERT_EQUAL_INT32(0, out.hyd_pressure_rear_kPa);
        TEST_ASSERT_EQUAL_INT32(0, total_N(&out));
        TEST_ASSERT_EQUAL_INT32(0, drive_mNm(&out));
        const brake_outputs_t h = hyd_req_sent();
        TEST_ASSERT_TRUE(h.hyd_push_through);
        TEST_ASSERT_EQUAL_INT32(0, h.hyd_pressure_front_kPa);
        tick(skip);
    }
    /* Frames back: push-through until DEMAND_LOST has healed, then the
     * VCU's requests again. */
    const uint16_t heal = diag_table[DIAG_ID_DEMAND_LOST].heal_ticks;
    for (uint16_t k = 0u; k + 1u < heal; k++) {
        tick(0u);
        TEST_ASSERT_TRUE(out.hyd_push_through);
    }
    /* Healed: the VCU's requests take over from the circuits' pressure (the
     * driver's MCP), so braking does not dip below the demand. */
    tick(0u);
    TEST_ASSERT_FALSE(out.hyd_push_through);
    TEST_ASSERT_TRUE(total_N(&out) >= demand_N - 1);
}

static void test_ecu_step_tx_frames_in_index_order_counters_advance(void)
{
    tick(0u);
    tick(0u);
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        TEST_ASSERT_EQUAL_UINT32(can_msgs_tx_id(i), tx[i].id);
        if (i < CAN_MSGS_TX_PROTECTED) {
            TEST_ASSERT_EQUAL_UINT8(1u, can_msgs_counter(&tx[i]));
        }
    }
    brake_outputs_t back = {0};
    (void)can_msgs_unpack_tx(CAN_MSGS_TX_VCU_MOTOR_REQ, &tx[CAN_MSGS_TX_VCU_MOTOR_REQ], &back, NULL);
    TEST_ASSERT_EQUAL_INT32(out.motor_torque_front_mNm, back.motor_torque_front_mNm);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, ecu_step(&ecu, now, &out, NULL));
}

/* VCU_CALIB_ID carries the calibration the ECU runs: its source hash and layout version. */
static void test_ecu_step_calib_id_frame_carries_source_hash_and_layout(void)
{
    cal.source_hash = 0xC0FFEE42u; /* above INT32_MAX: all 32 bits go out */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_init(&ecu, &cal));
    tick(0u);
    TEST_ASSERT_EQUAL_UINT32(0xC0FFEE42u, out.calib_source_hash);
    TEST_ASSERT_EQUAL_UINT16(CALIB_LAYOUT_VERSION, out.calib_layout_version);
    brake_outputs_t back = {0};
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_unpack_tx(CAN_MSGS_TX_VCU_CALIB_ID, &tx[CAN_MSGS_TX_VCU_CALIB_ID], &back,
                                                       NULL));
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_ID_VCU_CALIB_ID, tx[CAN_MSGS_TX_VCU_CALIB_ID].id);
    TEST_ASSERT_EQUAL_UINT32(0xC0FFEE42u, back.calib_source_hash);
    TEST_ASSERT_EQUAL_UINT16(CALIB_LAYOUT_VERSION, back.calib_layout_version);
}

/* VCU_CALIB_ID at its low rate: the first tick, then once every
 * CAN_MSGS_CALIB_ID_PERIOD_US; dlc 0 (not due) in between; every other frame every tick. */
static void test_ecu_step_calib_id_once_a_second_others_every_tick(void)
{
    const uint32_t period_ticks = CAN_MSGS_CALIB_ID_PERIOD_US / TICK_US;
    uint32_t due_ticks[3] = {0u};
    uint32_t n_due = 0u;
    for (uint32_t k = 0u; k <= 2u * period_ticks; k++) {
        tick(0u);
        for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
            if (i != CAN_MSGS_TX_VCU_CALIB_ID) {
                TEST_ASSERT_TRUE(ecu_tx_due(&tx[i]));
            }
        }
        if (ecu_tx_due(&tx[CAN_MSGS_TX_VCU_CALIB_ID])) {
            TEST_ASSERT_TRUE(n_due < 3u);
            due_ticks[n_due++] = k;
        } else {
            TEST_ASSERT_EQUAL_UINT8(0u, tx[CAN_MSGS_TX_VCU_CALIB_ID].dlc);
        }
    }
    TEST_ASSERT_EQUAL_UINT32(3u, n_due);
    TEST_ASSERT_EQUAL_UINT32(0u, due_ticks[0]);
    TEST_ASSERT_EQUAL_UINT32(period_ticks, due_ticks[1]);
    TEST_ASSERT_EQUAL_UINT32(2u * period_ticks, due_ticks[2]);
    TEST_ASSERT_FALSE(ecu_tx_due(NULL));
}

static void test_ecu_inputs_fewer_than_two_brake_sensors_valid_demand_lost(void)
{
    brake_inputs_t in;
    sent.brake_pedal_b_permille = BRAKE_SENSOR_INVALID;
    tick(0u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_inputs(&ecu, now, &in));
    TEST_ASSERT_EQUAL_HEX8(0u, in.inputs_lost_mask & BRAKE_LOST_DEMAND); /* two left: the vote goes on */
    TEST_ASSERT_EQUAL_UINT(2u, ecu_demand_sources_valid(&in));
    sent.master_cyl_pressure_kPa = BRAKE_SENSOR_INVALID;
    send(CAN_MSGS_RX_DRIVER_DEMAND);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_inputs(&ecu, now, &in));
    TEST_ASSERT_EQUAL_HEX8(BRAKE_LOST_DEMAND, in.inputs_lost_mask & BRAKE_LOST_DEMAND);
    TEST_ASSERT_EQUAL_UINT32(0u, ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND].timeouts);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_ecu_init_null_or_bad_calib_returns_error);
    RUN_TEST(test_ecu_inputs_before_any_frame_regen_off_and_limits_zero);
    RUN_TEST(test_ecu_inputs_all_frames_valid_equals_sent);
    RUN_TEST(test_ecu_inputs_no_new_inverter_frame_torque_unknown);
    RUN_TEST(test_ecu_inputs_no_new_pressure_frame_pressures_unknown);
    RUN_TEST(test_ecu_step_pressure_timeout_unknown_counted_nothing_lost);
    RUN_TEST(test_ecu_step_pressure_half_of_request_push_through);
    RUN_TEST(test_ecu_rx_frame_unknown_id_counted);
    RUN_TEST(test_ecu_rx_frame_bad_crc_dropped_last_value_held);
    RUN_TEST(test_ecu_rx_frame_repeated_counter_counted);
    RUN_TEST(test_ecu_step_inverter_front_timeout_regen_front_off_no_hole);
    RUN_TEST(test_ecu_step_bms_timeout_all_regen_off_no_hole);
    RUN_TEST(test_ecu_step_wheel_speed_timeout_both_motors_off);
    RUN_TEST(test_ecu_step_demand_timeout_traction_zero_until_healed);
    RUN_TEST(test_ecu_inputs_one_demand_frame_lost_overdue_until_next_frame);
    RUN_TEST(test_ecu_step_demand_timeout_braking_held_then_push_through);
    RUN_TEST(test_ecu_step_tx_frames_in_index_order_counters_advance);
    RUN_TEST(test_ecu_step_calib_id_frame_carries_source_hash_and_layout);
    RUN_TEST(test_ecu_step_calib_id_once_a_second_others_every_tick);
    RUN_TEST(test_ecu_inputs_fewer_than_two_brake_sensors_valid_demand_lost);
    return UNITY_END();
}
