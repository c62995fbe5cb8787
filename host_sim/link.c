/* SPDX-License-Identifier: MIT */
#include "link.h"

#include <stdio.h>
#include <string.h>

#include "e2e.h"

int link_fault_kind(const char *name)
{
    static const char *const names[] = {"",           "inv-front-stop", "bms-crc",    "bms-stale",
                                        "bms-dlc",    "unknown-ids",    "demand-stop", "bms-stop",
                                        "accel-stop", "wheels-front-stop", "inv-rear-stop",
                                        "hyd-pressure-stop"};
    for (int i = 1; name != NULL && i < (int)(sizeof names / sizeof names[0]); i++) {
        if (strcmp(name, names[i]) == 0) {
            return i;
        }
    }
    return -1;
}

size_t link_plant_pack(link_plant_t *lp, uint64_t tick, const brake_inputs_t *in,
                       hal_can_frame_t frames[LINK_PLANT_MAX_FRAMES])
{
    const bool on = lp->fault.kind != LINK_FAULT_NONE && tick >= lp->fault.tick_from && tick < lp->fault.tick_to;
    const int kind = on ? lp->fault.kind : LINK_FAULT_NONE;
    size_t n = 0;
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
    }
    for (unsigned k = 0; kind == LINK_FAULT_UNKNOWN_IDS && k < LINK_FLOOD_FRAMES; k++) {
        frames[n++] = (hal_can_frame_t){.id = 0x700u + k, .dlc = CAN_MSGS_DLC};
    }
    return n;
}

int link_plant_unpack(link_plant_t *lp, const hal_can_frame_t *frames, size_t n, brake_outputs_t *out, char *err,
                      size_t err_len)
{
    bool seen[CAN_MSGS_TX_COUNT] = {false};
    *out = (brake_outputs_t){0};
    can_msgs_e2e_counters_t cnt = {0};
    for (size_t k = 0; k < n; k++) {
        const hal_can_frame_t *f = &frames[k];
        const int idx = can_msgs_tx_index(f->id);
        if (idx < 0 || seen[idx]) {
            snprintf(err, err_len, "link: ECU frame 0x%03x %s", (unsigned)f->id, idx < 0 ? "unknown" : "repeated");
            return LINK_ERR_FRAME;
        }
        seen[idx] = true;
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
        if (!seen[i]) {
            snprintf(err, err_len, "link: ECU frame 0x%03x missing", (unsigned)can_msgs_tx_id(i));
            return LINK_ERR_FRAME;
        }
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

int link_inproc_step(void *user, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                     size_t err_len)
{
    link_inproc_t *l = user;
    hal_can_frame_t rx[LINK_PLANT_MAX_FRAMES];
    hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
    /* The ECU's own clock in lockstep: tick x tick_us, wrapping as on the VCU. */
    const uint32_t now_us = (uint32_t)(tick * (uint64_t)l->tick_us);
    const size_t n = link_plant_pack(&l->plant, tick, in, rx);
    for (size_t i = 0; i < n; i++) {
        (void)ecu_rx_frame(&l->ecu, &rx[i], now_us);
    }
    brake_outputs_t ecu_out;
    const int rc = ecu_step(&l->ecu, now_us, &ecu_out, tx);
    if (rc != BRAKE_OK) {
        snprintf(err, err_len, "link: ECU step returned %d", rc);
        return LINK_ERR_PARAM;
    }
    return link_plant_unpack(&l->plant, tx, CAN_MSGS_TX_COUNT, out, err, err_len);
}
