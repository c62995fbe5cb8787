/* SPDX-License-Identifier: MIT */
#include <string.h>

#include "secoc.h"
#include "unity.h"

static cmac_ctx_t key;
static cmac_ctx_t other_key;
static secoc_tx_t tx;
static secoc_rx_t rx;

/* RFC 4493's example key; a DRIVER_DEMAND-like payload. */
static const uint8_t key_bytes[16] = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                      0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};
static const uint8_t other_bytes[16] = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                        0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3d};
static const uint8_t payload[SECOC_PAYLOAD_BYTES] = {0x5a, 0x13, 0xe8, 0x03, 0x20, 0x4e, 0x00, 0x10};

#define ID_DEMAND 0x080u
#define ID_HYD_PRESSURE 0x213u

void setUp(void)
{
    (void)cmac_init(&key, key_bytes);
    (void)cmac_init(&other_key, other_bytes);
    memset(&tx, 0, sizeof tx);
    memset(&rx, 0, sizeof rx);
}
void tearDown(void) {}

/* Expected trailers computed independently with Python cryptography 51.0.1
 * (CMAC over the 2-byte ID, the payload and the 4-byte FV, big-endian; FV low
 * 16 bits, then the MAC's first 6 bytes). */
static void test_secoc_trailer_known_answers_match_python_cryptography(void)
{
    static const struct {
        uint16_t id;
        uint32_t fv;
        uint8_t trailer[SECOC_TRAILER_BYTES];
    } cases[] = {
        {ID_DEMAND, 0x00000001u, {0x00, 0x01, 0x5f, 0xcc, 0xc6, 0x76, 0x84, 0x55}},
        {ID_DEMAND, 0x0001ffffu, {0xff, 0xff, 0x1e, 0x49, 0xc7, 0xf7, 0x4b, 0x00}},
        {ID_HYD_PRESSURE, 0xfffffffeu, {0xff, 0xfe, 0xb6, 0x85, 0x53, 0xd8, 0x61, 0xb5}},
    };
    for (size_t i = 0u; i < sizeof cases / sizeof cases[0]; i++) {
        uint8_t t[SECOC_TRAILER_BYTES];
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_trailer(&key, cases[i].id, payload, cases[i].fv, t));
        TEST_ASSERT_EQUAL_HEX8_ARRAY(cases[i].trailer, t, SECOC_TRAILER_BYTES);
    }
}

static void test_secoc_fv_rebuild_low_bits_above_last_smallest_value(void)
{
    uint32_t fv = 0u;
    TEST_ASSERT_TRUE(secoc_fv_rebuild(0x00010005u, 0x0006u, &fv));
    TEST_ASSERT_EQUAL_HEX32(0x00010006u, fv);
    /* The same or lower low bits: the next 2^16 block. */
    TEST_ASSERT_TRUE(secoc_fv_rebuild(0x00010005u, 0x0005u, &fv));
    TEST_ASSERT_EQUAL_HEX32(0x00020005u, fv);
    TEST_ASSERT_TRUE(secoc_fv_rebuild(0x0001ffffu, 0x0000u, &fv));
    TEST_ASSERT_EQUAL_HEX32(0x00020000u, fv);
    /* 65 535 frames lost in a row: still rebuilt. */
    TEST_ASSERT_TRUE(secoc_fv_rebuild(0x00010005u, 0x0004u, &fv));
    TEST_ASSERT_EQUAL_HEX32(0x00020004u, fv);
}

static void test_secoc_fv_rebuild_beyond_fv_max_returns_false_untouched(void)
{
    uint32_t fv = 7u;
    TEST_ASSERT_FALSE(secoc_fv_rebuild(0xffff0005u, 0x0005u, &fv));
    TEST_ASSERT_EQUAL_UINT32(7u, fv);
    TEST_ASSERT_FALSE(secoc_fv_rebuild(SECOC_FV_MAX, 0xffffu, &fv));
    TEST_ASSERT_TRUE(secoc_fv_rebuild(0xfffffffeu, 0xffffu, &fv));
    TEST_ASSERT_EQUAL_HEX32(SECOC_FV_MAX, fv);
    TEST_ASSERT_FALSE(secoc_fv_rebuild(1u, 2u, NULL));
}

static void test_secoc_protect_verify_round_trip_accepts_and_advances(void)
{
    secoc_tx_sync(&tx, 41u);
    secoc_rx_sync(&rx, 41u);
    for (uint32_t k = 1u; k <= 5u; k++) {
        uint8_t t[SECOC_TRAILER_BYTES];
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_protect(&key, &tx, ID_DEMAND, payload, t));
        TEST_ASSERT_EQUAL_UINT32(41u + k, tx.fv);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
        TEST_ASSERT_EQUAL_UINT32(41u + k, rx.fv);
    }
    TEST_ASSERT_EQUAL_UINT32(5u, rx.accepted);
    TEST_ASSERT_EQUAL_UINT32(0u, rx.rejected);
}

/* Authenticate the next frame; rx must then accept it. */
static void send(uint8_t t[SECOC_TRAILER_BYTES])
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_protect(&key, &tx, ID_DEMAND, payload, t));
}

static void test_secoc_verify_forgeries_rejected_counted_genuine_goes_on(void)
{
    secoc_tx_sync(&tx, 100u);
    secoc_rx_sync(&rx, 100u);
    uint8_t t[SECOC_TRAILER_BYTES];
    send(t);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
    /* A wrong key, no key (a guessed MAC of zeros), another message's ID, a
     * flipped payload bit and a flipped MAC bit: all rejected, L stays. */
    uint8_t forged[SECOC_TRAILER_BYTES];
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_trailer(&other_key, ID_DEMAND, payload, 102u, forged));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_verify(&key, &rx, ID_DEMAND, payload, forged));
    const uint8_t zeros[SECOC_TRAILER_BYTES] = {0x00, 0x66, 0, 0, 0, 0, 0, 0};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_verify(&key, &rx, ID_DEMAND, payload, zeros));
    uint8_t next[SECOC_TRAILER_BYTES];
    send(next);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_verify(&key, &rx, ID_HYD_PRESSURE, payload, next));
    uint8_t p[SECOC_PAYLOAD_BYTES];
    memcpy(p, payload, sizeof p);
    p[3] ^= 0x10u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_verify(&key, &rx, ID_DEMAND, p, next));
    uint8_t bad[SECOC_TRAILER_BYTES];
    memcpy(bad, next, sizeof bad);
    bad[SECOC_TRAILER_BYTES - 1u] ^= 0x01u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_verify(&key, &rx, ID_DEMAND, payload, bad));
    TEST_ASSERT_EQUAL_UINT32(101u, rx.fv);
    TEST_ASSERT_EQUAL_UINT32(5u, rx.rejected);
    TEST_ASSERT_EQUAL_UINT16(5u, rx.reject_run);
    /* The genuine frame after them is accepted: freshness was not desynchronised. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_verify(&key, &rx, ID_DEMAND, payload, next));
    TEST_ASSERT_EQUAL_UINT32(102u, rx.fv);
    TEST_ASSERT_EQUAL_UINT16(0u, rx.reject_run);
}

static void test_secoc_verify_replays_rejected_recent_and_old(void)
{
    secoc_tx_sync(&tx, 0u);
    secoc_rx_sync(&rx, 0u);
    uint8_t first[SECOC_TRAILER_BYTES];
    send(first);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_verify(&key, &rx, ID_DEMAND, payload, first));
    /* The same frame again. */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_verify(&key, &rx, ID_DEMAND, payload, first));
    /* Recorded, then replayed after 70 000 newer frames were received (past
     * one 2^16 block, so its low bits rebuild to a value above L, not its own). */
    uint8_t t[SECOC_TRAILER_BYTES];
    for (uint32_t k = 0u; k < 70000u; k++) {
        send(t);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
    }
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_verify(&key, &rx, ID_DEMAND, payload, first));
    TEST_ASSERT_EQUAL_UINT32(70001u, rx.fv);
    TEST_ASSERT_EQUAL_UINT32(2u, rx.rejected);
    send(t);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
}

static void test_secoc_verify_lost_frames_up_to_65535_tolerated(void)
{
    secoc_tx_sync(&tx, 7u);
    secoc_rx_sync(&rx, 7u);
    uint8_t t[SECOC_TRAILER_BYTES];
    for (uint32_t k = 0u; k < 65535u; k++) {
        send(t); /* never received */
    }
    send(t);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_UINT32(7u + 65536u, rx.fv);
    /* 65 536 lost in a row: the low bits wrap onto the last accepted ones, and
     * the frame is rejected (the receiver then needs a new synchronisation). */
    for (uint32_t k = 0u; k < 65536u; k++) {
        send(t);
    }
    send(t);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
}

static void test_secoc_verify_unsynchronised_rejects_then_sync_accepts(void)
{
    secoc_tx_sync(&tx, 500u);
    uint8_t t[SECOC_TRAILER_BYTES];
    send(t);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_FRESHNESS, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_UINT32(1u, rx.rejected);
    secoc_rx_sync(&rx, 500u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_UINT32(1u, rx.rejected);
    TEST_ASSERT_EQUAL_UINT32(1u, rx.accepted);
}

static void test_secoc_protect_unsynchronised_or_exhausted_returns_err_freshness(void)
{
    uint8_t t[SECOC_TRAILER_BYTES] = {0};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_FRESHNESS, secoc_protect(&key, &tx, ID_DEMAND, payload, t));
    secoc_tx_sync(&tx, SECOC_FV_MAX - 1u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_protect(&key, &tx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_UINT32(SECOC_FV_MAX, tx.fv);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_FRESHNESS, secoc_protect(&key, &tx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_UINT32(SECOC_FV_MAX, tx.fv);
    /* The receiver at the last value has nothing left to accept. */
    secoc_rx_sync(&rx, SECOC_FV_MAX);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_FRESHNESS, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
}

static void test_secoc_unkeyed_context_returns_err_key_counted(void)
{
    cmac_ctx_t none;
    memset(&none, 0, sizeof none);
    cmac_wipe(&none);
    secoc_tx_sync(&tx, 1u);
    secoc_rx_sync(&rx, 1u);
    uint8_t t[SECOC_TRAILER_BYTES] = {0};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, secoc_protect(&none, &tx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_UINT32(1u, tx.fv);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_KEY, secoc_verify(&none, &rx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_UINT32(1u, rx.rejected);
    TEST_ASSERT_EQUAL_UINT32(1u, rx.fv);
}

static void test_secoc_counters_saturate(void)
{
    secoc_rx_sync(&rx, 0u);
    rx.rejected = UINT32_MAX;
    rx.reject_run = UINT16_MAX;
    const uint8_t zeros[SECOC_TRAILER_BYTES] = {0x00, 0x01, 0, 0, 0, 0, 0, 0};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_verify(&key, &rx, ID_DEMAND, payload, zeros));
    TEST_ASSERT_EQUAL_UINT32(UINT32_MAX, rx.rejected);
    TEST_ASSERT_EQUAL_UINT16(UINT16_MAX, rx.reject_run);
    secoc_tx_sync(&tx, 0u);
    uint8_t t[SECOC_TRAILER_BYTES];
    send(t);
    rx.accepted = UINT32_MAX;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_UINT32(UINT32_MAX, rx.accepted);
}

static void test_secoc_null_arguments_return_err_null(void)
{
    uint8_t t[SECOC_TRAILER_BYTES] = {0};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_trailer(NULL, ID_DEMAND, payload, 1u, t));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_trailer(&key, ID_DEMAND, NULL, 1u, t));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_trailer(&key, ID_DEMAND, payload, 1u, NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_protect(&key, NULL, ID_DEMAND, payload, t));
    secoc_tx_sync(&tx, 1u);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_protect(&key, &tx, ID_DEMAND, NULL, t));
    TEST_ASSERT_EQUAL_UINT32(1u, tx.fv);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_verify(NULL, &rx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_verify(&key, NULL, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_verify(&key, &rx, ID_DEMAND, NULL, t));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_verify(&key, &rx, ID_DEMAND, payload, NULL));
    secoc_tx_sync(NULL, 1u);
    secoc_rx_sync(NULL, 1u);
}


/* Expected answers computed independently with Python cryptography 51.0.1
 * (CMAC over resp_id, data_id, FV and the nonce, big-endian; data_id, FV,
 * the MAC's first 8 bytes, two zero bytes). */
static void test_secoc_sync_answer_known_answers_match_python_cryptography(void)
{
    static const uint8_t n1[SECOC_NONCE_BYTES] = {1, 2, 3, 4, 5, 6, 7, 8};
    static const uint8_t n2[SECOC_NONCE_BYTES] = {0xa5, 0xa5, 0xa5, 0xa5, 0x5a, 0x5a, 0x5a, 0x5a};
    static const uint8_t a1[SECOC_SYNC_RESP_BYTES] = {0x00, 0x80, 0x00, 0x01, 0x23, 0x45, 0x0d, 0xfa,
                                                      0x19, 0xdd, 0x67, 0x00, 0x93, 0x8f, 0x00, 0x00};
    static const uint8_t a2[SECOC_SYNC_RESP_BYTES] = {0x01, 0x01, 0xff, 0xff, 0xff, 0xfe, 0xa8, 0xd1,
                                                      0x38, 0x15, 0x44, 0x53, 0xc5, 0x56, 0x00, 0x00};
    uint8_t out[SECOC_SYNC_RESP_BYTES];
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&key, 0x7E1u, ID_DEMAND, 0x00012345u, n1, out));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(a1, out, SECOC_SYNC_RESP_BYTES);
    TEST_ASSERT_EQUAL_UINT16(ID_DEMAND, secoc_sync_data_id(out));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&key, 0x7E9u, 0x101u, 0xfffffffeu, n2, out));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(a2, out, SECOC_SYNC_RESP_BYTES);
}

static void test_secoc_sync_accept_genuine_synchronises_forged_old_or_backwards_rejected(void)
{
    static const uint8_t nonce[SECOC_NONCE_BYTES] = {8, 7, 6, 5, 4, 3, 2, 1};
    static const uint8_t old_nonce[SECOC_NONCE_BYTES] = {8, 7, 6, 5, 4, 3, 2, 0};
    uint8_t a[SECOC_SYNC_RESP_BYTES];
    /* Another request's answer, another key's, another resp_id's: rejected, rx unchanged. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&key, 0x7E1u, ID_DEMAND, 5000u, old_nonce, a));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_sync_accept(&key, &rx, 0x7E1u, nonce, a));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&other_key, 0x7E1u, ID_DEMAND, 5000u, nonce, a));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_sync_accept(&key, &rx, 0x7E1u, nonce, a));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&key, 0x7E9u, ID_DEMAND, 5000u, nonce, a));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_sync_accept(&key, &rx, 0x7E1u, nonce, a));
    /* A changed FV breaks the MAC. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&key, 0x7E1u, ID_DEMAND, 5000u, nonce, a));
    a[SECOC_SYNC_FV_OFFSET + 3u] ^= 1u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, secoc_sync_accept(&key, &rx, 0x7E1u, nonce, a));
    TEST_ASSERT_FALSE(rx.synced);
    /* The genuine answer: synchronised to its FV; the next frame is FV + 1. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&key, 0x7E1u, ID_DEMAND, 5000u, nonce, a));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_accept(&key, &rx, 0x7E1u, nonce, a));
    TEST_ASSERT_TRUE(rx.synced);
    TEST_ASSERT_EQUAL_UINT32(5000u, rx.fv);
    secoc_tx_sync(&tx, 5000u);
    uint8_t t[SECOC_TRAILER_BYTES];
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_protect(&key, &tx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_verify(&key, &rx, ID_DEMAND, payload, t));
    /* A synchronised receiver never moves back; forward is fine. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&key, 0x7E1u, ID_DEMAND, 4999u, nonce, a));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_FRESHNESS, secoc_sync_accept(&key, &rx, 0x7E1u, nonce, a));
    TEST_ASSERT_EQUAL_UINT32(5001u, rx.fv);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&key, 0x7E1u, ID_DEMAND, 90000u, nonce, a));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_accept(&key, &rx, 0x7E1u, nonce, a));
    TEST_ASSERT_EQUAL_UINT32(90000u, rx.fv);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_sync_accept(&key, NULL, 0x7E1u, nonce, a));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, secoc_sync_answer(&key, 0x7E1u, ID_DEMAND, 1u, NULL, a));
    TEST_ASSERT_EQUAL_UINT16(0u, secoc_sync_data_id(NULL));
}

static void test_secoc_protect_at_the_limit_returns_err_freshness_until_raised(void)
{
    secoc_tx_sync(&tx, 10u);
    secoc_tx_limit(&tx, 11u);
    uint8_t t[SECOC_TRAILER_BYTES];
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_protect(&key, &tx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_FRESHNESS, secoc_protect(&key, &tx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_UINT32(11u, tx.fv);
    secoc_tx_limit(&tx, 12u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_protect(&key, &tx, ID_DEMAND, payload, t));
    TEST_ASSERT_EQUAL_UINT32(12u, tx.fv);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_secoc_trailer_known_answers_match_python_cryptography);
    RUN_TEST(test_secoc_fv_rebuild_low_bits_above_last_smallest_value);
    RUN_TEST(test_secoc_fv_rebuild_beyond_fv_max_returns_false_untouched);
    RUN_TEST(test_secoc_protect_verify_round_trip_accepts_and_advances);
    RUN_TEST(test_secoc_verify_forgeries_rejected_counted_genuine_goes_on);
    RUN_TEST(test_secoc_verify_replays_rejected_recent_and_old);
    RUN_TEST(test_secoc_verify_lost_frames_up_to_65535_tolerated);
    RUN_TEST(test_secoc_verify_unsynchronised_rejects_then_sync_accepts);
    RUN_TEST(test_secoc_protect_unsynchronised_or_exhausted_returns_err_freshness);
    RUN_TEST(test_secoc_unkeyed_context_returns_err_key_counted);
    RUN_TEST(test_secoc_counters_saturate);
    RUN_TEST(test_secoc_null_arguments_return_err_null);
    RUN_TEST(test_secoc_sync_answer_known_answers_match_python_cryptography);
    RUN_TEST(test_secoc_sync_accept_genuine_synchronises_forged_old_or_backwards_rejected);
    RUN_TEST(test_secoc_protect_at_the_limit_returns_err_freshness_until_raised);
    return UNITY_END();
}
