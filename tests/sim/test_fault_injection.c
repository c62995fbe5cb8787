/* SPDX-License-Identifier: MIT */
/*
 * The SIL's fault injection below the command line: sil_fault_parse on good
 * and bad specs, the kind and diagnostic name tables, the plant's actuator
 * gains open-loop, and sil_run with a stuck wheel sensor and a fault list
 * longer than SIL_FAULTS_MAX (ma2020).
 */
#include <math.h>
#include <string.h>

#include "diag.h"
#include "plant.h"
#include "sil.h"
#include "unity.h"
#include "vehicles.h"

#define TICK_S 0.005
#define ERR_LEN 256

void setUp(void)
{
}

void tearDown(void)
{
}

static const vehicle_entry_t *vehicle(void)
{
    for (unsigned i = 0; i < vehicle_table_count; i++) {
        if (strcmp(vehicle_table[i].name, "ma2020") == 0) {
            return &vehicle_table[i];
        }
    }
    TEST_FAIL_MESSAGE("vehicle ma2020 not in vehicle_table");
    return NULL;
}

static void test_sil_fault_parse_gain_with_value_and_duration_fills_fault(void)
{
    sil_fault_t f;
    char err[ERR_LEN] = "";
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_fault_parse("motor-rear-gain=1.5@2.5:0.5", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT(SIL_FAULT_MOTOR_REAR_GAIN, f.kind);
    TEST_ASSERT_EQUAL_DOUBLE(1.5, f.value);
    TEST_ASSERT_EQUAL_DOUBLE(2.5, f.from_s);
    TEST_ASSERT_EQUAL_DOUBLE(3.0, f.to_s);
    TEST_ASSERT_EQUAL_DOUBLE(0.5, f.duration_s);
}

static void test_sil_fault_parse_no_value_no_duration_value_and_duration_nan(void)
{
    sil_fault_t f;
    char err[ERR_LEN] = "";
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_fault_parse("wheel-fl-zero@1", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT(SIL_FAULT_WHEEL_FL_ZERO, f.kind);
    TEST_ASSERT_TRUE(isnan(f.value));
    TEST_ASSERT_TRUE(isnan(f.duration_s));
    TEST_ASSERT_EQUAL_DOUBLE(1.0 + SIL_FAULT_FOREVER_S, f.to_s);
}

static void test_sil_fault_parse_bad_specs_rejected_fault_untouched(void)
{
    static const char *const bad[] = {
        "mcp-gain@1",   "mcp-gain=@1",      "mcp-gain=-0.1@1", "mcp-gain=10.01@1", "mcp-gain=inf@1",
        "mcp-zero=0@1", "mcp-zero",         "mcp-zero@-0.5",   "mcp-zero@1:0",     "mcp-zero@1:",
        "nope@1",       "mcp-offset=3e4@1", "@1",              "mcp-zero@1e7",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        sil_fault_t f = {.kind = -7};
        char err[ERR_LEN] = "";
        TEST_ASSERT_EQUAL_INT_MESSAGE(SIL_ERR_PARAM, sil_fault_parse(bad[i], &f, err, sizeof err), bad[i]);
        TEST_ASSERT_EQUAL_INT_MESSAGE(-7, f.kind, bad[i]);
        TEST_ASSERT_TRUE_MESSAGE(err[0] != '\0' && strchr(err, '\n') == NULL, bad[i]);
    }
}

static void test_sil_fault_parse_pedal_b_kinds_accepted_without_value(void)
{
    sil_fault_t f;
    char err[ERR_LEN] = "";
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_fault_parse("pedal-b-high@1", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT(SIL_FAULT_PEDAL_B_HIGH, f.kind);
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_fault_parse("pedal-b-zero@2:0.5", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT(SIL_FAULT_PEDAL_B_ZERO, f.kind);
    TEST_ASSERT_EQUAL_INT(SIL_ERR_PARAM, sil_fault_parse("pedal-b-high=1@1", &f, err, sizeof err));
}

static void test_sil_fault_kind_every_name_round_trips(void)
{
    TEST_ASSERT_NULL(sil_fault_name(SIL_FAULT_NONE));
    TEST_ASSERT_NULL(sil_fault_name(SIL_FAULT_KINDS));
    for (int k = 1; k < SIL_FAULT_KINDS; k++) {
        const char *name = sil_fault_name(k);
        TEST_ASSERT_NOT_NULL(name);
        TEST_ASSERT_EQUAL_INT(k, sil_fault_kind(name));
        TEST_ASSERT_NOT_NULL_MESSAGE(strstr(SIL_FAULT_NAMES, name), name);
    }
    TEST_ASSERT_EQUAL_INT(-1, sil_fault_kind("pedal-c-high"));
}

static void test_sil_diag_name_every_id_named_unknown_null(void)
{
    TEST_ASSERT_EQUAL_STRING("DIAG_ID_WHEEL_SPEED_LOST", sil_diag_name(DIAG_ID_WHEEL_SPEED_LOST));
    TEST_ASSERT_EQUAL_STRING("DIAG_ID_DEMAND_LOST", sil_diag_name(DIAG_ID_DEMAND_LOST));
    for (unsigned id = 0; id < DIAG_ID_COUNT; id++) {
        TEST_ASSERT_NOT_NULL(sil_diag_name(id));
        TEST_ASSERT_EQUAL_INT(0, strncmp(sil_diag_name(id), "DIAG_ID_", 8));
    }
    TEST_ASSERT_NULL(sil_diag_name(DIAG_ID_COUNT));
}

/* 0.3 s of a constant regen request at 60 km/h: the torque lag has settled. */
static void regen_hold(plant_t *pl, double torque_Nm, double pressure_kPa)
{
    plant_cmd_t cmd = {
        .motor_torque_req_Nm = {-torque_Nm, -torque_Nm},
        .hyd_pressure_req_kPa = {pressure_kPa, pressure_kPa},
    };
    for (int k = 0; k < 60; k++) {
        TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(pl, &cmd, TICK_S));
    }
}

static void test_plant_step_motor_gain_half_delivers_half_the_request(void)
{
    plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, vehicle()->plant, 60.0 / 3.6, 0.4, 0.85, 0.0));
    TEST_ASSERT_EQUAL_DOUBLE(1.0, pl.motor_torque_gain[PLANT_AXLE_FRONT]);
    pl.motor_torque_gain[PLANT_AXLE_FRONT] = 0.5;
    regen_hold(&pl, 20.0, 0.0);
    TEST_ASSERT_DOUBLE_WITHIN(0.05, -10.0, pl.motor_torque_Nm[PLANT_AXLE_FRONT]);
    TEST_ASSERT_DOUBLE_WITHIN(0.05, -20.0, pl.motor_torque_Nm[PLANT_AXLE_REAR]);
}

static void test_plant_step_hyd_gain_fixed_mode_scales_that_axle_only(void)
{
    const plant_params_t *p = vehicle()->plant;
    TEST_ASSERT_EQUAL_INT(PLANT_HYD_FIXED, p->hyd_mode);
    plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 60.0 / 3.6, 0.4, 0.85, 0.0));
    pl.hyd_pressure_gain[PLANT_AXLE_REAR] = 0.5;
    regen_hold(&pl, 0.0, 1000.0);
    TEST_ASSERT_DOUBLE_WITHIN(5.0, 1000.0, pl.hyd_pressure_kPa[PLANT_AXLE_FRONT]);
    TEST_ASSERT_DOUBLE_WITHIN(5.0, 500.0, pl.hyd_pressure_kPa[PLANT_AXLE_REAR]);
}

typedef struct {
    double from_s;
    int32_t held_mradps;
    bool seen;
    unsigned moved_after;        /* ticks after from_s with a different FL reading */
    double v_at_fault_mps;
    double v_end_mps;
} stuck_ctx_t;

static int watch_fl(const sil_tick_t *t, void *user)
{
    stuck_ctx_t *c = user;
    if (t->now_s < c->from_s) {
        return 0;
    }
    if (!c->seen) {
        c->seen = true;
        c->held_mradps = t->in->wheel_speed_mradps[BRAKE_WHEEL_FL];
        c->v_at_fault_mps = t->speed_mps;
    }
    c->moved_after += t->in->wheel_speed_mradps[BRAKE_WHEEL_FL] != c->held_mradps ? 1u : 0u;
    c->v_end_mps = t->speed_mps;
    return 0;
}

static sil_config_t stop_config(void)
{
    const vehicle_entry_t *v = vehicle();
    return (sil_config_t){
        .calib = v->calib,
        .plant = v->plant,
        .vehicle = "ma2020",
        .scenario = SIL_SCENARIO_BRAKE_Z,
        .z = 0.35,
        .v0_kmh = 80.0,
        .ramp_s = 0.3,
        .mu = 0.85,
        .soc0 = 0.4,
    };
}

static void test_sil_run_wheel_fl_stuck_controller_sees_frozen_reading(void)
{
    sil_config_t cfg = stop_config();
    char err[ERR_LEN] = "";
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_fault_parse("wheel-fl-stuck@1", &cfg.faults[0], err, sizeof err));
    cfg.fault_count = 1;
    stuck_ctx_t c = {.from_s = 1.0};
    sil_summary_t s;
    TEST_ASSERT_EQUAL_INT_MESSAGE(SIL_OK, sil_run(&cfg, watch_fl, &c, &s, err, sizeof err), err);
    TEST_ASSERT_TRUE(c.seen);
    TEST_ASSERT_EQUAL_UINT(0u, c.moved_after);
    TEST_ASSERT_TRUE(c.held_mradps > 10000);
    TEST_ASSERT_TRUE(c.v_at_fault_mps - c.v_end_mps > 15.0);
    TEST_ASSERT_TRUE(isnan(s.t_demand_lost_s));
    TEST_ASSERT_EQUAL_DOUBLE(0.0, s.traction_after_demand_loss_max_Nm);
    TEST_ASSERT_TRUE(s.faults[0].detected_id == -1 || s.faults[0].t_detect_s >= 1.0);
}

static void test_sil_run_more_faults_than_max_rejected(void)
{
    sil_config_t cfg = stop_config();
    cfg.fault_count = SIL_FAULTS_MAX + 1u;
    char err[ERR_LEN] = "";
    sil_summary_t s;
    TEST_ASSERT_EQUAL_INT(SIL_ERR_PARAM, sil_run(&cfg, NULL, NULL, &s, err, sizeof err));
    TEST_ASSERT_NOT_NULL(strstr(err, "--fault"));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sil_fault_parse_gain_with_value_and_duration_fills_fault);
    RUN_TEST(test_sil_fault_parse_no_value_no_duration_value_and_duration_nan);
    RUN_TEST(test_sil_fault_parse_bad_specs_rejected_fault_untouched);
    RUN_TEST(test_sil_fault_parse_pedal_b_kinds_accepted_without_value);
    RUN_TEST(test_sil_fault_kind_every_name_round_trips);
    RUN_TEST(test_sil_diag_name_every_id_named_unknown_null);
    RUN_TEST(test_plant_step_motor_gain_half_delivers_half_the_request);
    RUN_TEST(test_plant_step_hyd_gain_fixed_mode_scales_that_axle_only);
    RUN_TEST(test_sil_run_wheel_fl_stuck_controller_sees_frozen_reading);
    RUN_TEST(test_sil_run_more_faults_than_max_rejected);
    return UNITY_END();
}
