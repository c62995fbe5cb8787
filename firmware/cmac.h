/* SPDX-License-Identifier: MIT */
/*
 * AES-128 CMAC (RFC 4493, NIST SP 800-38B) and its truncated-MAC check, the
 * primitive for authenticating CAN frames in the manner of AUTOSAR SecOC
 * (freshness value and a truncated MAC). A sender or receiver keys one
 * cmac_ctx_t per key with cmac_init() (key expansion and subkeys, once), then
 * per frame calls cmac_compute() (or cmac_start/update/final for a message
 * in pieces) and cmac_verify() on reception, from the application's tick;
 * nothing is read from outside the context. No heap, no float, buffers of
 * fixed size; key material stays in the context until cmac_wipe().
 */
#ifndef CMAC_H
#define CMAC_H

#include <stddef.h>
#include <stdint.h>

#include "aes.h"
#include "brake_err.h"

#define CMAC_MAC_BYTES AES_BLOCK_BYTES /* the untruncated MAC, 128 bits */
/* R_128 of SP 800-38B 5.3 (x^128 + x^7 + x^2 + x + 1): folded into a subkey
 * when the doubled value's top bit falls off. */
#define CMAC_RB 0x87u
#define CMAC_PAD_FIRST 0x80u          /* 10^i padding of an incomplete last block (RFC 4493 2.4) */
/* Truncated MAC lengths accepted, in bits, taken from the MAC's most
 * significant end (SP 800-38B 5.5). 24 bits is the shortest MAC of the
 * AUTOSAR SecOC profiles; SP 800-38B Appendix A says so short a MAC needs a
 * limit on the number of failed verifications, which is the caller's. */
#define CMAC_TAG_MIN_bits 24u
#define CMAC_TAG_MAX_bits 128u

_Static_assert(CMAC_TAG_MAX_bits == (8u * CMAC_MAC_BYTES), "a tag is at most the whole MAC");

/* One key and the message in progress. */
typedef struct {
    aes_ctx_t aes;                 /* the expanded key */
    uint8_t k1[AES_BLOCK_BYTES];   /* subkey for a complete last block */
    uint8_t k2[AES_BLOCK_BYTES];   /* subkey for a padded last block */
    uint8_t x[AES_BLOCK_BYTES];    /* CBC chaining value of the blocks done */
    uint8_t tail[AES_BLOCK_BYTES]; /* message bytes not chained yet: the last block may need a subkey */
    uint8_t tail_len;              /* 0..AES_BLOCK_BYTES bytes used in tail */
} cmac_ctx_t;

/* Key ctx with the 16-byte key (AES key expansion, subkeys K1 and K2 of RFC
 * 4493 2.3) and start a message. Returns BRAKE_OK or BRAKE_ERR_NULL. */
int cmac_init(cmac_ctx_t *ctx, const uint8_t key[AES_KEY_BYTES]);

/* Start a new message with ctx's key, dropping any message in progress.
 * Returns BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_CRYPTO_KEY (not keyed, or
 * tail_len out of range: a corrupted context; as for every call below). */
int cmac_start(cmac_ctx_t *ctx);

/* Append len bytes of msg (msg may be NULL when len is 0) to the message.
 * Returns BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_CRYPTO_KEY. */
int cmac_update(cmac_ctx_t *ctx, const uint8_t *msg, size_t len);

/* Finish the message: its 16-byte MAC into mac; ctx is then started on a new,
 * empty message with the same key. Returns BRAKE_OK, BRAKE_ERR_NULL or
 * BRAKE_ERR_CRYPTO_KEY. */
int cmac_final(cmac_ctx_t *ctx, uint8_t mac[CMAC_MAC_BYTES]);

/* One-shot: the 16-byte MAC of len bytes of msg with ctx's key (any message in
 * progress is dropped). Errors as cmac_update(). */
int cmac_compute(cmac_ctx_t *ctx, const uint8_t *msg, size_t len, uint8_t mac[CMAC_MAC_BYTES]);

/* The first tag_bits bits of mac (CMAC_TAG_MIN_bits..CMAC_TAG_MAX_bits) into
 * tag's first ceil(tag_bits / 8) bytes, unused low bits of the last byte zero.
 * Returns BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_CRYPTO_LENGTH. */
int cmac_truncate(const uint8_t mac[CMAC_MAC_BYTES], uint32_t tag_bits, uint8_t *tag);

/* Whether the first tag_bits bits of a and b (ceil(tag_bits / 8) bytes each)
 * are equal, in a time that depends on tag_bits only. Returns BRAKE_OK (equal),
 * BRAKE_ERR_CRYPTO_MAC, BRAKE_ERR_NULL or BRAKE_ERR_CRYPTO_LENGTH. */
int cmac_tag_equal(const uint8_t *a, const uint8_t *b, uint32_t tag_bits);

/* Check a received tag of tag_bits bits against the MAC of len bytes of msg
 * with ctx's key. Returns BRAKE_OK (authentic), BRAKE_ERR_CRYPTO_MAC,
 * BRAKE_ERR_NULL, BRAKE_ERR_CRYPTO_KEY or BRAKE_ERR_CRYPTO_LENGTH. */
int cmac_verify(cmac_ctx_t *ctx, const uint8_t *msg, size_t len, const uint8_t *tag, uint32_t tag_bits);

/* Overwrite ctx's key, subkeys and message state with zeros; ctx is then
 * unkeyed (BRAKE_ERR_CRYPTO_KEY until the next cmac_init()). NULL is a no-op. */
void cmac_wipe(cmac_ctx_t *ctx);

#endif /* CMAC_H */
