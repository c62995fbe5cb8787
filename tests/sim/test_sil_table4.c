/* SPDX-License-Identifier: MIT */
/*
 * Ma & Sun (2020) Table 4 on the host plant: accelerate to 80 km/h at full
 * load, then brake at a fixed z = 0.10, 0.35, 0.75 (mu 0.85, SOC 0.40). The
 * paper applies the fixed braking strength as a step at brake start, so the
 * runs use a pedal step (ramp 0); with the default 0.3 s ramp the z = 0.75
 * pedal passes through normal braking on its way up and regen is allowed
 * there for a quarter of a second.
 */
#include <math.h>
#include <string.h>

#include "sil.h"
#include "unity.h"
#include "vehicles.h"

#define PAPER_EK_J 343490.0
#define PAPER_EK_TOL_SHARE 0.01
#define PAPER_RECOVERY_Z010_PCT 78.55
#define RECOVERY_TOL_PP 3.0
#define BALANCE_MAX_PCT 0.5

void setUp(void)
{
}

void tearDown(void)
{
}

typedef struct {
    unsigned regen_ticks;      /* ticks with any regen torque commanded */
    unsigned regen_actual_ticks; /* ticks with regen shaft torque in the plant */
} tally_t;

static int count_regen(const sil_tick_t *t, void *user)
{
    tally_t *c = user;
    if (t->out->motor_torque_front_mNm < 0 || t->out->motor_torque_rear_mNm < 0) {
        c->regen_ticks++;
    }
    for (int a = 0; a < PLANT_AXLES; a++) {
        if (t->plant->motor_torque_Nm[a] * t->plant->motor_speed_radps[a] < -1e-9) {
            c->regen_actual_ticks++;
            break;
        }
    }
    return 0;
}

static sil_summary_t run_table4_substep(double z, double substep_s, tally_t *tally)
{
    const vehicle_entry_t *veh = NULL;
    for (unsigned i = 0; i < vehicle_table_count; i++) {
        if (strcmp(vehicle_table[i].name, "ma2020") == 0) {
            veh = &vehicle_table[i];
        }
    }
    TEST_ASSERT_NOT_NULL_MESSAGE(veh, "vehicle ma2020 not in vehicle_table");
    sil_config_t cfg = {
        .calib = veh->calib,
        .plant = veh->plant,
        .vehicle = veh->name,
        .strategy = "curve_i",
        .scenario = SIL_SCENARIO_BRAKE_Z,
        .z = z,
        .v0_kmh = 80.0,
        .launch = true,
        .ramp_s = 0.0,
        .mu = 0.85,
        .soc0 = 0.40,
        .plant_substep_s = substep_s,
    };
    sil_summary_t s;
    char err[256];
    *tally = (tally_t){0};
    TEST_ASSERT_EQUAL_INT_MESSAGE(SIL_OK, sil_run(&cfg, count_regen, tally, &s, err, sizeof err), err);
    TEST_ASSERT_TRUE_MESSAGE(s.stopped, "run did not reach standstill");
    TEST_ASSERT_DOUBLE_WITHIN(PAPER_EK_TOL_SHARE * PAPER_EK_J, PAPER_EK_J, s.kinetic_energy_J);
    TEST_ASSERT_TRUE_MESSAGE(s.energy_balance_error_pct < BALANCE_MAX_PCT, "energy balance error >= 0.5 %");
    TEST_ASSERT_EQUAL_DOUBLE(0.0, s.curve_i_violation_s);
    return s;
}

static sil_summary_t run_table4(double z, tally_t *tally)
{
    return run_table4_substep(z, 0.0, tally);
}

static void test_sil_run_table4_z010_recovery_near_paper(void)
{
    tally_t t;
    sil_summary_t s = run_table4(0.10, &t);
    TEST_ASSERT_DOUBLE_WITHIN(RECOVERY_TOL_PP, PAPER_RECOVERY_Z010_PCT, s.recovery_pct);
    TEST_ASSERT_TRUE(t.regen_ticks > 0u);
}

static void test_sil_run_table4_z035_recovers_part(void)
{
    /* The paper's 28.80 % is not asserted: with the published motor ratings
     * the rear motor fills further than the paper's model allows; the
     * quasi-static reference (tools/quasi_static.py) is the comparison. */
    tally_t t;
    sil_summary_t s = run_table4(0.35, &t);
    TEST_ASSERT_TRUE(s.recovery_pct > 0.0);
    TEST_ASSERT_TRUE(s.recovery_pct < PAPER_RECOVERY_Z010_PCT);
    TEST_ASSERT_TRUE(s.friction_energy_J > 0.0);
}

static void test_sil_run_table4_z075_emergency_no_regen(void)
{
    tally_t t;
    sil_summary_t s = run_table4(0.75, &t);
    TEST_ASSERT_EQUAL_UINT_MESSAGE(0u, t.regen_ticks, "regen torque commanded in emergency braking");
    TEST_ASSERT_EQUAL_UINT_MESSAGE(0u, t.regen_actual_ticks, "regen torque in the plant in emergency braking");
    TEST_ASSERT_EQUAL_DOUBLE(0.0, s.recovered_charge_J);
    /* Net terminal energy is the motors' zero-torque losses the battery supplies: <= 0. */
    TEST_ASSERT_TRUE(s.recovered_energy_J <= 0.0);
    TEST_ASSERT_TRUE(s.emergency_s > 0.0);
    TEST_ASSERT_DOUBLE_WITHIN(RECOVERY_TOL_PP, 0.0, s.recovery_pct);
}

/* Numerical convergence of the plant's integration: the default substep
 * (PLANT_SUBSTEP_S) against one eight times finer. 0.1 pp of recovery and
 * 0.2 % of stopping distance are far below every physical effect the tests
 * judge (the paper comparison is +-3 pp). */
static void test_sil_run_substep_refined_eightfold_results_converge(void)
{
    tally_t t;
    sil_summary_t coarse = run_table4_substep(0.35, PLANT_SUBSTEP_S, &t);
    sil_summary_t fine = run_table4_substep(0.35, PLANT_SUBSTEP_S / 8.0, &t);
    TEST_ASSERT_DOUBLE_WITHIN(0.1, fine.recovery_pct, coarse.recovery_pct);
    TEST_ASSERT_DOUBLE_WITHIN(0.002 * fine.stop_distance_m, fine.stop_distance_m, coarse.stop_distance_m);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sil_run_table4_z010_recovery_near_paper);
    RUN_TEST(test_sil_run_table4_z035_recovers_part);
    RUN_TEST(test_sil_run_table4_z075_emergency_no_regen);
    RUN_TEST(test_sil_run_substep_refined_eightfold_results_converge);
    return UNITY_END();
}
