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

/* Freshness synchronisation (a challenge and its answers): a receiver that
 * knows no last value (at start, after a reset) or has lost track (more
 * than 2^16 - 1 frames lost, a sender restarted higher) sends a request
 * with a fresh random nonce; each sender answers for each message it sends
 * with its last used freshness value FV and a MAC over
 *     resp_id (2 bytes) | data_id (2 bytes) | FV (4 bytes) | nonce (8 bytes)
 * with that message's key (one CMAC block), first SECOC_SYNC_MAC_BYTES
 * bytes. Answer frame (SECOC_SYNC_RESP_BYTES): data_id (2, big-endian), FV
 * (4, big-endian), MAC (8), 2 zero bytes. A receiver takes an answer only
 * to its latest request and never moves back: an old answer's MAC is over
 * another nonce, so a recorded answer cannot be replayed. */
#define SECOC_NONCE_BYTES 8u
#define SECOC_SYNC_REQ_BYTES 8u     /* the request frame: the nonce */
#define SECOC_SYNC_RESP_BYTES 16u   /* the answer frame */
#define SECOC_SYNC_MAC_BYTES 8u     /* MAC bytes in an answer */
#define SECOC_SYNC_AUTH_BYTES 16u   /* resp_id, data_id, FV, nonce */
#define SECOC_SYNC_FV_OFFSET 2u     /* byte of the FV in an answer */
#define SECOC_SYNC_MAC_OFFSET 6u    /* byte of the MAC in an answer */

_Static_assert((SECOC_SYNC_MAC_OFFSET + SECOC_SYNC_MAC_BYTES) <= SECOC_SYNC_RESP_BYTES, "the answer fits its frame");
_Static_assert(((SECOC_DATA_ID_BYTES * 2u) + SECOC_FV_BYTES + SECOC_NONCE_BYTES) == SECOC_SYNC_AUTH_BYTES,
               "the answer's authenticator is one block");

/* Non-volatile reservation of a sender's freshness: a node's senders never
 * use a value above the one it last stored, so after a reset (which
 * restarts them at the stored value) every frame is newer than any sent
 * before. A node stores base + SECOC_FV_RESERVE_BLOCK before its first
 * frame, and the next block once a sender is within SECOC_FV_RESERVE_AHEAD
 * of the stored value (about every 2.7 min at 200 Hz). A reset costs at
 * most one block: the 32-bit counter lasts 2^16 resets, or 5 965 h of
 * sending at 200 Hz, after which the keys (and counters) are renewed. */
#define SECOC_FV_RESERVE_BLOCK 0x10000u
#define SECOC_FV_RESERVE_AHEAD 0x8000u
_Static_assert(SECOC_FV_RESERVE_AHEAD < SECOC_FV_RESERVE_BLOCK, "the next block is stored before this one ends");

/* A sender of one message: the last freshness value it used, and the
 * highest it may use (its node's stored reservation). */
typedef struct {
    uint32_t fv;
    uint32_t fv_limit;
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

/* The reservation a node stores after fv: fv + SECOC_FV_RESERVE_BLOCK,
 * saturated at SECOC_FV_MAX. */
uint32_t secoc_fv_reservation(uint32_t fv);

/* Whether one of the n senders tx is within SECOC_FV_RESERVE_AHEAD of the
 * stored reservation fv_stored (false once it is SECOC_FV_MAX): the next
 * reservation, secoc_fv_reservation(fv_stored), is due. */
bool secoc_reserve_due(const secoc_tx_t *tx, uint32_t n, uint32_t fv_stored);

/* secoc_tx_limit for each of the n senders tx. */
void secoc_tx_limit_all(secoc_tx_t *tx, uint32_t n, uint32_t fv_limit);

/* Set the sender's or receiver's freshness base to fv (from the start-up or
 * an authenticated synchronisation): the next frame sent carries fv + 1;
 * the receiver accepts only values above fv. The receiver's counters stay.
 * The sender's limit becomes SECOC_FV_MAX (secoc_tx_limit lowers it). */
void secoc_tx_sync(secoc_tx_t *tx, uint32_t fv);
void secoc_rx_sync(secoc_rx_t *rx, uint32_t fv);

/* The highest freshness value tx may use (its node's stored reservation). */
void secoc_tx_limit(secoc_tx_t *tx, uint32_t fv_limit);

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
 * counter is at its limit or SECOC_FV_MAX: nothing is sent and tx is
 * unchanged) or cmac.h's errors. */
int secoc_protect(cmac_ctx_t *key, secoc_tx_t *tx, uint16_t data_id, const uint8_t *payload,
                  uint8_t trailer[SECOC_TRAILER_BYTES]);

/* Receiver: whether trailer authenticates payload of data_id now. BRAKE_OK
 * (accepted: rx->fv advanced), BRAKE_ERR_CRYPTO_MAC (a forged, corrupted or
 * replayed frame), BRAKE_ERR_CRYPTO_FRESHNESS (not synchronised, or no
 * freshness value left), BRAKE_ERR_NULL or cmac.h's errors. Every rejection
 * is counted and leaves rx->fv as it was. */
int secoc_verify(cmac_ctx_t *key, secoc_rx_t *rx, uint16_t data_id, const uint8_t *payload,
                 const uint8_t trailer[SECOC_TRAILER_BYTES]);

/* Sender: the answer (SECOC_SYNC_RESP_BYTES into out) for message data_id
 * whose last used freshness value is fv, to the request carrying nonce,
 * sent as resp_id. BRAKE_OK, BRAKE_ERR_NULL or cmac.h's errors. */
int secoc_sync_answer(cmac_ctx_t *key, uint16_t resp_id, uint16_t data_id, uint32_t fv,
                      const uint8_t nonce[SECOC_NONCE_BYTES], uint8_t out[SECOC_SYNC_RESP_BYTES]);

/* The message an answer is for (its data_id field). */
uint16_t secoc_sync_data_id(const uint8_t answer[SECOC_SYNC_RESP_BYTES]);

/* Receiver: take answer (received as resp_id) to the request that carried
 * nonce, with the key of the message it names. BRAKE_OK (rx synchronised to
 * the answer's FV), BRAKE_ERR_CRYPTO_MAC (forged, or an answer to another
 * request), BRAKE_ERR_CRYPTO_FRESHNESS (a synchronised rx would move back:
 * the answer's FV is below the last value it accepted) or BRAKE_ERR_NULL /
 * cmac.h's errors. A rejected answer changes nothing in rx. */
int secoc_sync_accept(cmac_ctx_t *key, secoc_rx_t *rx, uint16_t resp_id, const uint8_t nonce[SECOC_NONCE_BYTES],
                      const uint8_t answer[SECOC_SYNC_RESP_BYTES]);

#endif /* SECOC_H */
