/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "brake_tick.h"
#include "decel_mon.h"
#include "diag.h"
#include "unity.h"

#define TICK_us 5000u
#define G_mmps2 9807

static brake_calib_t cal;
static decel_mon_t s;
static brake_inputs_t in;
static decel_mon_ctx_t ctx;
static brake_tick_t t;

/* The simulated car: speed (um/s, fine enough for 5 ms steps) and the
 * decelerations it really has and its accelerometer reads (mm/s^2). */
static int64_t v_umps;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    decel_mon_init(&s);
    in = (brake_inputs_t){0};
    ctx = (decel_mon_ctx_t){0};
    ctx.wheels_trusted = true;
    v_umps = 20000000; /* 72 km/h */
}

void tearDown(void) {}

/* The force (N) that decelerates the fixture's design mass by decel_mmps2. */
static int32_t force_for_decel_N(int32_t decel_mmps2)
{
    return (int32_t)(((int64_t)decel_mmps2 * CALIB_FIXTURE_WEIGHT_N) / G_mmps2);
}

/* One tick: the car's wheels slow by kin_mmps2 (kinematic), its
 * accelerometer reads -accel_decel_mmps2, then the stage runs. */
static void tick(int32_t kin_mmps2, int32_t accel_decel_mmps2)
{
    v_umps -= ((int64_t)kin_mmps2 * TICK_us) / 1000;
    const int32_t w = (int32_t)((v_umps * 1000) / CALIB_FIXTURE_RADIUS_um);
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.wheel_speed_mradps[i] = w;
    }
    in.accel_long_mmps2 = -accel_decel_mmps2;
    in.now_us += TICK_us;
    t = (brake_tick_t){0};
    t.dt_us = TICK_us;
    decel_mon_step(&cal, &s, &in, &ctx, &t);
}

/* Ticks in a row with no verdict. */
static void ticks_clean(int n, int32_t kin_mmps2, int32_t accel_decel_mmps2)
{
    for (int k = 0; k < n; k++) {
        tick(kin_mmps2, accel_decel_mmps2);
        TEST_ASSERT_FALSE(t.decel_implausible);
        TEST_ASSERT_FALSE(t.accel_implausible);
        TEST_ASSERT_EQUAL_INT32(in.accel_long_mmps2, t.accel_mmps2);
    }
}

/* ---------------------------------------------------------------- bands */

static void test_decel_mon_band_no_force_road_load_and_offset_only(void)
{
    const applied_total_t f = {0, 0};
    const decel_mon_band_t b = decel_mon_band(&cal, f, 0);
    /* lo: no force, minus the 100 mm/s^2 offset; hi: rolling 147 x 1.07 =
     * 157.3, rounded up to 158, + 100 */
    TEST_ASSERT_EQUAL_INT32(-100, b.lo_mmps2);
    TEST_ASSERT_EQUAL_INT32(258, b.hi_mmps2);
}

static void test_decel_mon_band_drag_at_30_mps_at_lightest_mass(void)
{
    const applied_total_t f = {0, 0};
    const decel_mon_band_t b = decel_mon_band(&cal, f, 30000);
    /* 0.65 x 30^2 = 585 N; x 1.07 / 0.7 = 894.2, up to 895 N; on the design
     * weight 895 x 9.807 / 13633 N = 643.8 mm/s^2, + 258 (rolling and
     * offset as without drag) = 901.8, floor 901 */
    TEST_ASSERT_EQUAL_INT32(901, b.hi_mmps2);
    /* none at rest */
    TEST_ASSERT_EQUAL_INT32(258, decel_mon_band(&cal, f, 0).hi_mmps2);
    TEST_ASSERT_EQUAL_INT32(-100, b.lo_mmps2);
}

static void test_decel_mon_band_hydraulic_and_regen_tolerances_and_mass(void)
{
    /* 3000 N hydraulic, 1000 N regen: lo 0.8 x 3000 + 0.9 x 1000 = 3300 N,
     * hi 1.2 x 3000 + 1.1 x 1000 = 4700 N. */
    const applied_total_t f = {1000, 3000};
    const decel_mon_band_t b = decel_mon_band(&cal, f, 0);
    /* lo: 3300 x 0.93 / 1.10 = 2790 N; 2790 x 9807 / 13633 = 2007.0
     * mm/s^2, - 100 */
    TEST_ASSERT_EQUAL_INT32(1907, b.lo_mmps2);
    /* hi: 4700 x 1.07 / 0.70 = 7184.3, up to 7185 N; 7185 x 9807 / 13633
     * = 5168.6 mm/s^2, + 258 = 5426.6, floor */
    TEST_ASSERT_EQUAL_INT32(5426, b.hi_mmps2);
}

static void test_decel_mon_band_negative_parts_count_as_none(void)
{
    const applied_total_t f = {-5000, -5000};
    const decel_mon_band_t b = decel_mon_band(&cal, f, 0);
    TEST_ASSERT_EQUAL_INT32(-100, b.lo_mmps2);
    TEST_ASSERT_EQUAL_INT32(258, b.hi_mmps2);
}

static void test_decel_mon_accel_band_grade_offset_scale_radius_slip(void)
{
    /* 2818 + 100 + 10, 7 % of 3000 = 210, 3 % of 2000 = 60, slip at 20 m/s
     * over 100 ms: 20000 x 655 x 1e6 / (32768 x 10 x 100000) = 399 (floor) */
    TEST_ASSERT_EQUAL_INT32(2818 + 100 + 10 + 210 + 60 + 399, decel_mon_accel_band(3000, 2000, 20000, 100000u));
    /* signs do not matter, no speed no slip term */
    TEST_ASSERT_EQUAL_INT32(2818 + 100 + 10 + 210 + 60, decel_mon_accel_band(-3000, -2000, 0, 100000u));
    /* a zero window is taken as 1 us, not a division by zero */
    TEST_ASSERT_TRUE(decel_mon_accel_band(0, 0, 20000, 0u) > 0);
}

/* ---------------------------------------------------------------- healthy cars */

static void test_decel_mon_step_healthy_braking_car_no_verdict(void)
{
    /* z 0.35 all hydraulic, the car as the model says, 2 s */
    ctx.force.hyd_N = force_for_decel_N(3432);
    ticks_clean(400, 3432, 3432);
    TEST_ASSERT_TRUE(s.quiet_ticks >= DECEL_MON_QUIET_TICKS); /* it was judged */
}

static void test_decel_mon_step_healthy_car_on_grades_no_verdict(void)
{
    /* Uphill 10 %: the wheels slow by g sin(5.71 deg) = 974 more than the
     * accelerometer reads; downhill the other way. */
    ctx.force.hyd_N = force_for_decel_N(3432);
    ticks_clean(200, 3432 + 974, 3432);
    setUp();
    ctx.force.hyd_N = force_for_decel_N(3432);
    ticks_clean(200, 3432 - 974, 3432);
}

static void test_decel_mon_step_heaviest_and_lightest_car_no_verdict(void)
{
    /* 110 % and 70 % of the design mass, pads at the tolerance ends */
    ctx.force.hyd_N = force_for_decel_N(3432);
    const int32_t heavy = (3432 * 80 * 93) / (110 * 100) - 100 + 5; /* just inside lo */
    ticks_clean(200, heavy, heavy);
    setUp();
    ctx.force.hyd_N = force_for_decel_N(3432);
    const int32_t light = 3432 * 120 / 70;
    ticks_clean(200, light, light);
}

/* ---------------------------------------------------------------- deceleration */

static void test_decel_mon_step_half_the_modelled_braking_raises_decel_when_quiet(void)
{
    /* The hydraulics deliver half: accelerometer and wheels agree. */
    ctx.force.hyd_N = force_for_decel_N(3432);
    /* the first tick starts the quiet phase, QUIET_TICKS more judge */
    for (unsigned k = 0u; k < DECEL_MON_QUIET_TICKS; k++) {
        tick(1716, 1716);
        TEST_ASSERT_FALSE(t.decel_implausible); /* not quiet long enough yet */
    }
    for (int k = 0; k < 10; k++) {
        tick(1716, 1716);
        TEST_ASSERT_TRUE(t.decel_implausible);
        TEST_ASSERT_FALSE(t.accel_implausible); /* the wheels confirm it */
    }
}

static void test_decel_mon_step_more_than_modelled_braking_raises_decel(void)
{
    /* 2.1 x the model: above 1.2 / 0.7 x 1.07 = 1.83 x, plus the rolling
     * resistance and the offset (3925 mm/s^2 here) */
    ctx.force.hyd_N = force_for_decel_N(2000);
    ticks_clean((int)DECEL_MON_QUIET_TICKS, 4200, 4200);
    tick(4200, 4200);
    TEST_ASSERT_TRUE(t.decel_implausible);
    TEST_ASSERT_FALSE(t.accel_implausible);
}

static void test_decel_mon_step_brake_lets_go_wheels_beyond_accel_blames_brakes(void)
{
    /* A brake letting go reduces the slip: the wheels then read even less
     * deceleration than the car, 3.5 m/s^2 off the accelerometer (beyond
     * the accelerometer band): they side with it, not with the model. */
    ctx.force.hyd_N = force_for_decel_N(5000);
    ticks_clean((int)DECEL_MON_QUIET_TICKS, 5000, 5000);
    for (int k = 0; k < 4; k++) {
        tick(-2000, 1500);
    }
    TEST_ASSERT_TRUE(t.decel_implausible);
    TEST_ASSERT_FALSE(t.accel_implausible);
}

static void test_decel_mon_step_wheels_locking_at_adhesion_limit_no_verdict(void)
{
    /* z 0.9 asked on a road that gives 0.8 g: the wheels slow at 13 m/s^2
     * (the slip grows before slip control takes over) while the car, and
     * its accelerometer, decelerate at 7.8: neither is blamed. */
    ctx.force.hyd_N = force_for_decel_N(8826);
    ticks_clean(100, 13000, 7800);
    /* z 0.3 on ice (0.1 g): the accelerometer is below the model's band,
     * but the wheels lock (20 m/s^2, beyond the model's band by more than
     * a grade): no deceleration fault, and the accelerometer is not
     * outvoted either. */
    setUp();
    ctx.force.hyd_N = force_for_decel_N(2942);
    v_umps = 40000000;
    ticks_clean(100, 20000, 980);
}

static void test_decel_mon_step_accel_within_model_band_not_outvoted_by_wheels(void)
{
    /* The wheels read 4.9 m/s^2 off the accelerometer but the accelerometer
     * agrees with the model (2.6 m/s^2 within 0.68 .. 1.83 of 3 m/s^2): no
     * two-against-one. */
    ctx.force.hyd_N = force_for_decel_N(3000);
    ticks_clean(100, 7500, 2600);
}

static void test_decel_mon_step_force_change_restarts_quiet_phase(void)
{
    ctx.force.hyd_N = force_for_decel_N(1716);
    ticks_clean(100, 1716, 1716);
    /* the model doubles (a harder pedal): no verdict while it settles, even
     * though the car has not followed yet */
    ctx.force.hyd_N = force_for_decel_N(3432);
    ticks_clean((int)DECEL_MON_QUIET_TICKS, 1716, 1716);
    tick(1716, 1716);
    TEST_ASSERT_TRUE(t.decel_implausible);
}

static void test_decel_mon_step_not_judged_under_abs_drive_push_through_or_slow(void)
{
    ctx.force.hyd_N = force_for_decel_N(3432);
    ctx.abs_active_mask = 1u << BRAKE_WHEEL_FL;
    ticks_clean(100, 1000, 1000);
    setUp();
    ctx.force.hyd_N = force_for_decel_N(3432);
    ctx.drive = true;
    ticks_clean(100, 1000, 1000);
    setUp();
    ctx.force.hyd_N = force_for_decel_N(3432);
    ctx.push_through = true;
    ticks_clean(100, 1000, 1000);
    setUp();
    ctx.force.hyd_N = force_for_decel_N(3432);
    ctx.wheels_trusted = false;
    ticks_clean(100, 1000, 1000);
    setUp();
    ctx.force.hyd_N = force_for_decel_N(3432);
    v_umps = DECEL_MON_V_MIN_mmps * 1000;
    ticks_clean(100, 0, 0);
}

static void test_decel_mon_step_accel_lost_not_judged_unknown_passed_on(void)
{
    ctx.force.hyd_N = force_for_decel_N(3432);
    in.inputs_lost_mask = BRAKE_LOST_ACCEL;
    ticks_clean(100, 1000, 1000);
    in.inputs_lost_mask = 0u;
    for (int k = 0; k < 100; k++) {
        tick(1000, 1000);
        in.accel_long_mmps2 = BRAKE_ACCEL_UNKNOWN_mmps2;
        t = (brake_tick_t){0};
        t.dt_us = TICK_us;
        decel_mon_step(&cal, &s, &in, &ctx, &t);
        TEST_ASSERT_FALSE(t.decel_implausible);
        TEST_ASSERT_FALSE(t.accel_implausible);
        TEST_ASSERT_EQUAL_INT32(BRAKE_ACCEL_UNKNOWN_mmps2, t.accel_mmps2);
    }
}

/* ---------------------------------------------------------------- accelerometer */

static void test_decel_mon_step_accel_stuck_outvoted_after_4_quiet_ticks_latched(void)
{
    /* z 0.5 by model and wheels, the accelerometer stuck at 0 */
    ctx.force.hyd_N = force_for_decel_N(4904);
    for (unsigned k = 0u; k < DECEL_MON_QUIET_TICKS + DECEL_MON_ACCEL_TICKS - 1u; k++) {
        tick(4904, 0);
        TEST_ASSERT_FALSE(t.accel_implausible);
        TEST_ASSERT_FALSE(t.decel_implausible); /* never the brakes' fault */
    }
    tick(4904, 0);
    TEST_ASSERT_TRUE(t.accel_implausible);
    TEST_ASSERT_EQUAL_INT32(BRAKE_ACCEL_UNKNOWN_mmps2, t.accel_mmps2);
    /* latched: agreeing again by chance does not bring it back */
    for (int k = 0; k < 100; k++) {
        tick(4904, 4904);
        TEST_ASSERT_TRUE(t.accel_implausible);
        TEST_ASSERT_FALSE(t.decel_implausible);
        TEST_ASSERT_EQUAL_INT32(BRAKE_ACCEL_UNKNOWN_mmps2, t.accel_mmps2);
    }
}

static void test_decel_mon_step_accel_off_3_ticks_not_implausible(void)
{
    ctx.force.hyd_N = force_for_decel_N(4904);
    ticks_clean((int)DECEL_MON_QUIET_TICKS, 4904, 4904);
    for (int k = 0; k < 3; k++) {
        tick(4904, 0); /* the mean over the window barely moves: not off */
    }
    /* a reading that is off for 3 ticks of the 100 ms mean is not a fault */
    ticks_clean(50, 4904, 4904);
}

static void test_decel_mon_step_forward_reading_without_drive_implausible_any_tick(void)
{
    /* Under ABS (no quiet tick): a car braking with no drive torque cannot
     * read +2 m/s^2. Drive torque just gone: 10 ticks to settle, then 4. */
    ctx.force.hyd_N = force_for_decel_N(3000);
    ctx.abs_active_mask = 0x0Fu;
    ctx.drive = true;
    ticks_clean(5, 3000, -2000);
    ctx.drive = false;
    for (unsigned k = 1u; k < DECEL_MON_DRIVE_SETTLE_TICKS + DECEL_MON_ACCEL_TICKS - 1u; k++) {
        tick(3000, -2000);
        TEST_ASSERT_FALSE(t.accel_implausible);
    }
    tick(3000, -2000);
    TEST_ASSERT_TRUE(t.accel_implausible);
    TEST_ASSERT_FALSE(t.decel_implausible);
}

static void test_decel_mon_step_forward_reading_3_ticks_not_implausible(void)
{
    ctx.force.hyd_N = force_for_decel_N(3000);
    ctx.abs_active_mask = 0x0Fu;
    ticks_clean(20, 3000, 3000);
    for (int k = 0; k < 3; k++) {
        tick(3000, -2000); /* a glitch of three frames */
        TEST_ASSERT_FALSE(t.accel_implausible);
    }
    ticks_clean(50, 3000, 3000);
}

static void test_decel_mon_step_forward_0_6_mps2_implausible(void)
{
    ctx.abs_active_mask = 0x0Fu;
    ticks_clean(20, 1000, 1000);
    for (int k = 0; k < 3; k++) {
        tick(1000, -600);
        TEST_ASSERT_FALSE(t.accel_implausible);
    }
    tick(1000, -600);
    TEST_ASSERT_TRUE(t.accel_implausible);
}

static void test_decel_mon_step_forward_reading_within_allowance_accepted(void)
{
    /* +0.5 m/s^2 (offset, misalignment, tailwind) is accepted, more is not */
    ctx.abs_active_mask = 0x0Fu; /* no quiet tick: the forward rule alone */
    ticks_clean(200, 1000, -DECEL_MON_FORWARD_mmps2);
    for (unsigned k = 0u; k < DECEL_MON_ACCEL_TICKS; k++) {
        TEST_ASSERT_FALSE(t.accel_implausible);
        tick(1000, -DECEL_MON_FORWARD_mmps2 - 1);
    }
    TEST_ASSERT_TRUE(t.accel_implausible);
}

/* ---------------------------------------------------------------- the table row */

static void test_diag_decel_debounced_4_ticks_latched_push_through_no_traction(void)
{
    diag_t d;
    diag_init(&d);
    const uint32_t bit = DIAG_BIT(DIAG_ID_DECEL);
    for (int k = 0; k < 3; k++) {
        TEST_ASSERT_EQUAL_UINT32(0u, diag_update(&d, bit));
    }
    TEST_ASSERT_EQUAL_UINT32(0u, diag_update(&d, 0u)); /* a 3-tick glitch is none */
    for (int k = 0; k < 3; k++) {
        TEST_ASSERT_EQUAL_UINT32(0u, diag_update(&d, bit));
    }
    TEST_ASSERT_EQUAL_UINT32(bit, diag_update(&d, bit));
    for (int k = 0; k < 500; k++) {
        TEST_ASSERT_EQUAL_UINT32(bit, diag_update(&d, 0u));
    }
    TEST_ASSERT_EQUAL_UINT32(bit, d.latched_mask);
    TEST_ASSERT_EQUAL_UINT8(DIAG_REACT_PUSH_THROUGH | DIAG_REACT_TRACTION_OFF, diag_reactions(bit));
    TEST_ASSERT_EQUAL_UINT8(DIAG_SEV_SAFE, diag_table[DIAG_ID_DECEL].severity);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_decel_mon_band_no_force_road_load_and_offset_only);
    RUN_TEST(test_decel_mon_band_drag_at_30_mps_at_lightest_mass);
    RUN_TEST(test_decel_mon_band_hydraulic_and_regen_tolerances_and_mass);
    RUN_TEST(test_decel_mon_band_negative_parts_count_as_none);
    RUN_TEST(test_decel_mon_accel_band_grade_offset_scale_radius_slip);
    RUN_TEST(test_decel_mon_step_healthy_braking_car_no_verdict);
    RUN_TEST(test_decel_mon_step_healthy_car_on_grades_no_verdict);
    RUN_TEST(test_decel_mon_step_heaviest_and_lightest_car_no_verdict);
    RUN_TEST(test_decel_mon_step_half_the_modelled_braking_raises_decel_when_quiet);
    RUN_TEST(test_decel_mon_step_more_than_modelled_braking_raises_decel);
    RUN_TEST(test_decel_mon_step_brake_lets_go_wheels_beyond_accel_blames_brakes);
    RUN_TEST(test_decel_mon_step_wheels_locking_at_adhesion_limit_no_verdict);
    RUN_TEST(test_decel_mon_step_accel_within_model_band_not_outvoted_by_wheels);
    RUN_TEST(test_decel_mon_step_force_change_restarts_quiet_phase);
    RUN_TEST(test_decel_mon_step_not_judged_under_abs_drive_push_through_or_slow);
    RUN_TEST(test_decel_mon_step_accel_lost_not_judged_unknown_passed_on);
    RUN_TEST(test_decel_mon_step_accel_stuck_outvoted_after_4_quiet_ticks_latched);
    RUN_TEST(test_decel_mon_step_accel_off_3_ticks_not_implausible);
    RUN_TEST(test_decel_mon_step_forward_reading_without_drive_implausible_any_tick);
    RUN_TEST(test_decel_mon_step_forward_reading_3_ticks_not_implausible);
    RUN_TEST(test_decel_mon_step_forward_0_6_mps2_implausible);
    RUN_TEST(test_decel_mon_step_forward_reading_within_allowance_accepted);
    RUN_TEST(test_diag_decel_debounced_4_ticks_latched_push_through_no_traction);
    return UNITY_END();
}
