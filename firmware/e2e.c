/* SPDX-License-Identifier: MIT */
#include "e2e.h"

static void count(uint32_t *c)
{
    if (*c < UINT32_MAX) {
        (*c)++;
    }
}

uint8_t e2e_crc8_update(uint8_t crc, const uint8_t *data, size_t len)
{
    uint32_t c = crc;
    for (size_t i = 0u; data != NULL && i < len; i++) {
        c ^= data[i];
        for (unsigned b = 0u; b < 8u; b++) {
            c = ((c & 0x80u) != 0u) ? (((c << 1u) ^ E2E_CRC8_POLY) & 0xFFu) : ((c << 1u) & 0xFFu);
        }
    }
    return (uint8_t)c;
}

uint8_t e2e_crc8(const uint8_t *data, size_t len)
{
    return (uint8_t)(e2e_crc8_update(E2E_CRC8_INIT, data, len) ^ E2E_CRC8_XOR_OUT);
}

uint8_t e2e_frame_crc(uint32_t id, const uint8_t *data, uint8_t dlc)
{
    /* The identifier as data ID: a frame copied onto another ID fails the CRC. */
    const uint8_t data_id[2] = {(uint8_t)(id & 0xFFu), (uint8_t)((id >> 8u) & 0xFFu)};
    uint8_t crc = e2e_crc8_update(E2E_CRC8_INIT, data_id, sizeof data_id);
    if (data != NULL && dlc > 1u) {
        crc = e2e_crc8_update(crc, &data[1], (size_t)dlc - 1u);
    }
    return (uint8_t)(crc ^ E2E_CRC8_XOR_OUT);
}

int e2e_protect(uint32_t id, uint8_t counter, uint8_t *data, uint8_t dlc)
{
    if (data == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (dlc < E2E_MIN_DLC) {
        return BRAKE_ERR_CAN_DLC;
    }
    data[E2E_BYTE_COUNTER] = (uint8_t)((data[E2E_BYTE_COUNTER] & (uint8_t)~E2E_COUNTER_MASK) |
                                       (counter & E2E_COUNTER_MASK));
    data[E2E_BYTE_CRC] = e2e_frame_crc(id, data, dlc);
    return BRAKE_OK;
}

uint8_t e2e_counter_next(uint8_t c)
{
    return (uint8_t)((c + 1u) & E2E_COUNTER_MASK);
}

int e2e_rx_init(e2e_rx_t *rx, uint32_t period_us, uint8_t dlc)
{
    if (rx == NULL) {
        return BRAKE_ERR_NULL;
    }
    *rx = (e2e_rx_t){0};
    rx->period_us = period_us;
    rx->dlc = dlc;
    rx->timed_out = true;
    return BRAKE_OK;
}

int e2e_rx_check(e2e_rx_t *rx, uint32_t id, const uint8_t *data, uint8_t dlc, uint32_t now_us)
{
    if (rx == NULL || data == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (dlc != rx->dlc || dlc < E2E_MIN_DLC) {
        count(&rx->dlc_errors);
        return BRAKE_ERR_CAN_DLC;
    }
    if (data[E2E_BYTE_CRC] != e2e_frame_crc(id, data, dlc)) {
        count(&rx->crc_errors);
        return BRAKE_ERR_E2E_CRC;
    }
    const uint8_t ctr = (uint8_t)(data[E2E_BYTE_COUNTER] & E2E_COUNTER_MASK);
    if (rx->seen) {
        const uint8_t delta = (uint8_t)((ctr + E2E_COUNTER_MOD - rx->last_counter) & E2E_COUNTER_MASK);
        if (delta == 0u) {
            count(&rx->repeated_errors);
            return BRAKE_ERR_E2E_REPEATED;
        }
        if (delta > E2E_MAX_DELTA) {
            count(&rx->sequence_errors);
            rx->last_counter = ctr;
            return BRAKE_ERR_E2E_SEQUENCE;
        }
    }
    rx->seen = true;
    rx->timed_out = false;
    rx->last_counter = ctr;
    rx->last_ok_us = now_us;
    count(&rx->ok_frames);
    return BRAKE_OK;
}

bool e2e_rx_timed_out(e2e_rx_t *rx, uint32_t now_us)
{
    if (rx == NULL) {
        return true;
    }
    if (!rx->seen) {
        rx->timed_out = true;
        return true;
    }
    /* Unsigned difference: correct across the 2^32 us wrap. */
    const uint64_t limit_us = (uint64_t)rx->period_us * E2E_TIMEOUT_PERIODS;
    const bool out = (uint64_t)(uint32_t)(now_us - rx->last_ok_us) >= limit_us;
    if (out) {
        count(&rx->timeouts);
        /* After a timeout the sender may have restarted: any counter is taken. */
        rx->seen = false;
    }
    rx->timed_out = out;
    return out;
}
