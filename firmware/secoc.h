/* SPDX-License-Identifier: MIT */
/*
 * Authenticated CAN frames in the manner of AUTOSAR SecOC (PRS 969): each
 * protected message carries, after its authentic payload (the message's 8
 * bytes, E2E CRC and alive counter included), the low SECOC_FV_TX_bits of a
 * freshness value and the most significant SECOC_MAC_TX_bits of an AES-128
 * CMAC (cmac.h) over
 *     DataID (the CAN ID, 2 bytes big-endian) | payload | FV (4 bytes big-endian),
 * a 16-byte CAN FD frame. The freshness value is a 32-bit counter per
 * message and direction: a sender's first frame after synchronisation to F
 * carries F + 1, each next one the previous + 1, and it never wraps. The
 * receiver keeps the last FV it accepted, L, rebuilds the full FV from the
 * received low bits (the smallest value above L with those low bits, so up
 * to 2^16 - 1 lost frames in a row are tolerated) and accepts the frame only
 * if the MAC over that value matches; then L becomes it. A rejected frame
 * never changes L: forged frames (no key, a wrong key) and replays (whose FV
 * is at or below L, so the rebuilt value differs from the one they were
 * authenticated with) are dropped and counted, and the genuine traffic goes
 * on. Until synchronised (secoc_rx_sync) a receiver rejects every frame.
 * Pure functions of the contexts they are given; no heap, no float.
 */
#ifndef SECOC_H
#define SECOC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "brake_err.h"
#include "cmac.h"

#define SECOC_PAYLOAD_BYTES 8u   /* the authentic payload: a classic message's data */
#define SECOC_DATA_ID_BYTES 2u   /* the CAN ID, big-endian */
#define SECOC_FV_BYTES 4u        /* the full freshness value in the authenticator */
#define SECOC_FV_TX_bits 16u     /* freshness bits on the bus */
#define SECOC_MAC_TX_bits 48u    /* MAC bits on the bus */
#define SECOC_FV_TX_BYTES 2u
#define SECOC_MAC_TX_BYTES 6u
#define SECOC_TRAILER_BYTES 8u   /* FV and MAC after the payload */
#define SECOC_FRAME_BYTES 16u    /* payload and trailer: one CAN FD frame (DLC 10 = 16 bytes) */
#define SECOC_AUTH_BYTES 14u     /* DataID, payload, FV */
#define SECOC_FV_MAX 0xFFFFFFFFu /* the last usable freshness value */

_Static_assert((SECOC_FV_TX_BYTES * 8u) == SECOC_FV_TX_bits, "the FV travels in whole bytes");
_Static_assert((SECOC_MAC_TX_BYTES * 8u) == SECOC_MAC_TX_bits, "the MAC travels in whole bytes");
_Static_assert(SECOC_MAC_TX_bits >= CMAC_TAG_MIN_bits, "a MAC no shorter than cmac.h accepts");
_Static_assert((SECOC_PAYLOAD_BYTES + SECOC_TRAILER_BYTES) == SECOC_FRAME_BYTES, "one frame");
_Static_assert((SECOC_DATA_ID_BYTES + SECOC_PAYLOAD_BYTES + SECOC_FV_BYTES) == SECOC_AUTH_BYTES, "authenticator");

/* A sender of one message: the last freshness value it used. */
typedef struct {
    uint32_t fv;
    bool synced;
} secoc_tx_t;

/* A receiver of one message. */
typedef struct {
    uint32_t fv;          /* L: the last freshness value accepted (or synchronised to) */
    bool synced;
    uint32_t accepted;    /* frames accepted (saturating) */
    uint32_t rejected;    /* frames rejected: MAC, freshness or not synchronised (saturating) */
    uint16_t reject_run;  /* frames rejected since the last accepted one (saturating) */
} secoc_rx_t;

/* Set the sender's or receiver's freshness base to fv (from the start-up or
 * an authenticated synchronisation): the next frame sent carries fv + 1;
 * the receiver accepts only values above fv. The receiver's counters stay. */
void secoc_tx_sync(secoc_tx_t *tx, uint32_t fv);
void secoc_rx_sync(secoc_rx_t *rx, uint32_t fv);

/* The full freshness value a receiver that last accepted last_fv rebuilds
 * from the received low SECOC_FV_TX_bits fv_tx: the smallest value above
 * last_fv with those low bits. false when there is none below 2^32 (the
 * counter would wrap), *out_fv then untouched. */
bool secoc_fv_rebuild(uint32_t last_fv, uint32_t fv_tx, uint32_t *out_fv);

/* The trailer (FV low bits, MAC high bits) of payload (SECOC_PAYLOAD_BYTES)
 * of message data_id authenticated with freshness value fv and key's CMAC
 * context. BRAKE_OK, BRAKE_ERR_NULL or cmac.h's errors. */
int secoc_trailer(cmac_ctx_t *key, uint16_t data_id, const uint8_t *payload, uint32_t fv,
                  uint8_t trailer[SECOC_TRAILER_BYTES]);

/* Sender: the next freshness value and the trailer for payload. BRAKE_OK,
 * BRAKE_ERR_NULL, BRAKE_ERR_CRYPTO_FRESHNESS (not synchronised, or the
 * counter is at SECOC_FV_MAX: nothing is sent and tx is unchanged) or
 * cmac.h's errors. */
int secoc_protect(cmac_ctx_t *key, secoc_tx_t *tx, uint16_t data_id, const uint8_t *payload,
                  uint8_t trailer[SECOC_TRAILER_BYTES]);

/* Receiver: whether trailer authenticates payload of data_id now. BRAKE_OK
 * (accepted: rx->fv advanced), BRAKE_ERR_CRYPTO_MAC (a forged, corrupted or
 * replayed frame), BRAKE_ERR_CRYPTO_FRESHNESS (not synchronised, or no
 * freshness value left), BRAKE_ERR_NULL or cmac.h's errors. Every rejection
 * is counted and leaves rx->fv as it was. */
int secoc_verify(cmac_ctx_t *key, secoc_rx_t *rx, uint16_t data_id, const uint8_t *payload,
                 const uint8_t trailer[SECOC_TRAILER_BYTES]);

#endif /* SECOC_H */
