/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "demand.h"
#include "unity.h"
#include "vote.h"

static brake_calib_t cal;
static vote_state_t v;
static brake_inputs_t in;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    vote_init(&v);
    in = (brake_inputs_t){0};
}
void tearDown(void) {}

static demand_t z_mcp(int32_t kPa)
{
    demand_t d;
    (void)demand_compute_source(&cal, CALIB_DEMAND_SRC_MCP, kPa, 0, &d);
    return d;
}

static demand_t z_pedal(int32_t permille)
{
    demand_t d;
    (void)demand_compute_source(&cal, CALIB_DEMAND_SRC_PEDAL, 0, permille, &d);
    return d;
}

static brake_tick_t vote(int32_t mcp_kPa, int32_t a_permille, int32_t b_permille)
{
    in.master_cyl_pressure_kPa = mcp_kPa;
    in.brake_pedal_permille = a_permille;
    in.brake_pedal_b_permille = b_permille;
    brake_tick_t t = {0};
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, vote_step(&cal, &v, &in, &t));
    return t;
}

/* z 0.30 on both fixture maps: 3100 kPa and 400 permille. */
#define MCP_Z30_kPa 3100
#define PEDAL_Z30_permille 400

static void test_vote_step_all_agree_calibrated_source_decides(void)
{
    brake_tick_t t = vote(MCP_Z30_kPa, PEDAL_Z30_permille, PEDAL_Z30_permille + 20);
    TEST_ASSERT_EQUAL_INT32(z_mcp(MCP_Z30_kPa).z_q15, t.dem.z_q15);
    TEST_ASSERT_EQUAL_INT32(z_mcp(MCP_Z30_kPa).force_N, t.dem.force_N);
    TEST_ASSERT_EQUAL_UINT8(0u, t.demand_excluded_mask);
    TEST_ASSERT_FALSE(t.demand_implausible);
    cal.demand_source = CALIB_DEMAND_SRC_PEDAL;
    t = vote(MCP_Z30_kPa, PEDAL_Z30_permille + 20, PEDAL_Z30_permille);
    TEST_ASSERT_EQUAL_INT32(z_pedal(PEDAL_Z30_permille + 20).z_q15, t.dem.z_q15);
}

static void test_vote_step_pedal_a_high_outvoted_at_once_excluded_after_debounce_latched(void)
{
    const int32_t want = z_mcp(MCP_Z30_kPa).z_q15;
    brake_tick_t t = {0};
    for (unsigned k = 1u; k < VOTE_DEBOUNCE_TICKS; k++) {
        t = vote(MCP_Z30_kPa, 1000, PEDAL_Z30_permille);
        TEST_ASSERT_EQUAL_INT32(want, t.dem.z_q15); /* never the stuck sensor's full braking */
        TEST_ASSERT_EQUAL_UINT8(0u, t.demand_excluded_mask);
    }
    t = vote(MCP_Z30_kPa, 1000, PEDAL_Z30_permille);
    TEST_ASSERT_EQUAL_UINT8(1u << VOTE_SRC_PEDAL_A, t.demand_excluded_mask);
    TEST_ASSERT_FALSE(t.demand_implausible);
    TEST_ASSERT_EQUAL_INT32(want, t.dem.z_q15);
    /* Agreeing again by chance does not bring it back. */
    for (int k = 0; k < 50; k++) {
        t = vote(MCP_Z30_kPa, PEDAL_Z30_permille, PEDAL_Z30_permille);
    }
    TEST_ASSERT_EQUAL_UINT8(1u << VOTE_SRC_PEDAL_A, t.demand_excluded_mask);
    /* ... and it has no say any more: the driver releases, A stays high. */
    t = vote(0, 1000, 0);
    TEST_ASSERT_EQUAL_INT32(0, t.dem.z_q15);
    TEST_ASSERT_FALSE(t.demand_implausible);
}

static void test_vote_step_pedal_b_zero_outvoted_mcp_decides(void)
{
    brake_tick_t t = {0};
    for (unsigned k = 0u; k < VOTE_DEBOUNCE_TICKS; k++) {
        t = vote(MCP_Z30_kPa, PEDAL_Z30_permille, 0);
        TEST_ASSERT_EQUAL_INT32(z_mcp(MCP_Z30_kPa).z_q15, t.dem.z_q15);
    }
    TEST_ASSERT_EQUAL_UINT8(1u << VOTE_SRC_PEDAL_B, t.demand_excluded_mask);
    /* MCP and A left: they agree, the MCP decides; B has no say. */
    t = vote(MCP_Z30_kPa, PEDAL_Z30_permille + 10, 1000);
    TEST_ASSERT_EQUAL_INT32(z_mcp(MCP_Z30_kPa).z_q15, t.dem.z_q15);
    TEST_ASSERT_FALSE(t.demand_implausible);
}

static void test_vote_step_mcp_outvoted_mean_of_pedals(void)
{
    const demand_t a = z_pedal(PEDAL_Z30_permille);
    const demand_t b = z_pedal(PEDAL_Z30_permille + 30);
    const int32_t mean = (a.z_q15 + b.z_q15) / 2;
    brake_tick_t t = {0};
    for (unsigned k = 0u; k < VOTE_DEBOUNCE_TICKS; k++) {
        t = vote(0, PEDAL_Z30_permille, PEDAL_Z30_permille + 30);
        TEST_ASSERT_EQUAL_INT32(mean, t.dem.z_q15);
    }
    TEST_ASSERT_EQUAL_UINT8(1u << VOTE_SRC_MCP, t.demand_excluded_mask);
    /* force = round(z * weight) of the mean, as demand.c forms it */
    TEST_ASSERT_INT32_WITHIN(1, (int32_t)(((int64_t)CALIB_FIXTURE_WEIGHT_N * mean) / 32768), t.dem.force_N);
    /* After the exclusion the two pedals alone: still their mean. */
    t = vote(8000, PEDAL_Z30_permille, PEDAL_Z30_permille + 30);
    TEST_ASSERT_EQUAL_INT32(mean, t.dem.z_q15);
    TEST_ASSERT_FALSE(t.demand_implausible);
}

static void test_vote_step_odd_for_one_tick_less_than_debounce_not_excluded(void)
{
    for (int round = 0; round < 3; round++) {
        for (unsigned k = 1u; k < VOTE_DEBOUNCE_TICKS; k++) {
            TEST_ASSERT_EQUAL_UINT8(0u, vote(MCP_Z30_kPa, 1000, PEDAL_Z30_permille).demand_excluded_mask);
        }
        /* one agreeing tick restarts the count */
        TEST_ASSERT_EQUAL_UINT8(0u, vote(MCP_Z30_kPa, PEDAL_Z30_permille, PEDAL_Z30_permille).demand_excluded_mask);
    }
    /* odd for a different source in between does not add up either */
    for (unsigned k = 1u; k < VOTE_DEBOUNCE_TICKS; k++) {
        (void)vote(MCP_Z30_kPa, 1000, PEDAL_Z30_permille);
    }
    TEST_ASSERT_EQUAL_UINT8(0u, vote(MCP_Z30_kPa, PEDAL_Z30_permille, 0).demand_excluded_mask);
    TEST_ASSERT_EQUAL_UINT8(0u, vote(MCP_Z30_kPa, 1000, PEDAL_Z30_permille).demand_excluded_mask);
}

/* The band vote.h derives from the sensor tolerances: 0.05 in z. Written
 * out here so that a changed constant fails the boundary test. */
#define BAND_Z005_q15 1638

/* A pedal reading near z 0.30 and an MCP reading whose z is exactly
 * BAND_Z005_q15 + extra above it (the two maps' slopes, 33 and 3.3 q15 per
 * unit, hit every difference somewhere). */
static void pair_at_dz(int32_t extra, int32_t *mcp_kPa, int32_t *pedal_permille)
{
    for (int32_t p = 350; p <= 450; p++) {
        const int32_t target = z_pedal(p).z_q15 + BAND_Z005_q15 + extra;
        for (int32_t kPa = 2600; kPa <= 6100; kPa++) {
            if (z_mcp(kPa).z_q15 == target) {
                *mcp_kPa = kPa;
                *pedal_permille = p;
                return;
            }
        }
    }
    TEST_FAIL_MESSAGE("no reading pair at that z difference");
}

static void test_vote_step_band_boundary_agree_at_band_outvoted_one_above(void)
{
    int32_t mcp = 0;
    int32_t ped = 0;
    pair_at_dz(0, &mcp, &ped);
    brake_tick_t t = {0};
    for (int k = 0; k < 10; k++) {
        t = vote(mcp, ped, ped);
    }
    TEST_ASSERT_EQUAL_UINT8(0u, t.demand_excluded_mask);
    TEST_ASSERT_EQUAL_INT32(z_mcp(mcp).z_q15, t.dem.z_q15);
    pair_at_dz(1, &mcp, &ped);
    for (unsigned k = 0u; k < VOTE_DEBOUNCE_TICKS; k++) {
        t = vote(mcp, ped, ped);
    }
    TEST_ASSERT_EQUAL_UINT8(1u << VOTE_SRC_MCP, t.demand_excluded_mask);
    TEST_ASSERT_EQUAL_INT32(z_pedal(ped).z_q15, t.dem.z_q15);
}

static void test_vote_step_mcp_25pct_high_at_z035_outvoted(void)
{
    /* z 0.35: 3600 kPa on the fixture's MCP map, 25 % high is 4500 kPa
     * (z 0.44): the drift must not go unnoticed. */
    const int32_t ped = 450; /* z 0.35 on the pedal map */
    TEST_ASSERT_INT32_WITHIN(40, 11469, z_pedal(ped).z_q15);
    TEST_ASSERT_INT32_WITHIN(40, 11469, z_mcp(3600).z_q15);
    brake_tick_t t = {0};
    for (unsigned k = 0u; k < VOTE_DEBOUNCE_TICKS; k++) {
        t = vote(4500, ped, ped);
        TEST_ASSERT_EQUAL_INT32(z_pedal(ped).z_q15, t.dem.z_q15);
    }
    TEST_ASSERT_EQUAL_UINT8(1u << VOTE_SRC_MCP, t.demand_excluded_mask);
}

static void test_vote_step_chain_middle_source_decides_no_fault(void)
{
    /* A 0.04 above MCP, B 0.04 below: A and B 0.08 apart, both agree with MCP. */
    cal.demand_source = CALIB_DEMAND_SRC_PEDAL;
    const int32_t a = PEDAL_Z30_permille + 40;
    const int32_t b = PEDAL_Z30_permille - 40;
    TEST_ASSERT_TRUE(z_pedal(a).z_q15 - z_pedal(b).z_q15 > VOTE_AGREE_q15);
    brake_tick_t t = {0};
    for (int k = 0; k < 10; k++) {
        t = vote(MCP_Z30_kPa, a, b);
    }
    TEST_ASSERT_EQUAL_INT32(z_mcp(MCP_Z30_kPa).z_q15, t.dem.z_q15);
    TEST_ASSERT_EQUAL_UINT8(0u, t.demand_excluded_mask);
    TEST_ASSERT_FALSE(t.demand_implausible);
}

static void test_vote_step_none_agree_median_implausible_each_tick(void)
{
    /* z 0.10 (MCP 1100), 0.30 (A 400), 0.50 (B ~533): A is the median. */
    brake_tick_t t = vote(1100, PEDAL_Z30_permille, 533);
    TEST_ASSERT_TRUE(t.demand_implausible);
    TEST_ASSERT_EQUAL_INT32(z_pedal(PEDAL_Z30_permille).z_q15, t.dem.z_q15);
    t = vote(1100, 533, PEDAL_Z30_permille); /* B the median */
    TEST_ASSERT_EQUAL_INT32(z_pedal(PEDAL_Z30_permille).z_q15, t.dem.z_q15);
    t = vote(MCP_Z30_kPa, 533, 150); /* MCP the median */
    TEST_ASSERT_EQUAL_INT32(z_mcp(MCP_Z30_kPa).z_q15, t.dem.z_q15);
    TEST_ASSERT_EQUAL_UINT8(0u, t.demand_excluded_mask); /* nobody outvoted */
    /* The sources agree again: the tick is plausible (diag.c latches). */
    TEST_ASSERT_FALSE(vote(MCP_Z30_kPa, PEDAL_Z30_permille, PEDAL_Z30_permille).demand_implausible);
}

static void test_vote_step_none_agree_every_order_middle_z_decides(void)
{
    /* z 0.1, 0.3 and 0.5 on each map, 0.2 apart: no pair agrees. */
    const int32_t mcp[3] = {1100, MCP_Z30_kPa, 5100};
    const int32_t ped[3] = {200, PEDAL_Z30_permille, 600};
    static const unsigned order[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    for (unsigned k = 0u; k < 6u; k++) {
        vote_init(&v);
        const brake_tick_t t = vote(mcp[order[k][0]], ped[order[k][1]], ped[order[k][2]]);
        TEST_ASSERT_TRUE(t.demand_implausible);
        TEST_ASSERT_INT32_WITHIN(1, 9830, t.dem.z_q15); /* z 0.30, whichever sensor reads it */
    }
}

static void test_vote_step_excluded_then_survivors_disagree_mean_implausible(void)
{
    for (unsigned k = 0u; k < VOTE_DEBOUNCE_TICKS; k++) {
        (void)vote(MCP_Z30_kPa, 1000, PEDAL_Z30_permille);
    }
    TEST_ASSERT_EQUAL_UINT8(1u << VOTE_SRC_PEDAL_A, v.excluded_mask);
    /* Second fault: B reads 0. MCP and B disagree: their mean, not MCP. */
    const brake_tick_t t = vote(MCP_Z30_kPa, 1000, 0);
    TEST_ASSERT_TRUE(t.demand_implausible);
    TEST_ASSERT_EQUAL_INT32(z_mcp(MCP_Z30_kPa).z_q15 / 2, t.dem.z_q15);
    TEST_ASSERT_EQUAL_UINT8(1u << VOTE_SRC_PEDAL_A, t.demand_excluded_mask);
}

static void test_vote_step_demand_lost_counts_nothing_still_votes(void)
{
    in.inputs_lost_mask = BRAKE_LOST_DEMAND;
    brake_tick_t t = {0};
    for (int k = 0; k < 20; k++) {
        t = vote(MCP_Z30_kPa, 1000, PEDAL_Z30_permille);
        TEST_ASSERT_EQUAL_UINT8(0u, t.demand_excluded_mask);
        TEST_ASSERT_EQUAL_INT32(z_mcp(MCP_Z30_kPa).z_q15, t.dem.z_q15);
    }
    TEST_ASSERT_FALSE(vote(1100, PEDAL_Z30_permille, 533).demand_implausible);
    /* fresh frames again: the count starts from zero */
    in.inputs_lost_mask = 0u;
    for (unsigned k = 1u; k < VOTE_DEBOUNCE_TICKS; k++) {
        TEST_ASSERT_EQUAL_UINT8(0u, vote(MCP_Z30_kPa, 1000, PEDAL_Z30_permille).demand_excluded_mask);
    }
}

static void test_vote_step_outvoted_pair_saturation_flag_kept(void)
{
    /* Both pedals beyond the map's top (saturated), MCP at zero. */
    const brake_tick_t t = vote(0, 1010, 1005);
    TEST_ASSERT_EQUAL_UINT32(DEMAND_SATURATED, t.dem.flags);
    TEST_ASSERT_EQUAL_INT32(32768, t.dem.z_q15);
}

static void test_vote_step_null_arguments_rejected_zero_demand(void)
{
    brake_tick_t t = {0};
    t.dem.z_q15 = 99;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, vote_step(NULL, &v, &in, &t));
    TEST_ASSERT_EQUAL_INT32(0, t.dem.z_q15);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, vote_step(&cal, NULL, &in, &t));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, vote_step(&cal, &v, NULL, &t));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, vote_step(&cal, &v, &in, NULL));
    vote_init(NULL); /* no crash */
}

static void test_vote_step_sensor_invalid_excluded_at_once_second_leaves_one_implausible(void)
{
    /* Pedal A reports itself broken: out from the first tick, MCP and B vote. */
    brake_tick_t t = vote(MCP_Z30_kPa, BRAKE_SENSOR_INVALID, PEDAL_Z30_permille);
    TEST_ASSERT_EQUAL_UINT8(1u << VOTE_SRC_PEDAL_A, t.demand_excluded_mask);
    TEST_ASSERT_FALSE(t.demand_implausible);
    TEST_ASSERT_EQUAL_INT32(z_mcp(MCP_Z30_kPa).z_q15, t.dem.z_q15);
    /* Then B too: the MCP alone, every tick implausible (a second fault). */
    t = vote(MCP_Z30_kPa, BRAKE_SENSOR_INVALID, BRAKE_SENSOR_INVALID);
    TEST_ASSERT_EQUAL_UINT8((1u << VOTE_SRC_PEDAL_A) | (1u << VOTE_SRC_PEDAL_B), t.demand_excluded_mask);
    TEST_ASSERT_TRUE(t.demand_implausible);
    TEST_ASSERT_EQUAL_INT32(z_mcp(MCP_Z30_kPa).z_q15, t.dem.z_q15);
    /* B reads again: it stays out for the ignition cycle. */
    t = vote(MCP_Z30_kPa, PEDAL_Z30_permille, PEDAL_Z30_permille);
    TEST_ASSERT_TRUE(t.demand_implausible);
}

static void test_vote_step_sensor_invalid_in_lost_frame_not_excluded(void)
{
    in.inputs_lost_mask = BRAKE_LOST_DEMAND;
    const brake_tick_t t = vote(MCP_Z30_kPa, BRAKE_SENSOR_INVALID, PEDAL_Z30_permille);
    TEST_ASSERT_EQUAL_UINT8(0u, t.demand_excluded_mask);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_vote_step_all_agree_calibrated_source_decides);
    RUN_TEST(test_vote_step_pedal_a_high_outvoted_at_once_excluded_after_debounce_latched);
    RUN_TEST(test_vote_step_pedal_b_zero_outvoted_mcp_decides);
    RUN_TEST(test_vote_step_mcp_outvoted_mean_of_pedals);
    RUN_TEST(test_vote_step_odd_for_one_tick_less_than_debounce_not_excluded);
    RUN_TEST(test_vote_step_band_boundary_agree_at_band_outvoted_one_above);
    RUN_TEST(test_vote_step_mcp_25pct_high_at_z035_outvoted);
    RUN_TEST(test_vote_step_chain_middle_source_decides_no_fault);
    RUN_TEST(test_vote_step_none_agree_median_implausible_each_tick);
    RUN_TEST(test_vote_step_none_agree_every_order_middle_z_decides);
    RUN_TEST(test_vote_step_excluded_then_survivors_disagree_mean_implausible);
    RUN_TEST(test_vote_step_demand_lost_counts_nothing_still_votes);
    RUN_TEST(test_vote_step_outvoted_pair_saturation_flag_kept);
    RUN_TEST(test_vote_step_null_arguments_rejected_zero_demand);
    RUN_TEST(test_vote_step_sensor_invalid_excluded_at_once_second_leaves_one_implausible);
    RUN_TEST(test_vote_step_sensor_invalid_in_lost_frame_not_excluded);
    return UNITY_END();
}
