/* SPDX-License-Identifier: MIT */
/*
 * The lumped thermal node and the derating ramp (host_sim/thermal.c), and
 * the plant's use of them (host_sim/plant.c) on the ma2020 parameters:
 * exact first-order response, steady state P R above the coolant, the
 * derating ramp's ends and middle, the plant reporting and delivering the
 * derated regen torque, and a hot motor cooling at zero loss.
 */
#include <math.h>
#include <string.h>

#include "plant.h"
#include "thermal.h"
#include "unity.h"
#include "vehicles.h"

#define TICK_S 0.005

void setUp(void)
{
}

void tearDown(void)
{
}

static const plant_params_t *params(void)
{
    for (unsigned i = 0; i < vehicle_table_count; i++) {
        if (strcmp(vehicle_table[i].name, "ma2020") == 0) {
            return vehicle_table[i].plant;
        }
    }
    TEST_FAIL_MESSAGE("vehicle ma2020 not in vehicle_table");
    return NULL;
}

static void test_thermal_step_C_constant_loss_matches_exponential(void)
{
    /* C dT/dt = P - (T - Tc)/R from Tc: T(t) = Tc + P R (1 - exp(-t / (R C))). */
    const double r = 0.085, c = 3500.0, p = 870.0, tc = 65.0, dt = 0.001;
    const double decay = thermal_decay(dt, r, c);
    double t = tc;
    for (int k = 0; k < 300000; k++) { /* 300 s, about one time constant */
        t = thermal_step_C(t, p, tc, r, decay);
    }
    const double expect = tc + p * r * (1.0 - exp(-300.0 / (r * c)));
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, expect, t);
}

static void test_thermal_step_C_long_run_settles_at_loss_times_resistance(void)
{
    const double decay = thermal_decay(1.0, 0.15, 130.0);
    double t = 65.0;
    for (int k = 0; k < 1000; k++) { /* 1000 s, 51 time constants */
        t = thermal_step_C(t, 450.0, 65.0, 0.15, decay);
    }
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 65.0 + 450.0 * 0.15, t);
}

static void test_thermal_step_C_no_loss_hot_node_cools_toward_coolant(void)
{
    const double decay = thermal_decay(TICK_S, 0.085, 3500.0);
    double prev = 170.0;
    for (int k = 0; k < 1000; k++) {
        double t = thermal_step_C(prev, 0.0, 65.0, 0.085, decay);
        TEST_ASSERT_TRUE(t < prev && t > 65.0);
        prev = t;
    }
}

static void test_thermal_derate_ramp_full_below_start_zero_at_limit_linear_between(void)
{
    TEST_ASSERT_EQUAL_DOUBLE(1.0, thermal_derate(100.0, 140.0, 170.0));
    TEST_ASSERT_EQUAL_DOUBLE(1.0, thermal_derate(140.0, 140.0, 170.0));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.5, thermal_derate(155.0, 140.0, 170.0));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.1, thermal_derate(167.0, 140.0, 170.0));
    TEST_ASSERT_EQUAL_DOUBLE(0.0, thermal_derate(170.0, 140.0, 170.0));
    TEST_ASSERT_EQUAL_DOUBLE(0.0, thermal_derate(200.0, 140.0, 170.0));
}

static void test_plant_init_temps_at_coolant_no_derating(void)
{
    const plant_params_t *p = params();
    plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 16.0, 0.5, 0.85, 0.0));
    for (int a = 0; a < PLANT_AXLES; a++) {
        TEST_ASSERT_EQUAL_DOUBLE(p->coolant_temp_C, pl.motor_temp_C[a]);
        TEST_ASSERT_EQUAL_DOUBLE(p->coolant_temp_C, pl.inverter_temp_C[a]);
        TEST_ASSERT_EQUAL_DOUBLE(1.0, pl.thermal_derate[a]);
    }
}

static void test_plant_set_motor_temp_hot_motor_reports_lower_of_motor_and_inverter(void)
{
    const plant_params_t *p = params();
    plant_t cold, hot;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&cold, p, 16.0, 0.5, 0.85, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&hot, p, 16.0, 0.5, 0.85, 0.0));
    /* Winding at the middle of its ramp; the inverter then beyond its own
     * limit: the inverter's 0 rules. */
    const double mid = 0.5 * (p->motor_derate_start_C + p->motor_derate_limit_C);
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_set_motor_temp(&hot, mid));
    double f_inv = thermal_derate(mid, p->inverter_derate_start_C, p->inverter_derate_limit_C);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, f_inv < 0.5 ? f_inv : 0.5, hot.thermal_derate[PLANT_AXLE_FRONT]);
    /* Inverter cool, motor hot: the motor's factor. */
    hot.inverter_temp_C[PLANT_AXLE_FRONT] = p->coolant_temp_C;
    hot.inverter_temp_C[PLANT_AXLE_REAR] = p->coolant_temp_C;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_set_motor_temp(&hot, mid)); /* sets both again */
    hot.inverter_temp_C[PLANT_AXLE_FRONT] = p->coolant_temp_C;
    const plant_cmd_t idle = {0};
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(&hot, &idle, TICK_S));
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(&cold, &idle, TICK_S));
    double f = hot.thermal_derate[PLANT_AXLE_FRONT];
    TEST_ASSERT_DOUBLE_WITHIN(0.01, 0.5, f);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9 + 1e-3 * cold.regen_avail_Nm[0], cold.regen_avail_Nm[0] * f,
                              hot.regen_avail_Nm[PLANT_AXLE_FRONT]);
}

static void test_plant_step_full_regen_request_hot_motor_delivers_derated_torque(void)
{
    const plant_params_t *p = params();
    plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 16.0, 0.5, 0.85, 0.0));
    const double t0 = p->motor_derate_start_C + 0.75 * (p->motor_derate_limit_C - p->motor_derate_start_C);
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_set_motor_temp(&pl, t0));
    for (int a = 0; a < PLANT_AXLES; a++) {
        pl.inverter_temp_C[a] = p->coolant_temp_C; /* the motor's derating alone */
    }
    plant_cmd_t cmd = {0};
    cmd.motor_torque_req_Nm[0] = -200.0; /* beyond any envelope */
    cmd.motor_torque_req_Nm[1] = -200.0;
    for (int k = 0; k < 40; k++) { /* 0.2 s, 20 motor time constants */
        double cap0 = pl.regen_avail_Nm[0];
        TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(&pl, &cmd, TICK_S));
        TEST_ASSERT_TRUE(-pl.motor_torque_Nm[0] <= cap0 + 1e-9);
    }
    double env = plant_env_torque_Nm(p, 0, pl.motor_speed_radps[0] * 60.0 / 6.283185307179586);
    TEST_ASSERT_TRUE(-pl.motor_torque_Nm[0] < 0.3 * env); /* about a quarter of the envelope */
    TEST_ASSERT_TRUE(-pl.motor_torque_Nm[0] > 0.2 * env);
    /* At a quarter of the torque the loss (iron and mechanical losses
     * dominate at this speed) holds the winding far below t0: it cools. */
    TEST_ASSERT_TRUE(pl.motor_temp_C[0] < t0);
}

static void test_plant_step_motor_gain_fault_hot_inverter_still_caps_regen(void)
{
    const plant_params_t *p = params();
    plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 16.0, 0.5, 0.85, 0.0));
    const double t0 = p->motor_derate_start_C + 0.5 * (p->motor_derate_limit_C - p->motor_derate_start_C);
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_set_motor_temp(&pl, t0));
    pl.inverter_temp_C[0] = p->coolant_temp_C;
    pl.motor_torque_gain[0] = 3.0;
    plant_cmd_t cmd = {0};
    double avail = pl.regen_avail_Nm[0];
    cmd.motor_torque_req_Nm[0] = -avail; /* within the report, times 3 by the fault */
    double env = plant_env_torque_Nm(p, 0, pl.motor_speed_radps[0] * 60.0 / 6.283185307179586);
    for (int k = 0; k < 40; k++) {
        double f = pl.thermal_derate[0];
        TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(&pl, &cmd, TICK_S));
        TEST_ASSERT_TRUE(-pl.motor_torque_Nm[0] <= env * f + 1e-9);
    }
}

static void test_plant_set_motor_temp_out_of_range_rejected(void)
{
    const plant_params_t *p = params();
    plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 16.0, 0.5, 0.85, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_set_motor_temp(&pl, PLANT_MOTOR_TEMP_MAX_C + 0.1));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_set_motor_temp(&pl, PLANT_MOTOR_TEMP_MIN_C - 0.1));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_set_motor_temp(&pl, NAN));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_NULL, plant_set_motor_temp(NULL, 80.0));
    TEST_ASSERT_EQUAL_DOUBLE(p->coolant_temp_C, pl.motor_temp_C[0]);
}

static void test_plant_init_derate_limit_not_above_start_rejected(void)
{
    plant_params_t q = *params();
    q.motor_derate_limit_C = q.motor_derate_start_C;
    plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_init(&pl, &q, 16.0, 0.5, 0.85, 0.0));
    q = *params();
    q.inverter_heat_capacity_J_per_K = 0.0;
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_init(&pl, &q, 16.0, 0.5, 0.85, 0.0));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_thermal_step_C_constant_loss_matches_exponential);
    RUN_TEST(test_thermal_step_C_long_run_settles_at_loss_times_resistance);
    RUN_TEST(test_thermal_step_C_no_loss_hot_node_cools_toward_coolant);
    RUN_TEST(test_thermal_derate_ramp_full_below_start_zero_at_limit_linear_between);
    RUN_TEST(test_plant_init_temps_at_coolant_no_derating);
    RUN_TEST(test_plant_set_motor_temp_hot_motor_reports_lower_of_motor_and_inverter);
    RUN_TEST(test_plant_step_full_regen_request_hot_motor_delivers_derated_torque);
    RUN_TEST(test_plant_step_motor_gain_fault_hot_inverter_still_caps_regen);
    RUN_TEST(test_plant_set_motor_temp_out_of_range_rejected);
    RUN_TEST(test_plant_init_derate_limit_not_above_start_rejected);
    return UNITY_END();
}
