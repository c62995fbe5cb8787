/* SPDX-License-Identifier: MIT */
#include <string.h>

#include "cmac.h"
#include "unity.h"

static cmac_ctx_t ctx;

/* RFC 4493 section 4: key, subkeys, the 64-byte message (examples 1-4 MAC
 * its first 0, 16, 40 and 64 bytes) and the four MACs. */
static const uint8_t key[16] = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};
static const uint8_t k1[16] = {0xfb, 0xee, 0xd6, 0x18, 0x35, 0x71, 0x33, 0x66,
                               0x7c, 0x85, 0xe0, 0x8f, 0x72, 0x36, 0xa8, 0xde};
static const uint8_t k2[16] = {0xf7, 0xdd, 0xac, 0x30, 0x6a, 0xe2, 0x66, 0xcc,
                               0xf9, 0x0b, 0xc1, 0x1e, 0xe4, 0x6d, 0x51, 0x3b};
static const uint8_t msg[64] = {
    0x6b, 0xc1, 0xbe, 0xe2, 0x2e, 0x40, 0x9f, 0x96, 0xe9, 0x3d, 0x7e, 0x11, 0x73, 0x93, 0x17, 0x2a,
    0xae, 0x2d, 0x8a, 0x57, 0x1e, 0x03, 0xac, 0x9c, 0x9e, 0xb7, 0x6f, 0xac, 0x45, 0xaf, 0x8e, 0x51,
    0x30, 0xc8, 0x1c, 0x46, 0xa3, 0x5c, 0xe4, 0x11, 0xe5, 0xfb, 0xc1, 0x19, 0x1a, 0x0a, 0x52, 0xef,
    0xf6, 0x9f, 0x24, 0x45, 0xdf, 0x4f, 0x9b, 0x17, 0xad, 0x2b, 0x41, 0x7b, 0xe6, 0x6c, 0x37, 0x10};
static const uint8_t mac0[16] = {0xbb, 0x1d, 0x69, 0x29, 0xe9, 0x59, 0x37, 0x28,
                                 0x7f, 0xa3, 0x7d, 0x12, 0x9b, 0x75, 0x67, 0x46};
static const uint8_t mac16[16] = {0x07, 0x0a, 0x16, 0xb4, 0x6b, 0x4d, 0x41, 0x44,
                                  0xf7, 0x9b, 0xdd, 0x9d, 0xd0, 0x4a, 0x28, 0x7c};
static const uint8_t mac40[16] = {0xdf, 0xa6, 0x67, 0x47, 0xde, 0x9a, 0xe6, 0x30,
                                  0x30, 0xca, 0x32, 0x61, 0x14, 0x97, 0xc8, 0x27};
static const uint8_t mac64[16] = {0x51, 0xf0, 0xbe, 0xbf, 0x7e, 0x3b, 0x9d, 0x92,
                                  0xfc, 0x49, 0x74, 0x17, 0x79, 0x36, 0x3c, 0xfe};

void setUp(void)
{
    memset(&ctx, 0, sizeof ctx);
    (void)cmac_init(&ctx, key);
}
void tearDown(void) {}

static void test_cmac_init_rfc4493_key_subkeys_match(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_init(&ctx, key));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(k1, ctx.k1, 16);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(k2, ctx.k2, 16);
}

static void check_one_shot(size_t len, const uint8_t expected[16])
{
    uint8_t mac[16];
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_compute(&ctx, msg, len, mac));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(expected, mac, 16);
}

static void test_cmac_compute_rfc4493_example1_empty_matches(void)
{
    uint8_t mac[16];
    check_one_shot(0u, mac0);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_compute(&ctx, NULL, 0u, mac));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(mac0, mac, 16);
}

static void test_cmac_compute_rfc4493_example2_16_bytes_matches(void)
{
    check_one_shot(16u, mac16);
}

static void test_cmac_compute_rfc4493_example3_40_bytes_matches(void)
{
    check_one_shot(40u, mac40);
}

static void test_cmac_compute_rfc4493_example4_64_bytes_matches(void)
{
    check_one_shot(64u, mac64);
}

/* Every length 0..64 and every split point: the pieces give the one-shot MAC,
 * whether a piece ends on a block boundary or not. */
static void test_cmac_update_any_split_equals_one_shot(void)
{
    for (size_t len = 0u; len <= sizeof msg; len++) {
        uint8_t whole[16];
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_compute(&ctx, msg, len, whole));
        for (size_t cut = 0u; cut <= len; cut++) {
            uint8_t parts[16];
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_start(&ctx));
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_update(&ctx, msg, cut));
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_update(&ctx, &msg[cut], len - cut));
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_final(&ctx, parts));
            TEST_ASSERT_EQUAL_HEX8_ARRAY(whole, parts, 16);
        }
    }
}

static void test_cmac_update_byte_by_byte_rfc4493_example4_matches(void)
{
    uint8_t mac[16];
    for (size_t i = 0u; i < sizeof msg; i++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_update(&ctx, &msg[i], 1u));
    }
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_update(&ctx, NULL, 0u));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_final(&ctx, mac));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(mac64, mac, 16);
}

static void test_cmac_final_then_next_message_starts_empty(void)
{
    uint8_t mac[16];
    (void)cmac_update(&ctx, msg, 40u);
    (void)cmac_final(&ctx, mac);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(mac40, mac, 16);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_final(&ctx, mac));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(mac0, mac, 16);
    (void)cmac_update(&ctx, msg, 16u);
    (void)cmac_final(&ctx, mac);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(mac16, mac, 16);
}

static void test_cmac_start_message_in_progress_dropped(void)
{
    uint8_t mac[16];
    (void)cmac_update(&ctx, msg, 23u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_start(&ctx));
    (void)cmac_update(&ctx, msg, 16u);
    (void)cmac_final(&ctx, mac);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(mac16, mac, 16);
}

static void test_cmac_truncate_24_bits_first_three_bytes(void)
{
    uint8_t tag[16];
    memset(tag, 0xA5, sizeof tag);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_truncate(mac64, 24u, tag));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(mac64, tag, 3);
    TEST_ASSERT_EQUAL_HEX8(0xA5, tag[3]);
}

static void test_cmac_truncate_28_bits_low_nibble_cleared(void)
{
    uint8_t tag[4];
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_truncate(mac64, 28u, tag));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(mac64, tag, 3);
    TEST_ASSERT_EQUAL_HEX8(0xb0u, tag[3]); /* 0xbf, top 4 bits */
}

static void test_cmac_truncate_128_bits_whole_mac(void)
{
    uint8_t tag[16];
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_truncate(mac64, 128u, tag));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(mac64, tag, 16);
}

static void test_cmac_truncate_length_out_of_range_returns_err_length(void)
{
    uint8_t tag[17] = {0};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_LENGTH, cmac_truncate(mac64, 0u, tag));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_LENGTH, cmac_truncate(mac64, CMAC_TAG_MIN_bits - 1u, tag));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_LENGTH, cmac_truncate(mac64, CMAC_TAG_MAX_bits + 1u, tag));
    TEST_ASSERT_EQUAL_HEX8(0x00u, tag[0]);
}

static void test_cmac_tag_equal_same_tag_returns_ok(void)
{
    for (uint32_t bits = CMAC_TAG_MIN_bits; bits <= CMAC_TAG_MAX_bits; bits++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_tag_equal(mac64, mac64, bits));
    }
}

/* Each bit inside the tag counts, none after it does. */
static void test_cmac_tag_equal_one_bit_flipped_mismatch_only_inside_tag(void)
{
    const uint32_t lengths[] = {24u, 28u, 64u, 127u, 128u};
    for (size_t k = 0u; k < sizeof lengths / sizeof lengths[0]; k++) {
        const uint32_t bits = lengths[k];
        for (uint32_t bit = 0u; bit < 128u; bit++) {
            uint8_t other[16];
            memcpy(other, mac64, 16);
            other[bit / 8u] ^= (uint8_t)(0x80u >> (bit % 8u));
            const int expected = (bit < bits) ? BRAKE_ERR_CRYPTO_MAC : BRAKE_OK;
            TEST_ASSERT_EQUAL_INT(expected, cmac_tag_equal(mac64, other, bits));
            TEST_ASSERT_EQUAL_INT(expected, cmac_tag_equal(other, mac64, bits));
        }
    }
}

static void test_cmac_tag_equal_length_out_of_range_returns_err_length(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_LENGTH, cmac_tag_equal(mac64, mac64, CMAC_TAG_MIN_bits - 1u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_LENGTH, cmac_tag_equal(mac64, mac64, CMAC_TAG_MAX_bits + 1u));
}

static void test_cmac_verify_rfc4493_truncated_tag_returns_ok(void)
{
    uint8_t tag[8];
    (void)cmac_truncate(mac40, 64u, tag);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_verify(&ctx, msg, 40u, tag, 64u));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_verify(&ctx, msg, 64u, mac64, 128u));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_verify(&ctx, NULL, 0u, mac0, 24u));
}

static void test_cmac_verify_changed_message_returns_err_mac(void)
{
    uint8_t m[40];
    memcpy(m, msg, sizeof m);
    m[39] ^= 0x01u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, cmac_verify(&ctx, m, 40u, mac40, 64u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, cmac_verify(&ctx, msg, 39u, mac40, 64u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, cmac_verify(&ctx, msg, 16u, mac40, 24u));
}

static void test_cmac_verify_changed_tag_returns_err_mac(void)
{
    uint8_t tag[3];
    (void)cmac_truncate(mac16, 24u, tag);
    tag[2] ^= 0x01u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, cmac_verify(&ctx, msg, 16u, tag, 24u));
}

static void test_cmac_verify_other_key_returns_err_mac(void)
{
    uint8_t other_key[16];
    memcpy(other_key, key, sizeof other_key);
    other_key[0] ^= 0x80u;
    (void)cmac_init(&ctx, other_key);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, cmac_verify(&ctx, msg, 64u, mac64, 128u));
}

static void test_cmac_verify_length_out_of_range_returns_err_length(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_LENGTH, cmac_verify(&ctx, msg, 64u, mac64, 16u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_LENGTH, cmac_verify(&ctx, msg, 64u, mac64, 129u));
}

static void test_cmac_wipe_keyed_zeroes_keys_and_unkeys(void)
{
    const uint8_t zero[AES_ROUND_KEY_BYTES] = {0};
    uint8_t mac[16];
    (void)cmac_update(&ctx, msg, 20u);
    cmac_wipe(&ctx);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(zero, ctx.aes.round_key, AES_ROUND_KEY_BYTES);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(zero, ctx.k1, 16);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(zero, ctx.k2, 16);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(zero, ctx.x, 16);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(zero, ctx.tail, 16);
    TEST_ASSERT_EQUAL_UINT8(0u, ctx.tail_len);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, cmac_start(&ctx));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, cmac_update(&ctx, msg, 1u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, cmac_final(&ctx, mac));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, cmac_compute(&ctx, msg, 1u, mac));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, cmac_verify(&ctx, msg, 64u, mac64, 128u));
    cmac_wipe(NULL);
}

static void test_cmac_unkeyed_context_returns_err_key(void)
{
    static cmac_ctx_t fresh; /* zero, as a static context is before cmac_init() */
    uint8_t mac[16];
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, cmac_compute(&fresh, msg, 16u, mac));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, cmac_update(&fresh, msg, 16u));
}

static void test_cmac_update_tail_len_out_of_range_returns_err_key(void)
{
    uint8_t mac[16];
    ctx.tail_len = AES_BLOCK_BYTES + 1u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, cmac_update(&ctx, msg, 1u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, cmac_final(&ctx, mac));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, cmac_start(&ctx));
    ctx.tail_len = AES_BLOCK_BYTES;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_start(&ctx));
}

static void test_cmac_null_arguments_return_err_null(void)
{
    uint8_t mac[16];
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_init(NULL, key));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_init(&ctx, NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_start(NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_update(NULL, msg, 1u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_update(&ctx, NULL, 1u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_final(NULL, mac));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_final(&ctx, NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_compute(NULL, msg, 1u, mac));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_compute(&ctx, msg, 1u, NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_compute(&ctx, NULL, 1u, mac));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_truncate(NULL, 24u, mac));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_truncate(mac64, 24u, NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_tag_equal(NULL, mac64, 24u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_tag_equal(mac64, NULL, 24u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_verify(NULL, msg, 16u, mac16, 128u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_verify(&ctx, msg, 16u, NULL, 128u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, cmac_verify(&ctx, NULL, 16u, mac16, 128u));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_cmac_init_rfc4493_key_subkeys_match);
    RUN_TEST(test_cmac_compute_rfc4493_example1_empty_matches);
    RUN_TEST(test_cmac_compute_rfc4493_example2_16_bytes_matches);
    RUN_TEST(test_cmac_compute_rfc4493_example3_40_bytes_matches);
    RUN_TEST(test_cmac_compute_rfc4493_example4_64_bytes_matches);
    RUN_TEST(test_cmac_update_any_split_equals_one_shot);
    RUN_TEST(test_cmac_update_byte_by_byte_rfc4493_example4_matches);
    RUN_TEST(test_cmac_final_then_next_message_starts_empty);
    RUN_TEST(test_cmac_start_message_in_progress_dropped);
    RUN_TEST(test_cmac_truncate_24_bits_first_three_bytes);
    RUN_TEST(test_cmac_truncate_28_bits_low_nibble_cleared);
    RUN_TEST(test_cmac_truncate_128_bits_whole_mac);
    RUN_TEST(test_cmac_truncate_length_out_of_range_returns_err_length);
    RUN_TEST(test_cmac_tag_equal_same_tag_returns_ok);
    RUN_TEST(test_cmac_tag_equal_one_bit_flipped_mismatch_only_inside_tag);
    RUN_TEST(test_cmac_tag_equal_length_out_of_range_returns_err_length);
    RUN_TEST(test_cmac_verify_rfc4493_truncated_tag_returns_ok);
    RUN_TEST(test_cmac_verify_changed_message_returns_err_mac);
    RUN_TEST(test_cmac_verify_changed_tag_returns_err_mac);
    RUN_TEST(test_cmac_verify_other_key_returns_err_mac);
    RUN_TEST(test_cmac_verify_length_out_of_range_returns_err_length);
    RUN_TEST(test_cmac_wipe_keyed_zeroes_keys_and_unkeys);
    RUN_TEST(test_cmac_unkeyed_context_returns_err_key);
    RUN_TEST(test_cmac_update_tail_len_out_of_range_returns_err_key);
    RUN_TEST(test_cmac_null_arguments_return_err_null);
    return UNITY_END();
}
