/* SPDX-License-Identifier: MIT */
/* can_msgs: the argument checks of pack/unpack (NULL, index, identifier,
 * DLC, frame format) that the round-trip tests in test_can_msgs.c do not
 * reach. On every error the destination must stay untouched. */
#include <string.h>

#include "can_msgs.h"
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

static hal_can_frame_t frame_of(uint32_t id, uint8_t dlc)
{
    hal_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.dlc = dlc;
    return f;
}

static void test_can_msgs_tx_id_unknown_index_returns_0(void)
{
    TEST_ASSERT_EQUAL_UINT32(0u, can_msgs_tx_id(CAN_MSGS_TX_COUNT));
    TEST_ASSERT_EQUAL_UINT32(0u, can_msgs_rx_id(CAN_MSGS_RX_COUNT));
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_ID_VCU_E2E_COUNTERS, can_msgs_tx_id(CAN_MSGS_TX_VCU_E2E_COUNTERS));
}

static void test_can_msgs_counter_null_frame_returns_0(void)
{
    TEST_ASSERT_EQUAL_UINT8(0u, can_msgs_counter(NULL));
    hal_can_frame_t f = frame_of(CAN_MSGS_ID_BMS_STATE, 8u);
    f.data[1] = 0xA7u; /* counter is the low nibble of byte 1 */
    TEST_ASSERT_EQUAL_UINT8(7u, can_msgs_counter(&f));
}

static void test_can_msgs_pack_rx_null_or_bad_index_returns_error_frame_untouched(void)
{
    brake_inputs_t in;
    memset(&in, 0, sizeof in);
    hal_can_frame_t f = frame_of(0x55u, 3u);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, NULL, 0u, &f));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &in, 0u, NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_INDEX, can_msgs_pack_rx(CAN_MSGS_RX_COUNT, &in, 0u, &f));
    TEST_ASSERT_EQUAL_UINT32(0x55u, f.id);
    TEST_ASSERT_EQUAL_UINT8(3u, f.dlc);
}

static void test_can_msgs_unpack_rx_null_returns_err_null_inputs_untouched(void)
{
    brake_inputs_t in;
    memset(&in, 0, sizeof in);
    in.bms_soc_permille = 123;
    const hal_can_frame_t f = frame_of(CAN_MSGS_ID_BMS_STATE, 8u);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_unpack_rx(CAN_MSGS_RX_BMS_STATE, NULL, &in));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_unpack_rx(CAN_MSGS_RX_BMS_STATE, &f, NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_INDEX, can_msgs_unpack_rx(CAN_MSGS_RX_COUNT, &f, &in));
    TEST_ASSERT_EQUAL_INT32(123, in.bms_soc_permille);
}

static void test_can_msgs_pack_tx_null_or_bad_index_returns_error(void)
{
    brake_outputs_t out;
    memset(&out, 0, sizeof out);
    can_msgs_e2e_counters_t cnt;
    memset(&cnt, 0, sizeof cnt);
    hal_can_frame_t f = frame_of(0x55u, 3u);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_pack_tx(CAN_MSGS_TX_VCU_HYD_REQ, NULL, &cnt, 0u, &f));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_pack_tx(CAN_MSGS_TX_VCU_HYD_REQ, &out, &cnt, 0u, NULL));
    /* the counters frame needs cnt; the others do not */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_pack_tx(CAN_MSGS_TX_VCU_E2E_COUNTERS, &out, NULL, 0u, &f));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_INDEX, can_msgs_pack_tx(CAN_MSGS_TX_COUNT, &out, &cnt, 0u, &f));
    TEST_ASSERT_EQUAL_UINT32(0x55u, f.id);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_tx(CAN_MSGS_TX_VCU_HYD_REQ, &out, NULL, 0u, &f));
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_ID_VCU_HYD_REQ, f.id);
}

static void test_can_msgs_unpack_tx_bad_arguments_return_error_outputs_untouched(void)
{
    brake_outputs_t out;
    memset(&out, 0, sizeof out);
    out.hyd_pressure_front_kPa = 4321;
    can_msgs_e2e_counters_t cnt;
    memset(&cnt, 0, sizeof cnt);
    cnt.crc_errors = 9u;
    const hal_can_frame_t hyd = frame_of(CAN_MSGS_ID_VCU_HYD_REQ, 8u);
    const hal_can_frame_t counters = frame_of(CAN_MSGS_ID_VCU_E2E_COUNTERS, 8u);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_unpack_tx(CAN_MSGS_TX_VCU_HYD_REQ, NULL, &out, &cnt));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, can_msgs_unpack_tx(CAN_MSGS_TX_VCU_HYD_REQ, &hyd, NULL, &cnt));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL,
                          can_msgs_unpack_tx(CAN_MSGS_TX_VCU_E2E_COUNTERS, &counters, &out, NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_INDEX, can_msgs_unpack_tx(CAN_MSGS_TX_COUNT, &hyd, &out, &cnt));
    /* a VCU_HYD_REQ frame is not a VCU_MOTOR_REQ */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_ID, can_msgs_unpack_tx(CAN_MSGS_TX_VCU_MOTOR_REQ, &hyd, &out, &cnt));
    hal_can_frame_t short_hyd = frame_of(CAN_MSGS_ID_VCU_HYD_REQ, 7u);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_DLC, can_msgs_unpack_tx(CAN_MSGS_TX_VCU_HYD_REQ, &short_hyd, &out, &cnt));
    hal_can_frame_t ext_hyd = frame_of(CAN_MSGS_ID_VCU_HYD_REQ, 8u);
    ext_hyd.extended = true;
    TEST_ASSERT_NOT_EQUAL(BRAKE_OK, can_msgs_unpack_tx(CAN_MSGS_TX_VCU_HYD_REQ, &ext_hyd, &out, &cnt));
    TEST_ASSERT_EQUAL_INT32(4321, out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_UINT32(9u, cnt.crc_errors);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_can_msgs_tx_id_unknown_index_returns_0);
    RUN_TEST(test_can_msgs_counter_null_frame_returns_0);
    RUN_TEST(test_can_msgs_pack_rx_null_or_bad_index_returns_error_frame_untouched);
    RUN_TEST(test_can_msgs_unpack_rx_null_returns_err_null_inputs_untouched);
    RUN_TEST(test_can_msgs_pack_tx_null_or_bad_index_returns_error);
    RUN_TEST(test_can_msgs_unpack_tx_bad_arguments_return_error_outputs_untouched);
    return UNITY_END();
}
