/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "hyd_mon.h"
#include "unity.h"

#define TICK_US 5000u

static brake_calib_t cal;
static hyd_mon_t s;
static brake_inputs_t in;
static brake_outputs_t out;
static bool mcp_trusted;

void setUp(void)
{
    cal = calib_fixture_ma2020(); /* tau 40 ms, 40 MPa/s, one circuit */
    cal.hyd_feedback = CALIB_HYD_FEEDBACK_CIRCUIT;
    hyd_mon_init(&s);
    in = (brake_inputs_t){0};
    out = (brake_outputs_t){0};
    mcp_trusted = true;
}
void tearDown(void) {}

/* Hand-computed: 2 dt / (2 tau + dt) = 10 / 85 of the gap at dt = 5 ms,
 * tau = 40 ms: 1000 kPa -> 117.6, rounded away from zero 118; a gap of
 * 4 kPa still moves 1 (0.47 rounded away from zero). */
static void test_hyd_mon_lag_kPa_small_step_moves_ten_85ths(void)
{
    TEST_ASSERT_EQUAL_INT32(118, hyd_mon_lag_kPa(&cal, 0, 1000, TICK_US));
    TEST_ASSERT_EQUAL_INT32(882, hyd_mon_lag_kPa(&cal, 1000, 0, TICK_US));
    TEST_ASSERT_EQUAL_INT32(1500, hyd_mon_lag_kPa(&cal, 1500, 1500, TICK_US));
    TEST_ASSERT_EQUAL_INT32(1997, hyd_mon_lag_kPa(&cal, 1996, 2000, TICK_US));
    TEST_ASSERT_EQUAL_INT32(1995, hyd_mon_lag_kPa(&cal, 1996, 1992, TICK_US));
}

/* 40 MPa/s x 5 ms = 200 kPa per tick at most, either way; a 1 s tick is
 * past 2 tau (step factor 1) and the rate allows 40 MPa: the request. */
static void test_hyd_mon_lag_kPa_large_step_rate_limited(void)
{
    TEST_ASSERT_EQUAL_INT32(200, hyd_mon_lag_kPa(&cal, 0, 4000, TICK_US));
    TEST_ASSERT_EQUAL_INT32(3800, hyd_mon_lag_kPa(&cal, 4000, 0, TICK_US));
    TEST_ASSERT_EQUAL_INT32(4000, hyd_mon_lag_kPa(&cal, 0, 4000, 1000000u));
    TEST_ASSERT_EQUAL_INT32(700, hyd_mon_lag_kPa(&cal, 700, 4000, 0u));
    /* No lag calibrated: the step is the whole gap, the rate still bounds it;
     * no time, no step. */
    cal.hyd_tau_us = 0u;
    TEST_ASSERT_EQUAL_INT32(150, hyd_mon_lag_kPa(&cal, 0, 150, TICK_US));
    TEST_ASSERT_EQUAL_INT32(200, hyd_mon_lag_kPa(&cal, 0, 4000, TICK_US));
    TEST_ASSERT_EQUAL_INT32(700, hyd_mon_lag_kPa(&cal, 700, 4000, 0u));
}

/* 1500 kPa predicted: band 300 kPa + 10 % = 450 kPa either way. */
static void test_hyd_mon_deviates_band_boundary_exact(void)
{
    TEST_ASSERT_FALSE(hyd_mon_deviates(1500, 1500, 1950));
    TEST_ASSERT_TRUE(hyd_mon_deviates(1500, 1500, 1951));
    TEST_ASSERT_FALSE(hyd_mon_deviates(1500, 1500, 1050));
    TEST_ASSERT_TRUE(hyd_mon_deviates(1500, 1500, 1049));
}

/* Nothing asked: only the sensor's 300 kPa. */
static void test_hyd_mon_deviates_nothing_asked_absolute_band_only(void)
{
    TEST_ASSERT_FALSE(hyd_mon_deviates(0, 0, 300));
    TEST_ASSERT_TRUE(hyd_mon_deviates(0, 0, 301));
}

/* Between the two predictions (a frame late) is in; order does not matter;
 * the band is 10 % of the larger. */
static void test_hyd_mon_deviates_between_predictions_in_either_order(void)
{
    TEST_ASSERT_FALSE(hyd_mon_deviates(1000, 1500, 1200));
    TEST_ASSERT_FALSE(hyd_mon_deviates(1500, 1000, 550));
    TEST_ASSERT_TRUE(hyd_mon_deviates(1500, 1000, 549));
    TEST_ASSERT_FALSE(hyd_mon_deviates(1000, 1500, 1950));
}

/* Advance the monitor one tick with both circuits measured at p_kPa. */
static uint8_t check_at(int32_t front_kPa, int32_t rear_kPa)
{
    in.hyd_circuit_front_kPa = front_kPa;
    in.hyd_circuit_rear_kPa = rear_kPa;
    return hyd_mon_check(&cal, &s, &in, mcp_trusted, TICK_US);
}

static void test_hyd_mon_check_follows_committed_request(void)
{
    out.hyd_pressure_front_kPa = 2000;
    out.hyd_pressure_rear_kPa = 2000;
    hyd_mon_commit(&s, &out);
    int32_t p = 0;
    for (int k = 0; k < 100; k++) {
        p = hyd_mon_lag_kPa(&cal, p, 2000, TICK_US);
        TEST_ASSERT_EQUAL_UINT8(0u, check_at(p, p));
    }
    TEST_ASSERT_EQUAL_INT32(2000, s.model_kPa[0]);
    /* Half of it on the front circuit, 1.5 times on the rear: both out. */
    TEST_ASSERT_EQUAL_UINT8(HYD_MON_FRONT, check_at(1000, 2000));
    TEST_ASSERT_EQUAL_UINT8(HYD_MON_REAR, check_at(2000, 3000));
    TEST_ASSERT_EQUAL_UINT8(HYD_MON_FRONT | HYD_MON_REAR, check_at(1000, 3000));
}

/* A modulator that does not build: the prediction of a step rises by at
 * most 200 kPa a tick, and the last tick's one is accepted too (a frame
 * late), so the band is crossed in the third tick, not at once. */
static void test_hyd_mon_check_no_pressure_built_flagged_past_band(void)
{
    out.hyd_pressure_front_kPa = 3000;
    out.hyd_pressure_rear_kPa = 3000;
    hyd_mon_commit(&s, &out);
    TEST_ASSERT_EQUAL_UINT8(0u, check_at(0, 0)); /* 0 .. 200 predicted */
    TEST_ASSERT_EQUAL_UINT8(0u, check_at(0, 0)); /* 200 .. 400: 200 below, band 340 */
    TEST_ASSERT_EQUAL_UINT8(HYD_MON_FRONT | HYD_MON_REAR, check_at(0, 0)); /* 400 .. 600: 400 > 360 */
}

static void test_hyd_mon_check_unknown_pressure_not_judged(void)
{
    out.hyd_pressure_front_kPa = 3000;
    hyd_mon_commit(&s, &out);
    for (int k = 0; k < 50; k++) {
        TEST_ASSERT_EQUAL_UINT8(0u, check_at(BRAKE_PRESSURE_UNKNOWN_kPa, BRAKE_PRESSURE_UNKNOWN_kPa));
    }
    /* The model ran on: the next known reading is judged against it. */
    TEST_ASSERT_EQUAL_UINT8(HYD_MON_FRONT | HYD_MON_REAR, check_at(0, 0));
}

static void test_hyd_mon_check_no_feedback_never_judged(void)
{
    cal.hyd_feedback = CALIB_HYD_FEEDBACK_NONE;
    out.hyd_pressure_front_kPa = 3000;
    hyd_mon_commit(&s, &out);
    for (int k = 0; k < 50; k++) {
        TEST_ASSERT_EQUAL_UINT8(0u, check_at(0, 16000));
    }
}

/* One circuit pressure: the front request acts on the rear circuit too;
 * independent circuits follow their own requests. */
static void test_hyd_mon_check_fixed_mode_rear_follows_front_request(void)
{
    out.hyd_pressure_front_kPa = 2000;
    out.hyd_pressure_rear_kPa = 0;
    hyd_mon_commit(&s, &out);
    for (int k = 0; k < 100; k++) {
        (void)check_at(s.model_kPa[0], s.model_kPa[0]);
    }
    TEST_ASSERT_EQUAL_UINT8(0u, check_at(2000, 2000));
    cal.hyd_mode = CALIB_HYD_INDEPENDENT;
    for (int k = 0; k < 100; k++) {
        (void)check_at(s.model_kPa[0], s.model_kPa[1]);
    }
    TEST_ASSERT_EQUAL_UINT8(0u, check_at(2000, 0));
    TEST_ASSERT_EQUAL_UINT8(HYD_MON_REAR, check_at(2000, 2000));
}

/* Pushed through, both circuits follow the driver's master-cylinder
 * pressure (the request that left is 0). */
static void test_hyd_mon_check_push_through_follows_mcp(void)
{
    out.hyd_push_through = true;
    hyd_mon_commit(&s, &out);
    in.master_cyl_pressure_kPa = 3600;
    int32_t p = 0;
    for (int k = 0; k < 100; k++) {
        p = hyd_mon_lag_kPa(&cal, p, 3600, TICK_US);
        TEST_ASSERT_EQUAL_UINT8(0u, check_at(p, p));
    }
    TEST_ASSERT_EQUAL_UINT8(HYD_MON_FRONT | HYD_MON_REAR, check_at(0, 0));
}

/* Pushed through while the demand frame is timed out: the MCP is stale, so
 * nothing is judged and the model takes the measurement. */
static void test_hyd_mon_check_push_through_demand_lost_not_judged_model_reseeded(void)
{
    out.hyd_push_through = true;
    hyd_mon_commit(&s, &out);
    in.master_cyl_pressure_kPa = 3600;
    in.inputs_lost_mask = BRAKE_LOST_DEMAND;
    TEST_ASSERT_EQUAL_UINT8(0u, check_at(900, 800));
    TEST_ASSERT_EQUAL_INT32(900, s.model_kPa[0]);
    TEST_ASSERT_EQUAL_INT32(800, s.model_kPa[1]);
    TEST_ASSERT_EQUAL_UINT8(0u, check_at(BRAKE_PRESSURE_UNKNOWN_kPa, 5000));
    TEST_ASSERT_EQUAL_INT32(900, s.model_kPa[0]);
    TEST_ASSERT_EQUAL_INT32(5000, s.model_kPa[1]);
}

/* Pushed through with the pressure sensor outvoted (vote.h): its reading is
 * not the circuits', so nothing is judged and the model takes the
 * measurement. */
static void test_hyd_mon_check_push_through_mcp_outvoted_not_judged(void)
{
    out.hyd_push_through = true;
    hyd_mon_commit(&s, &out);
    in.master_cyl_pressure_kPa = 0; /* the outvoted sensor reads 0 */
    mcp_trusted = false;
    TEST_ASSERT_EQUAL_UINT8(0u, check_at(3600, 3600));
    TEST_ASSERT_EQUAL_INT32(3600, s.model_kPa[0]);
    /* Trusted again, at 0: the model falls at 200 kPa a tick from 3600, and
     * circuits still at 3600 leave the band (300 + 10 %) in the 5th tick. */
    mcp_trusted = true;
    for (int k = 0; k < 4; k++) {
        TEST_ASSERT_EQUAL_UINT8(0u, check_at(3600, 3600));
    }
    TEST_ASSERT_EQUAL_UINT8(HYD_MON_FRONT | HYD_MON_REAR, check_at(3600, 3600));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_hyd_mon_lag_kPa_small_step_moves_ten_85ths);
    RUN_TEST(test_hyd_mon_lag_kPa_large_step_rate_limited);
    RUN_TEST(test_hyd_mon_deviates_band_boundary_exact);
    RUN_TEST(test_hyd_mon_deviates_nothing_asked_absolute_band_only);
    RUN_TEST(test_hyd_mon_deviates_between_predictions_in_either_order);
    RUN_TEST(test_hyd_mon_check_follows_committed_request);
    RUN_TEST(test_hyd_mon_check_no_pressure_built_flagged_past_band);
    RUN_TEST(test_hyd_mon_check_unknown_pressure_not_judged);
    RUN_TEST(test_hyd_mon_check_no_feedback_never_judged);
    RUN_TEST(test_hyd_mon_check_fixed_mode_rear_follows_front_request);
    RUN_TEST(test_hyd_mon_check_push_through_follows_mcp);
    RUN_TEST(test_hyd_mon_check_push_through_demand_lost_not_judged_model_reseeded);
    RUN_TEST(test_hyd_mon_check_push_through_mcp_outvoted_not_judged);
    return UNITY_END();
}
