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
    }
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        if (cmac_init(&a->tx_key[i], tx_keys[i]) != (int)BRAKE_OK) {
            *a = (ecu_secoc_t){0};
            return BRAKE_ERR_CRYPTO_KEY;
        }
        secoc_tx_sync(&a->tx[i], fv_base);
    }
    a->fv_stored = secoc_fv_reservation(fv_base);
    secoc_tx_limit_all(a->tx, CAN_MSGS_TX_COUNT, a->fv_stored);
    a->enabled = true;
    return BRAKE_OK;
}

bool ecu_sync_wanted(const ecu_t *e, uint32_t now_us)
{
    if (e == NULL || !e->secoc.enabled) {
        return false;
    }
    const ecu_secoc_t *a = &e->secoc;
    bool lost = false;
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        lost = lost || !a->rx[i].synced || a->rx[i].reject_run >= ECU_SYNC_REJECT_RUN;
    }
    return lost && (!a->req_open || (uint32_t)(now_us - a->req_us) >= ECU_SYNC_RETRY_US);
}

uint32_t ecu_sync_frames(ecu_t *e, uint32_t now_us, const uint8_t *nonce, hal_can_frame_t out[ECU_SYNC_FRAMES_MAX])
{
    if (e == NULL || out == NULL || !e->secoc.enabled) {
        return 0u;
    }
    ecu_secoc_t *a = &e->secoc;
    uint32_t n = 0u;
    if (a->ans_due) {
        a->ans_due = false;
        for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
            hal_can_frame_t *f = &out[n];
            *f = (hal_can_frame_t){.id = CAN_MSGS_ID_SECOC_SYNC_RESP_VCU, .dlc = (uint8_t)SECOC_SYNC_RESP_BYTES};
            if (secoc_sync_answer(&a->tx_key[i], (uint16_t)CAN_MSGS_ID_SECOC_SYNC_RESP_VCU,
                                  (uint16_t)can_msgs_tx_id(i), a->tx[i].fv, a->ans_nonce, f->data) == (int)BRAKE_OK) {
                n++;
            }
        }
    }
    if (nonce != NULL && ecu_sync_wanted(e, now_us)) {
        hal_can_frame_t *f = &out[n];
        *f = (hal_can_frame_t){.id = CAN_MSGS_ID_SECOC_SYNC_REQ_VCU, .dlc = (uint8_t)SECOC_SYNC_REQ_BYTES};
        for (unsigned b = 0u; b < SECOC_NONCE_BYTES; b++) {
            f->data[b] = nonce[b];
            a->req_nonce[b] = nonce[b];
        }
        a->req_open = true;
        a->req_us = now_us;
        count(&a->requests);
        n++;
    }
    return n;
}

bool ecu_secoc_reserve_due(const ecu_t *e, uint32_t *fv_store)
{
    if (e == NULL || fv_store == NULL || !e->secoc.enabled ||
        !secoc_reserve_due(e->secoc.tx, CAN_MSGS_TX_COUNT, e->secoc.fv_stored)) {
        return false;
    }
    *fv_store = secoc_fv_reservation(e->secoc.fv_stored);
    return true;
}

void ecu_secoc_reserved(ecu_t *e, uint32_t fv_stored)
{
    if (e == NULL || !e->secoc.enabled || fv_stored <= e->secoc.fv_stored) {
        return;
    }
    e->secoc.fv_stored = fv_stored;
    secoc_tx_limit_all(e->secoc.tx, CAN_MSGS_TX_COUNT, fv_stored);
}

/* A synchronisation frame from the nodes (the ECU is keyed): BRAKE_OK, a
 * rejected answer's error (counted), or BRAKE_ERR_UNKNOWN_ID for any other
 * frame. */
static int rx_sync(ecu_t *e, const hal_can_frame_t *f)
{
    ecu_secoc_t *a = &e->secoc;
    if (f->id == CAN_MSGS_ID_SECOC_SYNC_REQ_NODES) {
        if (f->dlc != (uint8_t)SECOC_SYNC_REQ_BYTES) {
            count(&a->auth_errors);
            return BRAKE_ERR_CAN_DLC;
        }
        for (unsigned b = 0u; b < SECOC_NONCE_BYTES; b++) {
            a->ans_nonce[b] = f->data[b];
        }
        a->ans_due = true;
        return BRAKE_OK;
    }
    if (f->id != CAN_MSGS_ID_SECOC_SYNC_RESP_NODES) {
        return BRAKE_ERR_UNKNOWN_ID;
    }
    const int idx = can_msgs_rx_index((uint32_t)secoc_sync_data_id(f->data));
    int rc = (int)BRAKE_ERR_CRYPTO_MAC;
    if (f->dlc == (uint8_t)SECOC_SYNC_RESP_BYTES && idx >= 0 && a->req_open) {
        rc = secoc_sync_accept(&a->rx_key[idx], &a->rx[idx], (uint16_t)CAN_MSGS_ID_SECOC_SYNC_RESP_NODES,
                               a->req_nonce, f->data);
    }
    if (rc != (int)BRAKE_OK) {
        count(&a->auth_errors);
    }
    return rc;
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
    if (!a->rx[i].synced) {
        count(&a->unsynced_drops);
        return BRAKE_ERR_CRYPTO_FRESHNESS;
    }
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
    if (e->secoc.enabled && !f->extended) {
        const int sync = rx_sync(e, f);
        if (sync != (int)BRAKE_ERR_UNKNOWN_ID) {
            return sync;
        }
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
    /* The calibration's ID at its low rate: the first tick, then once a
     * period (unsigned time difference: right across a wrap of now_us). */
    const bool calib_id_due =
        (!e->calib_id_sent) || ((uint32_t)(now_us - e->calib_id_us) >= CAN_MSGS_CALIB_ID_PERIOD_US);
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        if ((i == CAN_MSGS_TX_VCU_CALIB_ID) && (!calib_id_due)) {
            tx[i] = (hal_can_frame_t){0};
            tx[i].id = can_msgs_tx_id(i); /* dlc 0: not due, not sent */
            continue;
        }
        (void)can_msgs_pack_tx(i, &o, &c, e->tx_counter[i], &tx[i]);
        e->tx_counter[i] = e2e_counter_next(e->tx_counter[i]);
        /* A frame whose trailer cannot be made (freshness exhausted) goes
         * out unauthenticated: every receiver drops it. */
        if (e->secoc.enabled) {
            (void)ecu_frame_protect(&e->secoc.tx_key[i], &e->secoc.tx[i], &tx[i]);
        }
    }
    if (calib_id_due) {
        e->calib_id_sent = true;
        e->calib_id_us = now_us;
    }
    if (out != NULL) {
        *out = o;
    }
    return rc;
}

bool ecu_tx_due(const hal_can_frame_t *f)
{
    return (f != NULL) && (f->dlc != 0u);
}
