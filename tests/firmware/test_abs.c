/* SPDX-License-Identifier: MIT */
/* Unit tests of abs.c on the ma2020 fixture (wheel radius 0.280 m, optimal
 * slip 0.180, on 0.20, band 0.04, dump 100 MPa/s, build 20 MPa/s, 5 ms
 * ticks, prediction 20 ms, 40 ms hydraulic model). */
#include "abs.h"
#include "distrib.h"

#include "brake_ctrl.h"
#include "calib_fixture.h"
#include "fxp.h"
#include "unity.h"

#define ALL_WHEELS ((uint8_t)((1u << BRAKE_WHEELS) - 1u))
#define REAR_PAIR ((uint8_t)((1u << BRAKE_WHEEL_RL) | (1u << BRAKE_WHEEL_RR)))

#define TICK_us 5000u

static brake_calib_t cal;
static abs_state_t st;
static abs_in_t in;
static abs_out_t out;

/* Wheel speed (mrad/s) of a linear speed (mm/s) on the fixture's radius. */
static int32_t w_of(int32_t v_mmps)
{
    return fxp_muldiv_round_sat(v_mmps, 1000000, CALIB_FIXTURE_RADIUS_um);
}

static void all_wheels(int32_t v_mmps)
{
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.wheel_speed_mradps[i] = w_of(v_mmps);
    }
}

/* One tick: reference from the wheels and accel, then slip control. */
static void tick(void)
{
    (void)abs_speed_ref_update(&cal, &st, in.wheel_speed_mradps, in.ignore_mask, in.accel_long_mmps2, TICK_us);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, abs_step(&cal, &st, &in, TICK_us, &out));
}

void setUp(void)
{
    cal = calib_fixture_ma2020();
    abs_init(&st);
    in = (abs_in_t){0};
    out = (abs_out_t){0};
}

void tearDown(void) {}

static void test_abs_decel_bound_mmps2_margin_floor_and_cap(void)
{
    /* 8000 x 102 / 100 + 100 = 8260 */
    TEST_ASSERT_EQUAL_INT32(8260, abs_decel_bound_mmps2(&cal, -8000));
    /* accelerating or coasting: the floor only */
    TEST_ASSERT_EQUAL_INT32(100, abs_decel_bound_mmps2(&cal, 500));
    /* never beyond abs_decel_max (12 m/s^2) */
    TEST_ASSERT_EQUAL_INT32(12000, abs_decel_bound_mmps2(&cal, -20000));
}

static void test_abs_slip_q15_quarter_slower_wheel_minus_quarter(void)
{
    /* wheel at 15 m/s against 20 m/s: -0.25 = -8192 (within 1 LSB of rounding) */
    TEST_ASSERT_INT32_WITHIN(2, -8192, abs_slip_q15(&cal, w_of(15000), 20000));
    /* locked wheel: -1.0 */
    TEST_ASSERT_EQUAL_INT32(-32768, abs_slip_q15(&cal, 0, 20000));
    /* below the 0.5 m/s floor the denominator is the floor: (0 - 250) / 500 */
    TEST_ASSERT_INT32_WITHIN(2, -16384, abs_slip_q15(&cal, 0, 250));
}

static void test_abs_speed_ref_update_falls_no_faster_than_accelerometer(void)
{
    all_wheels(20000);
    in.accel_long_mmps2 = -2000;
    TEST_ASSERT_EQUAL_INT32(20000, abs_speed_ref_update(&cal, &st, in.wheel_speed_mradps, 0u, -2000, TICK_us));
    /* All four wheels drop to 10 m/s at once (slipping together): the
     * reference falls by (2000 x 1.02 + 100) mm/s^2 x 5 ms = 10.7 mm/s only. */
    all_wheels(10000);
    const int32_t v = abs_speed_ref_update(&cal, &st, in.wheel_speed_mradps, 0u, -2000, TICK_us);
    TEST_ASSERT_INT32_WITHIN(1, 20000 - 11, v);
    /* A wheel faster than the reference lifts it at once. */
    all_wheels(25000);
    TEST_ASSERT_INT32_WITHIN(2, 25000, abs_speed_ref_update(&cal, &st, in.wheel_speed_mradps, 0u, -2000, TICK_us));
}

static void test_abs_speed_ref_update_small_decel_moves_every_tick(void)
{
    /* 0.3 m/s^2 is 1.5 mm/s per 5 ms tick: kept in um/s, 100 ticks fall by
     * (300 x 1.02 + 100) x 0.5 s = 203 mm/s, not 100 (whole mm/s per tick). */
    all_wheels(5000);
    (void)abs_speed_ref_update(&cal, &st, in.wheel_speed_mradps, 0u, -300, TICK_us);
    all_wheels(0);
    int32_t v = 0;
    for (int k = 0; k < 100; k++) {
        v = abs_speed_ref_update(&cal, &st, in.wheel_speed_mradps, 0u, -300, TICK_us);
    }
    TEST_ASSERT_INT32_WITHIN(2, 5000 - 203, v);
}

static void test_abs_step_no_slip_inactive_caps_at_max(void)
{
    all_wheels(20000);
    in.braking = true;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = 6000;
    }
    tick();
    TEST_ASSERT_EQUAL_UINT8(0u, out.active_mask);
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        TEST_ASSERT_EQUAL_INT32(cal.hyd_pressure_max_kPa, out.cap_kPa[i]);
    }
}

static void test_abs_step_deep_slip_enters_and_dumps_below_model(void)
{
    all_wheels(20000);
    in.braking = true;
    in.accel_long_mmps2 = -8000;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = 6000;
    }
    for (int k = 0; k < 40; k++) {
        tick(); /* the pressure model settles toward 6000 kPa */
    }
    const int32_t p_est = st.p_est_kPa[BRAKE_WHEEL_FL];
    TEST_ASSERT_TRUE(p_est > 5000 && p_est <= 6000);
    /* FL at 0.30 slip (past slip_on 0.20): under control, cap below the model. */
    in.wheel_speed_mradps[BRAKE_WHEEL_FL] = w_of(14000);
    tick();
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_FL, out.active_mask);
    TEST_ASSERT_TRUE(out.cap_kPa[BRAKE_WHEEL_FL] < p_est);
    TEST_ASSERT_EQUAL_INT32(0, out.cap_kPa[BRAKE_WHEEL_FL] % ABS_CAP_STEP_kPa);
    /* Still too deep: the cap keeps falling, at most 100 MPa/s x 5 ms per tick. */
    const int32_t cap1 = out.cap_kPa[BRAKE_WHEEL_FL];
    tick();
    TEST_ASSERT_TRUE(out.cap_kPa[BRAKE_WHEEL_FL] < cap1);
    TEST_ASSERT_TRUE(cap1 - out.cap_kPa[BRAKE_WHEEL_FL] <= 500 + ABS_CAP_STEP_kPa);
    /* The other wheels are untouched. */
    TEST_ASSERT_EQUAL_INT32(cal.hyd_pressure_max_kPa, out.cap_kPa[BRAKE_WHEEL_FR]);
}

static void test_abs_step_inside_band_holds_then_shallow_builds_and_exits(void)
{
    all_wheels(20000);
    in.braking = true;
    in.accel_long_mmps2 = -8000;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = 6000;
    }
    for (int k = 0; k < 40; k++) {
        tick();
    }
    in.wheel_speed_mradps[BRAKE_WHEEL_FL] = w_of(14000);
    tick();
    tick();
    /* Slip 0.18 (the target), steady: hold. The reference falls 1.02 x 8 m/s^2
     * + 0.1 per tick, so keep the wheel at 0.82 of it. */
    for (int k = 0; k < 3; k++) { /* the slip's rate settles (prediction 20 ms) */
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] = w_of(fxp_muldiv_round_sat(abs_v_ref_mmps(&st), 82, 100));
        tick();
    }
    int32_t cap = out.cap_kPa[BRAKE_WHEEL_FL];
    for (int k = 0; k < 10; k++) {
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] =
            w_of(fxp_muldiv_round_sat(abs_v_ref_mmps(&st), 82, 100));
        tick();
    }
    TEST_ASSERT_INT32_WITHIN(ABS_CAP_STEP_kPa, cap, out.cap_kPa[BRAKE_WHEEL_FL]);
    /* Back to no slip: the cap rebuilds at <= 20 MPa/s, the wheel leaves
     * control once the cap reaches its request. */
    cap = out.cap_kPa[BRAKE_WHEEL_FL];
    int ticks = 0;
    while ((out.active_mask & (1u << BRAKE_WHEEL_FL)) != 0u && ticks < 1000) {
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] = w_of(abs_v_ref_mmps(&st));
        tick();
        ticks++;
    }
    TEST_ASSERT_TRUE(ticks < 1000);
    /* (6000 - cap) / (20 MPa/s x 5 ms) ticks at least */
    TEST_ASSERT_TRUE(ticks >= (6000 - cap) / 100);
    TEST_ASSERT_EQUAL_INT32(cal.hyd_pressure_max_kPa, out.cap_kPa[BRAKE_WHEEL_FL]);
}

static void test_abs_step_no_demand_never_active(void)
{
    all_wheels(20000);
    in.braking = false;
    in.wheel_speed_mradps[BRAKE_WHEEL_RL] = 0;
    tick();
    tick();
    TEST_ASSERT_EQUAL_UINT8(0u, out.active_mask);
}

static void test_abs_step_standstill_no_decel_disabled(void)
{
    /* Reference left high (uphill the accelerometer does not see), wheels at
     * rest, no deceleration: a stopped car keeps its brakes. */
    all_wheels(3000);
    in.braking = true;
    tick();
    all_wheels(0);
    in.accel_long_mmps2 = 0;
    tick();
    TEST_ASSERT_TRUE(abs_v_ref_mmps(&st) > cal.abs_speed_min_mmps);
    TEST_ASSERT_EQUAL_UINT8(0u, out.active_mask);
}

static void test_abs_step_sliding_locked_low_reference_still_enabled(void)
{
    /* Four locked wheels and a reference that drifted below abs_speed_min,
     * but the accelerometer still reads 2 m/s^2: the car slides, release. */
    all_wheels(900);
    in.braking = true;
    tick();
    all_wheels(0);
    in.accel_long_mmps2 = -2000;
    tick();
    TEST_ASSERT_TRUE(abs_v_ref_mmps(&st) < cal.abs_speed_min_mmps);
    TEST_ASSERT_EQUAL_UINT8(ALL_WHEELS, out.active_mask);
}


/* Brake with every wheel at 0.25 slip of a car decelerating at 3 m/s^2 (the
 * accelerometer says so) until the reference is anchored; returns the ticks
 * it took and leaves the car's speed in *v_car. */
static int slide_until_anchor(int32_t *v_car)
{
    all_wheels(*v_car);
    in.braking = true;
    in.accel_long_mmps2 = -3000;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = 6000;
    }
    for (int k = 0; k < 40; k++) { /* pressures build, no slip */
        *v_car -= 15;
        all_wheels(*v_car);
        tick();
    }
    int ticks = 0;
    while (st.anchor_mask == 0u) {
        *v_car -= 15;
        all_wheels(fxp_muldiv_round_sat(*v_car, 75, 100));
        tick();
        ticks++;
        TEST_ASSERT_TRUE(ticks < 200);
    }
    return ticks;
}

static void test_abs_step_unsupported_reference_releases_both_rear_wheels_and_anchors(void)
{
    /* All four wheels at 0.25 slip: the reference is dead reckoning (falls 3.16 m/s^2). */
    int32_t v_car = 20000;
    const int ticks = slide_until_anchor(&v_car);
    /* Released after ABS_ANCHOR_AFTER_us unsupported (60 ticks) from the entry tick. */
    TEST_ASSERT_INT32_WITHIN(2, (int32_t)(ABS_ANCHOR_AFTER_us / TICK_us), ticks);
    TEST_ASSERT_EQUAL_UINT8(REAR_PAIR, st.anchor_mask);
    TEST_ASSERT_EQUAL_UINT8(ALL_WHEELS, out.active_mask);
    /* both rear wheels, so that the two sides brake alike */
    TEST_ASSERT_EQUAL_INT32(0, out.cap_kPa[BRAKE_WHEEL_RL]);
    TEST_ASSERT_EQUAL_INT32(0, out.cap_kPa[BRAKE_WHEEL_RR]);
    /* The released wheels spin up; RR, the faster, to 0.97 of the car, and stays there. */
    for (int k = 0; k < 10; k++) {
        v_car -= 15;
        all_wheels(fxp_muldiv_round_sat(v_car, 75, 100));
        in.wheel_speed_mradps[BRAKE_WHEEL_RL] = w_of(fxp_muldiv_round_sat(v_car, 90, 100) - (k < 4 ? 2000 : 0));
        in.wheel_speed_mradps[BRAKE_WHEEL_RR] = w_of(fxp_muldiv_round_sat(v_car, 97, 100) - (k < 4 ? 2000 : 0));
        tick();
    }
    /* Anchored: the reference is the faster wheel's speed (within the ticks since). */
    TEST_ASSERT_INT32_WITHIN(100, fxp_muldiv_round_sat(v_car, 97, 100), abs_v_ref_mmps(&st));
    TEST_ASSERT_EQUAL_UINT8(0u, st.anchor_mask);
    TEST_ASSERT_TRUE(out.cap_kPa[BRAKE_WHEEL_RL] > 0);
    TEST_ASSERT_TRUE(out.cap_kPa[BRAKE_WHEEL_RR] > 0);
}

/* A released wheel whose speed still falls, but slower than the car's, is
 * still catching up (a low-adhesion road): not spun up. */
static void test_abs_step_anchor_wheel_falling_slower_than_car_not_spun_up(void)
{
    int32_t v_car = 20000;
    (void)slide_until_anchor(&v_car);
    int32_t v_wheel = fxp_muldiv_round_sat(v_car, 75, 100);
    /* The car falls 15 mm/s a tick (3 m/s^2); the wheel 5 mm/s: catching up. */
    for (int k = 0; k < (int)(ABS_ANCHOR_MAX_us / TICK_us) - 2; k++) {
        v_car -= 15;
        v_wheel -= 5;
        all_wheels(fxp_muldiv_round_sat(v_car, 75, 100));
        in.wheel_speed_mradps[BRAKE_WHEEL_RL] = w_of(v_wheel);
        in.wheel_speed_mradps[BRAKE_WHEEL_RR] = w_of(v_wheel);
        tick();
        TEST_ASSERT_EQUAL_UINT8(REAR_PAIR, st.anchor_mask);
    }
}

/* At the longest release a wheel still catching up is slower than the car:
 * it raises a reference below it, and never lowers one above it. */
static void test_abs_step_anchor_timeout_wheel_below_reference_keeps_reference(void)
{
    int32_t v_car = 20000;
    (void)slide_until_anchor(&v_car);
    const int32_t v_wheel = fxp_muldiv_round_sat(v_car, 60, 100);
    int32_t v_ref_before = 0;
    for (int k = 0; k < (int)(ABS_ANCHOR_MAX_us / TICK_us) + 2 && st.anchor_mask != 0u; k++) {
        v_car -= 15;
        all_wheels(fxp_muldiv_round_sat(v_car, 75, 100));
        /* still rising: never spun up */
        in.wheel_speed_mradps[BRAKE_WHEEL_RL] = w_of(v_wheel + 10 * k);
        in.wheel_speed_mradps[BRAKE_WHEEL_RR] = w_of(v_wheel + 10 * k);
        v_ref_before = abs_v_ref_mmps(&st);
        tick();
    }
    TEST_ASSERT_EQUAL_UINT8(0u, st.anchor_mask);
    /* the reference fell by its dead reckoning only (3.16 m/s^2, 16 mm/s a tick), not to the wheel */
    TEST_ASSERT_INT32_WITHIN(20, v_ref_before - 16, abs_v_ref_mmps(&st));
    TEST_ASSERT_TRUE(abs_v_ref_mmps(&st) > fxp_muldiv_round_sat(v_car, 90, 100));
}

/* Every wheel under slip control, one of them near the reference (so it is
 * supported): the reference still anchors after ABS_ANCHOR_PERIOD_us, since
 * it drifts low by its margin while no wheel rolls outside slip control. */
static void test_abs_step_all_wheels_controlled_supported_anchors_after_period(void)
{
    int32_t v_car = 30000;
    all_wheels(v_car);
    in.braking = true;
    in.accel_long_mmps2 = -3000;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = cal.hyd_pressure_max_kPa;
    }
    tick();
    /* all four enter slip control at 0.25 slip */
    v_car -= 15;
    all_wheels(fxp_muldiv_round_sat(v_car, 75, 100));
    tick();
    TEST_ASSERT_EQUAL_UINT8(ALL_WHEELS, out.active_mask);
    /* then three in the band (0.18) and RR just inside the near limit (target - band - 0.005) */
    const int32_t near_q15 = (int32_t)cal.abs_slip_target_q15 - (int32_t)cal.abs_slip_band_q15 - 164;
    int ticks = 1;
    while (st.anchor_mask == 0u) {
        v_car -= 15;
        const int32_t v_ref = abs_v_ref_mmps(&st);
        all_wheels(fxp_muldiv_round_sat(v_ref, FXP_Q15_ONE - (int32_t)cal.abs_slip_target_q15, FXP_Q15_ONE));
        in.wheel_speed_mradps[BRAKE_WHEEL_RR] = w_of(fxp_muldiv_round_sat(v_ref, FXP_Q15_ONE - near_q15, FXP_Q15_ONE));
        tick();
        ticks++;
        TEST_ASSERT_TRUE(ticks < 400);
        TEST_ASSERT_EQUAL_UINT32(0u, st.unsupported_us);
        if (st.anchor_mask == 0u) {
            TEST_ASSERT_EQUAL_UINT8(ALL_WHEELS, out.active_mask);
        }
    }
    TEST_ASSERT_INT32_WITHIN(2, (int32_t)(ABS_ANCHOR_PERIOD_us / TICK_us), ticks);
    TEST_ASSERT_EQUAL_UINT8(REAR_PAIR, st.anchor_mask);
}

/* A wheel outside slip control holds the reference up: no periodic anchor. */
static void test_abs_step_wheel_outside_control_no_periodic_anchor(void)
{
    int32_t v_car = 30000;
    all_wheels(v_car);
    in.braking = true;
    in.accel_long_mmps2 = -3000;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = 6000;
    }
    tick();
    for (int k = 0; k < (int)(2u * ABS_ANCHOR_PERIOD_us / TICK_us); k++) {
        v_car -= 15;
        all_wheels(fxp_muldiv_round_sat(v_car, 95, 100));
        /* FL deep under slip control, the others rolling at 0.05 */
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] = w_of(fxp_muldiv_round_sat(v_car, 70, 100));
        tick();
        TEST_ASSERT_EQUAL_UINT8(0u, st.anchor_mask);
    }
    TEST_ASSERT_TRUE((out.active_mask & (1u << BRAKE_WHEEL_FL)) != 0u);
}

/* Both front speeds lost: the front caps follow the rear wheels under
 * control, so an anchor releases one rear wheel, alternately RL and RR. */
static void test_abs_step_both_front_speeds_lost_anchor_releases_one_rear_wheel_alternately(void)
{
    in.ignore_mask = (uint8_t)((1u << BRAKE_WHEEL_FL) | (1u << BRAKE_WHEEL_FR));
    int32_t v_car = 20000;
    (void)slide_until_anchor(&v_car);
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_RL, st.anchor_mask);
    TEST_ASSERT_TRUE(out.cap_kPa[BRAKE_WHEEL_RR] > 0 || (out.active_mask & (1u << BRAKE_WHEEL_RR)) != 0u);
    /* RL spins up and anchors; the next anchor releases RR */
    int guard = 0;
    while (st.anchor_mask != 0u) {
        v_car -= 15;
        all_wheels(fxp_muldiv_round_sat(v_car, 75, 100));
        in.wheel_speed_mradps[BRAKE_WHEEL_RL] = w_of(v_car);
        tick();
        TEST_ASSERT_TRUE(++guard < 100);
    }
    while (st.anchor_mask == 0u) {
        v_car -= 15;
        all_wheels(fxp_muldiv_round_sat(v_car, 75, 100));
        tick();
        TEST_ASSERT_TRUE(++guard < 400);
    }
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_RR, st.anchor_mask);
}

/* Without the accelerometer the reference falls with the wheels, so wheels
 * near it prove nothing: all four sliding together at the reference's pace,
 * the rear wheels are released after ABS_ANCHOR_BLIND_us all the same. */
static void test_abs_step_accelerometer_unknown_anchors_though_wheels_near(void)
{
    all_wheels(20000);
    in.braking = true;
    in.accel_long_mmps2 = BRAKE_ACCEL_UNKNOWN_mmps2;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = 6000;
    }
    int32_t v_wheels = 20000;
    tick();
    int ticks = 0;
    while (st.anchor_mask == 0u) {
        v_wheels -= 600; /* 12 m/s^2: the wheels lock up, the reference follows them */
        all_wheels(v_wheels);
        /* one deep wheel keeps slip control on */
        in.wheel_speed_mradps[BRAKE_WHEEL_FL] = w_of(fxp_muldiv_round_sat(v_wheels, 60, 100));
        tick();
        ticks++;
        TEST_ASSERT_TRUE(ticks < 60);
    }
    TEST_ASSERT_EQUAL_UINT8(REAR_PAIR, st.anchor_mask);
    TEST_ASSERT_TRUE(ticks <= (int)(ABS_ANCHOR_BLIND_us / TICK_us) + 2);
}

static void test_abs_step_null_arguments_all_inactive(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, abs_step(&cal, NULL, &in, TICK_us, &out));
    TEST_ASSERT_EQUAL_UINT8(0u, out.active_mask);
    TEST_ASSERT_EQUAL_INT32(cal.hyd_pressure_max_kPa, out.cap_kPa[0]);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, abs_step(&cal, &st, &in, TICK_us, NULL));
    TEST_ASSERT_EQUAL_INT32(0, abs_speed_ref_update(NULL, &st, in.wheel_speed_mradps, 0u, 0, TICK_us));
}

static void test_abs_tick_no_slip_gives_axle_requests_uncapped(void)
{
    brake_inputs_t bin = {0};
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        bin.wheel_speed_mradps[i] = 50000;
    }
    brake_tick_t t = {0};
    t.dt_us = 5000u;
    t.dem.z_q15 = 3277;
    t.p_front_kPa = 800;
    t.p_rear_kPa = 700;
    (void)abs_speed_ref_update(&cal, &st, bin.wheel_speed_mradps, 0u, 0, t.dt_us);
    abs_tick(&cal, &st, &bin, &t);
    TEST_ASSERT_EQUAL_UINT8(0u, t.abs_active_mask);
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        TEST_ASSERT_EQUAL_INT32(cal.hyd_pressure_max_kPa, t.abs_cap_kPa[i]);
    }
}

/* Select-low: the front left speed is not trusted, the front right slips
 * deep: FL gets FR's cap and is under control with it (the valves apply a
 * cap only to wheels in the active mask). */
static void test_abs_step_ignored_wheel_follows_partner_cap(void)
{
    all_wheels(20000);
    in.braking = true;
    in.accel_long_mmps2 = -8000;
    in.ignore_mask = 1u << BRAKE_WHEEL_FL;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = 6000;
    }
    for (int k = 0; k < 40; k++) {
        tick();
    }
    TEST_ASSERT_EQUAL_INT32(cal.hyd_pressure_max_kPa, out.cap_kPa[BRAKE_WHEEL_FL]);
    in.wheel_speed_mradps[BRAKE_WHEEL_FL] = w_of(5000); /* untrusted: no effect */
    in.wheel_speed_mradps[BRAKE_WHEEL_FR] = w_of(14000);
    tick();
    TEST_ASSERT_EQUAL_UINT8((1u << BRAKE_WHEEL_FR) | (1u << BRAKE_WHEEL_FL), out.active_mask);
    TEST_ASSERT_TRUE(out.cap_kPa[BRAKE_WHEEL_FR] < 6000);
    TEST_ASSERT_EQUAL_INT32(out.cap_kPa[BRAKE_WHEEL_FR], out.cap_kPa[BRAKE_WHEEL_FL]);
    TEST_ASSERT_EQUAL_INT32(0, out.slip_q15[BRAKE_WHEEL_FL]);
    /* Its modelled pressure falls with the cap as its partner's does. */
    TEST_ASSERT_EQUAL_INT32(st.p_est_kPa[BRAKE_WHEEL_FR], st.p_est_kPa[BRAKE_WHEEL_FL]);
}

/* Both speeds of an axle untrusted, the other axle not under control:
 * that axle's wheels get its pressure. */
static void test_abs_step_ignored_axle_uncapped(void)
{
    all_wheels(20000);
    in.braking = true;
    in.accel_long_mmps2 = -8000;
    in.ignore_mask = BRAKE_WHEELS_REAR_MASK;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = 6000;
    }
    in.wheel_speed_mradps[BRAKE_WHEEL_RL] = w_of(10000);
    in.wheel_speed_mradps[BRAKE_WHEEL_RR] = w_of(10000);
    tick();
    TEST_ASSERT_EQUAL_UINT8(0u, out.active_mask);
    TEST_ASSERT_EQUAL_INT32(cal.hyd_pressure_max_kPa, out.cap_kPa[BRAKE_WHEEL_RL]);
    TEST_ASSERT_EQUAL_INT32(cal.hyd_pressure_max_kPa, out.cap_kPa[BRAKE_WHEEL_RR]);
}

/* Both front speeds lost while the rear wheels are under slip control: the
 * fronts get the rear cap carried over by the axles' loads (curve I's split
 * at the measured deceleration) and the caliper gains, under control too. */
static void test_abs_step_ignored_axle_takes_other_axle_cap_by_loads_and_gains(void)
{
    all_wheels(20000);
    in.braking = true;
    in.accel_long_mmps2 = -3000;
    in.ignore_mask = BRAKE_WHEELS_FRONT_MASK;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = 6000;
    }
    tick();
    in.wheel_speed_mradps[BRAKE_WHEEL_RL] = w_of(14000);
    in.wheel_speed_mradps[BRAKE_WHEEL_RR] = w_of(14000);
    tick();
    TEST_ASSERT_EQUAL_UINT8(ALL_WHEELS, out.active_mask);
    const int32_t p_r = out.cap_kPa[BRAKE_WHEEL_RL];
    TEST_ASSERT_TRUE(p_r < 6000);
    const int32_t z_q15 = fxp_muldiv_round_sat(3000, FXP_Q15_ONE, BRAKE_GRAVITY_mmps2);
    const int64_t share_f = distrib_curve_i_front_share_q15(&cal, z_q15);
    const int64_t expect = ((int64_t)p_r * cal.hyd_gain_rear_mN_per_kPa * share_f +
                            (cal.hyd_gain_front_mN_per_kPa * (FXP_Q15_ONE - share_f)) / 2) /
                           (cal.hyd_gain_front_mN_per_kPa * (FXP_Q15_ONE - share_f));
    TEST_ASSERT_INT32_WITHIN(1, (int32_t)expect, out.cap_kPa[BRAKE_WHEEL_FL]);
    TEST_ASSERT_EQUAL_INT32(out.cap_kPa[BRAKE_WHEEL_FL], out.cap_kPa[BRAKE_WHEEL_FR]);
}

/* The trusted rear partner is released to anchor the reference: the
 * untrusted wheel is released with it (held at the resume cap it would
 * never shed the slip its partner sheds, and lock). */
static void test_abs_step_ignored_wheel_beside_anchor_released_with_it(void)
{
    all_wheels(20000);
    in.braking = true;
    in.accel_long_mmps2 = -3000;
    in.ignore_mask = 1u << BRAKE_WHEEL_RR;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.p_req_kPa[i] = 6000;
    }
    tick();
    st.anchor_mask = 1u << BRAKE_WHEEL_RL; /* the anchor leaves an untrusted wheel out */
    st.anchor_us = 0u;
    st.cap_kPa[BRAKE_WHEEL_RL] = 3000;
    tick();
    TEST_ASSERT_EQUAL_UINT8(1u << BRAKE_WHEEL_RL, st.anchor_mask);
    TEST_ASSERT_EQUAL_INT32(0, out.cap_kPa[BRAKE_WHEEL_RL]);
    TEST_ASSERT_EQUAL_INT32(0, out.cap_kPa[BRAKE_WHEEL_RR]);
    TEST_ASSERT_EQUAL_UINT8((1u << BRAKE_WHEEL_RL) | (1u << BRAKE_WHEEL_RR), out.active_mask);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_abs_decel_bound_mmps2_margin_floor_and_cap);
    RUN_TEST(test_abs_slip_q15_quarter_slower_wheel_minus_quarter);
    RUN_TEST(test_abs_speed_ref_update_falls_no_faster_than_accelerometer);
    RUN_TEST(test_abs_speed_ref_update_small_decel_moves_every_tick);
    RUN_TEST(test_abs_step_no_slip_inactive_caps_at_max);
    RUN_TEST(test_abs_step_deep_slip_enters_and_dumps_below_model);
    RUN_TEST(test_abs_step_inside_band_holds_then_shallow_builds_and_exits);
    RUN_TEST(test_abs_step_no_demand_never_active);
    RUN_TEST(test_abs_step_standstill_no_decel_disabled);
    RUN_TEST(test_abs_step_sliding_locked_low_reference_still_enabled);
    RUN_TEST(test_abs_step_unsupported_reference_releases_both_rear_wheels_and_anchors);
    RUN_TEST(test_abs_step_anchor_wheel_falling_slower_than_car_not_spun_up);
    RUN_TEST(test_abs_step_anchor_timeout_wheel_below_reference_keeps_reference);
    RUN_TEST(test_abs_step_all_wheels_controlled_supported_anchors_after_period);
    RUN_TEST(test_abs_step_wheel_outside_control_no_periodic_anchor);
    RUN_TEST(test_abs_step_both_front_speeds_lost_anchor_releases_one_rear_wheel_alternately);
    RUN_TEST(test_abs_step_accelerometer_unknown_anchors_though_wheels_near);
    RUN_TEST(test_abs_step_null_arguments_all_inactive);
    RUN_TEST(test_abs_tick_no_slip_gives_axle_requests_uncapped);
    RUN_TEST(test_abs_step_ignored_wheel_follows_partner_cap);
    RUN_TEST(test_abs_step_ignored_axle_uncapped);
    RUN_TEST(test_abs_step_ignored_axle_takes_other_axle_cap_by_loads_and_gains);
    RUN_TEST(test_abs_step_ignored_wheel_beside_anchor_released_with_it);
    return UNITY_END();
}
