/* SPDX-License-Identifier: MIT */
#include "cmac.h"

#define BITS_PER_BYTE 8u

/* Overwrite n bytes with zeros through a volatile pointer, so that a buffer
 * going out of scope is still cleared. */
static void wipe(uint8_t *p, size_t n)
{
    volatile uint8_t *v = p;
    for (size_t i = 0u; i < n; i++) {
        v[i] = 0u;
    }
}

/* out = in * x in GF(2^128) (SP 800-38B 6.1): a 1-bit left shift of the
 * big-endian block, with R_128 folded in when the top bit falls off; the
 * fold is a mask, not a branch, as in is secret. */
static void dbl(const uint8_t in[AES_BLOCK_BYTES], uint8_t out[AES_BLOCK_BYTES])
{
    const uint32_t msb = ((uint32_t)in[0] >> 7u) & 1u;
    for (uint32_t i = 0u; i < (AES_BLOCK_BYTES - 1u); i++) {
        out[i] = (uint8_t)((((uint32_t)in[i] << 1u) | ((uint32_t)in[i + 1u] >> 7u)) & 0xFFu);
    }
    out[AES_BLOCK_BYTES - 1u] =
        (uint8_t)(((((uint32_t)in[AES_BLOCK_BYTES - 1u] << 1u) & 0xFFu) ^ (msb * CMAC_RB)) & 0xFFu);
}

static void xor_into(uint8_t dst[AES_BLOCK_BYTES], const uint8_t src[AES_BLOCK_BYTES])
{
    for (uint32_t i = 0u; i < AES_BLOCK_BYTES; i++) {
        dst[i] = (uint8_t)(dst[i] ^ src[i]);
    }
}

/* Keyed, and tail_len in range: a context overwritten by a stray write must
 * not make cmac_update / cmac_final index past tail. */
static bool usable(const cmac_ctx_t *ctx)
{
    return ctx->aes.ready && (ctx->tail_len <= AES_BLOCK_BYTES);
}

static void reset_message(cmac_ctx_t *ctx)
{
    wipe(ctx->x, sizeof ctx->x);
    wipe(ctx->tail, sizeof ctx->tail);
    ctx->tail_len = 0u;
}

int cmac_init(cmac_ctx_t *ctx, const uint8_t key[AES_KEY_BYTES])
{
    if ((ctx == NULL) || (key == NULL)) {
        return BRAKE_ERR_NULL;
    }
    (void)aes_key_expand(&ctx->aes, key);
    /* L = AES-128(K, 0^128); K1 = L * x; K2 = K1 * x (RFC 4493 2.3). */
    uint8_t l[AES_BLOCK_BYTES];
    for (uint32_t i = 0u; i < AES_BLOCK_BYTES; i++) {
        l[i] = 0u;
    }
    (void)aes_encrypt_block(&ctx->aes, l, l);
    dbl(l, ctx->k1);
    dbl(ctx->k1, ctx->k2);
    wipe(l, sizeof l);
    reset_message(ctx);
    return BRAKE_OK;
}

int cmac_start(cmac_ctx_t *ctx)
{
    if (ctx == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (!usable(ctx)) {
        return BRAKE_ERR_CRYPTO_KEY;
    }
    reset_message(ctx);
    return BRAKE_OK;
}

int cmac_update(cmac_ctx_t *ctx, const uint8_t *msg, size_t len)
{
    if ((ctx == NULL) || ((msg == NULL) && (len > 0u))) {
        return BRAKE_ERR_NULL;
    }
    if (!usable(ctx)) {
        return BRAKE_ERR_CRYPTO_KEY;
    }
    for (size_t i = 0u; i < len; i++) {
        /* A full tail is chained only once a further byte shows it is not
         * the last block. */
        if (ctx->tail_len == AES_BLOCK_BYTES) {
            xor_into(ctx->x, ctx->tail);
            (void)aes_encrypt_block(&ctx->aes, ctx->x, ctx->x);
            ctx->tail_len = 0u;
        }
        ctx->tail[ctx->tail_len] = msg[i];
        ctx->tail_len++;
    }
    return BRAKE_OK;
}

int cmac_final(cmac_ctx_t *ctx, uint8_t mac[CMAC_MAC_BYTES])
{
    if ((ctx == NULL) || (mac == NULL)) {
        return BRAKE_ERR_NULL;
    }
    if (!usable(ctx)) {
        return BRAKE_ERR_CRYPTO_KEY;
    }
    /* RFC 4493 2.4 steps 3-6: a complete last block takes K1; an incomplete
     * one (also the empty message's) is padded with 10^i and takes K2. */
    if (ctx->tail_len == AES_BLOCK_BYTES) {
        xor_into(ctx->tail, ctx->k1);
    } else {
        ctx->tail[ctx->tail_len] = CMAC_PAD_FIRST;
        for (uint32_t i = (uint32_t)ctx->tail_len + 1u; i < AES_BLOCK_BYTES; i++) {
            ctx->tail[i] = 0u;
        }
        xor_into(ctx->tail, ctx->k2);
    }
    xor_into(ctx->x, ctx->tail);
    (void)aes_encrypt_block(&ctx->aes, ctx->x, mac);
    reset_message(ctx);
    return BRAKE_OK;
}

int cmac_compute(cmac_ctx_t *ctx, const uint8_t *msg, size_t len, uint8_t mac[CMAC_MAC_BYTES])
{
    if (mac == NULL) {
        return BRAKE_ERR_NULL;
    }
    int rc = cmac_start(ctx);
    if (rc == (int)BRAKE_OK) {
        rc = cmac_update(ctx, msg, len);
    }
    if (rc == (int)BRAKE_OK) {
        rc = cmac_final(ctx, mac);
    }
    return rc;
}

static bool tag_bits_ok(uint32_t tag_bits)
{
    return (tag_bits >= CMAC_TAG_MIN_bits) && (tag_bits <= CMAC_TAG_MAX_bits);
}

/* Bytes of a tag of tag_bits bits, and the mask of its last byte's used bits
 * (the most significant tag_bits - 8 (bytes - 1) of them). */
static uint32_t tag_bytes(uint32_t tag_bits)
{
    return (tag_bits + (BITS_PER_BYTE - 1u)) / BITS_PER_BYTE;
}
static uint8_t last_mask(uint32_t tag_bits)
{
    const uint32_t used = tag_bits - (BITS_PER_BYTE * (tag_bytes(tag_bits) - 1u)); /* 1..8 */
    return (uint8_t)((0xFFu << (BITS_PER_BYTE - used)) & 0xFFu);
}

int cmac_truncate(const uint8_t mac[CMAC_MAC_BYTES], uint32_t tag_bits, uint8_t *tag)
{
    if ((mac == NULL) || (tag == NULL)) {
        return BRAKE_ERR_NULL;
    }
    if (!tag_bits_ok(tag_bits)) {
        return BRAKE_ERR_CRYPTO_LENGTH;
    }
    const uint32_t n = tag_bytes(tag_bits);
    for (uint32_t i = 0u; i < (n - 1u); i++) {
        tag[i] = mac[i];
    }
    tag[n - 1u] = (uint8_t)(mac[n - 1u] & last_mask(tag_bits));
    return BRAKE_OK;
}

int cmac_tag_equal(const uint8_t *a, const uint8_t *b, uint32_t tag_bits)
{
    if ((a == NULL) || (b == NULL)) {
        return BRAKE_ERR_NULL;
    }
    if (!tag_bits_ok(tag_bits)) {
        return BRAKE_ERR_CRYPTO_LENGTH;
    }
    /* Every byte is looked at and the differences are OR-ed: no early exit
     * tells a forger how many leading bytes were right. */
    const uint32_t n = tag_bytes(tag_bits);
    uint32_t diff = 0u;
    for (uint32_t i = 0u; i < (n - 1u); i++) {
        diff |= (uint32_t)a[i] ^ (uint32_t)b[i];
    }
    diff |= ((uint32_t)a[n - 1u] ^ (uint32_t)b[n - 1u]) & (uint32_t)last_mask(tag_bits);
    return (diff == 0u) ? (int)BRAKE_OK : (int)BRAKE_ERR_CRYPTO_MAC;
}

int cmac_verify(cmac_ctx_t *ctx, const uint8_t *msg, size_t len, const uint8_t *tag, uint32_t tag_bits)
{
    if (tag == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (!tag_bits_ok(tag_bits)) {
        return BRAKE_ERR_CRYPTO_LENGTH;
    }
    uint8_t mac[CMAC_MAC_BYTES];
    int rc = cmac_compute(ctx, msg, len, mac);
    if (rc == (int)BRAKE_OK) {
        rc = cmac_tag_equal(mac, tag, tag_bits);
    }
    wipe(mac, sizeof mac);
    return rc;
}

void cmac_wipe(cmac_ctx_t *ctx)
{
    if (ctx == NULL) {
        return;
    }
    aes_wipe(&ctx->aes);
    wipe(ctx->k1, sizeof ctx->k1);
    wipe(ctx->k2, sizeof ctx->k2);
    reset_message(ctx);
}
