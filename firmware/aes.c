/* SPDX-License-Identifier: MIT */
#include "aes.h"

#include <stddef.h>

/* The state is kept as FIPS-197 lays out input and output: byte r + 4c is
 * row r, column c (section 3.4), so a column is 4 consecutive bytes. */
#define WORD_BYTES 4u
#define KEY_WORDS (AES_KEY_BYTES / WORD_BYTES)                        /* Nk */
#define SCHEDULE_WORDS (AES_ROUND_KEY_BYTES / WORD_BYTES)             /* Nb (Nr + 1) */
#define GF_REDUCE 0x1Bu /* x^8 = x^4 + x^3 + x + 1 in GF(2^8) (FIPS-197 4.2.1) */

_Static_assert(AES_ROUND_KEY_BYTES == 176u, "AES-128 key schedule is 44 words");
_Static_assert((AES_BLOCK_BYTES % WORD_BYTES) == 0u, "block is whole words");

/* SubBytes table, FIPS-197 Figure 7: the multiplicative inverse in GF(2^8)
 * followed by the affine map of section 5.1.1. Checked by the FIPS-197 and
 * RFC 4493 vectors and by the random cross-check against Python cryptography
 * (tests/tools/test_cmac_cross.py). */
static const uint8_t sbox[256] = {
    0x63u, 0x7Cu, 0x77u, 0x7Bu, 0xF2u, 0x6Bu, 0x6Fu, 0xC5u, 0x30u, 0x01u, 0x67u, 0x2Bu, 0xFEu, 0xD7u, 0xABu, 0x76u,
    0xCAu, 0x82u, 0xC9u, 0x7Du, 0xFAu, 0x59u, 0x47u, 0xF0u, 0xADu, 0xD4u, 0xA2u, 0xAFu, 0x9Cu, 0xA4u, 0x72u, 0xC0u,
    0xB7u, 0xFDu, 0x93u, 0x26u, 0x36u, 0x3Fu, 0xF7u, 0xCCu, 0x34u, 0xA5u, 0xE5u, 0xF1u, 0x71u, 0xD8u, 0x31u, 0x15u,
    0x04u, 0xC7u, 0x23u, 0xC3u, 0x18u, 0x96u, 0x05u, 0x9Au, 0x07u, 0x12u, 0x80u, 0xE2u, 0xEBu, 0x27u, 0xB2u, 0x75u,
    0x09u, 0x83u, 0x2Cu, 0x1Au, 0x1Bu, 0x6Eu, 0x5Au, 0xA0u, 0x52u, 0x3Bu, 0xD6u, 0xB3u, 0x29u, 0xE3u, 0x2Fu, 0x84u,
    0x53u, 0xD1u, 0x00u, 0xEDu, 0x20u, 0xFCu, 0xB1u, 0x5Bu, 0x6Au, 0xCBu, 0xBEu, 0x39u, 0x4Au, 0x4Cu, 0x58u, 0xCFu,
    0xD0u, 0xEFu, 0xAAu, 0xFBu, 0x43u, 0x4Du, 0x33u, 0x85u, 0x45u, 0xF9u, 0x02u, 0x7Fu, 0x50u, 0x3Cu, 0x9Fu, 0xA8u,
    0x51u, 0xA3u, 0x40u, 0x8Fu, 0x92u, 0x9Du, 0x38u, 0xF5u, 0xBCu, 0xB6u, 0xDAu, 0x21u, 0x10u, 0xFFu, 0xF3u, 0xD2u,
    0xCDu, 0x0Cu, 0x13u, 0xECu, 0x5Fu, 0x97u, 0x44u, 0x17u, 0xC4u, 0xA7u, 0x7Eu, 0x3Du, 0x64u, 0x5Du, 0x19u, 0x73u,
    0x60u, 0x81u, 0x4Fu, 0xDCu, 0x22u, 0x2Au, 0x90u, 0x88u, 0x46u, 0xEEu, 0xB8u, 0x14u, 0xDEu, 0x5Eu, 0x0Bu, 0xDBu,
    0xE0u, 0x32u, 0x3Au, 0x0Au, 0x49u, 0x06u, 0x24u, 0x5Cu, 0xC2u, 0xD3u, 0xACu, 0x62u, 0x91u, 0x95u, 0xE4u, 0x79u,
    0xE7u, 0xC8u, 0x37u, 0x6Du, 0x8Du, 0xD5u, 0x4Eu, 0xA9u, 0x6Cu, 0x56u, 0xF4u, 0xEAu, 0x65u, 0x7Au, 0xAEu, 0x08u,
    0xBAu, 0x78u, 0x25u, 0x2Eu, 0x1Cu, 0xA6u, 0xB4u, 0xC6u, 0xE8u, 0xDDu, 0x74u, 0x1Fu, 0x4Bu, 0xBDu, 0x8Bu, 0x8Au,
    0x70u, 0x3Eu, 0xB5u, 0x66u, 0x48u, 0x03u, 0xF6u, 0x0Eu, 0x61u, 0x35u, 0x57u, 0xB9u, 0x86u, 0xC1u, 0x1Du, 0x9Eu,
    0xE1u, 0xF8u, 0x98u, 0x11u, 0x69u, 0xD9u, 0x8Eu, 0x94u, 0x9Bu, 0x1Eu, 0x87u, 0xE9u, 0xCEu, 0x55u, 0x28u, 0xDFu,
    0x8Cu, 0xA1u, 0x89u, 0x0Du, 0xBFu, 0xE6u, 0x42u, 0x68u, 0x41u, 0x99u, 0x2Du, 0x0Fu, 0xB0u, 0x54u, 0xBBu, 0x16u,
};

/* Multiply by x in GF(2^8) (FIPS-197 4.2.1 xtime) without a branch on the value. */
static uint8_t xtime(uint8_t a)
{
    const uint32_t hi = ((uint32_t)a >> 7u) & 1u;
    return (uint8_t)((((uint32_t)a << 1u) ^ (hi * GF_REDUCE)) & 0xFFu);
}

static void add_round_key(uint8_t s[AES_BLOCK_BYTES], const uint8_t *rk)
{
    for (uint32_t i = 0u; i < AES_BLOCK_BYTES; i++) {
        s[i] = (uint8_t)(s[i] ^ rk[i]);
    }
}

/* SubBytes and ShiftRows in one pass: row r of column c takes the
 * substituted byte of column (c + r) mod 4 (FIPS-197 5.1.2), i.e. output byte
 * i = r + 4c reads byte shift_src[i] = r + 4 ((c + r) mod 4). */
static void sub_shift(uint8_t s[AES_BLOCK_BYTES])
{
    static const uint8_t shift_src[AES_BLOCK_BYTES] = {0u, 5u, 10u, 15u, 4u, 9u, 14u, 3u,
                                                       8u, 13u, 2u, 7u, 12u, 1u, 6u, 11u};
    uint8_t t[AES_BLOCK_BYTES];
    for (uint32_t i = 0u; i < AES_BLOCK_BYTES; i++) {
        t[i] = sbox[s[shift_src[i]]];
    }
    for (uint32_t i = 0u; i < AES_BLOCK_BYTES; i++) {
        s[i] = t[i];
    }
}

/* MixColumns (FIPS-197 5.1.3): each column times {03}x^3 + {01}x^2 + {01}x + {02}. */
static void mix_columns(uint8_t s[AES_BLOCK_BYTES])
{
    for (uint32_t c = 0u; c < AES_BLOCK_BYTES; c += WORD_BYTES) {
        const uint8_t a0 = s[c];
        const uint8_t a1 = s[c + 1u];
        const uint8_t a2 = s[c + 2u];
        const uint8_t a3 = s[c + 3u];
        const uint8_t all = (uint8_t)(a0 ^ a1 ^ a2 ^ a3);
        /* {02}a_r ^ {03}a_(r+1) ^ a_(r+2) ^ a_(r+3) = a_r ^ all ^ {02}(a_r ^ a_(r+1)) */
        s[c] = (uint8_t)(a0 ^ all ^ xtime((uint8_t)(a0 ^ a1)));
        s[c + 1u] = (uint8_t)(a1 ^ all ^ xtime((uint8_t)(a1 ^ a2)));
        s[c + 2u] = (uint8_t)(a2 ^ all ^ xtime((uint8_t)(a2 ^ a3)));
        s[c + 3u] = (uint8_t)(a3 ^ all ^ xtime((uint8_t)(a3 ^ a0)));
    }
}

int aes_key_expand(aes_ctx_t *ctx, const uint8_t key[AES_KEY_BYTES])
{
    /* Rcon[i] = x^(i-1) in GF(2^8), i = 1..10 (FIPS-197 5.2); index 0 unused. */
    static const uint8_t rcon[AES_ROUNDS + 1u] = {0x00u, 0x01u, 0x02u, 0x04u, 0x08u, 0x10u,
                                                  0x20u, 0x40u, 0x80u, 0x1Bu, 0x36u};
    if ((ctx == NULL) || (key == NULL)) {
        return BRAKE_ERR_NULL;
    }
    uint8_t *w = ctx->round_key;
    for (uint32_t i = 0u; i < AES_KEY_BYTES; i++) {
        w[i] = key[i];
    }
    for (uint32_t i = KEY_WORDS; i < SCHEDULE_WORDS; i++) {
        const uint8_t *prev = &w[WORD_BYTES * (i - 1u)];
        uint8_t temp[WORD_BYTES] = {prev[0], prev[1], prev[2], prev[3]};
        if ((i % KEY_WORDS) == 0u) {
            /* SubWord(RotWord(temp)) xor Rcon[i / Nk] */
            const uint8_t first = temp[0];
            temp[0] = (uint8_t)(sbox[temp[1]] ^ rcon[i / KEY_WORDS]);
            temp[1] = sbox[temp[2]];
            temp[2] = sbox[temp[3]];
            temp[3] = sbox[first];
        }
        for (uint32_t j = 0u; j < WORD_BYTES; j++) {
            w[(WORD_BYTES * i) + j] = (uint8_t)(w[(WORD_BYTES * (i - KEY_WORDS)) + j] ^ temp[j]);
        }
    }
    ctx->ready = true;
    return BRAKE_OK;
}

int aes_encrypt_block(const aes_ctx_t *ctx, const uint8_t in[AES_BLOCK_BYTES], uint8_t out[AES_BLOCK_BYTES])
{
    if ((ctx == NULL) || (in == NULL) || (out == NULL)) {
        return BRAKE_ERR_NULL;
    }
    if (!ctx->ready) {
        return BRAKE_ERR_CRYPTO_KEY;
    }
    uint8_t s[AES_BLOCK_BYTES];
    for (uint32_t i = 0u; i < AES_BLOCK_BYTES; i++) {
        s[i] = in[i];
    }
    add_round_key(s, ctx->round_key);
    for (uint32_t round = 1u; round < AES_ROUNDS; round++) {
        sub_shift(s);
        mix_columns(s);
        add_round_key(s, &ctx->round_key[AES_BLOCK_BYTES * round]);
    }
    sub_shift(s);
    add_round_key(s, &ctx->round_key[AES_BLOCK_BYTES * AES_ROUNDS]);
    for (uint32_t i = 0u; i < AES_BLOCK_BYTES; i++) {
        out[i] = s[i];
    }
    return BRAKE_OK;
}

void aes_wipe(aes_ctx_t *ctx)
{
    if (ctx == NULL) {
        return;
    }
    /* Through a volatile pointer: the stores must happen even though the
     * compiler sees no later read. */
    volatile uint8_t *p = ctx->round_key;
    for (uint32_t i = 0u; i < AES_ROUND_KEY_BYTES; i++) {
        p[i] = 0u;
    }
    ctx->ready = false;
}
