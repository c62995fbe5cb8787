/* SPDX-License-Identifier: MIT */
#include "brake_ctrl.h"
#include "../fakes/calib_fixture.h"
#include "../fakes/fake_car.h"
#include "distrib.h"
#include "fxp.h"
#include "limit.h"
#include "torque_mon.h"
#include "unity.h"

#define TICK_us 5000u
#define G_N CALIB_FIXTURE_WEIGHT_N
#define GAIN_SUM_mN_per_kPa (1270 + 423)

static brake_calib_t cal;
static brake_ctrl_t st;
static brake_inputs_t in;
static brake_outputs_t out;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
}
void tearDown(void) {}

/* Motor speed for a vehicle speed: n = v / r * i * 60 / (2 pi), 2 pi ~ 710 / 113. */
static int32_t rpm_for_mmps(int32_t v_mmps)
{
    return (int32_t)(((int64_t)v_mmps * 60 * CALIB_FIXTURE_RATIO_milli * 113) /
                     ((int64_t)710 * CALIB_FIXTURE_RADIUS_um));
}

/* Master-cylinder pressure for a braking strength (inverse of the fixture
 * map z = (p - 100 kPa) / 10000 kPa). */
static int32_t mcp_for_z_q15(int32_t z_q15)
{
    return 100 + fxp_muldiv_round_sat(z_q15, 10000, FXP_Q15_ONE);
}

/* Pedal travel for a braking strength: inverse of the fixture's pedal map
 * (linear between its breakpoints), so both pedal sensors agree (the
 * diagnostics compare them). */
static int32_t pedal_for_z_q15(int32_t z_q15)
{
    const brake_calib_t *c = &cal;
    for (int i = 1; i < CALIB_DEMAND_POINTS; i++) {
        const int32_t z0 = c->demand_pedal_z_q15[i - 1];
        const int32_t z1 = c->demand_pedal_z_q15[i];
        if (z_q15 <= z1 && z1 > z0) {
            return fxp_lerp_i32(z0, z1, c->demand_pedal_permille[i - 1], c->demand_pedal_permille[i], z_q15);
        }
    }
    return c->demand_pedal_permille[CALIB_DEMAND_POINTS - 1];
}

/* Healthy car at a speed, ample battery, no pedal. */
static void set_inputs(int32_t v_mmps, int32_t z_q15)
{
    const uint32_t now = in.now_us;
    const int32_t tq_front_mNm = in.motor_torque_actual_front_mNm; /* the inverters' state, step() moves it */
    const int32_t tq_rear_mNm = in.motor_torque_actual_rear_mNm;
    in = (brake_inputs_t){0};
    in.now_us = now;
    in.motor_torque_actual_front_mNm = tq_front_mNm;
    in.motor_torque_actual_rear_mNm = tq_rear_mNm;
    in.master_cyl_pressure_kPa = (z_q15 > 0) ? mcp_for_z_q15(z_q15) : 0;
    in.brake_pedal_permille = (z_q15 > 0) ? pedal_for_z_q15(z_q15) : 0;
    in.brake_pedal_b_permille = in.brake_pedal_permille;
    const int32_t w_mradps = fxp_muldiv_round_sat(v_mmps, 1000000, CALIB_FIXTURE_RADIUS_um);
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.wheel_speed_mradps[i] = w_mradps;
    }
    in.motor_speed_front_rpm = rpm_for_mmps(v_mmps);
    in.motor_speed_rear_rpm = rpm_for_mmps(v_mmps);
    in.motor_regen_avail_front_mNm = 200000;
    in.motor_regen_avail_rear_mNm = 200000;
    in.bms_charge_power_limit_W = 100000;
    in.bms_charge_current_limit_mA = 500000;
    in.bms_pack_voltage_mV = 144000;
    in.bms_soc_permille = 400;
}

static int32_t total_N(const brake_outputs_t *o)
{
    return o->force_regen_front_N + o->force_regen_rear_N + o->force_hyd_front_N +
           o->force_hyd_rear_N;
}

static void assert_not_above_curve_i(const brake_outputs_t *o)
{
    const int32_t front = o->force_regen_front_N + o->force_hyd_front_N;
    const int32_t rear = o->force_regen_rear_N + o->force_hyd_rear_N;
    TEST_ASSERT_EQUAL_UINT32(0u, o->diag_flags & BRAKE_DIAG_ABOVE_CURVE_I);
    TEST_ASSERT_FALSE(distrib_rear_above_curve_i(o->z_q15, front, rear, &cal));
    const int32_t z_cmd = fxp_clamp_i32(fxp_muldiv_round_sat(front + rear, FXP_Q15_ONE, G_N), 0,
                                        FXP_Q15_ONE);
    TEST_ASSERT_FALSE(distrib_rear_above_curve_i(z_cmd, front, rear, &cal));
}

static void step(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_step(&st, &in, &out));
    in.now_us += TICK_us;
    /* The car slows as braked (the deceleration monitor checks it). */
    fake_car_follow(&cal, &out, TICK_us, &in);
    /* Healthy inverters: they deliver their requests with the calibrated
     * response the torque monitor expects (torque_mon.h). */
    in.motor_torque_actual_front_mNm = torque_mon_lag_mNm(in.motor_torque_actual_front_mNm, out.motor_torque_front_mNm, cal.motor_tau_us, TICK_us);
    in.motor_torque_actual_rear_mNm = torque_mon_lag_mNm(in.motor_torque_actual_rear_mNm, out.motor_torque_rear_mNm, cal.motor_tau_us, TICK_us);
}

static void run_ticks(int n)
{
    for (int i = 0; i < n; i++) {
        step();
        assert_not_above_curve_i(&out);
    }
}

static void test_brake_ctrl_init_good_calib_returns_ok(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
    TEST_ASSERT_EQUAL_PTR(&cal, st.calib);
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_DRIVE, st.mode);
    TEST_ASSERT_FALSE(st.started);
}

static void test_brake_ctrl_init_null_returns_err_null(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, brake_ctrl_init(NULL, &cal));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, brake_ctrl_init(&st, NULL));
    TEST_ASSERT_NULL(st.calib);
}

static void test_brake_ctrl_init_bad_calib_returns_err_calib(void)
{
    brake_calib_t bad[32];
    size_t n = 0u;
    for (size_t i = 0u; i < 32u; i++) {
        bad[i] = calib_fixture_ma2020();
    }
    bad[n++].tick_us = 0u;
    bad[n++].weight_N = 0;
    bad[n++].wheel_radius_um = -1;
    bad[n++].gear_ratio_front_milli = 0;
    bad[n++].gear_ratio_rear_milli = -5460;
    bad[n++].gear_eff_q15 = 0u;
    bad[n++].gear_eff_q15 = 40000u;
    bad[n++].curve_i_z_q15[5] = 3277u; /* below its predecessor: not increasing */
    bad[n++].curve_i_front_share_q15[3] = 40000u;        /* share above 1 */
    bad[n++].demand_mcp_kPa[2] = 50;                     /* falls */
    bad[n++].demand_source = 9u;
    bad[n++].z_emergency_off_q15 = 23000u; /* off above on */
    bad[n++].z_emergency_on_q15 = 0u;
    bad[n++].env_speed_rpm[7] = 2000;
    bad[n++].env_torque_rear_mNm[3] = -1;
    bad[n++].regen_cutoff_rpm = 800; /* cutoff == fade start */
    bad[n++].regen_torque_rate_mNm_per_s = 0;
    bad[n++].regen_chain_eff_q15 = 0u;
    bad[n++].hyd_mode = 7u;
    bad[n++].beta_b_q15 = 0u;
    bad[n++].beta_b_q15 = 32768u;
    bad[n++].beta_b_q15 = 19661u; /* 0.6 < curve I share 0.6575 at z 0.7 */
    bad[n++].hyd_gain_front_mN_per_kPa = 0;
    bad[n++].hyd_pressure_max_kPa = 0;
    bad[n++].hyd_pressure_rate_kPa_per_s = -1;
    bad[n++].strategy = 3u;
    bad[n++].lamp_off_decel_mmps2 = 1200; /* off above on */
    bad[n++].wheel_radius_um = LIMIT_RADIUS_MAX_um + 1;
    bad[n++].weight_N = LIMIT_FORCE_MAX_N + 1;
    bad[n++].hyd_gain_rear_mN_per_kPa = 600; /* gains give 0.68, beta_b says 0.75 */
    bad[n++].hyd_pressure_max_kPa = INT32_MAX; /* force at max pressure beyond range */
    for (size_t i = 0u; i < n; i++) {
        TEST_ASSERT_EQUAL_INT_MESSAGE(BRAKE_ERR_CALIB, brake_ctrl_init(&st, &bad[i]),
                                      "bad calibration accepted");
        TEST_ASSERT_NULL(st.calib);
    }
}

static void test_brake_ctrl_init_pedal_source_still_checks_mcp_table(void)
{
    /* The vote reads all three sources: the table the calibration does not
     * prefer is used as well and must be valid. */
    cal.demand_source = CALIB_DEMAND_SRC_PEDAL;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
    cal.demand_mcp_kPa[2] = 0;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, brake_ctrl_init(&st, &cal));
    cal = calib_fixture_ma2020();
    cal.demand_pedal_permille[3] = cal.demand_pedal_permille[2]; /* MCP source: the pedal table too */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, brake_ctrl_init(&st, &cal));
}

static void test_brake_ctrl_step_after_failed_init_gives_safe_outputs(void)
{
    cal.tick_us = 0u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, brake_ctrl_init(&st, &cal));
    set_inputs(16667, 16384);
    in.accel_pedal_permille = 500;
    out.motor_torque_front_mNm = 123;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, brake_ctrl_step(&st, &in, &out));
    TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(0, out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_INT32(0, out.hyd_pressure_rear_kPa);
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_DRIVE, out.mode);
    TEST_ASSERT_EQUAL_UINT32(BRAKE_DIAG_CALIB_INVALID, out.diag_flags);
}

static void test_brake_ctrl_step_null_args_give_safe_outputs(void)
{
    set_inputs(16667, 16384);
    out.hyd_pressure_front_kPa = 77;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, brake_ctrl_step(NULL, &in, &out));
    TEST_ASSERT_EQUAL_INT32(0, out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_UINT32(BRAKE_DIAG_CALIB_INVALID, out.diag_flags);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, brake_ctrl_step(&st, NULL, &out));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, brake_ctrl_step(&st, &in, NULL));
}

static void test_brake_ctrl_step_low_z_at_speed_settles_to_pure_regen(void)
{
    /* 60 km/h (~3100 rpm, ~1200 N per motor), z = 0.1: F = 1363 N, curve I
     * 713 / 650 N, all regen once the 300 Nm/s ramps are through. */
    set_inputs(16667, 3277);
    run_ticks(200);
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_NORMAL, out.mode);
    TEST_ASSERT_EQUAL_INT32(3277, out.z_q15);
    TEST_ASSERT_EQUAL_INT32(1363, out.force_demand_N);
    TEST_ASSERT_EQUAL_INT32(713, out.force_regen_front_N);
    TEST_ASSERT_EQUAL_INT32(650, out.force_regen_rear_N);
    TEST_ASSERT_EQUAL_INT32(0, out.force_hyd_front_N + out.force_hyd_rear_N);
    TEST_ASSERT_EQUAL_INT32(0, out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_INT32(0, out.hyd_pressure_rear_kPa);
    TEST_ASSERT_EQUAL_INT32(-limit_torque_from_force_mNm(&cal, 713, LIMIT_AXLE_FRONT),
                            out.motor_torque_front_mNm);
    TEST_ASSERT_TRUE(out.motor_torque_rear_mNm < 0);
    TEST_ASSERT_EQUAL_INT32(17121, out.curve_i_front_share_q15);
    TEST_ASSERT_TRUE(out.brake_lamp_on);
}

/* One tick with the inverters offering no regen: the hydraulics take the
 * whole demand, so regen that comes back after it hands over (slewed). */
static void step_without_regen(void)
{
    in.motor_regen_avail_front_mNm = 0;
    in.motor_regen_avail_rear_mNm = 0;
    step();
    in.motor_regen_avail_front_mNm = 200000;
    in.motor_regen_avail_rear_mNm = 200000;
}

static void test_brake_ctrl_step_first_tick_regen_follows_demand_no_hydraulics(void)
{
    set_inputs(16667, 3277);
    step();
    /* The pedal's first tick: regen follows the demand's rise at once
     * (nothing to take over from the hydraulics), the slew's 1.5 Nm does
     * not hold it back: the front motor gives its whole curve-I share
     * (713 N of z 0.1's 1363 N); the rear waits for the front's motor lag
     * (the applied-force trim), the hydraulics make that up at their apply
     * ramp. */
    TEST_ASSERT_EQUAL_INT32(-limit_torque_from_force_mNm(&cal, 713, LIMIT_AXLE_FRONT),
                            out.motor_torque_front_mNm);
    assert_not_above_curve_i(&out);
    run_ticks(3);
    TEST_ASSERT_INT32_WITHIN(1, 1363, total_N(&out));
}

static void test_brake_ctrl_step_regen_after_hydraulics_slewed_hydraulic_makes_up(void)
{
    set_inputs(16667, 3277);
    step_without_regen();
    /* the hydraulic apply ramp (40 MPa/s) gives 200 kPa on the first tick */
    TEST_ASSERT_EQUAL_INT32(200, out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_front_mNm);
    step();
    /* regen back with the demand steady: it takes over from the hydraulics
     * at the ramp, 300 Nm/s * 5 ms = 1.5 Nm per motor */
    TEST_ASSERT_EQUAL_INT32(-1500, out.motor_torque_front_mNm);
    TEST_ASSERT_TRUE(out.force_hyd_front_N > 0);
    assert_not_above_curve_i(&out);
    /* two ticks later hydraulic and regen together meet the demand */
    run_ticks(2);
    TEST_ASSERT_INT32_WITHIN(1, 1363, total_N(&out));
}

static void test_brake_ctrl_step_emergency_zero_regen_beta_split_at_once(void)
{
    set_inputs(16667, 3277);
    run_ticks(200);
    TEST_ASSERT_TRUE(out.force_regen_front_N > 0);
    /* z = 0.8: F = 13633 * 26214 / 32768 = 10906.3 -> 10906 N; pressure
     * 10906000 / 1693 = 6441.8 -> 6442 kPa at once, no apply ramp */
    set_inputs(16667, 26214);
    step();
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_EMERGENCY, out.mode);
    TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
    TEST_ASSERT_EQUAL_INT32(6442, out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_INT32(6442, out.hyd_pressure_rear_kPa);
    /* forces from the pressure and the caliper gains (split 0.7501, beta_b
     * 0.75): front floor(6442 * 1.270) = 8181 N, rear ceil(6442 * 0.423) =
     * ceil(2724.97) = 2725 N */
    TEST_ASSERT_EQUAL_INT32(10906, out.force_demand_N);
    TEST_ASSERT_EQUAL_INT32(8181, out.force_hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(2725, out.force_hyd_rear_N);
    assert_not_above_curve_i(&out);
}

static void test_brake_ctrl_step_emergency_hysteresis_keeps_regen_off(void)
{
    set_inputs(16667, 26214);
    run_ticks(10);
    /* 0.67 is inside the 0.65 .. 0.70 band: still emergency, no regen */
    set_inputs(16667, 21955);
    run_ticks(50);
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_EMERGENCY, out.mode);
    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
    set_inputs(16667, 19661);
    run_ticks(1);
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_NORMAL, out.mode);
}

static void test_brake_ctrl_step_independent_hydraulics_pressures_per_axle(void)
{
    cal.hyd_mode = CALIB_HYD_INDEPENDENT;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
    set_inputs(16667, 26214);
    step();
    /* Emergency with independent pressures: curve-I split at z = 0.8 (front
     * share 22282 / 32768 = 0.680). F = 10906 N: rear floor(10906 x 10486 /
     * 32768) = 3489 N -> floor(3489 / 0.423) = 8248 kPa; front 7417 N ->
     * ceil(7417 / 1.270) = 5841 kPa. */
    TEST_ASSERT_EQUAL_INT32(5841, out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_INT32(8248, out.hyd_pressure_rear_kPa);
    TEST_ASSERT_INT32_WITHIN(1, 10906, total_N(&out));
    set_inputs(16667, 3277);
    run_ticks(400);
    TEST_ASSERT_INT32_WITHIN(1, 1363, total_N(&out));
}

static void test_brake_ctrl_step_below_cutoff_gives_point_c(void)
{
    /* 400 rpm motor speed: no regen at all, pure hydraulic at beta_b */
    set_inputs(2150, 6554); /* ~390 rpm, z = 0.2 */
    TEST_ASSERT_TRUE(in.motor_speed_front_rpm < 500);
    run_ticks(100);
    distrib_t c;
    distrib_hydraulic_only(out.force_demand_N, CALIB_FIXTURE_BETA_B_q15, &c);
    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
    /* within the 1 kPa quantisation of the circuit pressure (1.7 N) */
    TEST_ASSERT_INT32_WITHIN(2, c.hyd_front_N, out.force_hyd_front_N);
    TEST_ASSERT_INT32_WITHIN(1, c.hyd_rear_N, out.force_hyd_rear_N);
    TEST_ASSERT_EQUAL_INT32(out.hyd_pressure_front_kPa, out.hyd_pressure_rear_kPa);
    TEST_ASSERT_TRUE((out.diag_flags & BRAKE_DIAG_REGEN_SPEED_FADE) != 0u);
}

static void test_brake_ctrl_step_hydraulic_apply_slewed_in_normal(void)
{
    set_inputs(2150, 16384); /* no regen, z = 0.5 */
    step();
    TEST_ASSERT_EQUAL_INT32(200, out.hyd_pressure_front_kPa); /* 40 MPa/s * 5 ms */
    step();
    TEST_ASSERT_EQUAL_INT32(400, out.hyd_pressure_front_kPa);
    /* release is slewed too */
    run_ticks(100);
    set_inputs(2150, 0);
    const int32_t p = out.hyd_pressure_front_kPa;
    step();
    TEST_ASSERT_EQUAL_INT32(p - 200, out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_DRIVE, out.mode);
}

static void test_brake_ctrl_step_traction_when_no_brake_scales_envelope(void)
{
    set_inputs(16667, 0);
    in.accel_pedal_permille = 500;
    step();
    const int32_t env = limit_envelope_front_mNm(&cal, in.motor_speed_front_rpm);
    TEST_ASSERT_EQUAL_INT32(fxp_div_round_sat(env, 2), out.motor_torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(fxp_div_round_sat(env, 2), out.motor_torque_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(0, out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_DRIVE, out.mode);
    TEST_ASSERT_FALSE(out.brake_lamp_on);
    /* brake pedal overrides the accelerator */
    set_inputs(16667, 3277);
    in.accel_pedal_permille = 500;
    step();
    TEST_ASSERT_TRUE(out.motor_torque_front_mNm <= 0);
    TEST_ASSERT_EQUAL_UINT8(BRAKE_MODE_NORMAL, out.mode);
}

static void test_brake_ctrl_step_motor_fault_hydraulic_covers(void)
{
    set_inputs(16667, 6554);
    in.motor_fault_front = true;
    run_ticks(200);
    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N);
    TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_front_mNm);
    TEST_ASSERT_TRUE(out.force_regen_rear_N > 0);
    TEST_ASSERT_INT32_WITHIN(1, out.force_demand_N, total_N(&out));
    TEST_ASSERT_TRUE((out.diag_flags & BRAKE_DIAG_MOTOR_FRONT_FAULT) != 0u);
    /* the rear motor then stops too: at once, and no hole */
    in.motor_fault_rear = true;
    step();
    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_rear_N);
    TEST_ASSERT_INT32_WITHIN(1, out.force_demand_N, total_N(&out));
    TEST_ASSERT_TRUE((out.diag_flags & BRAKE_DIAG_MOTOR_REAR_FAULT) != 0u);
    assert_not_above_curve_i(&out);
}

static void test_brake_ctrl_step_battery_full_flags_and_hydraulic_covers(void)
{
    set_inputs(16667, 3277);
    run_ticks(200);
    in.bms_charge_power_limit_W = 2000;
    step();
    TEST_ASSERT_TRUE((out.diag_flags & BRAKE_DIAG_REGEN_BATTERY_LIMITED) != 0u);
    TEST_ASSERT_INT32_WITHIN(1, 1363, total_N(&out));
    assert_not_above_curve_i(&out);
    const int32_t p = limit_shaft_power_W(-out.motor_torque_front_mNm, in.motor_speed_front_rpm) +
                      limit_shaft_power_W(-out.motor_torque_rear_mNm, in.motor_speed_rear_rpm);
    TEST_ASSERT_TRUE(p <= 2000 * 32768 / 31130);
}

static void test_brake_ctrl_step_demand_beyond_table_flags_saturated(void)
{
    set_inputs(16667, 0);
    in.master_cyl_pressure_kPa = 20000;
    in.brake_pedal_permille = 1000; /* full travel on both: the three agree on z 1.0 */
    in.brake_pedal_b_permille = 1000;
    step();
    TEST_ASSERT_TRUE((out.diag_flags & BRAKE_DIAG_DEMAND_SATURATED) != 0u);
    TEST_ASSERT_EQUAL_INT32(G_N, out.force_demand_N);
}

static void test_brake_ctrl_step_speed_est_uses_fastest_wheel(void)
{
    set_inputs(10000, 0);
    in.wheel_speed_mradps[0] = 30000;
    in.wheel_speed_mradps[1] = 35000; /* 35 rad/s * 0.28 m = 9.8 m/s */
    in.wheel_speed_mradps[2] = 20000;
    in.wheel_speed_mradps[3] = 10000;
    step();
    TEST_ASSERT_EQUAL_INT32(9800, out.speed_est_mmps);
}

static void test_brake_ctrl_step_now_us_wrap_same_as_no_wrap(void)
{
    brake_outputs_t ref[6];
    set_inputs(16667, 3277);
    in.motor_torque_actual_front_mNm = 0; /* both runs start with idle inverters */
    in.motor_torque_actual_rear_mNm = 0;
    in.now_us = 1000000u;
    step_without_regen(); /* then regen hands over at the slew */
    for (int i = 0; i < 6; i++) {
        step();
        ref[i] = out;
    }
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
    /* The same start: the inverters idle again, as at the first run's start. */
    in.motor_torque_actual_front_mNm = 0;
    in.motor_torque_actual_rear_mNm = 0;
    in.now_us = UINT32_MAX - 2u * TICK_us + 1u; /* wraps between tick 2 and 3 */
    step_without_regen();
    for (int i = 0; i < 6; i++) {
        step();
        TEST_ASSERT_EQUAL_INT32(ref[i].motor_torque_front_mNm, out.motor_torque_front_mNm);
        TEST_ASSERT_EQUAL_INT32(ref[i].hyd_pressure_front_kPa, out.hyd_pressure_front_kPa);
    }
    /* 6 ticks of 1.5 Nm */
    TEST_ASSERT_EQUAL_INT32(-9000, out.motor_torque_front_mNm);
}

static void test_brake_ctrl_step_long_gap_limits_slew_to_dt_max(void)
{
    set_inputs(16667, 3277);
    step_without_regen();
    step();
    in.now_us += 10000000u; /* 10 s late: slew as for 100 ms at most */
    step();
    TEST_ASSERT_EQUAL_INT32(-(1500 + 30000), out.motor_torque_front_mNm);
}

static void test_brake_ctrl_step_release_regen_and_lamp_off_at_once(void)
{
    /* 1500 rpm (~8 m/s): 1920 N per motor, z = 0.2 all regen: 2727 N, a =
     * 2727 * 9807 / 13633 = 1962 mm/s^2 > 1.0 m/s^2 */
    set_inputs(8060, 6554);
    run_ticks(300);
    TEST_ASSERT_EQUAL_INT32(0, out.hyd_pressure_front_kPa);
    TEST_ASSERT_TRUE(out.brake_lamp_on);
    /* released: the regen follows the demand down at once (it only
     * over-braked), so the regen deceleration is gone and the lamp goes off
     * with the demand and never relights */
    set_inputs(8060, 0);
    step();
    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
    for (int i = 0; i < 100; i++) {
        step();
        TEST_ASSERT_FALSE(out.brake_lamp_on);
        TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
    }
    TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_front_mNm);
}

/* Lead the fixture's hydraulics get over the motors (40 ms - 10 ms). */
#define LAG_COMP_us 30000

/* Decelerate at z = 0.1 through the 800 -> 500 rpm fade band at 1 m/s^2.
 * The fade is a ramp far gentler than the regen slew, so the hydraulic
 * make-up leads by the lag. On every tick the commanded total is at least
 * the demand (no hole) and at most the demand plus the largest loss per tick
 * x 30 ms / 5 ms (+ 2 N of whole-kPa rounding). The lead is a unit-DC-gain
 * filter of the loss, so over the whole fade the extra force adds up to the
 * regen lost x 30 ms / 5 ms (6 x the ~1360 N the motors give up, plus
 * the jitter of quantised speeds), within 2 N of rounding per leading tick. */
static void test_brake_ctrl_step_fade_out_leads_hydraulic_no_hole(void)
{
    /* Actuators modelled without lag: the applied-force observer's trim is
     * then the commanded guard's, and every regen drop is the fade's ramp
     * (test_applied.c covers the trim itself). */
    cal.motor_tau_us = 0u;
    cal.hyd_tau_us = 0u;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
    set_inputs(8000, 3277);
    run_ticks(200);
    int32_t v = 8000;
    int32_t regen_prev_N = out.force_regen_front_N + out.force_regen_rear_N;
    int32_t drop_max_N = 0;
    int64_t drop_sum_N = 0;
    int64_t extra_sum_N = 0;
    int32_t lead_ticks = 0;
    while (v > 1000) {
        set_inputs(v, 3277);
        in.accel_long_mmps2 = -1000; /* the accelerometer sees the 1 m/s^2 */
        step();
        assert_not_above_curve_i(&out);
        const int32_t regen_N = out.force_regen_front_N + out.force_regen_rear_N;
        const int32_t drop_N = regen_prev_N > regen_N ? regen_prev_N - regen_N : 0;
        drop_max_N = drop_N > drop_max_N ? drop_N : drop_max_N;
        drop_sum_N += drop_N;
        extra_sum_N += total_N(&out) - out.force_demand_N;
        lead_ticks += (total_N(&out) != out.force_demand_N) ? 1 : 0;
        TEST_ASSERT_TRUE(total_N(&out) >= out.force_demand_N - 1);
        TEST_ASSERT_TRUE(total_N(&out) <= out.force_demand_N + drop_max_N * LAG_COMP_us / (int32_t)TICK_us + 2);
        regen_prev_N = regen_N;
        v -= 5; /* 1 m/s^2 */
    }
    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
    TEST_ASSERT_TRUE(drop_sum_N > 1300);
    TEST_ASSERT_TRUE(lead_ticks > 50);
    TEST_ASSERT_INT64_WITHIN((uint64_t)(2 * lead_ticks), drop_sum_N * LAG_COMP_us / TICK_us, extra_sum_N);
}

/* With the lag compensation off the make-up is exactly what regen lacks. */
static void test_brake_ctrl_step_fade_out_no_lag_comp_total_is_demand(void)
{
    cal.hyd_lag_comp_us = 0u;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
    set_inputs(8000, 3277);
    run_ticks(200);
    int32_t v = 8000;
    while (v > 1000) {
        set_inputs(v, 3277);
        in.accel_long_mmps2 = -1000; /* the accelerometer sees the 1 m/s^2 */
        step();
        assert_not_above_curve_i(&out);
        TEST_ASSERT_INT32_WITHIN(1, out.force_demand_N, total_N(&out));
        v -= 5;
    }
    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
}

/* A lag compensation beyond 200 ms is rejected as a calibration error. */
static void test_brake_ctrl_init_lag_comp_too_long_rejected(void)
{
    cal.hyd_lag_comp_us = 200001u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, brake_ctrl_init(&st, &cal));
}

/* The BMS's limits are the controller's only view of the battery (full, cold
 * or faulty alike): either charge limit at 0, at speed under a mid-z demand,
 * means no regen torque on any tick, and the hydraulics brake the demand. */
static void test_brake_ctrl_step_bms_limit_zero_never_regens_hydraulics_meet_demand(void)
{
    static const int32_t power_W[] = {0, 100000};
    static const int32_t current_mA[] = {500000, 0};
    for (size_t c = 0u; c < sizeof power_W / sizeof power_W[0]; c++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
        set_inputs(22222, FXP_Q15_ONE * 15 / 100);
        in.bms_charge_power_limit_W = power_W[c];
        in.bms_charge_current_limit_mA = current_mA[c];
        const brake_inputs_t held = in;
        for (int k = 0; k < 150; k++) {
            step();
            TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_front_mNm);
            TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_rear_mNm);
            TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
            for (int i = 0; i < BRAKE_WHEELS; i++) {
                in.wheel_speed_mradps[i] = held.wheel_speed_mradps[i];
            }
            in.motor_speed_front_rpm = held.motor_speed_front_rpm;
            in.motor_speed_rear_rpm = held.motor_speed_rear_rpm;
        }
        TEST_ASSERT_TRUE(out.force_demand_N > 0);
        TEST_ASSERT_INT32_WITHIN(1, out.force_demand_N, total_N(&out));
    }
}

/* Closed-loop-free sweep: for z over 0..1 and a range of speeds and battery
 * limits, from rest of the controller, every tick is at or below curve I and
 * after settling the total equals the demand within 2 % (1 N here). */
static void test_brake_ctrl_step_sweep_never_above_curve_i_settles_to_demand(void)
{
    static const int32_t speeds_mmps[] = {0, 2150, 3200, 4300, 8000, 16667, 22222, 30000};
    static const int32_t batt_W[] = {100000, 12000, 3000, 0};
    for (size_t b = 0u; b < sizeof batt_W / sizeof batt_W[0]; b++) {
        for (size_t s = 0u; s < sizeof speeds_mmps / sizeof speeds_mmps[0]; s++) {
            for (int32_t z = 0; z <= FXP_Q15_ONE; z += 1024) {
                TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
                set_inputs(speeds_mmps[s], z);
                in.bms_charge_power_limit_W = batt_W[b];
                /* Held at the speed (a roller bench): the accelerometer
                 * reads the braking, the wheels do not slow, and the
                 * deceleration monitor finds the accelerometer, not the
                 * brakes, implausible, which changes no force. */
                const brake_inputs_t held = in;
                for (int k = 0; k < 150; k++) {
                    step();
                    assert_not_above_curve_i(&out);
                    for (int i = 0; i < BRAKE_WHEELS; i++) {
                        in.wheel_speed_mradps[i] = held.wheel_speed_mradps[i];
                    }
                    in.motor_speed_front_rpm = held.motor_speed_front_rpm;
                    in.motor_speed_rear_rpm = held.motor_speed_rear_rpm;
                }
                TEST_ASSERT_EQUAL_UINT32(0u, out.diag_active_mask & DIAG_BIT(DIAG_ID_DECEL));
                TEST_ASSERT_INT32_WITHIN(1, out.force_demand_N, total_N(&out));
                if (out.mode == BRAKE_MODE_EMERGENCY) {
                    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
                }
                if (in.motor_speed_front_rpm <= cal.regen_cutoff_rpm) {
                    TEST_ASSERT_EQUAL_INT32(0, out.force_regen_front_N + out.force_regen_rear_N);
                }
                TEST_ASSERT_TRUE(out.hyd_pressure_front_kPa >= 0);
                TEST_ASSERT_TRUE(out.motor_torque_front_mNm <= 0);
            }
        }
    }
}

/* Pseudo-random pedal and speed changes, including fast releases and
 * re-applications while ramps are moving: never above curve I, and the
 * regen command never exceeds what the limits allow. */
static void test_brake_ctrl_step_random_transients_never_above_curve_i(void)
{
    uint32_t lcg = 12345u;
    int32_t z = 0;
    int32_t v = 20000;
    set_inputs(v, z);
    for (int i = 0; i < 40000; i++) {
        lcg = lcg * 1664525u + 1013904223u;
        if ((lcg >> 28) == 0u) {
            z = (int32_t)((lcg >> 8) % 36000u) - 2000; /* some zero, some > 1 */
            if (z < 0) {
                z = 0;
            }
        }
        v += ((lcg >> 20) & 1u) ? 3 : -4;
        v = fxp_clamp_i32(v, 0, 30000);
        set_inputs(v, fxp_min_i32(z, FXP_Q15_ONE));
        in.bms_charge_power_limit_W = (int32_t)((lcg >> 12) % 3u) * 15000;
        in.motor_fault_rear = ((lcg >> 4) % 97u) == 0u;
        step();
        assert_not_above_curve_i(&out);
        TEST_ASSERT_TRUE(out.force_regen_front_N >= 0 && out.force_regen_rear_N >= 0);
        TEST_ASSERT_TRUE(out.force_hyd_front_N >= 0 && out.force_hyd_rear_N >= 0);
        TEST_ASSERT_TRUE(out.hyd_pressure_front_kPa <= cal.hyd_pressure_max_kPa);
        if (in.motor_fault_rear) {
            TEST_ASSERT_EQUAL_INT32(0, out.motor_torque_rear_mNm);
        }
    }
}

/* Every input at its extremes, tick after tick: outputs stay in range and
 * (under the sanitizers) no arithmetic overflows. */
static void test_brake_ctrl_step_extreme_inputs_stay_in_range(void)
{
    static const int32_t vals[] = {INT32_MIN, -1, 0, 1, 4000, INT32_MAX};
    const size_t nv = sizeof vals / sizeof vals[0];
    in = (brake_inputs_t){0};
    for (size_t k = 0u; k < 3000u; k++) {
        const int32_t a = vals[k % nv];
        const int32_t b = vals[(k / nv) % nv];
        const int32_t d = vals[(k / (nv * nv)) % nv];
        in.master_cyl_pressure_kPa = a;
        in.brake_pedal_permille = b;
        in.brake_pedal_b_permille = d;
        in.accel_pedal_permille = d;
        for (int i = 0; i < BRAKE_WHEELS; i++) {
            in.wheel_speed_mradps[i] = vals[(k + (size_t)i) % nv];
        }
        in.motor_speed_front_rpm = b;
        in.motor_speed_rear_rpm = d;
        in.motor_regen_avail_front_mNm = d;
        in.motor_regen_avail_rear_mNm = a;
        in.motor_fault_front = (k % 7u) == 0u;
        in.bms_charge_power_limit_W = b;
        in.bms_charge_current_limit_mA = a;
        in.bms_pack_voltage_mV = d;
        in.now_us += (k % 5u == 0u) ? UINT32_MAX / 3u : TICK_us;
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_step(&st, &in, &out));
        TEST_ASSERT_TRUE(out.hyd_pressure_front_kPa >= 0);
        TEST_ASSERT_TRUE(out.hyd_pressure_front_kPa <= cal.hyd_pressure_max_kPa);
        TEST_ASSERT_TRUE(out.hyd_pressure_rear_kPa <= cal.hyd_pressure_max_kPa);
        TEST_ASSERT_TRUE(out.z_q15 >= 0 && out.z_q15 <= FXP_Q15_ONE);
        TEST_ASSERT_TRUE(out.force_demand_N >= 0 && out.force_demand_N <= G_N);
        TEST_ASSERT_TRUE(out.motor_torque_front_mNm <= 95500 && out.motor_torque_front_mNm >= -95500);
        TEST_ASSERT_TRUE(out.motor_torque_rear_mNm <= 95500 && out.motor_torque_rear_mNm >= -95500);
        assert_not_above_curve_i(&out);
    }
}

/* A calibration changed while running (a calibration tool's write): the
 * regen stage's ramp-out factors follow its ratios, the slew state stays. */
static void test_brake_ctrl_calib_set_new_ratio_updates_rampout_keeps_slew(void)
{
    set_inputs(16667, 3277);
    run_ticks(3);
    const int32_t slew_front_mNm = st.regen.front_mNm;
    static brake_calib_t cal2;
    cal2 = cal;
    cal2.gear_ratio_front_milli = cal.gear_ratio_front_milli + 500;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_calib_set(&st, &cal2));
    TEST_ASSERT_EQUAL_INT32(limit_rampout_ms_mmps2_per_rpm(&cal2, cal2.gear_ratio_front_milli), st.regen.rampout_front_ms_mmps2_per_rpm);
    TEST_ASSERT_TRUE(st.regen.rampout_front_ms_mmps2_per_rpm != limit_rampout_ms_mmps2_per_rpm(&cal, cal.gear_ratio_front_milli));
    TEST_ASSERT_EQUAL_INT32(slew_front_mNm, st.regen.front_mNm);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_calib_set(&st, &cal));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_brake_ctrl_init_good_calib_returns_ok);
    RUN_TEST(test_brake_ctrl_init_null_returns_err_null);
    RUN_TEST(test_brake_ctrl_init_bad_calib_returns_err_calib);
    RUN_TEST(test_brake_ctrl_init_pedal_source_still_checks_mcp_table);
    RUN_TEST(test_brake_ctrl_step_after_failed_init_gives_safe_outputs);
    RUN_TEST(test_brake_ctrl_step_null_args_give_safe_outputs);
    RUN_TEST(test_brake_ctrl_step_low_z_at_speed_settles_to_pure_regen);
    RUN_TEST(test_brake_ctrl_step_first_tick_regen_follows_demand_no_hydraulics);
    RUN_TEST(test_brake_ctrl_calib_set_new_ratio_updates_rampout_keeps_slew);
    RUN_TEST(test_brake_ctrl_step_regen_after_hydraulics_slewed_hydraulic_makes_up);
    RUN_TEST(test_brake_ctrl_step_emergency_zero_regen_beta_split_at_once);
    RUN_TEST(test_brake_ctrl_step_emergency_hysteresis_keeps_regen_off);
    RUN_TEST(test_brake_ctrl_step_independent_hydraulics_pressures_per_axle);
    RUN_TEST(test_brake_ctrl_step_below_cutoff_gives_point_c);
    RUN_TEST(test_brake_ctrl_step_hydraulic_apply_slewed_in_normal);
    RUN_TEST(test_brake_ctrl_step_traction_when_no_brake_scales_envelope);
    RUN_TEST(test_brake_ctrl_step_motor_fault_hydraulic_covers);
    RUN_TEST(test_brake_ctrl_step_battery_full_flags_and_hydraulic_covers);
    RUN_TEST(test_brake_ctrl_step_demand_beyond_table_flags_saturated);
    RUN_TEST(test_brake_ctrl_step_speed_est_uses_fastest_wheel);
    RUN_TEST(test_brake_ctrl_step_now_us_wrap_same_as_no_wrap);
    RUN_TEST(test_brake_ctrl_step_long_gap_limits_slew_to_dt_max);
    RUN_TEST(test_brake_ctrl_step_release_regen_and_lamp_off_at_once);
    RUN_TEST(test_brake_ctrl_step_fade_out_leads_hydraulic_no_hole);
    RUN_TEST(test_brake_ctrl_step_fade_out_no_lag_comp_total_is_demand);
    RUN_TEST(test_brake_ctrl_init_lag_comp_too_long_rejected);
    RUN_TEST(test_brake_ctrl_step_sweep_never_above_curve_i_settles_to_demand);
    RUN_TEST(test_brake_ctrl_step_bms_limit_zero_never_regens_hydraulics_meet_demand);
    RUN_TEST(test_brake_ctrl_step_random_transients_never_above_curve_i);
    RUN_TEST(test_brake_ctrl_step_extreme_inputs_stay_in_range);
    return UNITY_END();
}
