/* SPDX-License-Identifier: MIT */
/*
 * AES-128 block encryption (FIPS-197), the block cipher under the CMAC of
 * firmware/cmac.h; nothing else calls it. Encryption only: CMAC never
 * decrypts. aes_key_expand() runs once per key (at start-up or key change),
 * aes_encrypt_block() once per 16-byte block; pure integer code on bytes, no
 * state outside aes_ctx_t. The S-box is a table (FIPS-197 section 5.1.1),
 * so the encryption's memory access pattern depends on key and data: see
 * docs/ARCHITECTURE.md for what that means on the target.
 */
#ifndef AES_H
#define AES_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_err.h"

#define AES_BLOCK_BYTES 16u        /* Nb = 4 words of 4 bytes */
#define AES_KEY_BYTES 16u          /* AES-128: Nk = 4 words */
#define AES_ROUNDS 10u             /* Nr for AES-128 */
#define AES_ROUND_KEY_BYTES (AES_BLOCK_BYTES * (AES_ROUNDS + 1u)) /* 44 words of the key schedule */

/* The expanded key of one AES-128 key. Holds key material: wipe it with
 * aes_wipe() when the key is retired. */
typedef struct {
    uint8_t round_key[AES_ROUND_KEY_BYTES]; /* w[0..43] of FIPS-197 5.2, byte 4*i+j = byte j of w[i] */
    bool ready;                             /* set by aes_key_expand(), cleared by aes_wipe() */
} aes_ctx_t;

/* Expand the 16-byte key into ctx (FIPS-197 KeyExpansion). Returns BRAKE_OK
 * or BRAKE_ERR_NULL. */
int aes_key_expand(aes_ctx_t *ctx, const uint8_t key[AES_KEY_BYTES]);

/* Encrypt one 16-byte block in to out with ctx's key (FIPS-197 Cipher); in
 * and out may be the same buffer. Returns BRAKE_OK, BRAKE_ERR_NULL or
 * BRAKE_ERR_CRYPTO_KEY (ctx not expanded). */
int aes_encrypt_block(const aes_ctx_t *ctx, const uint8_t in[AES_BLOCK_BYTES], uint8_t out[AES_BLOCK_BYTES]);

/* Overwrite ctx's key material with zeros and mark it unkeyed. NULL is a no-op. */
void aes_wipe(aes_ctx_t *ctx);

#endif /* AES_H */
