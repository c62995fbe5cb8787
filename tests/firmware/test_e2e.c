/* SPDX-License-Identifier: MIT */
#include <string.h>

#include "e2e.h"
#include "unity.h"

#define ID 0x180u
#define P_US 5000u

static e2e_rx_t rx;

void setUp(void)
{
    (void)e2e_rx_init(&rx, P_US, 8u);
}
void tearDown(void) {}

/* An 8-byte frame of ID with counter c and a fixed payload. */
static void frame(uint8_t d[8], uint8_t c)
{
    const uint8_t payload[8] = {0, 0, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66};
    memcpy(d, payload, 8);
    (void)e2e_protect(ID, c, d, 8u);
}

static void test_e2e_crc8_check_string_returns_0x4b(void)
{
    const uint8_t s[] = "123456789";
    TEST_ASSERT_EQUAL_HEX8(E2E_CRC8_CHECK, e2e_crc8(s, 9u));
    TEST_ASSERT_EQUAL_HEX8(0x4Bu, e2e_crc8(s, 9u));
}

static void test_e2e_crc8_empty_returns_init_xor_out(void)
{
    TEST_ASSERT_EQUAL_HEX8(0x00u, e2e_crc8(NULL, 0u));
}

static void test_e2e_crc8_update_in_two_parts_equals_whole(void)
{
    const uint8_t s[] = "123456789";
    uint8_t c = e2e_crc8_update(E2E_CRC8_INIT, s, 4u);
    c = e2e_crc8_update(c, &s[4], 5u);
    TEST_ASSERT_EQUAL_HEX8(0x4Bu, (uint8_t)(c ^ E2E_CRC8_XOR_OUT));
}

static void test_e2e_frame_crc_other_id_differs(void)
{
    uint8_t d[8];
    frame(d, 3u);
    TEST_ASSERT_EQUAL_HEX8(d[0], e2e_frame_crc(ID, d, 8u));
    TEST_ASSERT_NOT_EQUAL(d[0], e2e_frame_crc(ID + 1u, d, 8u));
}

static void test_e2e_frame_crc_is_crc8_of_id_and_payload(void)
{
    uint8_t d[8];
    frame(d, 5u);
    const uint8_t buf[9] = {(uint8_t)(ID & 0xFFu), (uint8_t)(ID >> 8), d[1], d[2], d[3], d[4], d[5], d[6], d[7]};
    TEST_ASSERT_EQUAL_HEX8(e2e_crc8(buf, 9u), d[0]);
}

static void test_e2e_protect_counter_sets_low_nibble_only(void)
{
    uint8_t d[8] = {0, 0xF0u, 0, 0, 0, 0, 0, 0};
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, e2e_protect(ID, 0x1Au, d, 8u));
    TEST_ASSERT_EQUAL_HEX8(0xFAu, d[1]);
}

static void test_e2e_protect_short_dlc_returns_err_dlc(void)
{
    uint8_t d[8] = {0};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_DLC, e2e_protect(ID, 1u, d, 1u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, e2e_protect(ID, 1u, NULL, 8u));
}

static void test_e2e_counter_next_15_wraps_to_0(void)
{
    TEST_ASSERT_EQUAL_UINT8(1u, e2e_counter_next(0u));
    TEST_ASSERT_EQUAL_UINT8(0u, e2e_counter_next(15u));
}

static void test_e2e_rx_check_first_frame_any_counter_accepted(void)
{
    uint8_t d[8];
    frame(d, 9u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, e2e_rx_check(&rx, ID, d, 8u, 100u));
    TEST_ASSERT_EQUAL_UINT32(1u, rx.ok_frames);
    TEST_ASSERT_FALSE(e2e_rx_timed_out(&rx, 100u));
}

static void test_e2e_rx_check_next_and_wrapped_counter_accepted(void)
{
    uint8_t d[8];
    for (uint32_t k = 0u; k < 40u; k++) {
        frame(d, (uint8_t)(k & 15u));
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, e2e_rx_check(&rx, ID, d, 8u, k * P_US));
    }
    TEST_ASSERT_EQUAL_UINT32(40u, rx.ok_frames);
}

static void test_e2e_rx_check_one_lost_frame_accepted(void)
{
    uint8_t d[8];
    frame(d, 14u);
    (void)e2e_rx_check(&rx, ID, d, 8u, 0u);
    frame(d, 0u); /* 15 lost */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, e2e_rx_check(&rx, ID, d, 8u, 2u * P_US));
}

static void test_e2e_rx_check_three_lost_frames_accepted_four_rejected(void)
{
    uint8_t d[8];
    frame(d, 14u);
    (void)e2e_rx_check(&rx, ID, d, 8u, 0u);
    frame(d, 2u); /* 15, 0, 1 lost: step 4 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, e2e_rx_check(&rx, ID, d, 8u, 3u * P_US));
    frame(d, 7u); /* 3, 4, 5, 6 lost: step 5 */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_E2E_SEQUENCE, e2e_rx_check(&rx, ID, d, 8u, 3u * P_US + 1u));
}

static void test_e2e_rx_check_repeated_counter_rejected(void)
{
    uint8_t d[8];
    frame(d, 4u);
    (void)e2e_rx_check(&rx, ID, d, 8u, 0u);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_E2E_REPEATED, e2e_rx_check(&rx, ID, d, 8u, P_US));
    TEST_ASSERT_EQUAL_UINT32(1u, rx.repeated_errors);
    TEST_ASSERT_EQUAL_UINT32(0u, rx.last_ok_us);
}

static void test_e2e_rx_check_stale_counter_rejected_then_resyncs(void)
{
    uint8_t d[8];
    frame(d, 4u);
    (void)e2e_rx_check(&rx, ID, d, 8u, 0u);
    frame(d, 3u); /* went back: delta 15 */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_E2E_SEQUENCE, e2e_rx_check(&rx, ID, d, 8u, P_US));
    frame(d, 8u); /* jumped by 5 from 3 */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_E2E_SEQUENCE, e2e_rx_check(&rx, ID, d, 8u, 2u * P_US));
    frame(d, 9u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, e2e_rx_check(&rx, ID, d, 8u, 3u * P_US));
    TEST_ASSERT_EQUAL_UINT32(2u, rx.sequence_errors);
}

static void test_e2e_rx_check_bad_crc_rejected(void)
{
    uint8_t d[8];
    frame(d, 1u);
    d[5] ^= 0x01u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_E2E_CRC, e2e_rx_check(&rx, ID, d, 8u, 0u));
    TEST_ASSERT_EQUAL_UINT32(1u, rx.crc_errors);
    TEST_ASSERT_TRUE(e2e_rx_timed_out(&rx, 0u));
}

static void test_e2e_rx_check_frame_on_other_id_rejected(void)
{
    uint8_t d[8];
    frame(d, 1u);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_E2E_CRC, e2e_rx_check(&rx, ID + 1u, d, 8u, 0u));
}

static void test_e2e_rx_check_wrong_dlc_rejected(void)
{
    uint8_t d[8];
    frame(d, 1u);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_DLC, e2e_rx_check(&rx, ID, d, 7u, 0u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_DLC, e2e_rx_check(&rx, ID, d, 0u, 0u));
    TEST_ASSERT_EQUAL_UINT32(2u, rx.dlc_errors);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, e2e_rx_check(NULL, ID, d, 8u, 0u));
}

static void test_e2e_rx_timed_out_before_first_frame_true_not_counted(void)
{
    TEST_ASSERT_TRUE(e2e_rx_timed_out(&rx, 0u));
    TEST_ASSERT_TRUE(e2e_rx_timed_out(&rx, 1000000u));
    TEST_ASSERT_EQUAL_UINT32(0u, rx.timeouts);
}

static void test_e2e_rx_timed_out_after_four_periods_true_counted_once(void)
{
    uint8_t d[8];
    frame(d, 1u);
    (void)e2e_rx_check(&rx, ID, d, 8u, 1000u);
    TEST_ASSERT_FALSE(e2e_rx_timed_out(&rx, 1000u + E2E_TIMEOUT_PERIODS * P_US - 1u));
    TEST_ASSERT_TRUE(e2e_rx_timed_out(&rx, 1000u + E2E_TIMEOUT_PERIODS * P_US));
    TEST_ASSERT_TRUE(e2e_rx_timed_out(&rx, 1000u + 10u * P_US));
    TEST_ASSERT_EQUAL_UINT32(1u, rx.timeouts);
}

static void test_e2e_rx_timed_out_across_clock_wrap_false(void)
{
    uint8_t d[8];
    frame(d, 1u);
    (void)e2e_rx_check(&rx, ID, d, 8u, UINT32_MAX - 1000u);
    TEST_ASSERT_FALSE(e2e_rx_timed_out(&rx, 2000u));
    TEST_ASSERT_TRUE(e2e_rx_timed_out(&rx, E2E_TIMEOUT_PERIODS * P_US));
}

static void test_e2e_rx_check_after_timeout_any_counter_accepted(void)
{
    uint8_t d[8];
    frame(d, 1u);
    (void)e2e_rx_check(&rx, ID, d, 8u, 0u);
    TEST_ASSERT_TRUE(e2e_rx_timed_out(&rx, 10u * P_US));
    frame(d, 1u); /* a restarted sender repeating its old counter */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, e2e_rx_check(&rx, ID, d, 8u, 11u * P_US));
    TEST_ASSERT_FALSE(e2e_rx_timed_out(&rx, 11u * P_US));
}

static void test_e2e_rx_check_counters_at_max_saturate(void)
{
    uint8_t d[8];
    frame(d, 1u);
    rx.crc_errors = UINT32_MAX;
    d[7] ^= 0x80u;
    (void)e2e_rx_check(&rx, ID, d, 8u, 0u);
    TEST_ASSERT_EQUAL_UINT32(UINT32_MAX, rx.crc_errors);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_e2e_crc8_check_string_returns_0x4b);
    RUN_TEST(test_e2e_crc8_empty_returns_init_xor_out);
    RUN_TEST(test_e2e_crc8_update_in_two_parts_equals_whole);
    RUN_TEST(test_e2e_frame_crc_other_id_differs);
    RUN_TEST(test_e2e_frame_crc_is_crc8_of_id_and_payload);
    RUN_TEST(test_e2e_protect_counter_sets_low_nibble_only);
    RUN_TEST(test_e2e_protect_short_dlc_returns_err_dlc);
    RUN_TEST(test_e2e_counter_next_15_wraps_to_0);
    RUN_TEST(test_e2e_rx_check_first_frame_any_counter_accepted);
    RUN_TEST(test_e2e_rx_check_next_and_wrapped_counter_accepted);
    RUN_TEST(test_e2e_rx_check_one_lost_frame_accepted);
    RUN_TEST(test_e2e_rx_check_three_lost_frames_accepted_four_rejected);
    RUN_TEST(test_e2e_rx_check_repeated_counter_rejected);
    RUN_TEST(test_e2e_rx_check_stale_counter_rejected_then_resyncs);
    RUN_TEST(test_e2e_rx_check_bad_crc_rejected);
    RUN_TEST(test_e2e_rx_check_frame_on_other_id_rejected);
    RUN_TEST(test_e2e_rx_check_wrong_dlc_rejected);
    RUN_TEST(test_e2e_rx_timed_out_before_first_frame_true_not_counted);
    RUN_TEST(test_e2e_rx_timed_out_after_four_periods_true_counted_once);
    RUN_TEST(test_e2e_rx_timed_out_across_clock_wrap_false);
    RUN_TEST(test_e2e_rx_check_after_timeout_any_counter_accepted);
    RUN_TEST(test_e2e_rx_check_counters_at_max_saturate);
    return UNITY_END();
}
