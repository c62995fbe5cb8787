/* SPDX-License-Identifier: MIT */
#include "link.h"

#define _DEFAULT_SOURCE
#include <stdio.h>
#include <string.h>

#include "e2e.h"
#include "host_random.h"

int link_fault_kind(const char *name)
{
    static const char *const names[] = {"",           "inv-front-stop", "bms-crc",    "bms-stale",
                                        "bms-dlc",    "unknown-ids",    "demand-stop", "bms-stop",
                                        "accel-stop", "wheels-front-stop", "inv-rear-stop",
                                        "hyd-pressure-stop", "forge-nokey", "forge-wrongkey",
                                        "forge-unsecured", "replay", "forge-vcu-nokey", "forge-vcu-wrongkey",
                                        "forge-vcu-unsecured", "replay-vcu"};
    for (int i = 1; name != NULL && i < (int)(sizeof names / sizeof names[0]); i++) {
        if (strcmp(name, names[i]) == 0) {
            return i;
        }
    }
    return -1;
}

bool link_fault_forges_vcu(int kind)
{
    return kind == LINK_FAULT_FORGE_VCU_NOKEY || kind == LINK_FAULT_FORGE_VCU_WRONGKEY ||
           kind == LINK_FAULT_FORGE_VCU_UNSECURED || kind == LINK_FAULT_REPLAY_VCU;
}

bool link_fault_forges(int kind)
{
    return kind == LINK_FAULT_FORGE_NOKEY || kind == LINK_FAULT_FORGE_WRONGKEY ||
           kind == LINK_FAULT_FORGE_UNSECURED || kind == LINK_FAULT_REPLAY || link_fault_forges_vcu(kind);
}

int link_random(uint8_t *out, size_t n)
{
    return host_random_fill(out, n) == HOST_RANDOM_OK ? LINK_OK : LINK_ERR_PARAM;
}

int link_plant_auth(link_plant_t *lp, const uint8_t rx_keys[CAN_MSGS_RX_COUNT][AES_KEY_BYTES],
                    const uint8_t tx_keys[CAN_MSGS_TX_COUNT][AES_KEY_BYTES], uint32_t fv_base, fv_file_t *store)
{
    if (lp == NULL || rx_keys == NULL || tx_keys == NULL) {
        return LINK_ERR_PARAM;
    }
    link_auth_t *a = &lp->auth;
    *a = (link_auth_t){0};
    a->store = store;
    a->fv_stored = SECOC_FV_MAX;
    if (store != NULL) {
        a->fv_stored = secoc_fv_reservation(fv_base);
        if (fv_file_store(store, a->fv_stored, NULL, 0u) != FV_FILE_OK) {
            return LINK_ERR_PARAM;
        }
    }
    for (unsigned i = 0; i < CAN_MSGS_RX_COUNT; i++) {
        if (cmac_init(&a->send_key[i], rx_keys[i]) != BRAKE_OK) {
            return LINK_ERR_PARAM;
        }
        secoc_tx_sync(&a->send[i], fv_base);
        secoc_tx_limit(&a->send[i], a->fv_stored);
    }
    for (unsigned i = 0; i < CAN_MSGS_TX_COUNT; i++) {
        if (cmac_init(&a->recv_key[i], tx_keys[i]) != BRAKE_OK) {
            return LINK_ERR_PARAM;
        }
        /* unsynchronised until the VCU answers the plant's request */
    }
    /* Another key: the first message's with every bit flipped. */
    uint8_t other[AES_KEY_BYTES];
    for (unsigned b = 0; b < AES_KEY_BYTES; b++) {
        other[b] = (uint8_t)~rx_keys[0][b];
    }
    (void)cmac_init(&a->wrong_key, other);
    a->nodes_auth_first_tick = -1;
    a->enabled = true;
    return LINK_OK;
}

/* One of the ECU's frames, if it is a synchronisation frame: its request
 * is kept for the next tick's answers, its answer synchronises a receiver.
 * 1 (taken), 0 (not a synchronisation frame) or LINK_ERR_FRAME. */
static int plant_sync_frame(link_plant_t *lp, const hal_can_frame_t *f, char *err, size_t err_len)
{
    link_auth_t *a = &lp->auth;
    if (!a->enabled || f->extended) {
        return 0;
    }
    if (f->id == CAN_MSGS_ID_SECOC_SYNC_REQ_VCU) {
        if (f->dlc != (uint8_t)SECOC_SYNC_REQ_BYTES) {
            snprintf(err, err_len, "link: ECU synchronisation request with DLC %u", (unsigned)f->dlc);
            return LINK_ERR_FRAME;
        }
        memcpy(a->ans_nonce, f->data, SECOC_NONCE_BYTES);
        a->ans_due = true;
        return 1;
    }
    if (f->id != CAN_MSGS_ID_SECOC_SYNC_RESP_VCU) {
        return 0;
    }
    const int idx = can_msgs_tx_index(secoc_sync_data_id(f->data));
    if (f->dlc != (uint8_t)SECOC_SYNC_RESP_BYTES || idx < 0 || !a->req_open ||
        secoc_sync_accept(&a->recv_key[idx], &a->recv[idx], (uint16_t)CAN_MSGS_ID_SECOC_SYNC_RESP_VCU, a->req_nonce,
                          f->data) != BRAKE_OK) {
        snprintf(err, err_len, "link: ECU synchronisation answer for 0x%03x fails its authentication",
                 (unsigned)secoc_sync_data_id(f->data));
        return LINK_ERR_FRAME;
    }
    return 1;
}

int link_plant_take_sync(link_plant_t *lp, const hal_can_frame_t *frames, size_t n, char *err, size_t err_len)
{
    for (size_t k = 0; lp != NULL && k < n; k++) {
        if (plant_sync_frame(lp, &frames[k], err, err_len) < 0) {
            return LINK_ERR_FRAME;
        }
    }
    return LINK_OK;
}

bool link_frames_have_sync_request(const hal_can_frame_t *frames, size_t n)
{
    for (size_t k = 0; frames != NULL && k < n; k++) {
        if (!frames[k].extended && frames[k].id == CAN_MSGS_ID_SECOC_SYNC_REQ_VCU) {
            return true;
        }
    }
    return false;
}

/* The plant's synchronisation frames of tick, before its data frames: the
 * answers to the VCU's request (each sender's last used value, so before
 * this tick's frames use the next), then its own request while a receiver
 * is unsynchronised; the next reservation is stored once it is due. */
static size_t plant_sync_pack(link_plant_t *lp, uint64_t tick, hal_can_frame_t *frames)
{
    link_auth_t *a = &lp->auth;
    size_t n = 0;
    if (!a->enabled) {
        return 0;
    }
    const uint32_t next = secoc_fv_reservation(a->fv_stored);
    if (a->store != NULL && secoc_reserve_due(a->send, CAN_MSGS_RX_COUNT, a->fv_stored) &&
        fv_file_store(a->store, next, NULL, 0u) == FV_FILE_OK) {
        a->fv_stored = next;
        secoc_tx_limit_all(a->send, CAN_MSGS_RX_COUNT, next);
    }
    if (a->ans_due) {
        a->ans_due = false;
        for (unsigned i = 0; i < CAN_MSGS_RX_COUNT; i++) {
            hal_can_frame_t *f = &frames[n];
            *f = (hal_can_frame_t){.id = CAN_MSGS_ID_SECOC_SYNC_RESP_NODES, .dlc = (uint8_t)SECOC_SYNC_RESP_BYTES};
            if (secoc_sync_answer(&a->send_key[i], (uint16_t)CAN_MSGS_ID_SECOC_SYNC_RESP_NODES,
                                  (uint16_t)can_msgs_rx_id(i), a->send[i].fv, a->ans_nonce, f->data) == BRAKE_OK) {
                n++;
            }
        }
    }
    bool unsynced = false;
    for (unsigned i = 0; i < CAN_MSGS_TX_COUNT; i++) {
        unsynced = unsynced || !a->recv[i].synced;
    }
    if (unsynced && (!a->req_open || tick - a->req_tick >= LINK_SYNC_RETRY_TICKS) &&
        link_random(a->req_nonce, SECOC_NONCE_BYTES) == LINK_OK) {
        hal_can_frame_t *f = &frames[n++];
        *f = (hal_can_frame_t){.id = CAN_MSGS_ID_SECOC_SYNC_REQ_NODES, .dlc = (uint8_t)SECOC_SYNC_REQ_BYTES};
        memcpy(f->data, a->req_nonce, SECOC_NONCE_BYTES);
        a->req_open = true;
        a->req_tick = tick;
    }
    return n;
}

/* What the attacker's frames say: an emergency brake demand by every demand
 * sensor, full accelerator, stopped wheels, and more regen than any motor or
 * battery of the calibrations can take. */
#define EVIL_MCP_kPa 15000
#define EVIL_PEDAL_permille 1000
#define EVIL_REGEN_AVAIL_mNm 250000
#define EVIL_CHARGE_POWER_W 1000000

/* The guessed MAC of a forgery without the key: an arbitrary byte pattern
 * that changes with the freshness value. */
#define LINK_GUESS_MAC_SEED 0xA5u
#define LINK_GUESS_MAC_STRIDE 29u

/* The attacker's trailer on payload frame f at the freshness value fv the
 * next genuine frame carries: authenticated with another key (wrong_key),
 * or the freshness with a guessed MAC (no_key: an arbitrary pattern that
 * changes with fv; any guess passes with a chance of 2^-48); otherwise f
 * stays the unauthenticated classic frame. */
static void attacker_trailer(link_auth_t *a, bool wrong_key, bool no_key, uint32_t fv, hal_can_frame_t *f)
{
    if (!wrong_key && !no_key) {
        return; /* unsecured: the classic frame as it is */
    }
    (void)secoc_trailer(&a->wrong_key, (uint16_t)f->id, f->data, fv, &f->data[SECOC_PAYLOAD_BYTES]);
    f->dlc = (uint8_t)SECOC_FRAME_BYTES;
    for (unsigned b = SECOC_PAYLOAD_BYTES + SECOC_FV_TX_BYTES; no_key && b < SECOC_FRAME_BYTES; b++) {
        f->data[b] = (uint8_t)(LINK_GUESS_MAC_SEED ^ (b * LINK_GUESS_MAC_STRIDE) ^ (unsigned)fv);
    }
}

/* An attacker's frame of message i (kind LINK_FAULT_FORGE_*), with the alive
 * counter the genuine frame of this tick carries, or the recorded genuine
 * frame (LINK_FAULT_REPLAY). */
static hal_can_frame_t forgery(link_auth_t *a, unsigned i, int kind, const brake_inputs_t *in, uint8_t counter)
{
    a->forged++;
    if (kind == LINK_FAULT_REPLAY) {
        return a->recorded[i];
    }
    brake_inputs_t evil = *in;
    evil.master_cyl_pressure_kPa = EVIL_MCP_kPa;
    evil.brake_pedal_permille = EVIL_PEDAL_permille;
    evil.brake_pedal_b_permille = EVIL_PEDAL_permille;
    evil.accel_pedal_permille = EVIL_PEDAL_permille;
    for (int w = 0; w < BRAKE_WHEELS; w++) {
        evil.wheel_speed_mradps[w] = 0;
    }
    evil.motor_regen_avail_front_mNm = EVIL_REGEN_AVAIL_mNm;
    evil.motor_regen_avail_rear_mNm = EVIL_REGEN_AVAIL_mNm;
    evil.bms_charge_power_limit_W = EVIL_CHARGE_POWER_W;
    hal_can_frame_t f;
    (void)can_msgs_pack_rx(i, &evil, counter, &f);
    attacker_trailer(a, kind == LINK_FAULT_FORGE_WRONGKEY, kind == LINK_FAULT_FORGE_NOKEY, a->send[i].fv + 1u, &f);
    return f;
}

/* What the attacker's VCU frames command: full drive torque on both
 * motors, no hydraulic pressure, no ABS, the stop lamp off. */
#define EVIL_DRIVE_mNm 250000

/* An attacker's frame of the VCU's message idx (kind LINK_FAULT_FORGE_VCU_*),
 * with the alive counter of the genuine frame g it goes before, or the
 * recorded genuine frame (LINK_FAULT_REPLAY_VCU). */
static hal_can_frame_t forgery_vcu(link_auth_t *a, unsigned idx, int kind, const hal_can_frame_t *g)
{
    a->forged++;
    if (kind == LINK_FAULT_REPLAY_VCU) {
        return a->recorded_vcu[idx];
    }
    brake_outputs_t evil = {0};
    evil.motor_torque_front_mNm = EVIL_DRIVE_mNm;
    evil.motor_torque_rear_mNm = EVIL_DRIVE_mNm;
    const can_msgs_e2e_counters_t cnt = {0};
    hal_can_frame_t f;
    (void)can_msgs_pack_tx(idx, &evil, &cnt, (uint8_t)(g->data[E2E_BYTE_COUNTER] & E2E_COUNTER_MASK), &f);
    attacker_trailer(a, kind == LINK_FAULT_FORGE_VCU_WRONGKEY, kind == LINK_FAULT_FORGE_VCU_NOKEY,
                     a->recv[idx].fv + 1u, &f);
    return f;
}

size_t link_plant_pack(link_plant_t *lp, uint64_t tick, const brake_inputs_t *in,
                       hal_can_frame_t frames[LINK_PLANT_MAX_FRAMES])
{
    const bool on = lp->fault.kind != LINK_FAULT_NONE && tick >= lp->fault.tick_from && tick < lp->fault.tick_to;
    const int kind = on ? lp->fault.kind : LINK_FAULT_NONE;
    lp->tick = tick;
    lp->kind = kind;
    size_t n = plant_sync_pack(lp, tick, frames);
    for (unsigned i = 0; i < CAN_MSGS_RX_COUNT; i++) {
        if ((kind == LINK_FAULT_INV_FRONT_STOP && i == CAN_MSGS_RX_INV_FRONT_STATUS) ||
            (kind == LINK_FAULT_INV_REAR_STOP && i == CAN_MSGS_RX_INV_REAR_STATUS) ||
            (kind == LINK_FAULT_DEMAND_STOP && i == CAN_MSGS_RX_DRIVER_DEMAND) ||
            (kind == LINK_FAULT_BMS_STOP && (i == CAN_MSGS_RX_BMS_LIMITS || i == CAN_MSGS_RX_BMS_STATE)) ||
            (kind == LINK_FAULT_ACCEL_STOP && i == CAN_MSGS_RX_ESC_ACCEL) ||
            (kind == LINK_FAULT_WHEELS_FRONT_STOP && i == CAN_MSGS_RX_WHEEL_SPEEDS_F) ||
            (kind == LINK_FAULT_HYD_PRESSURE_STOP && i == CAN_MSGS_RX_ESC_HYD_PRESSURE)) {
            continue;
        }
        /* An ESC without circuit pressure sensors (sensors.c) sends no
         * pressure frame. */
        if (i == CAN_MSGS_RX_ESC_HYD_PRESSURE && in->hyd_circuit_front_kPa == BRAKE_PRESSURE_UNKNOWN_kPa) {
            continue;
        }
        link_auth_t *a = &lp->auth;
        if (a->enabled && link_fault_forges(kind) && !link_fault_forges_vcu(kind)) {
            frames[n++] = forgery(a, i, kind, in, lp->counter[i]);
        }
        hal_can_frame_t *f = &frames[n++];
        const bool bms = i == CAN_MSGS_RX_BMS_LIMITS;
        if (bms && kind == LINK_FAULT_BMS_STALE) {
            /* The counter of the last frame sent, again. */
            (void)can_msgs_pack_rx(i, in, (uint8_t)((lp->counter[i] + E2E_COUNTER_MOD - 1u) & E2E_COUNTER_MASK), f);
            continue;
        }
        (void)can_msgs_pack_rx(i, in, lp->counter[i], f);
        lp->counter[i] = e2e_counter_next(lp->counter[i]);
        if (bms && kind == LINK_FAULT_BMS_CRC) {
            f->data[4] ^= 0x01u;
        } else if (bms && kind == LINK_FAULT_BMS_DLC) {
            f->dlc = (uint8_t)(CAN_MSGS_DLC - 1u);
        }
        if (a->enabled) {
            (void)ecu_frame_protect(&a->send_key[i], &a->send[i], f); /* a shortened (bms-dlc) frame stays as it is */
        }
        if (a->enabled && tick == LINK_REPLAY_TICK) {
            a->recorded[i] = *f;
        }
    }
    for (unsigned k = 0; kind == LINK_FAULT_UNKNOWN_IDS && k < LINK_FLOOD_FRAMES; k++) {
        frames[n++] = (hal_can_frame_t){.id = 0x700u + k, .dlc = CAN_MSGS_DLC};
    }
    return n;
}

/* The nodes' report of an attack on the VCU's frames after this tick. */
static void nodes_auth_update(link_plant_t *lp, bool rejected)
{
    link_auth_t *a = &lp->auth;
    if (rejected) {
        a->nodes_quiet_ticks = 0;
        if (a->nodes_reject_ticks < UINT32_MAX) {
            a->nodes_reject_ticks++;
        }
        if (a->nodes_reject_ticks >= LINK_NODES_AUTH_DEBOUNCE_TICKS && !a->nodes_auth_fault) {
            a->nodes_auth_fault = true;
            if (a->nodes_auth_first_tick < 0) {
                a->nodes_auth_first_tick = (int64_t)lp->tick;
            }
        }
    } else {
        a->nodes_reject_ticks = 0;
        if (a->nodes_auth_fault && ++a->nodes_quiet_ticks >= LINK_NODES_AUTH_HEAL_TICKS) {
            a->nodes_auth_fault = false;
        }
    }
    if (a->nodes_auth_fault) {
        a->nodes_auth_ticks++;
    }
}

int link_plant_unpack(link_plant_t *lp, const hal_can_frame_t *in_frames, size_t n_in, brake_outputs_t *out,
                      char *err, size_t err_len)
{
    bool seen[CAN_MSGS_TX_COUNT] = {false};
    bool dropped[CAN_MSGS_TX_COUNT] = {false};
    *out = (brake_outputs_t){0};
    can_msgs_e2e_counters_t cnt = {0};
    link_auth_t *a = &lp->auth;
    /* An attack on the VCU's frames: the attacker's frame before each genuine one. */
    hal_can_frame_t with_attack[2u * LINK_ECU_MAX_FRAMES];
    const hal_can_frame_t *frames = in_frames;
    size_t n = n_in;
    if (a->enabled && link_fault_forges_vcu(lp->kind) && n_in <= LINK_ECU_MAX_FRAMES) {
        n = 0;
        for (size_t k = 0; k < n_in; k++) {
            const int idx = can_msgs_tx_index(in_frames[k].id);
            if (idx >= 0) {
                with_attack[n++] = forgery_vcu(a, (unsigned)idx, lp->kind, &in_frames[k]);
            }
            with_attack[n++] = in_frames[k];
        }
        frames = with_attack;
    }
    bool rejected = false;
    for (size_t k = 0; k < n; k++) {
        const hal_can_frame_t *f = &frames[k];
        const int sync = plant_sync_frame(lp, f, err, err_len);
        if (sync < 0) {
            return LINK_ERR_FRAME;
        }
        if (sync > 0) {
            continue;
        }
        const int idx = can_msgs_tx_index(f->id);
        if (idx < 0 || seen[idx]) {
            snprintf(err, err_len, "link: ECU frame 0x%03x %s", (unsigned)f->id, idx < 0 ? "unknown" : "repeated");
            return LINK_ERR_FRAME;
        }
        hal_can_frame_t payload = *f;
        if (a->enabled) {
            /* The nodes drop and count a frame that fails, as the VCU does. */
            if (ecu_frame_verify(&a->recv_key[idx], &a->recv[idx], f) != BRAKE_OK) {
                a->nodes_rejected++;
                rejected = true;
                dropped[idx] = true;
                continue;
            }
            payload.dlc = (uint8_t)SECOC_PAYLOAD_BYTES;
            /* The last genuine frame up to LINK_REPLAY_TICK: that tick's, or
             * for the low-rate VCU_CALIB_ID the one before it. */
            if (lp->tick <= LINK_REPLAY_TICK) {
                a->recorded_vcu[idx] = *f;
            }
        }
        seen[idx] = true;
        f = &payload;
        if ((unsigned)idx < CAN_MSGS_TX_PROTECTED && f->dlc == CAN_MSGS_DLC &&
            f->data[E2E_BYTE_CRC] != e2e_frame_crc(f->id, f->data, f->dlc)) {
            snprintf(err, err_len, "link: ECU frame 0x%03x fails its CRC", (unsigned)f->id);
            return LINK_ERR_FRAME;
        }
        if (can_msgs_unpack_tx((unsigned)idx, f, out, &cnt) != (int)BRAKE_OK) {
            snprintf(err, err_len, "link: ECU frame 0x%03x has DLC %u", (unsigned)f->id, (unsigned)f->dlc);
            return LINK_ERR_FRAME;
        }
    }
    for (unsigned i = 0; i < CAN_MSGS_TX_COUNT; i++) {
        if (!seen[i] && i != CAN_MSGS_TX_VCU_CALIB_ID) { /* the low-rate frame: in some ticks only */
            snprintf(err, err_len, "link: ECU frame 0x%03x missing%s", (unsigned)can_msgs_tx_id(i),
                     dropped[i] ? " (its frames failed their authentication)" : "");
            return LINK_ERR_FRAME;
        }
    }
    if (a->enabled) {
        nodes_auth_update(lp, rejected);
    }
    lp->ecu_counters = cnt;
    return LINK_OK;
}

int link_inproc_init(link_inproc_t *l, const brake_calib_t *calib)
{
    if (l == NULL || calib == NULL) {
        return LINK_ERR_PARAM;
    }
    *l = (link_inproc_t){0};
    l->tick_us = calib->tick_us;
    return ecu_init(&l->ecu, calib) == (int)BRAKE_OK ? LINK_OK : LINK_ERR_PARAM;
}

int link_inproc_auth(link_inproc_t *l, const uint8_t rx_keys[CAN_MSGS_RX_COUNT][AES_KEY_BYTES],
                     const uint8_t tx_keys[CAN_MSGS_TX_COUNT][AES_KEY_BYTES], uint32_t ecu_fv_base,
                     fv_file_t *ecu_store, uint32_t nodes_fv_base, fv_file_t *nodes_store)
{
    if (l == NULL) {
        return LINK_ERR_PARAM;
    }
    if (ecu_store != NULL && fv_file_store(ecu_store, secoc_fv_reservation(ecu_fv_base), NULL, 0u) != FV_FILE_OK) {
        return LINK_ERR_PARAM;
    }
    if (ecu_secoc_setup(&l->ecu, rx_keys, tx_keys, ecu_fv_base) != BRAKE_OK) {
        return LINK_ERR_PARAM;
    }
    if (ecu_store == NULL) {
        ecu_secoc_reserved(&l->ecu, SECOC_FV_MAX);
    }
    l->ecu_store = ecu_store;
    if (link_plant_auth(&l->plant, rx_keys, tx_keys, nodes_fv_base, nodes_store) != LINK_OK) {
        return LINK_ERR_PARAM;
    }
    /* The ECU's start-up request, before the first tick (app_secoc_start). */
    uint8_t nonce[SECOC_NONCE_BYTES];
    hal_can_frame_t sync[ECU_SYNC_FRAMES_MAX];
    if (link_random(nonce, sizeof nonce) != LINK_OK) {
        return LINK_ERR_PARAM;
    }
    const uint32_t n = ecu_sync_frames(&l->ecu, 0u, nonce, sync);
    return link_plant_take_sync(&l->plant, sync, n, NULL, 0u);
}

int link_inproc_step(void *user, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                     size_t err_len)
{
    link_inproc_t *l = user;
    hal_can_frame_t rx[LINK_PLANT_MAX_FRAMES];
    hal_can_frame_t tx[LINK_ECU_MAX_FRAMES];
    /* The ECU's own clock in lockstep: tick x tick_us, wrapping as on the VCU. */
    const uint32_t now_us = (uint32_t)(tick * (uint64_t)l->tick_us);
    const size_t n = link_plant_pack(&l->plant, tick, in, rx);
    for (size_t i = 0; i < n; i++) {
        (void)ecu_rx_frame(&l->ecu, &rx[i], now_us);
    }
    /* As the application loop (app.c): the reservation when due, then the
     * synchronisation frames before the step's. */
    uint32_t reserve = 0;
    if (l->ecu_store != NULL && ecu_secoc_reserve_due(&l->ecu, &reserve) &&
        fv_file_store(l->ecu_store, reserve, NULL, 0u) == FV_FILE_OK) {
        ecu_secoc_reserved(&l->ecu, reserve);
    }
    uint8_t nonce[SECOC_NONCE_BYTES];
    const bool want = ecu_sync_wanted(&l->ecu, now_us) && link_random(nonce, sizeof nonce) == LINK_OK;
    const uint32_t nsync = ecu_sync_frames(&l->ecu, now_us, want ? nonce : NULL, tx);
    brake_outputs_t ecu_out;
    const int rc = ecu_step(&l->ecu, now_us, &ecu_out, &tx[nsync]);
    if (rc != BRAKE_OK) {
        snprintf(err, err_len, "link: ECU step returned %d", rc);
        return LINK_ERR_PARAM;
    }
    /* As the application loop: only the frames due this tick go out. */
    size_t nsent = nsync;
    for (size_t i = nsync; i < nsync + CAN_MSGS_TX_COUNT; i++) {
        if (ecu_tx_due(&tx[i])) {
            tx[nsent++] = tx[i];
        }
    }
    return link_plant_unpack(&l->plant, tx, nsent, out, err, err_len);
}
