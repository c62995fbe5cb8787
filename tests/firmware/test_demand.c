/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "demand.h"
#include "fxp.h"
#include "unity.h"

static brake_calib_t cal;

void setUp(void)
{
    cal = calib_fixture_ma2020();
}
void tearDown(void) {}

static void test_demand_compute_released_pedal_gives_zero(void)
{
    demand_t d;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, 0, 0, &d));
    TEST_ASSERT_EQUAL_INT32(0, d.z_q15);
    TEST_ASSERT_EQUAL_INT32(0, d.force_N);
    TEST_ASSERT_EQUAL_UINT32(0u, d.flags);
    /* inside the 0..100 kPa dead band and below the table (sensor offset) */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, 100, 0, &d));
    TEST_ASSERT_EQUAL_INT32(0, d.z_q15);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, -50, 0, &d));
    TEST_ASSERT_EQUAL_INT32(0, d.z_q15);
    TEST_ASSERT_EQUAL_UINT32(0u, d.flags);
}

static void test_demand_compute_mcp_at_breakpoint_gives_table_z(void)
{
    demand_t d;
    /* 1100 kPa: z = 0.1 (3277); F = 13633 * 3277 / 32768 = 1363.38 -> 1363 N */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, 1100, 0, &d));
    TEST_ASSERT_EQUAL_INT32(3277, d.z_q15);
    TEST_ASSERT_EQUAL_INT32(1363, d.force_N);
}

static void test_demand_compute_mcp_between_breakpoints_interpolates(void)
{
    demand_t d;
    /* 600 kPa: half way 0 -> 3277 = 1638.5 -> 1639; F = 13633 * 1639 / 32768
     * = 681.9 -> 682 N */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, 600, 0, &d));
    TEST_ASSERT_EQUAL_INT32(1639, d.z_q15);
    TEST_ASSERT_EQUAL_INT32(682, d.force_N);
    /* 3350 kPa: between 2600 (8192) and 4100 (13107): 8192 + 4915/2 = 10649.5
     * -> 10650 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, 3350, 0, &d));
    TEST_ASSERT_EQUAL_INT32(10650, d.z_q15);
}

static void test_demand_compute_mcp_top_gives_full_weight(void)
{
    demand_t d;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, 10100, 0, &d));
    TEST_ASSERT_EQUAL_INT32(FXP_Q15_ONE, d.z_q15);
    TEST_ASSERT_EQUAL_INT32(13633, d.force_N);
    TEST_ASSERT_EQUAL_UINT32(0u, d.flags);
}

static void test_demand_compute_mcp_beyond_table_flags_saturated(void)
{
    demand_t d;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, 12000, 0, &d));
    TEST_ASSERT_EQUAL_INT32(FXP_Q15_ONE, d.z_q15);
    TEST_ASSERT_EQUAL_INT32(13633, d.force_N);
    TEST_ASSERT_EQUAL_UINT32(DEMAND_SATURATED, d.flags);
}

static void test_demand_compute_pedal_source_reads_pedal(void)
{
    demand_t d;
    cal.demand_source = CALIB_DEMAND_SRC_PEDAL;
    /* pedal 600 permille: z 0.5 (16384); F = 13633 / 2 = 6816.5 -> 6817 N;
     * the MCP input is ignored */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, 10100, 600, &d));
    TEST_ASSERT_EQUAL_INT32(16384, d.z_q15);
    TEST_ASSERT_EQUAL_INT32(6817, d.force_N);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, 0, 1001, &d));
    TEST_ASSERT_EQUAL_UINT32(DEMAND_SATURATED, d.flags);
}

static void test_demand_compute_table_above_one_clamps_z(void)
{
    demand_t d;
    cal.demand_mcp_z_q15[CALIB_DEMAND_POINTS - 1u] = 40000u;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, demand_compute(&cal, 10100, 0, &d));
    TEST_ASSERT_EQUAL_INT32(FXP_Q15_ONE, d.z_q15);
    TEST_ASSERT_EQUAL_INT32(13633, d.force_N);
}

static void test_demand_compute_bad_source_returns_error_and_zero(void)
{
    demand_t d;
    cal.demand_source = 7u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_DEMAND_SOURCE, demand_compute(&cal, 5000, 500, &d));
    TEST_ASSERT_EQUAL_INT32(0, d.z_q15);
    TEST_ASSERT_EQUAL_INT32(0, d.force_N);
}

static void test_demand_compute_null_returns_error(void)
{
    demand_t d;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, demand_compute(NULL, 5000, 0, &d));
    TEST_ASSERT_EQUAL_INT32(0, d.z_q15);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, demand_compute(&cal, 5000, 0, NULL));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_demand_compute_released_pedal_gives_zero);
    RUN_TEST(test_demand_compute_mcp_at_breakpoint_gives_table_z);
    RUN_TEST(test_demand_compute_mcp_between_breakpoints_interpolates);
    RUN_TEST(test_demand_compute_mcp_top_gives_full_weight);
    RUN_TEST(test_demand_compute_mcp_beyond_table_flags_saturated);
    RUN_TEST(test_demand_compute_pedal_source_reads_pedal);
    RUN_TEST(test_demand_compute_table_above_one_clamps_z);
    RUN_TEST(test_demand_compute_bad_source_returns_error_and_zero);
    RUN_TEST(test_demand_compute_null_returns_error);
    return UNITY_END();
}
