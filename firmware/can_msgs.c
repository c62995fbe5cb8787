/* SPDX-License-Identifier: MIT */
#include "can_msgs.h"

#include "e2e.h"

/* Signal start bits and lengths: Intel (little-endian) layout of dbc/brake.dbc. */
#define SIG_PAYLOAD_START 16u      /* after the CRC byte and the counter byte */
/* VCU_DIAG_FAULTS (unprotected): active mask at bit 0, then these. */
#define DIAG_FAULTS_LATCHED_START CAN_MSGS_DIAG_MASK_BITS
#define DIAG_FAULTS_OCC_ID_START (2u * CAN_MSGS_DIAG_MASK_BITS)
#define DIAG_FAULTS_OCC_COUNT_START (DIAG_FAULTS_OCC_ID_START + 8u)

_Static_assert(BRAKE_DIAG_ABOVE_CURVE_I <= 0x80u, "VCU_STATUS.diag_flags carries BRAKE_DIAG_* bits 0..7");
_Static_assert(CAN_MSGS_DLC <= HAL_CAN_DLC_MAX, "classic CAN frames");
_Static_assert(CAN_MSGS_RX_COUNT <= 9u, "rx_timeout_mask is 9 bits");
_Static_assert(BRAKE_WHEELS == 4, "VCU_ABS_REQ carries four caps");

static const uint32_t rx_ids[CAN_MSGS_RX_COUNT] = {
    [CAN_MSGS_RX_DRIVER_DEMAND] = CAN_MSGS_ID_DRIVER_DEMAND,
    [CAN_MSGS_RX_INV_FRONT_STATUS] = CAN_MSGS_ID_INV_FRONT_STATUS,
    [CAN_MSGS_RX_INV_REAR_STATUS] = CAN_MSGS_ID_INV_REAR_STATUS,
    [CAN_MSGS_RX_BMS_LIMITS] = CAN_MSGS_ID_BMS_LIMITS,
    [CAN_MSGS_RX_BMS_STATE] = CAN_MSGS_ID_BMS_STATE,
    [CAN_MSGS_RX_WHEEL_SPEEDS_F] = CAN_MSGS_ID_WHEEL_SPEEDS_F,
    [CAN_MSGS_RX_WHEEL_SPEEDS_R] = CAN_MSGS_ID_WHEEL_SPEEDS_R,
    [CAN_MSGS_RX_ESC_ACCEL] = CAN_MSGS_ID_ESC_ACCEL,
    [CAN_MSGS_RX_ESC_HYD_PRESSURE] = CAN_MSGS_ID_ESC_HYD_PRESSURE,
};

static const uint32_t tx_ids[CAN_MSGS_TX_COUNT] = {
    [CAN_MSGS_TX_VCU_MOTOR_REQ] = CAN_MSGS_ID_VCU_MOTOR_REQ,
    [CAN_MSGS_TX_VCU_HYD_REQ] = CAN_MSGS_ID_VCU_HYD_REQ,
    [CAN_MSGS_TX_VCU_STATUS] = CAN_MSGS_ID_VCU_STATUS,
    [CAN_MSGS_TX_VCU_BRAKE_LAMP] = CAN_MSGS_ID_VCU_BRAKE_LAMP,
    [CAN_MSGS_TX_VCU_ABS_REQ] = CAN_MSGS_ID_VCU_ABS_REQ,
    [CAN_MSGS_TX_VCU_DIAG_FORCES] = CAN_MSGS_ID_VCU_DIAG_FORCES,
    [CAN_MSGS_TX_VCU_DIAG_SPEED] = CAN_MSGS_ID_VCU_DIAG_SPEED,
    [CAN_MSGS_TX_VCU_E2E_COUNTERS] = CAN_MSGS_ID_VCU_E2E_COUNTERS,
    [CAN_MSGS_TX_VCU_DIAG_FAULTS] = CAN_MSGS_ID_VCU_DIAG_FAULTS,
    [CAN_MSGS_TX_VCU_CALIB_ID] = CAN_MSGS_ID_VCU_CALIB_ID,
};

static uint64_t load(const uint8_t *d)
{
    uint64_t v = 0u;
    for (unsigned i = 0u; i < CAN_MSGS_DLC; i++) {
        v |= (uint64_t)d[i] << (8u * i);
    }
    return v;
}

static void store(uint8_t *d, uint64_t v)
{
    for (unsigned i = 0u; i < CAN_MSGS_DLC; i++) {
        d[i] = (uint8_t)((v >> (8u * i)) & 0xFFu);
    }
}

static uint64_t mask(unsigned len)
{
    return (len >= 64u) ? UINT64_MAX : ((UINT64_C(1) << len) - 1u);
}

/* Unsigned signal, value clamped to [0, max] (max within len bits). */
static void put_u(uint64_t *v, unsigned start, unsigned len, int64_t x, int64_t max)
{
    const int64_t c = x < 0 ? 0 : (x > max ? max : x);
    *v = (*v & ~(mask(len) << start)) | (((uint64_t)c & mask(len)) << start);
}

/* A brake-demand sensor signal: BRAKE_SENSOR_INVALID as the all-ones raw
 * value ("signal not available"), any other value clamped to [0, max]
 * (max below all-ones). */
static void put_sna(uint64_t *v, unsigned start, unsigned len, int32_t x, int32_t max)
{
    if (x == BRAKE_SENSOR_INVALID) {
        *v = *v | (mask(len) << start);
    } else {
        put_u(v, start, len, x, max);
    }
}

/* Signed two's-complement signal, clamped to the len-bit range. */
static void put_s(uint64_t *v, unsigned start, unsigned len, int32_t x)
{
    const int64_t hi = (int64_t)(mask(len - 1u));
    const int64_t lo = -hi - 1;
    const int64_t c = x < lo ? lo : (x > hi ? hi : (int64_t)x);
    *v = (*v & ~(mask(len) << start)) | (((uint64_t)c & mask(len)) << start);
}

/* x mNm in CAN_MSGS_TORQUE_ACTUAL_STEP_mNm steps, rounded half away from
 * zero (put_s clamps it to the signal's range). */
static int32_t torque_steps(int32_t x)
{
    const int64_t half = CAN_MSGS_TORQUE_ACTUAL_STEP_mNm / 2;
    const int64_t r = (x < 0) ? (((int64_t)x - half) / CAN_MSGS_TORQUE_ACTUAL_STEP_mNm)
                              : (((int64_t)x + half) / CAN_MSGS_TORQUE_ACTUAL_STEP_mNm);
    return (int32_t)r;
}

int32_t can_msgs_torque_report_mNm(int32_t x_mNm)
{
    const int32_t hi = (int32_t)mask(CAN_MSGS_TORQUE_ACTUAL_BITS - 1u);
    const int32_t steps = torque_steps(x_mNm);
    const int32_t c = (steps < (-hi - 1)) ? (-hi - 1) : ((steps > hi) ? hi : steps);
    return c * CAN_MSGS_TORQUE_ACTUAL_STEP_mNm;
}

static int32_t get_u(uint64_t v, unsigned start, unsigned len)
{
    return (int32_t)((v >> start) & mask(len));
}

/* put_sna's signal: all ones is BRAKE_SENSOR_INVALID. */
static int32_t get_sna(uint64_t v, unsigned start, unsigned len)
{
    const uint64_t raw = (v >> start) & mask(len);
    return (raw == mask(len)) ? BRAKE_SENSOR_INVALID : (int32_t)raw;
}

static int32_t get_s(uint64_t v, unsigned start, unsigned len)
{
    const uint64_t raw = (v >> start) & mask(len);
    const uint64_t sign = UINT64_C(1) << (len - 1u);
    /* Sign extension without implementation-defined conversions. */
    return (int32_t)((int64_t)(raw ^ sign) - (int64_t)sign);
}

static uint32_t sat_u32(uint32_t x, uint32_t max)
{
    return x > max ? max : x;
}

uint32_t can_msgs_rx_id(unsigned idx)
{
    return idx < CAN_MSGS_RX_COUNT ? rx_ids[idx] : 0u;
}

uint32_t can_msgs_tx_id(unsigned idx)
{
    return idx < CAN_MSGS_TX_COUNT ? tx_ids[idx] : 0u;
}

int can_msgs_rx_index(uint32_t id)
{
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        if (rx_ids[i] == id) {
            return (int)i;
        }
    }
    return BRAKE_ERR_CAN_ID;
}

int can_msgs_tx_index(uint32_t id)
{
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        if (tx_ids[i] == id) {
            return (int)i;
        }
    }
    return BRAKE_ERR_CAN_ID;
}

uint8_t can_msgs_counter(const hal_can_frame_t *f)
{
    return f == NULL ? 0u : (uint8_t)(f->data[E2E_BYTE_COUNTER] & E2E_COUNTER_MASK);
}

static void frame_start(hal_can_frame_t *f, uint32_t id)
{
    *f = (hal_can_frame_t){0};
    f->id = id;
    f->extended = false;
    f->dlc = CAN_MSGS_DLC;
}

static int frame_check(const hal_can_frame_t *f, uint32_t id)
{
    if (f->extended || f->id != id) {
        return BRAKE_ERR_CAN_ID;
    }
    return f->dlc == CAN_MSGS_DLC ? BRAKE_OK : BRAKE_ERR_CAN_DLC;
}

int can_msgs_pack_rx(unsigned idx, const brake_inputs_t *in, uint8_t counter, hal_can_frame_t *f)
{
    if (in == NULL || f == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (idx >= CAN_MSGS_RX_COUNT) {
        return BRAKE_ERR_CAN_INDEX;
    }
    frame_start(f, rx_ids[idx]);
    uint64_t v = 0u;
    const unsigned s = SIG_PAYLOAD_START;
    switch (idx) {
    case CAN_MSGS_RX_DRIVER_DEMAND:
        put_sna(&v, s, 16u, in->master_cyl_pressure_kPa, CAN_MSGS_MCP_MAX_kPa);
        put_sna(&v, s + 16u, 11u, in->brake_pedal_permille, 1000);
        put_u(&v, s + 27u, 11u, in->accel_pedal_permille, 1000);
        put_sna(&v, s + 38u, 10u, in->brake_pedal_b_permille, 1000);
        break;
    case CAN_MSGS_RX_INV_FRONT_STATUS:
    case CAN_MSGS_RX_INV_REAR_STATUS: {
        const bool front = idx == CAN_MSGS_RX_INV_FRONT_STATUS;
        put_s(&v, s, 16u, front ? in->motor_speed_front_rpm : in->motor_speed_rear_rpm);
        put_u(&v, s + 16u, 20u, front ? in->motor_regen_avail_front_mNm : in->motor_regen_avail_rear_mNm, 1048575);
        put_u(&v, s + 36u, 1u, (front ? in->motor_fault_front : in->motor_fault_rear) ? 1 : 0, 1);
        put_s(&v, s + 37u, CAN_MSGS_TORQUE_ACTUAL_BITS,
              torque_steps(front ? in->motor_torque_actual_front_mNm : in->motor_torque_actual_rear_mNm));
        break;
    }
    case CAN_MSGS_RX_BMS_LIMITS:
        put_u(&v, s, 24u, in->bms_charge_power_limit_W, 16777215);
        put_u(&v, s + 24u, 24u, in->bms_charge_current_limit_mA, 16777215);
        break;
    case CAN_MSGS_RX_BMS_STATE:
        put_u(&v, s, 20u, in->bms_pack_voltage_mV, 1048575);
        put_u(&v, s + 20u, 10u, in->bms_soc_permille, 1000);
        break;
    case CAN_MSGS_RX_ESC_ACCEL:
        put_s(&v, s, 20u, in->accel_long_mmps2);
        break;
    case CAN_MSGS_RX_ESC_HYD_PRESSURE:
        put_u(&v, s, 16u, in->hyd_circuit_front_kPa, 65535);
        put_u(&v, s + 16u, 16u, in->hyd_circuit_rear_kPa, 65535);
        break;
    default: { /* wheel speeds, front or rear pair */
        const unsigned w = (idx == CAN_MSGS_RX_WHEEL_SPEEDS_F) ? BRAKE_WHEEL_FL : BRAKE_WHEEL_RL;
        put_s(&v, s, 24u, in->wheel_speed_mradps[w]);
        put_s(&v, s + 24u, 24u, in->wheel_speed_mradps[w + 1u]);
        break;
    }
    }
    store(f->data, v);
    (void)e2e_protect(f->id, counter, f->data, f->dlc);
    return BRAKE_OK;
}

int can_msgs_unpack_rx(unsigned idx, const hal_can_frame_t *f, brake_inputs_t *in)
{
    if (in == NULL || f == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (idx >= CAN_MSGS_RX_COUNT) {
        return BRAKE_ERR_CAN_INDEX;
    }
    const int rc = frame_check(f, rx_ids[idx]);
    if (rc != BRAKE_OK) {
        return rc;
    }
    const uint64_t v = load(f->data);
    const unsigned s = SIG_PAYLOAD_START;
    switch (idx) {
    case CAN_MSGS_RX_DRIVER_DEMAND:
        in->master_cyl_pressure_kPa = get_sna(v, s, 16u);
        in->brake_pedal_permille = get_sna(v, s + 16u, 11u);
        in->accel_pedal_permille = get_u(v, s + 27u, 11u);
        in->brake_pedal_b_permille = get_sna(v, s + 38u, 10u);
        break;
    case CAN_MSGS_RX_INV_FRONT_STATUS:
        in->motor_speed_front_rpm = get_s(v, s, 16u);
        in->motor_regen_avail_front_mNm = get_u(v, s + 16u, 20u);
        in->motor_fault_front = get_u(v, s + 36u, 1u) != 0;
        in->motor_torque_actual_front_mNm = get_s(v, s + 37u, CAN_MSGS_TORQUE_ACTUAL_BITS) * CAN_MSGS_TORQUE_ACTUAL_STEP_mNm;
        break;
    case CAN_MSGS_RX_INV_REAR_STATUS:
        in->motor_speed_rear_rpm = get_s(v, s, 16u);
        in->motor_regen_avail_rear_mNm = get_u(v, s + 16u, 20u);
        in->motor_fault_rear = get_u(v, s + 36u, 1u) != 0;
        in->motor_torque_actual_rear_mNm = get_s(v, s + 37u, CAN_MSGS_TORQUE_ACTUAL_BITS) * CAN_MSGS_TORQUE_ACTUAL_STEP_mNm;
        break;
    case CAN_MSGS_RX_BMS_LIMITS:
        in->bms_charge_power_limit_W = get_u(v, s, 24u);
        in->bms_charge_current_limit_mA = get_u(v, s + 24u, 24u);
        break;
    case CAN_MSGS_RX_BMS_STATE:
        in->bms_pack_voltage_mV = get_u(v, s, 20u);
        in->bms_soc_permille = get_u(v, s + 20u, 10u);
        break;
    case CAN_MSGS_RX_ESC_ACCEL:
        in->accel_long_mmps2 = get_s(v, s, 20u);
        break;
    case CAN_MSGS_RX_ESC_HYD_PRESSURE:
        in->hyd_circuit_front_kPa = get_u(v, s, 16u);
        in->hyd_circuit_rear_kPa = get_u(v, s + 16u, 16u);
        break;
    default: {
        const unsigned w = (idx == CAN_MSGS_RX_WHEEL_SPEEDS_F) ? BRAKE_WHEEL_FL : BRAKE_WHEEL_RL;
        in->wheel_speed_mradps[w] = get_s(v, s, 24u);
        in->wheel_speed_mradps[w + 1u] = get_s(v, s + 24u, 24u);
        break;
    }
    }
    return BRAKE_OK;
}

int can_msgs_pack_tx(unsigned idx, const brake_outputs_t *out, const can_msgs_e2e_counters_t *cnt, uint8_t counter,
                     hal_can_frame_t *f)
{
    if (out == NULL || f == NULL || (idx == CAN_MSGS_TX_VCU_E2E_COUNTERS && cnt == NULL)) {
        return BRAKE_ERR_NULL;
    }
    if (idx >= CAN_MSGS_TX_COUNT) {
        return BRAKE_ERR_CAN_INDEX;
    }
    frame_start(f, tx_ids[idx]);
    uint64_t v = 0u;
    const unsigned s = SIG_PAYLOAD_START;
    switch (idx) {
    case CAN_MSGS_TX_VCU_MOTOR_REQ:
        put_s(&v, s, 24u, out->motor_torque_front_mNm);
        put_s(&v, s + 24u, 24u, out->motor_torque_rear_mNm);
        break;
    case CAN_MSGS_TX_VCU_HYD_REQ:
        put_u(&v, s, 16u, out->hyd_pressure_front_kPa, 65535);
        put_u(&v, s + 16u, 16u, out->hyd_pressure_rear_kPa, 65535);
        put_u(&v, s + 32u, 1u, out->hyd_push_through ? 1 : 0, 1);
        break;
    case CAN_MSGS_TX_VCU_STATUS:
        put_u(&v, s, 2u, out->mode, 2);
        put_u(&v, s + 2u, 8u, (int64_t)(out->diag_flags & 0xFFu), 255);
        put_u(&v, s + 10u, 16u, out->z_q15, 65535);
        put_u(&v, s + 26u, 16u, out->force_demand_N, 65535);
        break;
    case CAN_MSGS_TX_VCU_BRAKE_LAMP:
        put_u(&v, s, 1u, out->brake_lamp_on ? 1 : 0, 1);
        break;
    case CAN_MSGS_TX_VCU_ABS_REQ:
        put_u(&v, 12u, 4u, out->abs_active_mask & 0x0Fu, 15);
        for (unsigned w = 0u; w < BRAKE_WHEELS; w++) {
            put_u(&v, s + 12u * w, 12u, out->abs_cap_kPa[w] / ABS_CAP_STEP_kPa, ABS_CAP_RAW_MAX);
        }
        break;
    case CAN_MSGS_TX_VCU_DIAG_FORCES:
        put_s(&v, 0u, 16u, out->force_regen_front_N);
        put_s(&v, 16u, 16u, out->force_regen_rear_N);
        put_s(&v, 32u, 16u, out->force_hyd_front_N);
        put_s(&v, 48u, 16u, out->force_hyd_rear_N);
        break;
    case CAN_MSGS_TX_VCU_DIAG_SPEED:
        put_s(&v, 0u, 24u, out->speed_est_mmps);
        put_u(&v, 24u, 16u, out->curve_i_front_share_q15, 65535);
        break;
    case CAN_MSGS_TX_VCU_DIAG_FAULTS:
        put_u(&v, 0u, CAN_MSGS_DIAG_MASK_BITS, out->diag_active_mask, CAN_MSGS_DIAG_MASK_MAX);
        put_u(&v, DIAG_FAULTS_LATCHED_START, CAN_MSGS_DIAG_MASK_BITS, out->diag_latched_mask, CAN_MSGS_DIAG_MASK_MAX);
        put_u(&v, DIAG_FAULTS_OCC_ID_START, 8u, out->diag_occ_id, 255);
        put_u(&v, DIAG_FAULTS_OCC_COUNT_START, 16u, out->diag_occ_count, 65535);
        break;
    case CAN_MSGS_TX_VCU_CALIB_ID:
        put_u(&v, 0u, 32u, out->calib_source_hash, (int64_t)UINT32_MAX);
        put_u(&v, 32u, 16u, out->calib_layout_version, 65535);
        break;
    default: /* VCU_E2E_COUNTERS */
        put_u(&v, 0u, 12u, sat_u32(cnt->crc_errors, 4095u), 4095);
        put_u(&v, 12u, 12u, sat_u32(cnt->counter_errors, 4095u), 4095);
        put_u(&v, 24u, 12u, sat_u32(cnt->dlc_errors, 4095u), 4095);
        put_u(&v, 36u, 12u, sat_u32(cnt->timeouts, 4095u), 4095);
        put_u(&v, 48u, 7u, sat_u32(cnt->unknown_ids, 127u), 127);
        put_u(&v, 55u, 9u, cnt->timeout_mask, 511);
        break;
    }
    store(f->data, v);
    if (idx < CAN_MSGS_TX_PROTECTED) {
        (void)e2e_protect(f->id, counter, f->data, f->dlc);
    }
    return BRAKE_OK;
}

int can_msgs_unpack_tx(unsigned idx, const hal_can_frame_t *f, brake_outputs_t *out, can_msgs_e2e_counters_t *cnt)
{
    if (out == NULL || f == NULL || (idx == CAN_MSGS_TX_VCU_E2E_COUNTERS && cnt == NULL)) {
        return BRAKE_ERR_NULL;
    }
    if (idx >= CAN_MSGS_TX_COUNT) {
        return BRAKE_ERR_CAN_INDEX;
    }
    const int rc = frame_check(f, tx_ids[idx]);
    if (rc != BRAKE_OK) {
        return rc;
    }
    const uint64_t v = load(f->data);
    const unsigned s = SIG_PAYLOAD_START;
    switch (idx) {
    case CAN_MSGS_TX_VCU_MOTOR_REQ:
        out->motor_torque_front_mNm = get_s(v, s, 24u);
        out->motor_torque_rear_mNm = get_s(v, s + 24u, 24u);
        break;
    case CAN_MSGS_TX_VCU_HYD_REQ:
        out->hyd_pressure_front_kPa = get_u(v, s, 16u);
        out->hyd_pressure_rear_kPa = get_u(v, s + 16u, 16u);
        out->hyd_push_through = get_u(v, s + 32u, 1u) != 0;
        break;
    case CAN_MSGS_TX_VCU_STATUS:
        out->mode = (uint8_t)get_u(v, s, 2u);
        out->diag_flags = (uint32_t)get_u(v, s + 2u, 8u);
        out->z_q15 = get_u(v, s + 10u, 16u);
        out->force_demand_N = get_u(v, s + 26u, 16u);
        break;
    case CAN_MSGS_TX_VCU_BRAKE_LAMP:
        out->brake_lamp_on = get_u(v, s, 1u) != 0;
        break;
    case CAN_MSGS_TX_VCU_ABS_REQ:
        out->abs_active_mask = (uint8_t)get_u(v, 12u, 4u);
        for (unsigned w = 0u; w < BRAKE_WHEELS; w++) {
            out->abs_cap_kPa[w] = get_u(v, s + 12u * w, 12u) * ABS_CAP_STEP_kPa;
        }
        break;
    case CAN_MSGS_TX_VCU_DIAG_FORCES:
        out->force_regen_front_N = get_s(v, 0u, 16u);
        out->force_regen_rear_N = get_s(v, 16u, 16u);
        out->force_hyd_front_N = get_s(v, 32u, 16u);
        out->force_hyd_rear_N = get_s(v, 48u, 16u);
        break;
    case CAN_MSGS_TX_VCU_DIAG_SPEED:
        out->speed_est_mmps = get_s(v, 0u, 24u);
        out->curve_i_front_share_q15 = get_u(v, 24u, 16u);
        break;
    case CAN_MSGS_TX_VCU_DIAG_FAULTS:
        out->diag_active_mask = (uint32_t)get_u(v, 0u, CAN_MSGS_DIAG_MASK_BITS);
        out->diag_latched_mask = (uint32_t)get_u(v, DIAG_FAULTS_LATCHED_START, CAN_MSGS_DIAG_MASK_BITS);
        out->diag_occ_id = (uint8_t)get_u(v, DIAG_FAULTS_OCC_ID_START, 8u);
        out->diag_occ_count = (uint16_t)get_u(v, DIAG_FAULTS_OCC_COUNT_START, 16u);
        break;
    case CAN_MSGS_TX_VCU_CALIB_ID:
        out->calib_source_hash = (uint32_t)(v & mask(32u));
        out->calib_layout_version = (uint16_t)get_u(v, 32u, 16u);
        break;
    default:
        cnt->crc_errors = (uint32_t)get_u(v, 0u, 12u);
        cnt->counter_errors = (uint32_t)get_u(v, 12u, 12u);
        cnt->dlc_errors = (uint32_t)get_u(v, 24u, 12u);
        cnt->timeouts = (uint32_t)get_u(v, 36u, 12u);
        cnt->unknown_ids = (uint32_t)get_u(v, 48u, 7u);
        cnt->timeout_mask = (uint16_t)get_u(v, 55u, 9u);
        break;
    }
    return BRAKE_OK;
}
