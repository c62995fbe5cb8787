/* SPDX-License-Identifier: MIT */
#include <string.h>

#include "can_msgs.h"
#include "e2e.h"
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

static brake_inputs_t sample_inputs(void)
{
    brake_inputs_t in = {0};
    in.master_cyl_pressure_kPa = 4321;
    in.brake_pedal_permille = 1000;
    in.brake_pedal_b_permille = 999;
    in.accel_pedal_permille = 7;
    in.wheel_speed_mradps[0] = 297000;
    in.wheel_speed_mradps[1] = -8388608;
    in.wheel_speed_mradps[2] = 8388607;
    in.wheel_speed_mradps[3] = -1;
    in.motor_speed_front_rpm = -32768;
    in.motor_speed_rear_rpm = 4138;
    in.motor_regen_avail_front_mNm = 95500;
    in.motor_regen_avail_rear_mNm = 1048575;
    in.motor_fault_front = false;
    in.motor_fault_rear = true;
    in.bms_charge_power_limit_W = 57123;
    in.bms_charge_current_limit_mA = 16777215;
    in.bms_pack_voltage_mV = 151234;
    in.bms_soc_permille = 400;
    return in;
}

static brake_outputs_t sample_outputs(void)
{
    brake_outputs_t o = {0};
    o.motor_torque_front_mNm = -95500;
    o.motor_torque_rear_mNm = 171900;
    o.hyd_pressure_front_kPa = 65535;
    o.hyd_pressure_rear_kPa = 1234;
    o.mode = BRAKE_MODE_EMERGENCY;
    o.brake_lamp_on = true;
    o.hyd_push_through = true;
    o.z_q15 = 32768;
    o.force_demand_N = 13633;
    o.force_regen_front_N = -32768;
    o.force_regen_rear_N = 32767;
    o.force_hyd_front_N = 9000;
    o.force_hyd_rear_N = 0;
    o.curve_i_front_share_q15 = 20000;
    o.speed_est_mmps = -22222;
    o.diag_flags = BRAKE_DIAG_MOTOR_FRONT_FAULT | BRAKE_DIAG_ABOVE_CURVE_I;
    return o;
}

static void assert_inputs_equal(const brake_inputs_t *a, const brake_inputs_t *b)
{
    TEST_ASSERT_EQUAL_INT32(a->master_cyl_pressure_kPa, b->master_cyl_pressure_kPa);
    TEST_ASSERT_EQUAL_INT32(a->brake_pedal_permille, b->brake_pedal_permille);
    TEST_ASSERT_EQUAL_INT32(a->brake_pedal_b_permille, b->brake_pedal_b_permille);
    TEST_ASSERT_EQUAL_INT32(a->accel_pedal_permille, b->accel_pedal_permille);
    TEST_ASSERT_EQUAL_INT32_ARRAY(a->wheel_speed_mradps, b->wheel_speed_mradps, BRAKE_WHEELS);
    TEST_ASSERT_EQUAL_INT32(a->motor_speed_front_rpm, b->motor_speed_front_rpm);
    TEST_ASSERT_EQUAL_INT32(a->motor_speed_rear_rpm, b->motor_speed_rear_rpm);
    TEST_ASSERT_EQUAL_INT32(a->motor_regen_avail_front_mNm, b->motor_regen_avail_front_mNm);
    TEST_ASSERT_EQUAL_INT32(a->motor_regen_avail_rear_mNm, b->motor_regen_avail_rear_mNm);
    TEST_ASSERT_EQUAL(a->motor_fault_front, b->motor_fault_front);
    TEST_ASSERT_EQUAL(a->motor_fault_rear, b->motor_fault_rear);
    TEST_ASSERT_EQUAL_INT32(a->bms_charge_power_limit_W, b->bms_charge_power_limit_W);
    TEST_ASSERT_EQUAL_INT32(a->bms_charge_current_limit_mA, b->bms_charge_current_limit_mA);
    TEST_ASSERT_EQUAL_INT32(a->bms_pack_voltage_mV, b->bms_pack_voltage_mV);
    TEST_ASSERT_EQUAL_INT32(a->bms_soc_permille, b->bms_soc_permille);
}

static void assert_outputs_equal(const brake_outputs_t *a, const brake_outputs_t *b)
{
    TEST_ASSERT_EQUAL_INT32(a->motor_torque_front_mNm, b->motor_torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(a->motor_torque_rear_mNm, b->motor_torque_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(a->hyd_pressure_front_kPa, b->hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_INT32(a->hyd_pressure_rear_kPa, b->hyd_pressure_rear_kPa);
    TEST_ASSERT_EQUAL_UINT8(a->mode, b->mode);
    TEST_ASSERT_EQUAL(a->brake_lamp_on, b->brake_lamp_on);
    TEST_ASSERT_EQUAL(a->hyd_push_through, b->hyd_push_through);
    TEST_ASSERT_EQUAL_INT32(a->z_q15, b->z_q15);
    TEST_ASSERT_EQUAL_INT32(a->force_demand_N, b->force_demand_N);
    TEST_ASSERT_EQUAL_INT32(a->force_regen_front_N, b->force_regen_front_N);
    TEST_ASSERT_EQUAL_INT32(a->force_regen_rear_N, b->force_regen_rear_N);
    TEST_ASSERT_EQUAL_INT32(a->force_hyd_front_N, b->force_hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(a->force_hyd_rear_N, b->force_hyd_rear_N);
    TEST_ASSERT_EQUAL_INT32(a->curve_i_front_share_q15, b->curve_i_front_share_q15);
    TEST_ASSERT_EQUAL_INT32(a->speed_est_mmps, b->speed_est_mmps);
    TEST_ASSERT_EQUAL_UINT32(a->diag_flags, b->diag_flags);
}

static void test_can_msgs_pack_rx_every_message_round_trips_exactly(void)
{
    const brake_inputs_t in = sample_inputs();
    brake_inputs_t back = {0};
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        hal_can_frame_t f;
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_rx(i, &in, (uint8_t)i, &f));
        TEST_ASSERT_EQUAL_UINT32(can_msgs_rx_id(i), f.id);
        TEST_ASSERT_EQUAL_UINT8(CAN_MSGS_DLC, f.dlc);
        TEST_ASSERT_EQUAL_UINT8(i, can_msgs_counter(&f));
        TEST_ASSERT_EQUAL_HEX8(e2e_frame_crc(f.id, f.data, f.dlc), f.data[0]);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_unpack_rx(i, &f, &back));
    }
    assert_inputs_equal(&in, &back);
}

static void test_can_msgs_pack_rx_driver_demand_known_bytes(void)
{
    brake_inputs_t in = {0};
    in.master_cyl_pressure_kPa = 0x1234;
    in.brake_pedal_permille = 0x3E8; /* 1000 */
    in.accel_pedal_permille = 0x001;
    in.brake_pedal_b_permille = 0x2A5; /* 677 */
    hal_can_frame_t f;
    (void)can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &in, 5u, &f);
    /* bits 16..31 = 0x1234; 32..42 = 0x3E8; 43..53 = 0x001; 54..63 = 0x2A5 */
    const uint8_t want[8] = {f.data[0], 0x05, 0x34, 0x12, 0xE8, 0x0B, 0x40, 0xA9};
    TEST_ASSERT_EQUAL_HEX8_ARRAY(want, f.data, 8);
}

static void test_can_msgs_pack_rx_out_of_range_saturates_to_dbc_range(void)
{
    brake_inputs_t in = {0};
    in.master_cyl_pressure_kPa = -5;
    in.brake_pedal_permille = 1500;
    in.brake_pedal_b_permille = 1023;
    in.wheel_speed_mradps[0] = INT32_MAX;
    in.wheel_speed_mradps[1] = INT32_MIN;
    in.motor_regen_avail_front_mNm = -1;
    in.bms_soc_permille = 1023;
    brake_inputs_t back = {0};
    hal_can_frame_t f;
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        (void)can_msgs_pack_rx(i, &in, 0u, &f);
        (void)can_msgs_unpack_rx(i, &f, &back);
    }
    TEST_ASSERT_EQUAL_INT32(0, back.master_cyl_pressure_kPa);
    TEST_ASSERT_EQUAL_INT32(1000, back.brake_pedal_permille);
    TEST_ASSERT_EQUAL_INT32(1000, back.brake_pedal_b_permille);
    TEST_ASSERT_EQUAL_INT32(8388607, back.wheel_speed_mradps[0]);
    TEST_ASSERT_EQUAL_INT32(-8388608, back.wheel_speed_mradps[1]);
    TEST_ASSERT_EQUAL_INT32(0, back.motor_regen_avail_front_mNm);
    TEST_ASSERT_EQUAL_INT32(1000, back.bms_soc_permille);
}

static void test_can_msgs_unpack_rx_wrong_id_dlc_or_extended_rejected(void)
{
    const brake_inputs_t in = sample_inputs();
    brake_inputs_t back = {0};
    hal_can_frame_t f;
    (void)can_msgs_pack_rx(CAN_MSGS_RX_BMS_LIMITS, &in, 0u, &f);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_ID, can_msgs_unpack_rx(CAN_MSGS_RX_BMS_STATE, &f, &back));
    f.dlc = 7u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_DLC, can_msgs_unpack_rx(CAN_MSGS_RX_BMS_LIMITS, &f, &back));
    f.dlc = 8u;
    f.extended = true;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_ID, can_msgs_unpack_rx(CAN_MSGS_RX_BMS_LIMITS, &f, &back));
    TEST_ASSERT_EQUAL_INT32(0, back.bms_charge_power_limit_W);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_INDEX, can_msgs_unpack_rx(CAN_MSGS_RX_COUNT, &f, &back));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_unpack_rx(0u, NULL, &back));
}

static void test_can_msgs_pack_tx_every_message_round_trips_exactly(void)
{
    const brake_outputs_t o = sample_outputs();
    const can_msgs_e2e_counters_t c = {.crc_errors = 1, .counter_errors = 4095, .dlc_errors = 3, .timeouts = 17,
                                       .unknown_ids = 127, .timeout_mask = 0x141};
    brake_outputs_t back = {0};
    can_msgs_e2e_counters_t cb = {0};
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        hal_can_frame_t f;
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_tx(i, &o, &c, 9u, &f));
        TEST_ASSERT_EQUAL_UINT32(can_msgs_tx_id(i), f.id);
        if (i < CAN_MSGS_TX_PROTECTED) {
            TEST_ASSERT_EQUAL_UINT8(9u, can_msgs_counter(&f));
            TEST_ASSERT_EQUAL_HEX8(e2e_frame_crc(f.id, f.data, f.dlc), f.data[0]);
        }
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_unpack_tx(i, &f, &back, &cb));
    }
    assert_outputs_equal(&o, &back);
    TEST_ASSERT_EQUAL_UINT32(c.crc_errors, cb.crc_errors);
    TEST_ASSERT_EQUAL_UINT32(c.counter_errors, cb.counter_errors);
    TEST_ASSERT_EQUAL_UINT32(c.dlc_errors, cb.dlc_errors);
    TEST_ASSERT_EQUAL_UINT32(c.timeouts, cb.timeouts);
    TEST_ASSERT_EQUAL_UINT32(c.unknown_ids, cb.unknown_ids);
    TEST_ASSERT_EQUAL_HEX16(c.timeout_mask, cb.timeout_mask);
}

static void test_can_msgs_pack_tx_counters_above_field_saturate(void)
{
    const brake_outputs_t o = sample_outputs();
    const can_msgs_e2e_counters_t c = {.crc_errors = 100000, .unknown_ids = 300};
    can_msgs_e2e_counters_t cb = {0};
    brake_outputs_t back = {0};
    hal_can_frame_t f;
    (void)can_msgs_pack_tx(CAN_MSGS_TX_VCU_E2E_COUNTERS, &o, &c, 0u, &f);
    (void)can_msgs_unpack_tx(CAN_MSGS_TX_VCU_E2E_COUNTERS, &f, &back, &cb);
    TEST_ASSERT_EQUAL_UINT32(4095u, cb.crc_errors);
    TEST_ASSERT_EQUAL_UINT32(127u, cb.unknown_ids);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_pack_tx(CAN_MSGS_TX_VCU_E2E_COUNTERS, &o, NULL, 0u, &f));
}

/* VCU_DIAG_FAULTS: 20-bit masks at bits 0 and 20, occ id at byte 5, count
 * at bytes 6-7 (dbc/brake.dbc); a mask beyond 20 bits saturates, as every
 * signal does, to the DBC range. */
static void test_can_msgs_pack_tx_diag_faults_20_bit_masks_round_trip_wider_saturate(void)
{
    brake_outputs_t o = sample_outputs();
    o.diag_active_mask = (uint32_t)CAN_MSGS_DIAG_MASK_MAX;
    o.diag_latched_mask = DIAG_BIT(0u) | DIAG_BIT(CAN_MSGS_DIAG_MASK_BITS - 1u);
    o.diag_occ_id = (uint8_t)(DIAG_ID_COUNT - 1u);
    o.diag_occ_count = 0xBEEFu;
    brake_outputs_t back = {0};
    hal_can_frame_t f;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_tx(CAN_MSGS_TX_VCU_DIAG_FAULTS, &o, NULL, 0u, &f));
    const uint8_t want[8] = {0xFFu, 0xFFu, 0x1Fu, 0x00u, 0x80u, (uint8_t)(DIAG_ID_COUNT - 1u), 0xEFu, 0xBEu};
    TEST_ASSERT_EQUAL_HEX8_ARRAY(want, f.data, 8);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_unpack_tx(CAN_MSGS_TX_VCU_DIAG_FAULTS, &f, &back, NULL));
    TEST_ASSERT_EQUAL_HEX32(o.diag_active_mask, back.diag_active_mask);
    TEST_ASSERT_EQUAL_HEX32(o.diag_latched_mask, back.diag_latched_mask);
    TEST_ASSERT_EQUAL_UINT8(o.diag_occ_id, back.diag_occ_id);
    TEST_ASSERT_EQUAL_UINT16(o.diag_occ_count, back.diag_occ_count);

    o.diag_active_mask = DIAG_BIT(CAN_MSGS_DIAG_MASK_BITS);
    o.diag_latched_mask = DIAG_BIT(DIAG_ID_COUNT - 1u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_tx(CAN_MSGS_TX_VCU_DIAG_FAULTS, &o, NULL, 0u, &f));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_unpack_tx(CAN_MSGS_TX_VCU_DIAG_FAULTS, &f, &back, NULL));
    TEST_ASSERT_EQUAL_HEX32((uint32_t)CAN_MSGS_DIAG_MASK_MAX, back.diag_active_mask);
    TEST_ASSERT_EQUAL_HEX32(DIAG_BIT(DIAG_ID_COUNT - 1u), back.diag_latched_mask);
}

static void test_can_msgs_rx_index_known_and_unknown_ids(void)
{
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        TEST_ASSERT_EQUAL_INT((int)i, can_msgs_rx_index(can_msgs_rx_id(i)));
        TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_ID, can_msgs_tx_index(can_msgs_rx_id(i)));
    }
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        TEST_ASSERT_EQUAL_INT((int)i, can_msgs_tx_index(can_msgs_tx_id(i)));
    }
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_ID, can_msgs_rx_index(0x7FFu));
    TEST_ASSERT_EQUAL_UINT32(0u, can_msgs_rx_id(CAN_MSGS_RX_COUNT));
}

/* The report helper gives exactly what an INV_REAR_STATUS frame carries back:
 * steps rounded half away from zero, clamped to the 11-bit range. */
static void test_can_msgs_torque_report_mNm_any_torque_equals_bus_round_trip(void)
{
    const int32_t xs[] = {0, 127, 128, -128, -129, 1000, -47700, 261888, 262016, 300000, -262144, -262272, -300000, INT32_MAX,
                          INT32_MIN};
    for (size_t k = 0u; k < sizeof xs / sizeof xs[0]; k++) {
        brake_inputs_t in = {0};
        brake_inputs_t back = {0};
        hal_can_frame_t f;
        in.motor_torque_actual_rear_mNm = xs[k];
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_rx(CAN_MSGS_RX_INV_REAR_STATUS, &in, 0u, &f));
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_unpack_rx(CAN_MSGS_RX_INV_REAR_STATUS, &f, &back));
        TEST_ASSERT_EQUAL_INT32(back.motor_torque_actual_rear_mNm, can_msgs_torque_report_mNm(xs[k]));
    }
    TEST_ASSERT_EQUAL_INT32(256, can_msgs_torque_report_mNm(128));
    TEST_ASSERT_EQUAL_INT32(-256, can_msgs_torque_report_mNm(-128));
    TEST_ASSERT_EQUAL_INT32(1023 * 256, can_msgs_torque_report_mNm(INT32_MAX));
    TEST_ASSERT_EQUAL_INT32(-1024 * 256, can_msgs_torque_report_mNm(INT32_MIN));
}

static void test_can_msgs_pack_rx_sensor_invalid_is_all_ones_round_trips(void)
{
    brake_inputs_t in = {0};
    brake_inputs_t back = {0};
    hal_can_frame_t f;
    in.master_cyl_pressure_kPa = BRAKE_SENSOR_INVALID;
    in.brake_pedal_permille = BRAKE_SENSOR_INVALID;
    in.brake_pedal_b_permille = BRAKE_SENSOR_INVALID;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &in, 0u, &f));
    TEST_ASSERT_EQUAL_HEX8(0xFFu, f.data[2]); /* MCP 16 bits all ones */
    TEST_ASSERT_EQUAL_HEX8(0xFFu, f.data[3]);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_unpack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &f, &back));
    TEST_ASSERT_EQUAL_INT32(BRAKE_SENSOR_INVALID, back.master_cyl_pressure_kPa);
    TEST_ASSERT_EQUAL_INT32(BRAKE_SENSOR_INVALID, back.brake_pedal_permille);
    TEST_ASSERT_EQUAL_INT32(BRAKE_SENSOR_INVALID, back.brake_pedal_b_permille);
    /* A reading never packs as "not available": it stops below all ones. */
    in.master_cyl_pressure_kPa = 70000;
    in.brake_pedal_permille = 5000;
    in.brake_pedal_b_permille = -7;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &in, 1u, &f));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_unpack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &f, &back));
    TEST_ASSERT_EQUAL_INT32(CAN_MSGS_MCP_MAX_kPa, back.master_cyl_pressure_kPa);
    TEST_ASSERT_EQUAL_INT32(1000, back.brake_pedal_permille);
    TEST_ASSERT_EQUAL_INT32(0, back.brake_pedal_b_permille);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_can_msgs_pack_rx_every_message_round_trips_exactly);
    RUN_TEST(test_can_msgs_pack_rx_driver_demand_known_bytes);
    RUN_TEST(test_can_msgs_pack_rx_out_of_range_saturates_to_dbc_range);
    RUN_TEST(test_can_msgs_unpack_rx_wrong_id_dlc_or_extended_rejected);
    RUN_TEST(test_can_msgs_pack_tx_every_message_round_trips_exactly);
    RUN_TEST(test_can_msgs_pack_tx_counters_above_field_saturate);
    RUN_TEST(test_can_msgs_pack_tx_diag_faults_20_bit_masks_round_trip_wider_saturate);
    RUN_TEST(test_can_msgs_rx_index_known_and_unknown_ids);
    RUN_TEST(test_can_msgs_torque_report_mNm_any_torque_equals_bus_round_trip);
    RUN_TEST(test_can_msgs_pack_rx_sensor_invalid_is_all_ones_round_trips);
    return UNITY_END();
}
