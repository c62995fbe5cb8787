/* SPDX-License-Identifier: MIT */
/* e2e: NULL and degenerate-length paths not reached by test_e2e.c. */
#include <string.h>

#include "e2e.h"
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

static void test_e2e_frame_crc_no_payload_is_crc_of_data_id_only(void)
{
    /* CRC-8 J1850 of the data ID 0x180 as bytes 80 01: 0x6A (computed by
     * hand with the polynomial 0x1D, init and xor-out 0xFF). */
    const uint8_t data_id[2] = {0x80u, 0x01u};
    TEST_ASSERT_EQUAL_HEX8(0x6Au, e2e_crc8(data_id, 2u));
    TEST_ASSERT_EQUAL_HEX8(0x6Au, e2e_frame_crc(0x180u, NULL, 8u));
    const uint8_t one[1] = {0xEEu}; /* dlc 1: byte 0 is the CRC itself, nothing else covered */
    TEST_ASSERT_EQUAL_HEX8(0x6Au, e2e_frame_crc(0x180u, one, 1u));
}

static void test_e2e_rx_init_null_returns_err_null(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, e2e_rx_init(NULL, 5000u, 8u));
}

static void test_e2e_rx_check_null_rx_or_data_returns_err_null_not_counted(void)
{
    e2e_rx_t rx;
    (void)e2e_rx_init(&rx, 5000u, 8u);
    const uint8_t d[8] = {0};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, e2e_rx_check(NULL, 0x180u, d, 8u, 0u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, e2e_rx_check(&rx, 0x180u, NULL, 8u, 0u));
    TEST_ASSERT_EQUAL_UINT32(0u, rx.dlc_errors + rx.crc_errors + rx.ok_frames);
}

static void test_e2e_rx_check_message_shorter_than_e2e_bytes_rejected_as_dlc(void)
{
    /* A receiver set up for 1-byte frames cannot hold CRC and counter: the
     * matching DLC is still rejected. */
    e2e_rx_t rx;
    (void)e2e_rx_init(&rx, 5000u, 1u);
    const uint8_t d[1] = {0x6Au};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_DLC, e2e_rx_check(&rx, 0x180u, d, 1u, 0u));
    TEST_ASSERT_EQUAL_UINT32(1u, rx.dlc_errors);
    TEST_ASSERT_EQUAL_UINT32(0u, rx.ok_frames);
}

static void test_e2e_rx_timed_out_null_returns_true(void)
{
    TEST_ASSERT_TRUE(e2e_rx_timed_out(NULL, 0u));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_e2e_frame_crc_no_payload_is_crc_of_data_id_only);
    RUN_TEST(test_e2e_rx_init_null_returns_err_null);
    RUN_TEST(test_e2e_rx_check_null_rx_or_data_returns_err_null_not_counted);
    RUN_TEST(test_e2e_rx_check_message_shorter_than_e2e_bytes_rejected_as_dlc);
    RUN_TEST(test_e2e_rx_timed_out_null_returns_true);
    return UNITY_END();
}
