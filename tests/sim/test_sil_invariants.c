/* SPDX-License-Identifier: MIT */
/*
 * Closed-loop invariants of the curve-I controller on the host plant, over
 * constant braking strengths z = 0.02 .. 0.69 (step 0.01) from 20, 50 and
 * 80 km/h, checked on every controller tick through the sil_run callback:
 *  - the commanded distribution is never above curve I (sil_curve_i_tol_N: one kPa step on the larger gain);
 *  - no regen is commanded at or below the cut-off speed, nor in emergency;
 *  - once settled, the applied total brake force is within 2 % of demand;
 *  - while regen fades or slews, the applied total changes per tick by no
 *    more than the actuators can move it and stays within the lag hole.
 * The two dynamic bounds are derived from the plant's actuator lags and the
 * calibration's slew rates below, not fitted to the output.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "plant.h"
#include "sil.h"
#include "unity.h"
#include "vehicles.h"

#define RPM_PER_RADPS (60.0 / 6.283185307179586)
#define Z_FIRST_PERMILLE 20
#define Z_LAST_PERMILLE 690
#define Z_STEP_PERMILLE 10
#define SETTLE_S 1.0            /* demand constant this long before the 2 % check */
#define RATE_WINDOW_TICKS 40    /* 0.2 s = 5 hydraulic time constants of regen-rate history */
#define SETTLED_LAG_SHARE 0.005 /* "regen steady": predicted lag error below 0.5 % of demand */
#define DEMAND_TOL_SHARE 0.02
#define QUANT_N 5.0             /* 1 kPa x (gain_f + gain_r) + 1 mNm torque steps, rounded up */
#define MIN_CHECK_SPEED_MPS 0.5 /* below this the wheels may stick: static friction < capacity */
#define MSG_LEN 256

void setUp(void)
{
}

void tearDown(void)
{
}

typedef struct {
    const brake_calib_t *calib;
    const plant_params_t *p;
    double dt_s;
    double step_bound_N;   /* max |change| of applied total per tick */
    double hole_rate_N_per_s; /* max regen force rate, both axles together */
    int32_t last_demand_N;
    double demand_since_s;
    double prev_applied_N;
    double prev_regen_cmd_N;
    bool have_prev;
    double regen_rate_hist[RATE_WINDOW_TICKS];
    unsigned hist_pos;
    unsigned failures;
    unsigned settled_checks;  /* ticks the 2 % check ran: the test is not vacuous */
    unsigned fade_checks;     /* ticks the lag-hole check ran */
    unsigned curve_i_checks;  /* braking ticks whose commanded split was checked */
    char first[MSG_LEN];
} inv_ctx_t;

static const vehicle_entry_t *vehicle(void)
{
    for (unsigned i = 0; i < vehicle_table_count; i++) {
        if (strcmp(vehicle_table[i].name, "ma2020") == 0) {
            return &vehicle_table[i];
        }
    }
    return NULL;
}

static void fail_once(inv_ctx_t *c, const sil_tick_t *t, const char *what, double a, double b)
{
    if (c->failures++ == 0u) {
        snprintf(c->first, sizeof c->first, "t=%.3f s v=%.2f m/s: %s (%.2f vs %.2f)", t->now_s, t->speed_mps,
                 what, a, b);
    }
}

/* Regen tyre force per N m of shaft torque on an axle (regen side of the gear). */
static double force_per_Nm(const plant_params_t *p, int axle)
{
    double ratio = axle == PLANT_AXLE_FRONT ? p->gear_ratio_front : p->gear_ratio_rear;
    return ratio / (p->gear_eff * p->wheel_radius_m);
}

/*
 * Bounds for one run at braking strength z from v0.
 * Regen torque moves at most at S_eff per motor: the calibrated slew S, or
 * the speed fade if that is faster: the fade takes T_max(fade start) to 0
 * over (fade_start - cutoff) rpm while the motor decelerates at most
 * n_dot = a_max ratio / r (rpm/s) with a_max = (z G + rolling + aero(v0)) / m.
 * First-order lags (regen tau_m, hydraulics tau_h) never move faster than
 * their rate-limited inputs, and the hydraulic request moves as fast as the
 * regen it replaces, so the applied total changes by at most
 * 2 x sum_axles(S_eff F/Nm) x dt per tick. While regen ramps at rho (N/s,
 * both axles), the hydraulic lag trails it by rho (tau_h - tau_m) (lag
 * difference of two first-order systems tracking the same ramp, monotonic in
 * time) plus half a tick of sample-and-hold.
 */
static void derive_bounds(inv_ctx_t *c, double z, double v0_mps)
{
    const plant_params_t *p = c->p;
    const brake_calib_t *k = c->calib;
    double m = p->mass_kg;
    double g = p->gravity_mps2;
    double aero = 0.5 * p->air_density_kgpm3 * p->drag_coeff * p->frontal_area_m2 * v0_mps * v0_mps;
    double a_max = (z * m * g + p->rolling_coeff * m * g + aero) / m;
    double fade_band_rpm = (double)(k->regen_fade_start_rpm - k->regen_cutoff_rpm);
    double slew_Nm_per_s = k->regen_torque_rate_mNm_per_s / 1000.0;
    c->hole_rate_N_per_s = 0.0;
    for (int a = 0; a < PLANT_AXLES; a++) {
        double ratio = a == PLANT_AXLE_FRONT ? p->gear_ratio_front : p->gear_ratio_rear;
        double n_dot_rpm_per_s = a_max * ratio / p->wheel_radius_m * RPM_PER_RADPS;
        double t_fade = plant_env_torque_Nm(p, a, (double)k->regen_fade_start_rpm);
        double fade_rate = fade_band_rpm > 0.0 ? t_fade * n_dot_rpm_per_s / fade_band_rpm : INFINITY;
        double s_eff = fade_rate > slew_Nm_per_s ? fade_rate : slew_Nm_per_s;
        c->hole_rate_N_per_s += s_eff * force_per_Nm(p, a);
    }
    c->step_bound_N = 2.0 * c->hole_rate_N_per_s * c->dt_s + QUANT_N;
}

static int on_tick(const sil_tick_t *t, void *user)
{
    inv_ctx_t *c = user;
    const brake_outputs_t *o = t->out;
    const brake_inputs_t *in = t->in;
    const plant_params_t *p = c->p;

    /* Commanded distribution never above curve I. */
    if (o->mode != BRAKE_MODE_DRIVE) {
        c->curve_i_checks++;
        double total = t->cmd_force_front_N + t->cmd_force_rear_N;
        double limit = sil_curve_i_rear_share(p, o->z_q15 / 32768.0) * total + sil_curve_i_tol_N(p);
        if (t->cmd_force_rear_N > limit) {
            fail_once(c, t, "commanded rear force above curve I", t->cmd_force_rear_N, limit);
        }
    }
    /* No regen at or below cut-off, none in emergency. */
    if ((o->motor_torque_front_mNm < 0 && in->motor_speed_front_rpm <= c->calib->regen_cutoff_rpm) ||
        (o->motor_torque_rear_mNm < 0 && in->motor_speed_rear_rpm <= c->calib->regen_cutoff_rpm)) {
        fail_once(c, t, "regen commanded at or below cut-off rpm", (double)in->motor_speed_front_rpm,
                  (double)c->calib->regen_cutoff_rpm);
    }
    if (o->mode == BRAKE_MODE_EMERGENCY && (o->motor_torque_front_mNm < 0 || o->motor_torque_rear_mNm < 0)) {
        fail_once(c, t, "regen commanded in emergency", (double)o->motor_torque_front_mNm, 0.0);
    }

    double regen_cmd_N = 0.0;
    if (o->motor_torque_front_mNm < 0) {
        regen_cmd_N -= o->motor_torque_front_mNm / 1000.0 * force_per_Nm(p, PLANT_AXLE_FRONT);
    }
    if (o->motor_torque_rear_mNm < 0) {
        regen_cmd_N -= o->motor_torque_rear_mNm / 1000.0 * force_per_Nm(p, PLANT_AXLE_REAR);
    }
    double rate = c->have_prev ? fabs(regen_cmd_N - c->prev_regen_cmd_N) / c->dt_s : 0.0;
    c->regen_rate_hist[c->hist_pos] = rate;
    c->hist_pos = (c->hist_pos + 1u) % RATE_WINDOW_TICKS;
    double rate_max = 0.0;
    for (unsigned i = 0; i < RATE_WINDOW_TICKS; i++) {
        rate_max = c->regen_rate_hist[i] > rate_max ? c->regen_rate_hist[i] : rate_max;
    }

    if (o->force_demand_N != c->last_demand_N) {
        c->last_demand_N = o->force_demand_N;
        c->demand_since_s = t->now_s;
    }
    double applied = t->brake_force_front_N + t->brake_force_rear_N;
    double demand = (double)o->force_demand_N;
    bool constant = t->braking && demand > 0.0 && t->now_s - c->demand_since_s >= SETTLE_S &&
                    o->mode == BRAKE_MODE_NORMAL && t->speed_mps > MIN_CHECK_SPEED_MPS;
    if (constant) {
        double lag_dt = p->hyd_tau_s - p->motor_tau_s;
        double predicted_lag = rate_max * fabs(lag_dt);
        double err = fabs(applied - demand);
        if (predicted_lag < SETTLED_LAG_SHARE * demand) {
            c->settled_checks++;
            if (err > DEMAND_TOL_SHARE * demand + QUANT_N) {
                fail_once(c, t, "settled: applied total off demand by more than 2 %", applied, demand);
            }
        } else {
            c->fade_checks++;
            double hole = DEMAND_TOL_SHARE * demand + c->hole_rate_N_per_s * (fabs(lag_dt) + 0.5 * c->dt_s) +
                          QUANT_N;
            if (err > hole) {
                fail_once(c, t, "regen fade/slew: applied total outside the lag hole", applied, demand);
            }
        }
        if (c->have_prev && fabs(applied - c->prev_applied_N) > c->step_bound_N) {
            fail_once(c, t, "deceleration step: applied total changed too fast in one tick",
                      fabs(applied - c->prev_applied_N), c->step_bound_N);
        }
    }
    c->prev_applied_N = applied;
    c->prev_regen_cmd_N = regen_cmd_N;
    c->have_prev = true;
    return 0;
}

static void sweep(double v0_kmh)
{
    const vehicle_entry_t *veh = vehicle();
    TEST_ASSERT_NOT_NULL_MESSAGE(veh, "vehicle ma2020 not in vehicle_table");
    unsigned bad_runs = 0;
    unsigned settled_checks = 0;
    unsigned fade_checks = 0;
    unsigned curve_i_checks = 0;
    char report[4 * MSG_LEN] = "";
    for (int zp = Z_FIRST_PERMILLE; zp <= Z_LAST_PERMILLE; zp += Z_STEP_PERMILLE) {
        double z = zp / 1000.0;
        sil_config_t cfg = {
            .calib = veh->calib,
            .plant = veh->plant,
            .vehicle = veh->name,
            .strategy = "curve_i",
            .scenario = SIL_SCENARIO_BRAKE_Z,
            .z = z,
            .v0_kmh = v0_kmh,
            .launch = false,
            .ramp_s = 0.3,
            .mu = 0.85,
            .soc0 = 0.40,
        };
        static inv_ctx_t ctx;
        memset(&ctx, 0, sizeof ctx);
        ctx.calib = veh->calib;
        ctx.p = veh->plant;
        ctx.dt_s = veh->calib->tick_us * 1e-6;
        ctx.last_demand_N = -1;
        derive_bounds(&ctx, z, v0_kmh / 3.6);
        sil_summary_t s;
        char err[256];
        int rc = sil_run(&cfg, on_tick, &ctx, &s, err, sizeof err);
        TEST_ASSERT_EQUAL_INT_MESSAGE(SIL_OK, rc, err);
        TEST_ASSERT_TRUE_MESSAGE(s.stopped, "run did not reach standstill");
        settled_checks += ctx.settled_checks;
        fade_checks += ctx.fade_checks;
        curve_i_checks += ctx.curve_i_checks;
        if (ctx.failures > 0u) {
            if (bad_runs++ < 3u) {
                size_t used = strlen(report);
                snprintf(report + used, sizeof report - used, "[z=%.2f: %u ticks, first %s] ", z, ctx.failures,
                         ctx.first);
            }
        }
    }
    printf("sweep from %.0f km/h: %u braking ticks checked against curve I, %u settled 2 %% checks, "
           "%u fade/slew checks\n", v0_kmh, curve_i_checks, settled_checks, fade_checks);
    char msg[sizeof report + 64];
    snprintf(msg, sizeof msg, "%u runs violated an invariant: %s", bad_runs, report);
    TEST_ASSERT_EQUAL_UINT_MESSAGE(0u, bad_runs, msg);
    TEST_ASSERT_TRUE_MESSAGE(settled_checks > 1000u, "settled 2 % check hardly ran");
    TEST_ASSERT_TRUE_MESSAGE(fade_checks > 10u, "regen fade/slew check hardly ran");
}

static void test_sil_run_z_sweep_from_20kmh_invariants_hold(void)
{
    sweep(20.0);
}

static void test_sil_run_z_sweep_from_50kmh_invariants_hold(void)
{
    sweep(50.0);
}

static void test_sil_run_z_sweep_from_80kmh_invariants_hold(void)
{
    sweep(80.0);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sil_run_z_sweep_from_20kmh_invariants_hold);
    RUN_TEST(test_sil_run_z_sweep_from_50kmh_invariants_hold);
    RUN_TEST(test_sil_run_z_sweep_from_80kmh_invariants_hold);
    return UNITY_END();
}
