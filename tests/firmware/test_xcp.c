/* SPDX-License-Identifier: MIT */
/*
 * The XCP slave (firmware/xcp.h), the calibration pages (firmware/calpage.h),
 * the application's service of them (app_xcp_start, app.h) on the fake HAL,
 * and the VCU's XCP on CAN framing (hal/cortexm/xcp_can.h). Addresses here
 * are made up (the regions are given them); the ELF's are the A2L test's
 * (tests/tools/test_a2l.py).
 */
#include <stddef.h>
#include <string.h>

#include "../fakes/calib_fixture.h"
#include "../fakes/fake_car.h"
#include "../fakes/fake_hal.h"
#include "app.h"
#include "calib_check.h"
#include "calpage.h"
#include "can_ids.h"
#include "unity.h"
#include "xcp.h"
#include "xcp_can.h"

#define CAL_ADDR 0x20000000u
#define MEAS_ADDR 0x20001000u
#define ID_ADDR 0x08001000u
#define TICK_US 5000u
#define BETA_OFF ((uint32_t)offsetof(brake_calib_t, beta_b_q15))
/* Within calib_check's 0.01 of the fixture's caliper gains (CALIB_CHECK_BETA_GAIN_TOL_q15). */
#define BETA_VALID_q15 (CALIB_FIXTURE_BETA_B_q15 + 200u)
/* Below curve I's front share at z_emergency_on (0.66 for the fixture's geometry). */
#define BETA_BELOW_CURVE_I_q15 20000u

static brake_calib_t ref;
static calpage_t cp;
static xcp_t x;
static uint8_t res[XCP_PACKET_MAX];
static int32_t meas[4] = {11, -22, 33, -44};
static const char id[] = "brake_ecu";
static app_t app;

static uint32_t cmd(const uint8_t *c, uint32_t n)
{
    (void)memset(res, 0, sizeof res);
    return xcp_command(&x, c, n, 1234u, res);
}

static void wr32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void connect(void)
{
    const uint8_t c[] = {XCP_CMD_CONNECT, 0u};
    TEST_ASSERT_EQUAL_UINT32(8u, cmd(c, sizeof c));
}

static uint32_t set_mta(uint32_t addr)
{
    uint8_t c[8] = {XCP_CMD_SET_MTA, 0u, 0u, 0u};
    wr32(&c[4], addr);
    return cmd(c, sizeof c);
}

static uint32_t short_upload(uint8_t n, uint32_t addr)
{
    uint8_t c[8] = {XCP_CMD_SHORT_UPLOAD, n, 0u, 0u};
    wr32(&c[4], addr);
    return cmd(c, sizeof c);
}

static uint32_t download_u16(uint32_t addr, uint16_t v)
{
    (void)set_mta(addr);
    const uint8_t c[] = {XCP_CMD_DOWNLOAD, 2u, (uint8_t)v, (uint8_t)(v >> 8)};
    return cmd(c, sizeof c);
}

static void assert_error(uint8_t code)
{
    TEST_ASSERT_EQUAL_HEX8(XCP_PID_ERR, res[0]);
    TEST_ASSERT_EQUAL_HEX8(code, res[1]);
}

void setUp(void)
{
    ref = calib_fixture_ma2020();
    ref.crc32 = calib_check_crc32(&ref);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calpage_init(&cp, &ref));
    xcp_init(&x, 8u, TICK_US);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, xcp_cal_add(&x, CAL_ADDR, &cp));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, xcp_region_add(&x, MEAS_ADDR, (const uint8_t *)meas, (uint32_t)sizeof meas));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, xcp_id_set(&x, ID_ADDR, id, (uint32_t)(sizeof id - 1u)));
    fake_hal_reset();
}
void tearDown(void) {}

/* ---------------------------------------------------------------- session */

static void test_xcp_command_before_connect_gives_no_response(void)
{
    const uint8_t c[] = {XCP_CMD_GET_STATUS};
    TEST_ASSERT_EQUAL_UINT32(0u, cmd(c, sizeof c));
}

static void test_xcp_command_connect_gives_cal_daq_intel_and_packet_sizes(void)
{
    connect();
    TEST_ASSERT_EQUAL_HEX8(XCP_PID_RES, res[0]);
    TEST_ASSERT_EQUAL_HEX8(0x05u, res[1]); /* CAL/PAG and DAQ */
    TEST_ASSERT_EQUAL_HEX8(0x80u, res[2]); /* Intel, byte granularity, GET_COMM_MODE_INFO */
    TEST_ASSERT_EQUAL_UINT8(8u, res[3]);
    TEST_ASSERT_EQUAL_UINT8(8u, res[4]);
    TEST_ASSERT_EQUAL_UINT8(0u, res[5]);
}

static void test_xcp_init_large_packet_clamped_to_packet_max(void)
{
    xcp_init(&x, 1500u, TICK_US);
    connect();
    TEST_ASSERT_EQUAL_UINT8(XCP_PACKET_MAX, res[3]);
}

static void test_xcp_command_disconnect_then_silent(void)
{
    connect();
    const uint8_t d[] = {XCP_CMD_DISCONNECT};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(d, sizeof d));
    const uint8_t s[] = {XCP_CMD_GET_STATUS};
    TEST_ASSERT_EQUAL_UINT32(0u, cmd(s, sizeof s));
}

static void test_xcp_command_unknown_gives_cmd_unknown(void)
{
    connect();
    const uint8_t c[] = {0xC0u, 0u};
    TEST_ASSERT_EQUAL_UINT32(2u, cmd(c, sizeof c));
    assert_error(XCP_ERR_CMD_UNKNOWN);
}

static void test_xcp_command_short_packet_gives_cmd_syntax(void)
{
    connect();
    const uint8_t c[] = {XCP_CMD_SHORT_UPLOAD, 2u, 0u};
    (void)cmd(c, sizeof c);
    assert_error(XCP_ERR_CMD_SYNTAX);
}

static void test_xcp_command_get_id_then_upload_gives_name(void)
{
    connect();
    const uint8_t c[] = {XCP_CMD_GET_ID, 1u};
    TEST_ASSERT_EQUAL_UINT32(8u, cmd(c, sizeof c));
    TEST_ASSERT_EQUAL_UINT8(0u, res[1]); /* by upload */
    TEST_ASSERT_EQUAL_UINT32(sizeof id - 1u, rd32(&res[4]));
    const uint8_t u[] = {XCP_CMD_UPLOAD, 7u};
    TEST_ASSERT_EQUAL_UINT32(8u, cmd(u, sizeof u));
    TEST_ASSERT_EQUAL_MEMORY("brake_e", &res[1], 7u);
    const uint8_t u2[] = {XCP_CMD_UPLOAD, 2u};
    TEST_ASSERT_EQUAL_UINT32(3u, cmd(u2, sizeof u2));
    TEST_ASSERT_EQUAL_MEMORY("cu", &res[1], 2u);
}

/* ---------------------------------------------------------------- memory access */

static void test_xcp_command_short_upload_beta_gives_calibration_value(void)
{
    connect();
    TEST_ASSERT_EQUAL_UINT32(3u, short_upload(2u, CAL_ADDR + BETA_OFF));
    TEST_ASSERT_EQUAL_UINT16(CALIB_FIXTURE_BETA_B_q15, (uint16_t)(res[1] | (res[2] << 8)));
}

static void test_xcp_command_upload_measurement_gives_bytes_and_moves_mta(void)
{
    connect();
    TEST_ASSERT_EQUAL_UINT32(1u, set_mta(MEAS_ADDR));
    const uint8_t u[] = {XCP_CMD_UPLOAD, 4u};
    (void)cmd(u, sizeof u);
    TEST_ASSERT_EQUAL_UINT32(11u, rd32(&res[1]));
    (void)cmd(u, sizeof u);
    TEST_ASSERT_EQUAL_INT32(-22, (int32_t)rd32(&res[1]));
}

static void test_xcp_command_upload_outside_regions_gives_access_denied(void)
{
    connect();
    (void)short_upload(4u, 0u);
    assert_error(XCP_ERR_ACCESS_DENIED);
    (void)short_upload(1u, CAL_ADDR - 1u);
    assert_error(XCP_ERR_ACCESS_DENIED);
    (void)short_upload(1u, CAL_ADDR + CALPAGE_BYTES);
    assert_error(XCP_ERR_ACCESS_DENIED);
    /* The last bytes of the region plus one beyond. */
    (void)short_upload(4u, MEAS_ADDR + (uint32_t)sizeof meas - 3u);
    assert_error(XCP_ERR_ACCESS_DENIED);
    (void)short_upload(3u, MEAS_ADDR + (uint32_t)sizeof meas - 3u);
    TEST_ASSERT_EQUAL_HEX8(XCP_PID_RES, res[0]);
}

static void test_xcp_command_upload_longer_than_cto_gives_out_of_range(void)
{
    connect();
    (void)short_upload(8u, CAL_ADDR);
    assert_error(XCP_ERR_OUT_OF_RANGE);
}

static void test_xcp_command_download_valid_beta_commits_and_reseals_crc(void)
{
    connect();
    TEST_ASSERT_EQUAL_UINT32(1u, download_u16(CAL_ADDR + BETA_OFF, BETA_VALID_q15));
    TEST_ASSERT_EQUAL_UINT16(BETA_VALID_q15, cp.working.beta_b_q15);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check_crc(&cp.working));
    TEST_ASSERT_NOT_EQUAL(ref.crc32, cp.working.crc32);
    TEST_ASSERT_EQUAL_UINT32(1u, cp.commits);
    TEST_ASSERT_EQUAL_UINT16(CALIB_FIXTURE_BETA_B_q15, ref.beta_b_q15); /* the reference is untouched */
    TEST_ASSERT_EQUAL_UINT32(CAL_ADDR + BETA_OFF + 2u, x.mta);
}

static void test_xcp_command_download_beta_below_curve_i_gives_out_of_range_page_unchanged(void)
{
    connect();
    const brake_calib_t before = cp.working;
    (void)download_u16(CAL_ADDR + BETA_OFF, BETA_BELOW_CURVE_I_q15);
    assert_error(XCP_ERR_OUT_OF_RANGE);
    TEST_ASSERT_EQUAL_MEMORY(&before, &cp.working, sizeof before);
    TEST_ASSERT_EQUAL_UINT32(1u, cp.refusals);
    TEST_ASSERT_EQUAL_UINT32(0u, cp.commits);
    TEST_ASSERT_EQUAL_UINT32(CAL_ADDR + BETA_OFF, x.mta); /* a refused write does not move the MTA */
}

static void test_xcp_command_download_beta_one_gives_out_of_range(void)
{
    connect();
    (void)download_u16(CAL_ADDR + BETA_OFF, 32768u);
    assert_error(XCP_ERR_OUT_OF_RANGE);
    TEST_ASSERT_EQUAL_UINT16(CALIB_FIXTURE_BETA_B_q15, cp.working.beta_b_q15);
}

static void test_xcp_command_download_to_measurement_gives_access_denied(void)
{
    connect();
    (void)download_u16(MEAS_ADDR, 7u);
    assert_error(XCP_ERR_ACCESS_DENIED);
    TEST_ASSERT_EQUAL_INT32(11, meas[0]);
}

static void test_xcp_command_download_outside_regions_gives_access_denied(void)
{
    connect();
    (void)download_u16(CAL_ADDR + CALPAGE_BYTES - 1u, 7u); /* one byte in, one past the end */
    assert_error(XCP_ERR_ACCESS_DENIED);
}

static void test_xcp_command_download_read_only_fields_gives_write_protected(void)
{
    connect();
    (void)download_u16(CAL_ADDR + (uint32_t)offsetof(brake_calib_t, crc32), 7u);
    assert_error(XCP_ERR_WRITE_PROTECTED);
    (void)download_u16(CAL_ADDR + (uint32_t)offsetof(brake_calib_t, tick_us), 7u);
    assert_error(XCP_ERR_WRITE_PROTECTED);
    TEST_ASSERT_EQUAL_MEMORY(&ref, &cp.working, sizeof ref);
}

static void test_xcp_command_download_tool_on_reference_gives_write_protected(void)
{
    connect();
    const uint8_t s[] = {XCP_CMD_SET_CAL_PAGE, 0x02u, 0u, (uint8_t)CALPAGE_REFERENCE};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(s, sizeof s));
    (void)download_u16(CAL_ADDR + BETA_OFF, BETA_VALID_q15);
    assert_error(XCP_ERR_WRITE_PROTECTED);
}

static void test_calpage_write_working_crc_broken_gives_err_calib_not_resealed(void)
{
    cp.working.weight_N++; /* a RAM fault: the CRC no longer matches */
    const uint8_t v[2] = {(uint8_t)BETA_VALID_q15, (uint8_t)(BETA_VALID_q15 >> 8)};
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calpage_write(&cp, BETA_OFF, v, 2u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calib_check_crc(&cp.working));
}

static void test_calpage_write_longer_than_write_max_gives_err_access_unchanged(void)
{
    uint8_t v[CALPAGE_WRITE_MAX + 1u];
    (void)memcpy(v, &((const uint8_t *)&cp.working)[CALPAGE_WRITE_FIRST], sizeof v);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_ACCESS, calpage_write(&cp, CALPAGE_WRITE_FIRST, v, (uint32_t)sizeof v));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calpage_write(&cp, CALPAGE_WRITE_FIRST, v, CALPAGE_WRITE_MAX));
    TEST_ASSERT_EQUAL_MEMORY(&ref, &cp.working, sizeof ref); /* the same bytes: the same page */
}

/* ---------------------------------------------------------------- pages */

static void test_xcp_command_set_cal_page_reference_reads_reference_and_ecu_moves(void)
{
    connect();
    (void)download_u16(CAL_ADDR + BETA_OFF, BETA_VALID_q15);
    const uint8_t s[] = {XCP_CMD_SET_CAL_PAGE, 0x03u, 0u, (uint8_t)CALPAGE_REFERENCE};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(s, sizeof s));
    TEST_ASSERT_EQUAL_PTR(&ref, calpage_active(&cp));
    (void)short_upload(2u, CAL_ADDR + BETA_OFF);
    TEST_ASSERT_EQUAL_UINT16(CALIB_FIXTURE_BETA_B_q15, (uint16_t)(res[1] | (res[2] << 8)));
    const uint8_t g[] = {XCP_CMD_GET_CAL_PAGE, 0x01u, 0u};
    TEST_ASSERT_EQUAL_UINT32(4u, cmd(g, sizeof g));
    TEST_ASSERT_EQUAL_UINT8(CALPAGE_REFERENCE, res[3]);
}

static void test_xcp_command_set_cal_page_bad_page_gives_page_not_valid(void)
{
    connect();
    const uint8_t s[] = {XCP_CMD_SET_CAL_PAGE, 0x01u, 0u, 2u};
    (void)cmd(s, sizeof s);
    assert_error(XCP_ERR_PAGE_NOT_VALID);
    const uint8_t m[] = {XCP_CMD_SET_CAL_PAGE, 0x00u, 0u, 0u};
    (void)cmd(m, sizeof m);
    assert_error(XCP_ERR_MODE_NOT_VALID);
}

static void test_xcp_command_copy_cal_page_reference_over_working_restores(void)
{
    connect();
    (void)download_u16(CAL_ADDR + BETA_OFF, BETA_VALID_q15);
    const uint8_t c[] = {XCP_CMD_COPY_CAL_PAGE, 0u, (uint8_t)CALPAGE_REFERENCE, 0u, (uint8_t)CALPAGE_WORKING};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(c, sizeof c));
    TEST_ASSERT_EQUAL_MEMORY(&ref, &cp.working, sizeof ref);
    const uint8_t bad[] = {XCP_CMD_COPY_CAL_PAGE, 0u, (uint8_t)CALPAGE_WORKING, 0u, (uint8_t)CALPAGE_REFERENCE};
    (void)cmd(bad, sizeof bad);
    assert_error(XCP_ERR_PAGE_NOT_VALID);
}

/* ---------------------------------------------------------------- DAQ */

static uint32_t send3(uint8_t c0, uint8_t c1, uint16_t w, uint8_t b4, uint8_t b5)
{
    const uint8_t c[6] = {c0, c1, (uint8_t)w, (uint8_t)(w >> 8), b4, b5};
    return cmd(c, sizeof c);
}

static uint32_t write_daq(uint8_t size, uint32_t addr)
{
    uint8_t c[8] = {XCP_CMD_WRITE_DAQ, 0xFFu, size, 0u};
    wr32(&c[4], addr);
    return cmd(c, sizeof c);
}

/* One list, ODT 0: meas[0] (with the time stamp), ODT 1: meas[1] and beta_b. */
static void daq_setup(uint8_t mode, uint8_t prescaler)
{
    const uint8_t f[] = {XCP_CMD_FREE_DAQ};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(f, sizeof f));
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_DAQ, 0u, 1u, 0u, 0u));
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_ODT, 0u, 0u, 2u, 0u));
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 0u, 1u));
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 1u, 2u));
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_SET_DAQ_PTR, 0u, 0u, 0u, 0u));
    TEST_ASSERT_EQUAL_UINT32(1u, write_daq(2u, MEAS_ADDR));
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_SET_DAQ_PTR, 0u, 0u, 1u, 0u));
    TEST_ASSERT_EQUAL_UINT32(1u, write_daq(4u, MEAS_ADDR + 4u));
    TEST_ASSERT_EQUAL_UINT32(1u, write_daq(2u, CAL_ADDR + BETA_OFF));
    const uint8_t m[8] = {XCP_CMD_SET_DAQ_LIST_MODE, mode, 0u, 0u, (uint8_t)XCP_EVENT_TICK, 0u, prescaler, 0u};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(m, sizeof m));
}

static void test_xcp_daq_event_two_odts_with_timestamp_gives_sample_in_order(void)
{
    connect();
    daq_setup(0x10u, 1u);
    TEST_ASSERT_EQUAL_UINT32(2u, send3(XCP_CMD_START_STOP_DAQ_LIST, 2u, 0u, 0u, 0u)); /* select */
    TEST_ASSERT_EQUAL_UINT8(0u, res[1]);                                               /* FIRST_PID */
    const uint8_t s[] = {XCP_CMD_START_STOP_SYNCH, 1u};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(s, sizeof s));
    TEST_ASSERT_TRUE(xcp_daq_running(&x));
    uint8_t dto[XCP_PACKET_MAX];
    xcp_daq_event(&x, 0x01020304u);
    TEST_ASSERT_EQUAL_UINT32(7u, xcp_daq_next(&x, dto)); /* PID, time stamp, 2 bytes */
    TEST_ASSERT_EQUAL_UINT8(0u, dto[0]);
    TEST_ASSERT_EQUAL_HEX32(0x01020304u, rd32(&dto[1]));
    TEST_ASSERT_EQUAL_UINT8(11u, dto[5]);
    TEST_ASSERT_EQUAL_UINT32(7u, xcp_daq_next(&x, dto)); /* PID, 4 + 2 bytes */
    TEST_ASSERT_EQUAL_UINT8(1u, dto[0]);
    TEST_ASSERT_EQUAL_INT32(-22, (int32_t)rd32(&dto[1]));
    TEST_ASSERT_EQUAL_UINT16(CALIB_FIXTURE_BETA_B_q15, (uint16_t)(dto[5] | (dto[6] << 8)));
    TEST_ASSERT_EQUAL_UINT32(0u, xcp_daq_next(&x, dto));
    TEST_ASSERT_EQUAL_UINT32(1u, x.samples);
    const uint8_t st[] = {XCP_CMD_GET_STATUS};
    (void)cmd(st, sizeof st);
    TEST_ASSERT_EQUAL_HEX8(0x40u, res[1]);
}

static void test_xcp_daq_event_prescaler_2_samples_every_other_event(void)
{
    connect();
    daq_setup(0x00u, 2u);
    TEST_ASSERT_EQUAL_UINT32(2u, send3(XCP_CMD_START_STOP_DAQ_LIST, 1u, 0u, 0u, 0u));
    uint8_t dto[XCP_PACKET_MAX];
    uint32_t dtos = 0u;
    for (uint32_t k = 0u; k < 6u; k++) {
        xcp_daq_event(&x, k * TICK_US);
        while (xcp_daq_next(&x, dto) != 0u) {
            dtos++;
        }
    }
    TEST_ASSERT_EQUAL_UINT32(3u, x.samples);
    TEST_ASSERT_EQUAL_UINT32(6u, dtos);
}

static void test_xcp_daq_abort_counts_overrun_and_next_event_starts_over(void)
{
    connect();
    daq_setup(0x10u, 1u);
    (void)send3(XCP_CMD_START_STOP_DAQ_LIST, 1u, 0u, 0u, 0u);
    uint8_t dto[XCP_PACKET_MAX];
    xcp_daq_event(&x, 0u);
    (void)xcp_daq_next(&x, dto);
    xcp_daq_abort(&x);
    TEST_ASSERT_EQUAL_UINT32(1u, x.overruns);
    TEST_ASSERT_EQUAL_UINT32(0u, xcp_daq_next(&x, dto));
    xcp_daq_event(&x, TICK_US);
    TEST_ASSERT_EQUAL_UINT32(7u, xcp_daq_next(&x, dto));
    TEST_ASSERT_EQUAL_UINT8(0u, dto[0]);
}

static void test_xcp_command_write_daq_outside_regions_gives_access_denied(void)
{
    connect();
    (void)send3(XCP_CMD_ALLOC_DAQ, 0u, 1u, 0u, 0u);
    (void)send3(XCP_CMD_ALLOC_ODT, 0u, 0u, 1u, 0u);
    (void)send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 0u, 1u);
    (void)send3(XCP_CMD_SET_DAQ_PTR, 0u, 0u, 0u, 0u);
    (void)write_daq(4u, 0x1000u);
    assert_error(XCP_ERR_ACCESS_DENIED);
}

static void test_xcp_command_write_daq_odt_overfull_gives_daq_config(void)
{
    connect();
    (void)send3(XCP_CMD_ALLOC_DAQ, 0u, 1u, 0u, 0u);
    (void)send3(XCP_CMD_ALLOC_ODT, 0u, 0u, 1u, 0u);
    (void)send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 0u, 2u);
    (void)send3(XCP_CMD_SET_DAQ_PTR, 0u, 0u, 0u, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, write_daq(4u, MEAS_ADDR));
    (void)write_daq(4u, MEAS_ADDR + 4u); /* 1 + 4 + 4 > 8 */
    assert_error(XCP_ERR_DAQ_CONFIG);
}

static void test_xcp_command_start_with_timestamp_overfull_gives_daq_config(void)
{
    connect();
    (void)send3(XCP_CMD_ALLOC_DAQ, 0u, 1u, 0u, 0u);
    (void)send3(XCP_CMD_ALLOC_ODT, 0u, 0u, 1u, 0u);
    (void)send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 0u, 1u);
    (void)send3(XCP_CMD_SET_DAQ_PTR, 0u, 0u, 0u, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, write_daq(4u, MEAS_ADDR)); /* fits without a time stamp */
    const uint8_t m[8] = {XCP_CMD_SET_DAQ_LIST_MODE, 0x10u, 0u, 0u, 0u, 0u, 1u, 0u};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(m, sizeof m));
    (void)send3(XCP_CMD_START_STOP_DAQ_LIST, 1u, 0u, 0u, 0u);
    assert_error(XCP_ERR_DAQ_CONFIG);
    TEST_ASSERT_FALSE(xcp_daq_running(&x));
}

static void test_xcp_command_alloc_beyond_tables_gives_memory_overflow(void)
{
    connect();
    (void)send3(XCP_CMD_ALLOC_DAQ, 0u, (uint16_t)(XCP_DAQ_LISTS_MAX + 1u), 0u, 0u);
    assert_error(XCP_ERR_MEMORY_OVERFLOW);
    (void)send3(XCP_CMD_ALLOC_DAQ, 0u, 1u, 0u, 0u);
    (void)send3(XCP_CMD_ALLOC_ODT, 0u, 0u, (uint8_t)(XCP_ODTS_MAX + 1u), 0u);
    assert_error(XCP_ERR_MEMORY_OVERFLOW);
}

static void test_xcp_command_alloc_odt_before_alloc_daq_gives_out_of_range(void)
{
    connect();
    (void)send3(XCP_CMD_ALLOC_ODT, 0u, 0u, 1u, 0u);
    assert_error(XCP_ERR_OUT_OF_RANGE);
}

static void test_xcp_command_set_daq_list_mode_other_event_gives_out_of_range(void)
{
    connect();
    (void)send3(XCP_CMD_ALLOC_DAQ, 0u, 1u, 0u, 0u);
    const uint8_t m[8] = {XCP_CMD_SET_DAQ_LIST_MODE, 0u, 0u, 0u, 1u, 0u, 1u, 0u};
    (void)cmd(m, sizeof m);
    assert_error(XCP_ERR_OUT_OF_RANGE);
}

static void test_xcp_command_get_daq_processor_info_gives_dynamic_lists(void)
{
    connect();
    const uint8_t c[] = {XCP_CMD_GET_DAQ_PROCESSOR_INFO};
    TEST_ASSERT_EQUAL_UINT32(8u, cmd(c, sizeof c));
    TEST_ASSERT_EQUAL_HEX8(0x13u, res[1]);
    TEST_ASSERT_EQUAL_UINT8(XCP_DAQ_LISTS_MAX, res[2]);
    TEST_ASSERT_EQUAL_UINT8(1u, res[4]);
    const uint8_t e[] = {XCP_CMD_GET_DAQ_EVENT_INFO, 0u, 0u, 0u};
    TEST_ASSERT_EQUAL_UINT32(7u, cmd(e, sizeof e));
    TEST_ASSERT_EQUAL_UINT8(5u, res[4]); /* 5 ms */
    TEST_ASSERT_EQUAL_UINT8(6u, res[5]); /* unit 1 ms */
}


/* ---------------------------------------------------------------- the other commands and their errors */

static void test_xcp_command_info_commands_give_their_fixed_answers(void)
{
    connect();
    const uint8_t cm[] = {XCP_CMD_GET_COMM_MODE_INFO};
    TEST_ASSERT_EQUAL_UINT32(8u, cmd(cm, sizeof cm));
    TEST_ASSERT_EQUAL_HEX8(0x10u, res[7]);
    const uint8_t sy[] = {XCP_CMD_SYNCH};
    TEST_ASSERT_EQUAL_UINT32(2u, cmd(sy, sizeof sy));
    assert_error(XCP_ERR_CMD_SYNCH);
    const uint8_t pg[] = {XCP_CMD_GET_PAG_PROCESSOR_INFO};
    TEST_ASSERT_EQUAL_UINT32(3u, cmd(pg, sizeof pg));
    TEST_ASSERT_EQUAL_UINT8(1u, res[1]);
    const uint8_t rs[] = {XCP_CMD_GET_DAQ_RESOLUTION_INFO};
    TEST_ASSERT_EQUAL_UINT32(8u, cmd(rs, sizeof rs));
    TEST_ASSERT_EQUAL_UINT8(7u, res[2]);
    TEST_ASSERT_EQUAL_HEX8(0x34u, res[5]); /* 4-byte time stamp, 1 us */
    const uint8_t ck[] = {XCP_CMD_GET_DAQ_CLOCK};
    TEST_ASSERT_EQUAL_UINT32(8u, cmd(ck, sizeof ck));
    TEST_ASSERT_EQUAL_UINT32(1234u, rd32(&res[4]));
    const uint8_t ev[] = {XCP_CMD_GET_DAQ_EVENT_INFO, 0u, 1u, 0u};
    (void)cmd(ev, sizeof ev);
    assert_error(XCP_ERR_OUT_OF_RANGE);
}

static void test_xcp_command_get_segment_info_gives_page_address_size_and_pages(void)
{
    connect();
    const uint8_t a[] = {XCP_CMD_GET_SEGMENT_INFO, 0u, 0u, 0u, 0u};
    TEST_ASSERT_EQUAL_UINT32(8u, cmd(a, sizeof a));
    TEST_ASSERT_EQUAL_HEX32(CAL_ADDR, rd32(&res[4]));
    const uint8_t n[] = {XCP_CMD_GET_SEGMENT_INFO, 0u, 0u, 1u, 0u};
    TEST_ASSERT_EQUAL_UINT32(8u, cmd(n, sizeof n));
    TEST_ASSERT_EQUAL_UINT32(CALPAGE_BYTES, rd32(&res[4]));
    const uint8_t st[] = {XCP_CMD_GET_SEGMENT_INFO, 1u, 0u, 0u, 0u};
    TEST_ASSERT_EQUAL_UINT32(6u, cmd(st, sizeof st));
    TEST_ASSERT_EQUAL_UINT8(CALPAGE_COUNT, res[1]);
    const uint8_t bad_mode[] = {XCP_CMD_GET_SEGMENT_INFO, 2u, 0u, 0u, 0u};
    (void)cmd(bad_mode, sizeof bad_mode);
    assert_error(XCP_ERR_MODE_NOT_VALID);
    const uint8_t bad_seg[] = {XCP_CMD_GET_SEGMENT_INFO, 0u, 1u, 0u, 0u};
    (void)cmd(bad_seg, sizeof bad_seg);
    assert_error(XCP_ERR_SEGMENT_NOT_VALID);
}

static void test_xcp_command_address_extension_or_bad_page_args_refused(void)
{
    connect();
    const uint8_t m[8] = {XCP_CMD_SET_MTA, 0u, 0u, 1u};
    (void)cmd(m, sizeof m);
    assert_error(XCP_ERR_OUT_OF_RANGE);
    const uint8_t u[8] = {XCP_CMD_SHORT_UPLOAD, 1u, 0u, 1u};
    (void)cmd(u, sizeof u);
    assert_error(XCP_ERR_OUT_OF_RANGE);
    const uint8_t seg[] = {XCP_CMD_SET_CAL_PAGE, 0x01u, 1u, 0u};
    (void)cmd(seg, sizeof seg);
    assert_error(XCP_ERR_SEGMENT_NOT_VALID);
    const uint8_t g1[] = {XCP_CMD_GET_CAL_PAGE, 0x01u, 1u};
    (void)cmd(g1, sizeof g1);
    assert_error(XCP_ERR_SEGMENT_NOT_VALID);
    const uint8_t g2[] = {XCP_CMD_GET_CAL_PAGE, 0x03u, 0u};
    (void)cmd(g2, sizeof g2);
    assert_error(XCP_ERR_MODE_NOT_VALID);
    const uint8_t cc[] = {XCP_CMD_COPY_CAL_PAGE, 1u, 1u, 0u, 0u};
    (void)cmd(cc, sizeof cc);
    assert_error(XCP_ERR_SEGMENT_NOT_VALID);
    const uint8_t d[] = {XCP_CMD_DOWNLOAD, 7u, 1u, 2u, 3u, 4u, 5u, 6u}; /* 7 > MAX_CTO - 2 */
    (void)cmd(d, sizeof d);
    assert_error(XCP_ERR_OUT_OF_RANGE);
}

static void test_xcp_command_daq_sequence_and_range_errors(void)
{
    connect();
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_DAQ, 0u, 2u, 0u, 0u));
    (void)send3(XCP_CMD_ALLOC_DAQ, 0u, 1u, 0u, 0u); /* again without FREE_DAQ */
    assert_error(XCP_ERR_SEQUENCE);
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_ODT, 0u, 0u, 1u, 0u));
    (void)send3(XCP_CMD_ALLOC_ODT, 0u, 0u, 1u, 0u); /* the same list twice */
    assert_error(XCP_ERR_SEQUENCE);
    (void)send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 1u, 1u); /* no ODT 1 */
    assert_error(XCP_ERR_OUT_OF_RANGE);
    (void)send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 0u, (uint8_t)(XCP_ENTRIES_MAX + 1u));
    assert_error(XCP_ERR_MEMORY_OVERFLOW);
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 0u, 1u));
    (void)send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 0u, 1u); /* the same ODT twice */
    assert_error(XCP_ERR_SEQUENCE);
    (void)send3(XCP_CMD_ALLOC_ODT, 0u, 1u, 1u, 0u); /* ODTs after entries */
    assert_error(XCP_ERR_SEQUENCE);
    (void)write_daq(1u, MEAS_ADDR); /* no SET_DAQ_PTR yet */
    assert_error(XCP_ERR_SEQUENCE);
    (void)send3(XCP_CMD_SET_DAQ_PTR, 0u, 0u, 0u, 1u); /* no entry 1 */
    assert_error(XCP_ERR_OUT_OF_RANGE);
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_SET_DAQ_PTR, 0u, 0u, 0u, 0u));
    uint8_t w[8] = {XCP_CMD_WRITE_DAQ, 0u, 1u, 0u}; /* a bit offset: no bit entries */
    wr32(&w[4], MEAS_ADDR);
    (void)cmd(w, sizeof w);
    assert_error(XCP_ERR_OUT_OF_RANGE);
    const uint8_t mm[8] = {XCP_CMD_SET_DAQ_LIST_MODE, 0x20u, 0u, 0u, 0u, 0u, 1u, 0u}; /* PID_OFF */
    (void)cmd(mm, sizeof mm);
    assert_error(XCP_ERR_MODE_NOT_VALID);
    (void)send3(XCP_CMD_START_STOP_DAQ_LIST, 1u, 0u, 0u, 0u); /* no mode set, entry not written */
    assert_error(XCP_ERR_DAQ_CONFIG);
    (void)send3(XCP_CMD_START_STOP_DAQ_LIST, 3u, 0u, 0u, 0u);
    assert_error(XCP_ERR_MODE_NOT_VALID);
    (void)send3(XCP_CMD_START_STOP_DAQ_LIST, 1u, 5u, 0u, 0u);
    assert_error(XCP_ERR_OUT_OF_RANGE);
    const uint8_t sy[] = {XCP_CMD_START_STOP_SYNCH, 3u};
    (void)cmd(sy, sizeof sy);
    assert_error(XCP_ERR_MODE_NOT_VALID);
    const uint8_t gm[] = {XCP_CMD_GET_DAQ_LIST_MODE, 0u, 9u, 0u};
    (void)cmd(gm, sizeof gm);
    assert_error(XCP_ERR_OUT_OF_RANGE);
    const uint8_t cl[] = {XCP_CMD_CLEAR_DAQ_LIST, 0u, 9u, 0u};
    (void)cmd(cl, sizeof cl);
    assert_error(XCP_ERR_OUT_OF_RANGE);
}

static void test_xcp_command_running_list_refuses_reconfiguration_until_stopped(void)
{
    connect();
    daq_setup(0x10u, 1u);
    (void)send3(XCP_CMD_START_STOP_DAQ_LIST, 1u, 0u, 0u, 0u);
    const uint8_t gm[] = {XCP_CMD_GET_DAQ_LIST_MODE, 0u, 0u, 0u};
    TEST_ASSERT_EQUAL_UINT32(8u, cmd(gm, sizeof gm));
    TEST_ASSERT_EQUAL_HEX8(0x50u, res[1]); /* running, time stamped */
    (void)send3(XCP_CMD_ALLOC_DAQ, 0u, 1u, 0u, 0u);
    assert_error(XCP_ERR_DAQ_ACTIVE);
    (void)send3(XCP_CMD_ALLOC_ODT, 0u, 0u, 1u, 0u);
    assert_error(XCP_ERR_DAQ_ACTIVE);
    (void)send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 0u, 1u);
    assert_error(XCP_ERR_DAQ_ACTIVE);
    (void)send3(XCP_CMD_SET_DAQ_PTR, 0u, 0u, 0u, 0u);
    assert_error(XCP_ERR_DAQ_ACTIVE);
    const uint8_t m[8] = {XCP_CMD_SET_DAQ_LIST_MODE, 0u, 0u, 0u, 0u, 0u, 1u, 0u};
    (void)cmd(m, sizeof m);
    assert_error(XCP_ERR_DAQ_ACTIVE);
    TEST_ASSERT_EQUAL_UINT32(2u, send3(XCP_CMD_START_STOP_DAQ_LIST, 0u, 0u, 0u, 0u)); /* stop */
    TEST_ASSERT_FALSE(xcp_daq_running(&x));
    (void)send3(XCP_CMD_START_STOP_DAQ_LIST, 1u, 0u, 0u, 0u);
    const uint8_t stop_all[] = {XCP_CMD_START_STOP_SYNCH, 0u};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(stop_all, sizeof stop_all));
    TEST_ASSERT_FALSE(xcp_daq_running(&x));
    (void)send3(XCP_CMD_START_STOP_DAQ_LIST, 2u, 0u, 0u, 0u);
    const uint8_t stop_sel[] = {XCP_CMD_START_STOP_SYNCH, 2u};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(stop_sel, sizeof stop_sel));
    TEST_ASSERT_FALSE(xcp_daq_running(&x));
    const uint8_t cl[] = {XCP_CMD_CLEAR_DAQ_LIST, 0u, 0u, 0u};
    TEST_ASSERT_EQUAL_UINT32(1u, cmd(cl, sizeof cl));
    (void)send3(XCP_CMD_START_STOP_DAQ_LIST, 1u, 0u, 0u, 0u); /* cleared entries: nothing to send */
    assert_error(XCP_ERR_DAQ_CONFIG);
}

static void test_xcp_daq_event_two_lists_and_unsent_sample_counted(void)
{
    connect();
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_DAQ, 0u, 2u, 0u, 0u));
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_ODT, 0u, 0u, 1u, 0u));
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_ODT, 0u, 1u, 1u, 0u));
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 0u, 1u));
    TEST_ASSERT_EQUAL_UINT32(1u, send3(XCP_CMD_ALLOC_ODT_ENTRY, 0u, 1u, 0u, 1u));
    (void)send3(XCP_CMD_SET_DAQ_PTR, 0u, 0u, 0u, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, write_daq(4u, MEAS_ADDR));
    (void)send3(XCP_CMD_SET_DAQ_PTR, 0u, 1u, 0u, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, write_daq(4u, MEAS_ADDR + 8u));
    for (uint8_t d = 0u; d < 2u; d++) {
        const uint8_t m[8] = {XCP_CMD_SET_DAQ_LIST_MODE, 0u, d, 0u, 0u, 0u, 1u, 0u};
        TEST_ASSERT_EQUAL_UINT32(1u, cmd(m, sizeof m));
        TEST_ASSERT_EQUAL_UINT32(2u, send3(XCP_CMD_START_STOP_DAQ_LIST, 1u, d, 0u, 0u));
        TEST_ASSERT_EQUAL_UINT8(d, res[1]); /* FIRST_PID: the list's absolute ODT number */
    }
    uint8_t dto[XCP_PACKET_MAX];
    xcp_daq_event(&x, 0u);
    TEST_ASSERT_EQUAL_UINT32(5u, xcp_daq_next(&x, dto));
    TEST_ASSERT_EQUAL_UINT8(0u, dto[0]);
    TEST_ASSERT_EQUAL_UINT32(11u, rd32(&dto[1]));
    xcp_daq_event(&x, TICK_US); /* list 1's DTO of the first sample never went */
    TEST_ASSERT_EQUAL_UINT32(1u, x.overruns);
    TEST_ASSERT_EQUAL_UINT32(5u, xcp_daq_next(&x, dto));
    TEST_ASSERT_EQUAL_UINT32(5u, xcp_daq_next(&x, dto));
    TEST_ASSERT_EQUAL_UINT8(1u, dto[0]);
    TEST_ASSERT_EQUAL_UINT32(33u, rd32(&dto[1]));
    TEST_ASSERT_EQUAL_UINT32(0u, xcp_daq_next(&x, dto));
}

static void test_xcp_region_and_null_arguments_refused(void)
{
    xcp_t y;
    xcp_init(&y, 8u, TICK_US);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_ACCESS, xcp_region_add(&y, 0u, (const uint8_t *)meas, 0u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_ACCESS, xcp_region_add(&y, 0xFFFFFFF0u, (const uint8_t *)meas, 16u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, xcp_region_add(&y, 0u, NULL, 4u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, xcp_region_add(NULL, 0u, (const uint8_t *)meas, 4u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, xcp_cal_add(&y, 0u, NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, xcp_id_set(&y, 0u, NULL, 1u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_ACCESS, xcp_cal_add(&x, CAL_ADDR + 0x100000u, &cp)); /* a second one */
    for (uint32_t i = 0u; i < XCP_REGIONS_MAX; i++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, xcp_region_add(&y, i * 16u, (const uint8_t *)meas, 16u));
    }
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_ACCESS, xcp_region_add(&y, 0x1000u, (const uint8_t *)meas, 16u));
    xcp_init(NULL, 8u, TICK_US);
    xcp_daq_event(NULL, 0u);
    xcp_daq_abort(NULL);
    TEST_ASSERT_FALSE(xcp_daq_running(NULL));
    uint8_t dto[XCP_PACKET_MAX];
    TEST_ASSERT_EQUAL_UINT32(0u, xcp_daq_next(NULL, dto));
    const uint8_t c[] = {XCP_CMD_CONNECT, 0u};
    TEST_ASSERT_EQUAL_UINT32(0u, xcp_command(NULL, c, sizeof c, 0u, res));
    TEST_ASSERT_EQUAL_UINT32(0u, xcp_command(&x, c, 0u, 0u, res));
    TEST_ASSERT_EQUAL_UINT32(0u, xcp_command(&x, c, 9u, 0u, res)); /* longer than MAX_CTO */
    TEST_ASSERT_NULL(calpage_active(NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, calpage_init(NULL, &ref));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, calpage_read(&cp, 0u, NULL, 1u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, calpage_write(&cp, 0u, NULL, 1u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, calpage_select(NULL, true, true, 0u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, calpage_copy(NULL, 1u, 0u));
}

static void test_calpage_init_bad_reference_gives_err_calib(void)
{
    calpage_t c2;
    brake_calib_t bad = ref;
    bad.crc32 ^= 1u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calpage_init(&c2, &bad));
    bad = ref;
    bad.beta_b_q15 = 0u;
    bad.crc32 = calib_check_crc32(&bad);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calpage_init(&c2, &bad));
    uint8_t b[2];
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, calpage_read(&cp, CALPAGE_BYTES - 1u, b, 2u));
}

/* ---------------------------------------------------------------- the application */

static void app_started(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_init(&app, &ref));
    fake_hal.xcp_packet_max = 8u;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_xcp_start(&app, id, (uint32_t)(sizeof id - 1u)));
}

static void test_app_xcp_start_no_transport_gives_err_io_calib_unchanged(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_init(&app, &ref));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_IO, app_xcp_start(&app, id, (uint32_t)(sizeof id - 1u)));
    TEST_ASSERT_EQUAL_PTR(&ref, app.calib);
    TEST_ASSERT_EQUAL_PTR(&ref, app.ecu.ctrl.calib);
}

static void test_app_xcp_start_controller_runs_on_working_page(void)
{
    app_started();
    TEST_ASSERT_EQUAL_PTR(&app.cal.working, app.calib);
    TEST_ASSERT_EQUAL_PTR(&app.cal.working, app.ecu.ctrl.calib);
    TEST_ASSERT_EQUAL_MEMORY(&ref, &app.cal.working, sizeof ref);
}

/* A DOWNLOAD served in a tick: the controller has the new value from the
 * next step on, the CRC scan starts over on it and finds nothing over many
 * whole passes, and the watchdog keeps being kicked. */
static void test_app_tick_xcp_download_takes_effect_scan_stays_good(void)
{
    app_started();
    uint32_t beta_addr = 0u;
    TEST_ASSERT_EQUAL_INT(HAL_OK, hal_xcp_address(&app.cal.working.beta_b_q15, &beta_addr));
    const uint8_t c[] = {XCP_CMD_CONNECT, 0u};
    uint8_t mta[8] = {XCP_CMD_SET_MTA, 0u, 0u, 0u};
    wr32(&mta[4], beta_addr);
    const uint8_t d[] = {XCP_CMD_DOWNLOAD, 2u, (uint8_t)BETA_VALID_q15, (uint8_t)(BETA_VALID_q15 >> 8)};
    /* The scan past beta_b first (CALIB_CHECK_SCAN_CHUNK_BYTES a tick), so
     * the write lands on bytes this pass has already covered. */
    uint32_t t = 0u;
    const uint32_t ticks_past = BETA_OFF / CALIB_CHECK_SCAN_CHUNK_BYTES + 1u;
    for (uint32_t k = 0u; k < ticks_past; k++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, t += TICK_US));
    }
    TEST_ASSERT_TRUE(app.crc_scan.offset_bytes > BETA_OFF + 2u);
    TEST_ASSERT_EQUAL_INT(HAL_OK, fake_hal_xcp_push(c, sizeof c));
    TEST_ASSERT_EQUAL_INT(HAL_OK, fake_hal_xcp_push(mta, sizeof mta));
    TEST_ASSERT_EQUAL_INT(HAL_OK, fake_hal_xcp_push(d, sizeof d));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, t += TICK_US));
    TEST_ASSERT_EQUAL_UINT32(3u, fake_hal.xcp_tx_count); /* three responses */
    TEST_ASSERT_EQUAL_HEX8(XCP_PID_RES, fake_hal.xcp_tx[2][0]);
    TEST_ASSERT_EQUAL_UINT16(BETA_VALID_q15, app.ecu.ctrl.calib->beta_b_q15);
    const uint32_t kicks = fake_hal.kicks;
    for (uint32_t k = 0u; k < 40u; k++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, t += TICK_US));
    }
    TEST_ASSERT_FALSE(app.calib_crc_failed);
    TEST_ASSERT_TRUE(app.crc_scan.passes >= 4u);
    TEST_ASSERT_EQUAL_UINT32(kicks + 40u, fake_hal.kicks);
}

/* A change the slave did not commit (behind the application's back, after
 * the scan passed it) is found: what the scan restart of a commit avoids. */
static void test_app_tick_working_page_changed_without_commit_fails_scan(void)
{
    app_started();
    uint32_t t = 0u;
    for (uint32_t k = 0u; k < BETA_OFF / CALIB_CHECK_SCAN_CHUNK_BYTES + 1u; k++) {
        (void)app_tick(&app, t += TICK_US);
    }
    app.cal.working.beta_b_q15 = (uint16_t)BETA_VALID_q15;
    for (uint32_t k = 0u; k < 20u; k++) {
        (void)app_tick(&app, t += TICK_US);
    }
    TEST_ASSERT_TRUE(app.calib_crc_failed);
}

static void test_app_tick_xcp_daq_sample_after_step_carries_tick_count(void)
{
    app_started();
    uint32_t ticks_addr = 0u;
    TEST_ASSERT_EQUAL_INT(HAL_OK, hal_xcp_address(&app.ticks, &ticks_addr));
    uint8_t w[8] = {XCP_CMD_WRITE_DAQ, 0xFFu, 4u, 0u};
    wr32(&w[4], ticks_addr);
    const uint8_t cmds[][8] = {
        {XCP_CMD_CONNECT, 0u},
        {XCP_CMD_ALLOC_DAQ, 0u, 1u, 0u},
        {XCP_CMD_ALLOC_ODT, 0u, 0u, 0u, 1u},
        {XCP_CMD_ALLOC_ODT_ENTRY, 0u, 0u, 0u, 0u, 1u},
        {XCP_CMD_SET_DAQ_PTR, 0u, 0u, 0u, 0u, 0u},
        {w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]},
        {XCP_CMD_SET_DAQ_LIST_MODE, 0u, 0u, 0u, 0u, 0u, 1u, 0u},
        {XCP_CMD_START_STOP_DAQ_LIST, 1u, 0u, 0u},
    };
    const uint32_t lens[] = {2u, 4u, 5u, 6u, 6u, 8u, 8u, 4u};
    for (uint32_t i = 0u; i < 8u; i++) {
        TEST_ASSERT_EQUAL_INT(HAL_OK, fake_hal_xcp_push(cmds[i], lens[i]));
    }
    uint32_t t = 0u;
    (void)app_tick(&app, t += TICK_US); /* 4 commands */
    (void)app_tick(&app, t += TICK_US); /* 4 more: started after this tick's sample */
    TEST_ASSERT_EQUAL_UINT32(8u, fake_hal.xcp_tx_count);
    (void)app_tick(&app, t += TICK_US); /* the first sample */
    TEST_ASSERT_EQUAL_UINT32(9u, fake_hal.xcp_tx_count);
    TEST_ASSERT_EQUAL_UINT32(5u, fake_hal.xcp_tx_len[8]);
    TEST_ASSERT_EQUAL_UINT8(0u, fake_hal.xcp_tx[8][0]);
    TEST_ASSERT_EQUAL_UINT32(app.ticks, rd32(&fake_hal.xcp_tx[8][1]));
}

static void test_app_tick_xcp_commands_per_tick_bounded(void)
{
    app_started();
    const uint8_t c[] = {XCP_CMD_CONNECT, 0u};
    for (uint32_t i = 0u; i < APP_XCP_COMMANDS_PER_TICK + 2u; i++) {
        TEST_ASSERT_EQUAL_INT(HAL_OK, fake_hal_xcp_push(c, sizeof c));
    }
    (void)app_tick(&app, TICK_US);
    TEST_ASSERT_EQUAL_UINT32(APP_XCP_COMMANDS_PER_TICK, fake_hal.xcp_tx_count);
}

/* ---------------------------------------------------------------- XCP on CAN */

static void test_xcp_can_pack_response_on_res_id_dlc_is_length(void)
{
    const uint8_t p[3] = {0xFFu, 1u, 2u};
    hal_can_frame_t f;
    TEST_ASSERT_EQUAL_INT(HAL_OK, xcp_can_pack(p, 3u, &f));
    TEST_ASSERT_EQUAL_HEX32(CAN_ID_XCP_RES, f.id);
    TEST_ASSERT_FALSE(f.extended);
    TEST_ASSERT_EQUAL_UINT8(3u, f.dlc);
    TEST_ASSERT_EQUAL_MEMORY(p, f.data, 3u);
    TEST_ASSERT_EQUAL_INT(HAL_ERR_RANGE, xcp_can_pack(p, 9u, &f));
    TEST_ASSERT_EQUAL_INT(HAL_ERR_RANGE, xcp_can_pack(p, 0u, &f));
}

static void test_xcp_can_unpack_command_frame_gives_packet_other_id_channel(void)
{
    hal_can_frame_t f = {.id = CAN_ID_XCP_CMD, .dlc = 2u, .data = {0xFFu, 0u}};
    uint8_t p[8];
    uint32_t n = 0u;
    TEST_ASSERT_TRUE(xcp_can_is_cmd(&f));
    TEST_ASSERT_EQUAL_INT(HAL_OK, xcp_can_unpack(&f, p, sizeof p, &n));
    TEST_ASSERT_EQUAL_UINT32(2u, n);
    TEST_ASSERT_EQUAL_HEX8(0xFFu, p[0]);
    f.id = CAN_ID_XCP_RES;
    TEST_ASSERT_EQUAL_INT(HAL_ERR_CHANNEL, xcp_can_unpack(&f, p, sizeof p, &n));
    f.id = CAN_ID_XCP_CMD;
    f.extended = true;
    TEST_ASSERT_FALSE(xcp_can_is_cmd(&f));
    f.extended = false;
    f.dlc = 0u;
    TEST_ASSERT_EQUAL_INT(HAL_ERR_RANGE, xcp_can_unpack(&f, p, sizeof p, &n));
}

static void test_xcp_can_ids_above_every_bus_message(void)
{
    TEST_ASSERT_TRUE(CAN_ID_XCP_CMD > CAN_MSGS_ID_VCU_DIAG_FAULTS);
    TEST_ASSERT_TRUE(CAN_ID_XCP_CMD > 0x7E9u); /* the freshness synchronisation frames */
    TEST_ASSERT_TRUE(CAN_ID_XCP_CMD > 0x7F1u); /* the host links' lockstep sync frames (hal/host_link.h) */
    TEST_ASSERT_TRUE(CAN_ID_XCP_RES <= 0x7FFu);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_xcp_command_before_connect_gives_no_response);
    RUN_TEST(test_xcp_command_connect_gives_cal_daq_intel_and_packet_sizes);
    RUN_TEST(test_xcp_init_large_packet_clamped_to_packet_max);
    RUN_TEST(test_xcp_command_disconnect_then_silent);
    RUN_TEST(test_xcp_command_unknown_gives_cmd_unknown);
    RUN_TEST(test_xcp_command_short_packet_gives_cmd_syntax);
    RUN_TEST(test_xcp_command_get_id_then_upload_gives_name);
    RUN_TEST(test_xcp_command_short_upload_beta_gives_calibration_value);
    RUN_TEST(test_xcp_command_upload_measurement_gives_bytes_and_moves_mta);
    RUN_TEST(test_xcp_command_upload_outside_regions_gives_access_denied);
    RUN_TEST(test_xcp_command_upload_longer_than_cto_gives_out_of_range);
    RUN_TEST(test_xcp_command_download_valid_beta_commits_and_reseals_crc);
    RUN_TEST(test_xcp_command_download_beta_below_curve_i_gives_out_of_range_page_unchanged);
    RUN_TEST(test_xcp_command_download_beta_one_gives_out_of_range);
    RUN_TEST(test_xcp_command_download_to_measurement_gives_access_denied);
    RUN_TEST(test_xcp_command_download_outside_regions_gives_access_denied);
    RUN_TEST(test_xcp_command_download_read_only_fields_gives_write_protected);
    RUN_TEST(test_xcp_command_download_tool_on_reference_gives_write_protected);
    RUN_TEST(test_calpage_write_working_crc_broken_gives_err_calib_not_resealed);
    RUN_TEST(test_calpage_write_longer_than_write_max_gives_err_access_unchanged);
    RUN_TEST(test_xcp_command_set_cal_page_reference_reads_reference_and_ecu_moves);
    RUN_TEST(test_xcp_command_set_cal_page_bad_page_gives_page_not_valid);
    RUN_TEST(test_xcp_command_copy_cal_page_reference_over_working_restores);
    RUN_TEST(test_xcp_daq_event_two_odts_with_timestamp_gives_sample_in_order);
    RUN_TEST(test_xcp_daq_event_prescaler_2_samples_every_other_event);
    RUN_TEST(test_xcp_daq_abort_counts_overrun_and_next_event_starts_over);
    RUN_TEST(test_xcp_command_write_daq_outside_regions_gives_access_denied);
    RUN_TEST(test_xcp_command_write_daq_odt_overfull_gives_daq_config);
    RUN_TEST(test_xcp_command_start_with_timestamp_overfull_gives_daq_config);
    RUN_TEST(test_xcp_command_alloc_beyond_tables_gives_memory_overflow);
    RUN_TEST(test_xcp_command_alloc_odt_before_alloc_daq_gives_out_of_range);
    RUN_TEST(test_xcp_command_set_daq_list_mode_other_event_gives_out_of_range);
    RUN_TEST(test_xcp_command_get_daq_processor_info_gives_dynamic_lists);
    RUN_TEST(test_xcp_command_info_commands_give_their_fixed_answers);
    RUN_TEST(test_xcp_command_get_segment_info_gives_page_address_size_and_pages);
    RUN_TEST(test_xcp_command_address_extension_or_bad_page_args_refused);
    RUN_TEST(test_xcp_command_daq_sequence_and_range_errors);
    RUN_TEST(test_xcp_command_running_list_refuses_reconfiguration_until_stopped);
    RUN_TEST(test_xcp_daq_event_two_lists_and_unsent_sample_counted);
    RUN_TEST(test_xcp_region_and_null_arguments_refused);
    RUN_TEST(test_calpage_init_bad_reference_gives_err_calib);
    RUN_TEST(test_app_xcp_start_no_transport_gives_err_io_calib_unchanged);
    RUN_TEST(test_app_xcp_start_controller_runs_on_working_page);
    RUN_TEST(test_app_tick_xcp_download_takes_effect_scan_stays_good);
    RUN_TEST(test_app_tick_working_page_changed_without_commit_fails_scan);
    RUN_TEST(test_app_tick_xcp_daq_sample_after_step_carries_tick_count);
    RUN_TEST(test_app_tick_xcp_commands_per_tick_bounded);
    RUN_TEST(test_xcp_can_pack_response_on_res_id_dlc_is_length);
    RUN_TEST(test_xcp_can_unpack_command_frame_gives_packet_other_id_channel);
    RUN_TEST(test_xcp_can_ids_above_every_bus_message);
    return UNITY_END();
}
