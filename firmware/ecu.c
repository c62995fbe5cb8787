/* SPDX-License-Identifier: MIT */
#include "ecu.h"

static void count(uint32_t *c)
{
    if (*c < UINT32_MAX) {
        (*c)++;
    }
}

static uint32_t add_sat(uint32_t a, uint32_t b)
{
    return (a > UINT32_MAX - b) ? UINT32_MAX : a + b;
}

int ecu_init(ecu_t *e, const brake_calib_t *calib)
{
    if (e == NULL || calib == NULL) {
        return BRAKE_ERR_NULL;
    }
    *e = (ecu_t){0};
    if (brake_ctrl_init(&e->ctrl, calib) != (int)BRAKE_OK) {
        return BRAKE_ERR_CALIB;
    }
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        (void)e2e_rx_init(&e->rx[i], CAN_MSGS_PERIOD_US, (uint8_t)CAN_MSGS_DLC);
    }
    e->timeout_mask = (uint16_t)((1u << CAN_MSGS_RX_COUNT) - 1u);
    return BRAKE_OK;
}

int ecu_secoc_setup(ecu_t *e, const uint8_t rx_keys[CAN_MSGS_RX_COUNT][AES_KEY_BYTES],
                    const uint8_t tx_keys[CAN_MSGS_TX_COUNT][AES_KEY_BYTES], uint32_t fv_base)
{
    if (e == NULL || rx_keys == NULL || tx_keys == NULL) {
        return BRAKE_ERR_NULL;
    }
    ecu_secoc_t *a = &e->secoc;
    *a = (ecu_secoc_t){0};
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        if (cmac_init(&a->rx_key[i], rx_keys[i]) != (int)BRAKE_OK) {
            *a = (ecu_secoc_t){0};
            return BRAKE_ERR_CRYPTO_KEY;
        }
        secoc_rx_sync(&a->rx[i], fv_base);
    }
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        if (cmac_init(&a->tx_key[i], tx_keys[i]) != (int)BRAKE_OK) {
            *a = (ecu_secoc_t){0};
            return BRAKE_ERR_CRYPTO_KEY;
        }
        secoc_tx_sync(&a->tx[i], fv_base);
    }
    a->enabled = true;
    return BRAKE_OK;
}

int ecu_frame_protect(cmac_ctx_t *key, secoc_tx_t *tx, hal_can_frame_t *f)
{
    if (f == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (f->dlc != (uint8_t)SECOC_PAYLOAD_BYTES) {
        return BRAKE_ERR_CAN_DLC;
    }
    const int rc = secoc_protect(key, tx, (uint16_t)f->id, f->data, &f->data[SECOC_PAYLOAD_BYTES]);
    if (rc == (int)BRAKE_OK) {
        f->dlc = (uint8_t)SECOC_FRAME_BYTES;
    }
    return rc;
}

int ecu_frame_verify(cmac_ctx_t *key, secoc_rx_t *rx, const hal_can_frame_t *f)
{
    if (f == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (f->dlc != (uint8_t)SECOC_FRAME_BYTES) {
        return BRAKE_ERR_CRYPTO_MAC;
    }
    return secoc_verify(key, rx, (uint16_t)f->id, f->data, &f->data[SECOC_PAYLOAD_BYTES]);
}

/* The secured frame's check of received message i: BRAKE_OK and the
 * authentic payload's length in *dlc, or the counted rejection. */
static int rx_authenticate(ecu_t *e, unsigned i, const hal_can_frame_t *f, uint8_t *dlc)
{
    ecu_secoc_t *a = &e->secoc;
    const int rc = ecu_frame_verify(&a->rx_key[i], &a->rx[i], f);
    if (rc != (int)BRAKE_OK) {
        count(&a->auth_errors);
        return rc;
    }
    *dlc = (uint8_t)SECOC_PAYLOAD_BYTES;
    return BRAKE_OK;
}

int ecu_rx_frame(ecu_t *e, const hal_can_frame_t *f, uint32_t now_us)
{
    if (e == NULL || f == NULL) {
        return BRAKE_ERR_NULL;
    }
    const int idx = f->extended ? (int)BRAKE_ERR_CAN_ID : can_msgs_rx_index(f->id);
    if (idx < 0) {
        count(&e->unknown_ids);
        return BRAKE_ERR_UNKNOWN_ID;
    }
    const unsigned i = (unsigned)idx;
    uint8_t dlc = f->dlc;
    if (e->secoc.enabled) {
        const int auth = rx_authenticate(e, i, f, &dlc);
        if (auth != (int)BRAKE_OK) {
            return auth;
        }
    }
    const int rc = e2e_rx_check(&e->rx[i], f->id, f->data, dlc, now_us);
    if (rc != (int)BRAKE_OK) {
        return rc;
    }
    /* Same identifier and DLC as checked: cannot fail. An authenticated
     * frame's signals are in its payload, before the trailer. */
    const hal_can_frame_t *src = f;
    hal_can_frame_t payload;
    if (dlc != f->dlc) {
        payload = *f;
        payload.dlc = dlc;
        src = &payload;
    }
    (void)can_msgs_unpack_rx(i, src, &e->last);
    e->received_mask = (uint16_t)(e->received_mask | (1u << i));
    return BRAKE_OK;
}

unsigned ecu_demand_sources_valid(const brake_inputs_t *in)
{
    return (unsigned)(VOTE_SOURCES - vote_source_count(vote_invalid_sources(in)));
}

int ecu_inputs(ecu_t *e, uint32_t now_us, brake_inputs_t *in)
{
    if (e == NULL || in == NULL) {
        return BRAKE_ERR_NULL;
    }
    uint16_t m = 0u;
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        if (e2e_rx_timed_out(&e->rx[i], now_us)) {
            m = (uint16_t)(m | (1u << i));
        }
    }
    e->timeout_mask = m;
    *in = e->last;
    in->now_us = now_us;
    /* A delivered torque is judged only in the tick its frame came: a late
     * frame's value belongs to an older request. */
    static const unsigned inv_rx[2] = {CAN_MSGS_RX_INV_FRONT_STATUS, CAN_MSGS_RX_INV_REAR_STATUS};
    int32_t *const actual[2] = {&in->motor_torque_actual_front_mNm, &in->motor_torque_actual_rear_mNm};
    for (unsigned a = 0u; a < 2u; a++) {
        const uint32_t ok = e->rx[inv_rx[a]].ok_frames;
        if (ok == e->inv_ok_frames[a]) {
            *actual[a] = BRAKE_TORQUE_UNKNOWN_mNm;
        }
        e->inv_ok_frames[a] = ok;
    }
    /* The same for the circuit pressures: a timed-out message brings no
     * new frame either. */
    const uint32_t hyd_ok = e->rx[CAN_MSGS_RX_ESC_HYD_PRESSURE].ok_frames;
    if (hyd_ok == e->hyd_ok_frames) {
        in->hyd_circuit_front_kPa = BRAKE_PRESSURE_UNKNOWN_kPa;
        in->hyd_circuit_rear_kPa = BRAKE_PRESSURE_UNKNOWN_kPa;
    }
    e->hyd_ok_frames = hyd_ok;
    if ((m & (1u << CAN_MSGS_RX_INV_FRONT_STATUS)) != 0u) {
        in->motor_fault_front = true;
        in->motor_regen_avail_front_mNm = 0;
        in->motor_torque_actual_front_mNm = 0; /* not judged: the torque monitor skips a faulty inverter */
    }
    if ((m & (1u << CAN_MSGS_RX_INV_REAR_STATUS)) != 0u) {
        in->motor_fault_rear = true;
        in->motor_regen_avail_rear_mNm = 0;
        in->motor_torque_actual_rear_mNm = 0;
    }
    if ((m & ((1u << CAN_MSGS_RX_BMS_LIMITS) | (1u << CAN_MSGS_RX_BMS_STATE))) != 0u) {
        in->bms_charge_power_limit_W = 0;
        in->bms_charge_current_limit_mA = 0;
    }
    if ((m & (1u << CAN_MSGS_RX_ESC_ACCEL)) != 0u) {
        in->accel_long_mmps2 = ECU_ACCEL_UNKNOWN_mmps2;
    }
    /* Tell the controller's diagnostics which inputs are fallbacks: only
     * messages that came once can be lost (before the first frame the
     * values are the power-up zeros, and a latched fault would stay). */
    static const uint8_t lost_of_rx[CAN_MSGS_RX_COUNT] = {
        [CAN_MSGS_RX_DRIVER_DEMAND] = BRAKE_LOST_DEMAND,
        [CAN_MSGS_RX_INV_FRONT_STATUS] = BRAKE_LOST_INV_FRONT,
        [CAN_MSGS_RX_INV_REAR_STATUS] = BRAKE_LOST_INV_REAR,
        [CAN_MSGS_RX_BMS_LIMITS] = BRAKE_LOST_BMS,
        [CAN_MSGS_RX_BMS_STATE] = BRAKE_LOST_BMS,
        [CAN_MSGS_RX_WHEEL_SPEEDS_F] = BRAKE_LOST_WHEELS_FRONT,
        [CAN_MSGS_RX_WHEEL_SPEEDS_R] = BRAKE_LOST_WHEELS_REAR,
        [CAN_MSGS_RX_ESC_ACCEL] = BRAKE_LOST_ACCEL,
        [CAN_MSGS_RX_ESC_HYD_PRESSURE] = 0u, /* unknown pressures say it (above) */
    };
    uint8_t lost = 0u;
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        if ((m & e->received_mask & (1u << i)) != 0u) {
            lost = (uint8_t)(lost | lost_of_rx[i]);
        }
    }
    /* A demand that fewer than two brake sensors still give cannot be voted
     * on (vote.h): lost, as a frame that stopped (hold, then push-through). */
    if ((m & (1u << CAN_MSGS_RX_DRIVER_DEMAND)) == 0u && ecu_demand_sources_valid(in) < 2u) {
        lost = (uint8_t)(lost | BRAKE_LOST_DEMAND);
    }
    /* A demand frame overdue but not yet timed out: only traction reacts
     * (brake_io.h); the timeout itself is E2E's. */
    const e2e_rx_t *dd = &e->rx[CAN_MSGS_RX_DRIVER_DEMAND];
    if ((m & (1u << CAN_MSGS_RX_DRIVER_DEMAND)) == 0u &&
        (uint64_t)(uint32_t)(now_us - dd->last_ok_us) >= (uint64_t)dd->period_us * ECU_DEMAND_OVERDUE_PERIODS) {
        lost = (uint8_t)(lost | BRAKE_LOST_DEMAND_OVERDUE);
    }
    in->inputs_lost_mask = lost;
    in->exec_fault_mask = e->exec_fault_mask;
    in->auth_rejected = e->secoc.auth_errors != e->secoc.auth_errors_stepped;
    return BRAKE_OK;
}

int ecu_step(ecu_t *e, uint32_t now_us, brake_outputs_t *out, hal_can_frame_t tx[CAN_MSGS_TX_COUNT])
{
    if (e == NULL || tx == NULL) {
        return BRAKE_ERR_NULL;
    }
    brake_inputs_t in;
    (void)ecu_inputs(e, now_us, &in);
    e->secoc.auth_errors_stepped = e->secoc.auth_errors;
    brake_outputs_t o;
    const int rc = brake_ctrl_step(&e->ctrl, &in, &o);

    can_msgs_e2e_counters_t c = {0};
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        const e2e_rx_t *r = &e->rx[i];
        c.crc_errors = add_sat(c.crc_errors, r->crc_errors);
        c.counter_errors = add_sat(c.counter_errors, add_sat(r->repeated_errors, r->sequence_errors));
        c.dlc_errors = add_sat(c.dlc_errors, r->dlc_errors);
        c.timeouts = add_sat(c.timeouts, r->timeouts);
    }
    c.unknown_ids = e->unknown_ids;
    c.timeout_mask = e->timeout_mask;
    e->counters = c;
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        (void)can_msgs_pack_tx(i, &o, &c, e->tx_counter[i], &tx[i]);
        e->tx_counter[i] = e2e_counter_next(e->tx_counter[i]);
        /* A frame whose trailer cannot be made (freshness exhausted) goes
         * out unauthenticated: every receiver drops it. */
        if (e->secoc.enabled) {
            (void)ecu_frame_protect(&e->secoc.tx_key[i], &e->secoc.tx[i], &tx[i]);
        }
    }
    if (out != NULL) {
        *out = o;
    }
    return rc;
}
