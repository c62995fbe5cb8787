/* SPDX-License-Identifier: MIT */
#include "secoc.h"

#define BYTE_MASK 0xFFu
#define BITS_PER_BYTE 8u
#define FV_TX_MASK 0x0000FFFFu  /* the low SECOC_FV_TX_bits of a freshness value */
#define FV_TX_STEP 0x00010000ULL /* 2^SECOC_FV_TX_bits: one block of the bus's low bits */

_Static_assert(FV_TX_STEP == ((uint64_t)FV_TX_MASK + 1u), "the mask is one block less one");
_Static_assert(FV_TX_MASK == ((1ULL << SECOC_FV_TX_bits) - 1ULL), "the mask has SECOC_FV_TX_bits");

static uint32_t add_sat_u32(uint32_t a, uint32_t b)
{
    return (a > (UINT32_MAX - b)) ? UINT32_MAX : (a + b);
}

/* n bytes of v, most significant first. */
static void put_be(uint8_t *out, uint32_t v, uint32_t n)
{
    for (uint32_t i = 0u; i < n; i++) {
        out[i] = (uint8_t)((v >> (BITS_PER_BYTE * (n - 1u - i))) & BYTE_MASK);
    }
}

static uint32_t get_be(const uint8_t *in, uint32_t n)
{
    uint32_t v = 0u;
    for (uint32_t i = 0u; i < n; i++) {
        v = (v << BITS_PER_BYTE) | (uint32_t)in[i];
    }
    return v;
}

void secoc_tx_sync(secoc_tx_t *tx, uint32_t fv)
{
    if (tx != NULL) {
        tx->fv = fv;
        tx->fv_limit = SECOC_FV_MAX;
        tx->synced = true;
    }
}

void secoc_tx_limit(secoc_tx_t *tx, uint32_t fv_limit)
{
    if (tx != NULL) {
        tx->fv_limit = fv_limit;
    }
}

uint32_t secoc_fv_reservation(uint32_t fv)
{
    return add_sat_u32(fv, SECOC_FV_RESERVE_BLOCK);
}

bool secoc_reserve_due(const secoc_tx_t *tx, uint32_t n, uint32_t fv_stored)
{
    bool due = false;
    for (uint32_t i = 0u; tx != NULL && i < n && fv_stored != SECOC_FV_MAX; i++) {
        due = due || add_sat_u32(tx[i].fv, SECOC_FV_RESERVE_AHEAD) >= fv_stored;
    }
    return due;
}

void secoc_tx_limit_all(secoc_tx_t *tx, uint32_t n, uint32_t fv_limit)
{
    for (uint32_t i = 0u; tx != NULL && i < n; i++) {
        secoc_tx_limit(&tx[i], fv_limit);
    }
}

void secoc_rx_sync(secoc_rx_t *rx, uint32_t fv)
{
    if (rx != NULL) {
        rx->fv = fv;
        rx->synced = true;
        rx->reject_run = 0u;
    }
}

bool secoc_fv_rebuild(uint32_t last_fv, uint32_t fv_tx, uint32_t *out_fv)
{
    if (out_fv == NULL) {
        return false;
    }
    const uint32_t t = fv_tx & FV_TX_MASK;
    const uint32_t high = last_fv & ~FV_TX_MASK;
    const uint64_t last = last_fv;
    uint64_t candidate = high;
    candidate |= t;
    if (candidate <= last) {
        candidate += FV_TX_STEP;
    }
    if (candidate > (uint64_t)SECOC_FV_MAX) {
        return false;
    }
    *out_fv = (uint32_t)candidate;
    return true;
}

int secoc_trailer(cmac_ctx_t *key, uint16_t data_id, const uint8_t *payload, uint32_t fv,
                  uint8_t trailer[SECOC_TRAILER_BYTES])
{
    if (key == NULL || payload == NULL || trailer == NULL) {
        return BRAKE_ERR_NULL;
    }
    uint8_t auth[SECOC_AUTH_BYTES];
    put_be(auth, (uint32_t)data_id, SECOC_DATA_ID_BYTES);
    for (uint32_t i = 0u; i < SECOC_PAYLOAD_BYTES; i++) {
        auth[SECOC_DATA_ID_BYTES + i] = payload[i];
    }
    put_be(&auth[SECOC_DATA_ID_BYTES + SECOC_PAYLOAD_BYTES], fv, SECOC_FV_BYTES);
    uint8_t mac[CMAC_MAC_BYTES];
    const int rc = cmac_compute(key, auth, SECOC_AUTH_BYTES, mac);
    if (rc != (int)BRAKE_OK) {
        return rc;
    }
    put_be(trailer, fv & FV_TX_MASK, SECOC_FV_TX_BYTES);
    for (uint32_t i = 0u; i < SECOC_MAC_TX_BYTES; i++) {
        trailer[SECOC_FV_TX_BYTES + i] = mac[i];
    }
    return BRAKE_OK;
}

int secoc_protect(cmac_ctx_t *key, secoc_tx_t *tx, uint16_t data_id, const uint8_t *payload,
                  uint8_t trailer[SECOC_TRAILER_BYTES])
{
    if (tx == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (!tx->synced || tx->fv >= tx->fv_limit || tx->fv == SECOC_FV_MAX) {
        return BRAKE_ERR_CRYPTO_FRESHNESS;
    }
    const uint32_t fv = tx->fv + 1u;
    const int rc = secoc_trailer(key, data_id, payload, fv, trailer);
    if (rc == (int)BRAKE_OK) {
        tx->fv = fv;
    }
    return rc;
}

static int reject(secoc_rx_t *rx, int why)
{
    rx->rejected = add_sat_u32(rx->rejected, 1u);
    if (rx->reject_run < UINT16_MAX) {
        rx->reject_run++;
    }
    return why;
}

int secoc_verify(cmac_ctx_t *key, secoc_rx_t *rx, uint16_t data_id, const uint8_t *payload,
                 const uint8_t trailer[SECOC_TRAILER_BYTES])
{
    if (key == NULL || rx == NULL || payload == NULL || trailer == NULL) {
        return BRAKE_ERR_NULL;
    }
    uint32_t fv = 0u;
    if (!rx->synced || !secoc_fv_rebuild(rx->fv, get_be(trailer, SECOC_FV_TX_BYTES), &fv)) {
        return reject(rx, (int)BRAKE_ERR_CRYPTO_FRESHNESS);
    }
    uint8_t expect[SECOC_TRAILER_BYTES];
    const int rc = secoc_trailer(key, data_id, payload, fv, expect);
    if (rc != (int)BRAKE_OK) {
        return reject(rx, rc);
    }
    if (cmac_tag_equal(&expect[SECOC_FV_TX_BYTES], &trailer[SECOC_FV_TX_BYTES], SECOC_MAC_TX_bits) !=
        (int)BRAKE_OK) {
        return reject(rx, (int)BRAKE_ERR_CRYPTO_MAC);
    }
    rx->fv = fv;
    rx->accepted = add_sat_u32(rx->accepted, 1u);
    rx->reject_run = 0u;
    return BRAKE_OK;
}

/* The answer's authenticator (one block) and its MAC. */
static int sync_mac(cmac_ctx_t *key, uint16_t resp_id, uint16_t data_id, uint32_t fv,
                    const uint8_t nonce[SECOC_NONCE_BYTES], uint8_t mac[CMAC_MAC_BYTES])
{
    uint8_t auth[SECOC_SYNC_AUTH_BYTES];
    put_be(auth, (uint32_t)resp_id, SECOC_DATA_ID_BYTES);
    put_be(&auth[SECOC_DATA_ID_BYTES], (uint32_t)data_id, SECOC_DATA_ID_BYTES);
    put_be(&auth[2u * SECOC_DATA_ID_BYTES], fv, SECOC_FV_BYTES);
    for (uint32_t i = 0u; i < SECOC_NONCE_BYTES; i++) {
        auth[(2u * SECOC_DATA_ID_BYTES) + SECOC_FV_BYTES + i] = nonce[i];
    }
    return cmac_compute(key, auth, SECOC_SYNC_AUTH_BYTES, mac);
}

int secoc_sync_answer(cmac_ctx_t *key, uint16_t resp_id, uint16_t data_id, uint32_t fv,
                      const uint8_t nonce[SECOC_NONCE_BYTES], uint8_t out[SECOC_SYNC_RESP_BYTES])
{
    if (key == NULL || nonce == NULL || out == NULL) {
        return BRAKE_ERR_NULL;
    }
    uint8_t mac[CMAC_MAC_BYTES];
    const int rc = sync_mac(key, resp_id, data_id, fv, nonce, mac);
    if (rc != (int)BRAKE_OK) {
        return rc;
    }
    for (uint32_t i = 0u; i < SECOC_SYNC_RESP_BYTES; i++) {
        out[i] = 0u;
    }
    put_be(out, (uint32_t)data_id, SECOC_DATA_ID_BYTES);
    put_be(&out[SECOC_SYNC_FV_OFFSET], fv, SECOC_FV_BYTES);
    for (uint32_t i = 0u; i < SECOC_SYNC_MAC_BYTES; i++) {
        out[SECOC_SYNC_MAC_OFFSET + i] = mac[i];
    }
    return BRAKE_OK;
}

uint16_t secoc_sync_data_id(const uint8_t answer[SECOC_SYNC_RESP_BYTES])
{
    return (answer == NULL) ? 0u : (uint16_t)get_be(answer, SECOC_DATA_ID_BYTES);
}

int secoc_sync_accept(cmac_ctx_t *key, secoc_rx_t *rx, uint16_t resp_id, const uint8_t nonce[SECOC_NONCE_BYTES],
                      const uint8_t answer[SECOC_SYNC_RESP_BYTES])
{
    if (key == NULL || rx == NULL || nonce == NULL || answer == NULL) {
        return BRAKE_ERR_NULL;
    }
    const uint16_t data_id = secoc_sync_data_id(answer);
    const uint32_t fv = get_be(&answer[SECOC_SYNC_FV_OFFSET], SECOC_FV_BYTES);
    uint8_t mac[CMAC_MAC_BYTES];
    const int rc = sync_mac(key, resp_id, data_id, fv, nonce, mac);
    if (rc != (int)BRAKE_OK) {
        return rc;
    }
    if (cmac_tag_equal(mac, &answer[SECOC_SYNC_MAC_OFFSET], SECOC_SYNC_MAC_BYTES * BITS_PER_BYTE) != (int)BRAKE_OK) {
        return BRAKE_ERR_CRYPTO_MAC;
    }
    if (rx->synced && fv < rx->fv) {
        return BRAKE_ERR_CRYPTO_FRESHNESS;
    }
    secoc_rx_sync(rx, fv);
    return BRAKE_OK;
}
