/* SPDX-License-Identifier: MIT */
#include <string.h>

#include "aes.h"
#include "unity.h"

static aes_ctx_t ctx;

void setUp(void)
{
    memset(&ctx, 0, sizeof ctx);
}
void tearDown(void) {}

/* FIPS-197 Appendix C.1 (AES-128). */
static const uint8_t c1_key[16] = {0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07,
                                   0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f};
static const uint8_t c1_plain[16] = {0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77,
                                     0x88, 0x99, 0xaa, 0xbb, 0xcc, 0xdd, 0xee, 0xff};
static const uint8_t c1_cipher[16] = {0x69, 0xc4, 0xe0, 0xd8, 0x6a, 0x7b, 0x04, 0x30,
                                      0xd8, 0xcd, 0xb7, 0x80, 0x70, 0xb4, 0xc5, 0x5a};

/* FIPS-197 Appendix A.1: the key and words w[4] and w[40..43] of its schedule. */
static const uint8_t a1_key[16] = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                   0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};
static const uint8_t a1_w4[4] = {0xa0, 0xfa, 0xfe, 0x17};
static const uint8_t a1_w40_43[16] = {0xd0, 0x14, 0xf9, 0xa8, 0xc9, 0xee, 0x25, 0x89,
                                      0xe1, 0x3f, 0x0c, 0xc8, 0xb6, 0x63, 0x0c, 0xa6};

static void test_aes_encrypt_block_fips197_c1_matches(void)
{
    uint8_t out[16];
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, aes_key_expand(&ctx, c1_key));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, aes_encrypt_block(&ctx, c1_plain, out));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(c1_cipher, out, 16);
}

static void test_aes_encrypt_block_in_place_matches(void)
{
    uint8_t buf[16];
    memcpy(buf, c1_plain, 16);
    (void)aes_key_expand(&ctx, c1_key);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, aes_encrypt_block(&ctx, buf, buf));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(c1_cipher, buf, 16);
}

static void test_aes_key_expand_fips197_a1_schedule_matches(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, aes_key_expand(&ctx, a1_key));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(a1_key, ctx.round_key, 16);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(a1_w4, &ctx.round_key[16], 4);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(a1_w40_43, &ctx.round_key[160], 16);
}

static void test_aes_encrypt_block_unkeyed_returns_err_key(void)
{
    uint8_t out[16] = {0};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, aes_encrypt_block(&ctx, c1_plain, out));
}

static void test_aes_wipe_keyed_zeroes_schedule_and_unkeys(void)
{
    const uint8_t zero[AES_ROUND_KEY_BYTES] = {0};
    uint8_t out[16];
    (void)aes_key_expand(&ctx, c1_key);
    aes_wipe(&ctx);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(zero, ctx.round_key, AES_ROUND_KEY_BYTES);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, aes_encrypt_block(&ctx, c1_plain, out));
    aes_wipe(NULL);
}

static void test_aes_null_arguments_return_err_null(void)
{
    uint8_t out[16];
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, aes_key_expand(NULL, c1_key));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, aes_key_expand(&ctx, NULL));
    (void)aes_key_expand(&ctx, c1_key);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, aes_encrypt_block(NULL, c1_plain, out));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, aes_encrypt_block(&ctx, NULL, out));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, aes_encrypt_block(&ctx, c1_plain, NULL));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_aes_encrypt_block_fips197_c1_matches);
    RUN_TEST(test_aes_encrypt_block_in_place_matches);
    RUN_TEST(test_aes_key_expand_fips197_a1_schedule_matches);
    RUN_TEST(test_aes_encrypt_block_unkeyed_returns_err_key);
    RUN_TEST(test_aes_wipe_keyed_zeroes_schedule_and_unkeys);
    RUN_TEST(test_aes_null_arguments_return_err_null);
    return UNITY_END();
}
