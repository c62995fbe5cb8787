/* SPDX-License-Identifier: MIT */
/*
 * End-to-end protection of CAN frames: CRC-8 SAE J1850 and a 4-bit alive
 * counter in the first two payload bytes (byte 0 CRC, bits 8..11 counter),
 * as dbc/brake.dbc defines them. Senders call e2e_protect() once per frame;
 * the receiving application calls e2e_rx_check() for every received frame
 * and e2e_rx_timed_out() once per control tick, time passed in. Pure integer
 * code, no state outside e2e_rx_t.
 */
#ifndef E2E_H
#define E2E_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "brake_err.h"

/* CRC-8 SAE J1850: x^8 + x^4 + x^3 + x^2 + 1, init 0xFF, xor-out 0xFF, not
 * reflected; check value of "123456789" is 0x4B. */
#define E2E_CRC8_POLY 0x1Du
#define E2E_CRC8_INIT 0xFFu
#define E2E_CRC8_XOR_OUT 0xFFu
#define E2E_CRC8_CHECK 0x4Bu

#define E2E_BYTE_CRC 0u           /* payload byte of the CRC */
#define E2E_BYTE_COUNTER 1u       /* payload byte of the counter (low nibble) */
#define E2E_COUNTER_MASK 0x0Fu
#define E2E_COUNTER_MOD 16u
#define E2E_MIN_DLC 2u            /* CRC and counter bytes */

/* A receiver times out when E2E_TIMEOUT_PERIODS periods pass without a valid
 * frame (20 ms at the 5 ms period of every frame in dbc/brake.dbc). */
#define E2E_TIMEOUT_PERIODS 4u

/* A counter step of 1 is the next frame; steps up to E2E_MAX_DELTA accept the
 * frames lost (or rejected) in between, as many as the timeout tolerates (3);
 * 0 is a repeat; larger steps (also a counter that went back) are a sequence
 * error. */
#define E2E_MAX_DELTA E2E_TIMEOUT_PERIODS

/* Receive state of one protected message. Counters only go up (saturate at
 * UINT32_MAX). */
typedef struct {
    uint32_t period_us;        /* the message's cycle time */
    uint8_t dlc;               /* the message's payload length */
    bool seen;                 /* a valid frame since init or the last timeout */
    bool timed_out;            /* last e2e_rx_timed_out() verdict */
    uint8_t last_counter;      /* of the last accepted frame (also re-sync point) */
    uint32_t last_ok_us;       /* time of the last accepted frame */
    uint32_t ok_frames;
    uint32_t crc_errors;
    uint32_t dlc_errors;
    uint32_t repeated_errors;
    uint32_t sequence_errors;
    uint32_t timeouts;         /* transitions from valid to timed out */
} e2e_rx_t;

/* CRC-8 J1850 continuing from crc (pass E2E_CRC8_INIT to start) over len
 * bytes; the final xor is not applied. */
uint8_t e2e_crc8_update(uint8_t crc, const uint8_t *data, size_t len);

/* Complete CRC-8 J1850 (init and xor-out applied) of len bytes. */
uint8_t e2e_crc8(const uint8_t *data, size_t len);

/* CRC of a protected frame: over the identifier's low 16 bits (2 bytes,
 * little endian, the data ID) and payload bytes 1..dlc-1. dlc >= 1. */
uint8_t e2e_frame_crc(uint32_t id, const uint8_t *data, uint8_t dlc);

/* Write counter (low 4 bits used) into byte 1's low nibble, then the CRC into
 * byte 0. Returns BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_CAN_DLC (dlc < E2E_MIN_DLC). */
int e2e_protect(uint32_t id, uint8_t counter, uint8_t *data, uint8_t dlc);

/* Next alive counter value: (c + 1) mod 16. */
uint8_t e2e_counter_next(uint8_t c);

/* Reset rx for a message of period_us (> 0) and payload dlc. Returns BRAKE_OK
 * or BRAKE_ERR_NULL. Until the first valid frame the message counts as timed out. */
int e2e_rx_init(e2e_rx_t *rx, uint32_t period_us, uint8_t dlc);

/* Check one received frame at now_us and count its verdict. The first frame
 * after init or a timeout is accepted with any counter; a sequence error
 * re-syncs to the received counter (the next in-sequence frame is accepted).
 * Returns BRAKE_OK (accept) or BRAKE_ERR_CAN_DLC / _CRC / _REPEATED / _SEQUENCE / _NULL. */
int e2e_rx_check(e2e_rx_t *rx, uint32_t id, const uint8_t *data, uint8_t dlc, uint32_t now_us);

/* True when no valid frame was accepted for E2E_TIMEOUT_PERIODS periods up
 * to now_us (or none ever); counts each valid-to-timed-out transition. */
bool e2e_rx_timed_out(e2e_rx_t *rx, uint32_t now_us);

#endif /* E2E_H */
