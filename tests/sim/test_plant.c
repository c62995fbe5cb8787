/* SPDX-License-Identifier: MIT */
/*
 * Open-loop checks of the plant (host_sim/plant.c) on the ma2020 parameters:
 * envelope interpolation, inverter generating-current limit, stability at
 * standstill under a held brake, locked-wheel stop without reversing, and
 * the energy balance with every power path active; the battery's BMS
 * limits (SOC taper, cold derating, charge cut-off), SOC clamp, resistance
 * against temperature and lumped thermal model; which ticks are calm; the
 * MF 5.2 tyre's load sensitivity and relaxation (--tyre mf52).
 */
#include <math.h>
#include <string.h>

#include "plant.h"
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

static void test_plant_env_torque_Nm_between_and_beyond_breakpoints_interpolates_then_zero(void)
{
    const plant_params_t *p = params();
    double mid = 0.5 * (p->env_torque_front_Nm[7] + p->env_torque_front_Nm[8]);
    double rpm = 0.5 * (p->env_speed_rpm[7] + p->env_speed_rpm[8]);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, mid, plant_env_torque_Nm(p, PLANT_AXLE_FRONT, rpm));
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, mid, plant_env_torque_Nm(p, PLANT_AXLE_FRONT, -rpm));
    TEST_ASSERT_EQUAL_DOUBLE(0.0, plant_env_torque_Nm(p, PLANT_AXLE_REAR, p->env_speed_rpm[PLANT_ENV_POINTS - 1] + 1.0));
}

static void test_plant_init_at_speed_regen_avail_within_envelope_and_current_limit(void)
{
    const plant_params_t *p = params();
    static plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 80.0 / 3.6, 0.4, 0.85, 0.0));
    for (int a = 0; a < PLANT_AXLES; a++) {
        double w = pl.motor_speed_radps[a];
        double env = plant_env_torque_Nm(p, a, w * 60.0 / 6.283185307179586);
        TEST_ASSERT_TRUE(pl.regen_avail_Nm[a] <= env + 1e-9);
        TEST_ASSERT_TRUE(pl.regen_avail_Nm[a] > 0.0);
        /* Generating at the reported torque must not need more than the DC limit. */
        double t = pl.regen_avail_Nm[a];
        double p_e = t * w - (p->motor_k_cu_W_per_Nm2 * t * t + p->motor_k_fe_W_per_radps15 * pow(w, 1.5) +
                              p->motor_k_mech_W_per_radps * w);
        TEST_ASSERT_TRUE(p_e <= p->inverter_regen_current_max_A * pl.battery_voltage_V * 1.02 +
                                     p->inverter_k_sw_W_per_A * 150.0 + p->inverter_k_cond_W_per_A2 * 22500.0);
    }
}

static void test_plant_step_held_brake_at_standstill_stays_still(void)
{
    static plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, params(), 0.0, 0.4, 0.85, 5.0));
    plant_cmd_t cmd = {.hyd_pressure_req_kPa = {2000.0, 2000.0}};
    for (int k = 0; k < 2000; k++) {
        TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(&pl, &cmd, TICK_S));
    }
    /* 5 % grade, brake holds: wheels stay at 0, no chatter. Below the slip
     * floor the tyre is a viscous contact, so the body creeps at
     * v = m g sin(theta) v_floor / (sum mu Fz B C): the model's known limit
     * (a relaxation-length tyre would hold it exactly). */
    const plant_params_t *p = params();
    double th = atan(0.05);
    double creep = p->mass_kg * p->gravity_mps2 * sin(th) * PLANT_V_FLOOR_MPS /
                   (0.85 * p->mass_kg * p->gravity_mps2 * cos(th) * p->tyre_B * p->tyre_C);
    TEST_ASSERT_TRUE(pl.v_mps <= 0.0);
    TEST_ASSERT_DOUBLE_WITHIN(0.1 * creep, -creep, pl.v_mps);
    for (int i = 0; i < PLANT_WHEELS; i++) {
        TEST_ASSERT_DOUBLE_WITHIN(1e-6, 0.0, pl.w_radps[i]);
    }
}

static void test_plant_step_hard_brake_locks_without_reversing_balance_closes(void)
{
    static plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, params(), 20.0, 0.4, 0.85, 0.0));
    plant_cmd_t cmd = {.hyd_pressure_req_kPa = {16000.0, 16000.0}};
    double min_w = 0.0;
    for (int k = 0; k < 2000 && pl.v_mps > 0.01; k++) {
        (void)plant_step(&pl, &cmd, TICK_S);
        for (int i = 0; i < PLANT_WHEELS; i++) {
            min_w = pl.w_radps[i] < min_w ? pl.w_radps[i] : min_w;
        }
    }
    TEST_ASSERT_TRUE(pl.v_mps < 0.05);
    TEST_ASSERT_EQUAL_DOUBLE(0.0, min_w);
    double ek = 0.5 * params()->mass_kg * 400.0;
    TEST_ASSERT_TRUE(fabs(plant_energy_residual_J(&pl)) < 1e-6 * ek);
    TEST_ASSERT_TRUE(pl.e.tyre_slip_J > 0.1 * ek); /* locked wheels slide: most energy goes to the tyres */
}

static void test_plant_step_drive_then_regen_energy_balance_closes(void)
{
    static plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, params(), 0.0, 0.4, 0.85, 2.0));
    plant_cmd_t drive = {.motor_torque_req_Nm = {80.0, 80.0}};
    plant_cmd_t regen = {.motor_torque_req_Nm = {-30.0, -30.0}, .hyd_pressure_req_kPa = {300.0, 300.0}};
    for (int k = 0; k < 2000; k++) {
        (void)plant_step(&pl, &drive, TICK_S);
    }
    TEST_ASSERT_TRUE(pl.v_mps > 10.0);
    TEST_ASSERT_TRUE(pl.e.chem_out_J > 0.0);
    for (int k = 0; k < 1000; k++) {
        (void)plant_step(&pl, &regen, TICK_S);
    }
    TEST_ASSERT_TRUE(pl.e.chem_in_J > 0.0);
    double scale = pl.e.chem_out_J;
    TEST_ASSERT_TRUE(fabs(plant_energy_residual_J(&pl)) < 1e-9 * scale);
    TEST_ASSERT_TRUE(pl.e.gear_loss_J > 0.0 && pl.e.motor_loss_J > 0.0 && pl.e.inverter_loss_J > 0.0);
    TEST_ASSERT_TRUE(pl.e.battery_loss_J > 0.0 && pl.e.grade_J > 0.0 && pl.e.aero_J > 0.0);
}

static void test_plant_init_bad_params_rejected(void)
{
    static plant_t pl;
    plant_params_t p = *params();
    p.mass_kg = -1.0;
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_init(&pl, &p, 0.0, 0.4, 0.85, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_init(&pl, params(), 0.0, 1.5, 0.85, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_NULL, plant_init(NULL, params(), 0.0, 0.4, 0.85, 0.0));
}

static void test_plant_charge_derate_soc_taper_linear_to_zero_at_full(void)
{
    const plant_params_t *p = params();
    double s0 = p->charge_taper_soc;
    double s1 = p->charge_full_soc;
    TEST_ASSERT_EQUAL_DOUBLE(1.0, plant_charge_derate(p, 0.5 * s0, 25.0));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 1.0, plant_charge_derate(p, s0, 25.0));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.5, plant_charge_derate(p, 0.5 * (s0 + s1), 25.0));
    TEST_ASSERT_EQUAL_DOUBLE(0.0, plant_charge_derate(p, s1, 25.0));
    TEST_ASSERT_EQUAL_DOUBLE(0.0, plant_charge_derate(p, 0.5 * (s1 + 1.0), 25.0));
    TEST_ASSERT_EQUAL_DOUBLE(0.0, plant_charge_derate(p, 1.0, 25.0));
}

static void test_plant_charge_derate_cold_zero_below_min_linear_to_full(void)
{
    const plant_params_t *p = params();
    double t0 = p->charge_temp_min_C;
    double t1 = p->charge_temp_full_C;
    TEST_ASSERT_EQUAL_DOUBLE(0.0, plant_charge_derate(p, 0.4, t0 - 5.0));
    TEST_ASSERT_EQUAL_DOUBLE(0.0, plant_charge_derate(p, 0.4, t0));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.5, plant_charge_derate(p, 0.4, 0.5 * (t0 + t1)));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 1.0, plant_charge_derate(p, 0.4, t1));
    TEST_ASSERT_EQUAL_DOUBLE(1.0, plant_charge_derate(p, 0.4, t1 + 20.0));
}

static void test_plant_cell_resistance_ohm_cold_follows_arrhenius(void)
{
    const plant_params_t *p = params();
    double t_ref = p->cell_r_ref_temp_C;
    TEST_ASSERT_DOUBLE_WITHIN(1e-15, p->cell_r_charge_ohm, plant_cell_resistance_ohm(p, t_ref, 10.0));
    TEST_ASSERT_DOUBLE_WITHIN(1e-15, p->cell_r_discharge_ohm, plant_cell_resistance_ohm(p, t_ref, -10.0));
    double k = exp(p->cell_r_activation_K * (1.0 / 273.15 - 1.0 / (t_ref + 273.15)));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, p->cell_r_charge_ohm * k, plant_cell_resistance_ohm(p, 0.0, 10.0));
    TEST_ASSERT_TRUE(plant_cell_resistance_ohm(p, -20.0, 10.0) > plant_cell_resistance_ohm(p, 0.0, 10.0));
}

static void test_plant_bms_limits_full_or_cold_gives_zero(void)
{
    static plant_t pl;
    const plant_params_t *p = params();
    double i_A = -1.0;
    double p_W = -1.0;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 20.0, 0.4, 0.85, 0.0));
    plant_bms_limits(&pl, &i_A, &p_W);
    /* Mid SOC, 25 degC: the plain cap (the cut-off voltage is far). */
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, p->cell_charge_current_max_A * p->cells_parallel, i_A);
    TEST_ASSERT_TRUE(p_W > i_A * pl.battery_ocv_V);
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_set_battery_temp(&pl, p->charge_temp_min_C - 0.5));
    plant_bms_limits(&pl, &i_A, &p_W);
    TEST_ASSERT_EQUAL_DOUBLE(0.0, i_A);
    TEST_ASSERT_EQUAL_DOUBLE(0.0, p_W);
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 20.0, 1.0, 0.85, 0.0));
    plant_bms_limits(&pl, &i_A, &p_W);
    TEST_ASSERT_EQUAL_DOUBLE(0.0, i_A);
    TEST_ASSERT_EQUAL_DOUBLE(0.0, p_W);
}

static void test_plant_bms_limits_cut_off_near_gives_voltage_limit(void)
{
    static plant_t pl;
    plant_params_t p = *params();
    /* OCV(0.4) + 10 mV cut-off: the voltage limit, 10 mV / R_charge per cell, binds. */
    p.cell_v_charge_max = p.cell_ocv_V[4] + 0.010;
    double i_A = 0.0;
    double p_W = 0.0;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, &p, 20.0, 0.4, 0.85, 0.0));
    plant_bms_limits(&pl, &i_A, &p_W);
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, 0.010 / p.cell_r_charge_ohm * p.cells_parallel, i_A);
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, i_A * p.cell_v_charge_max * p.cells_series, p_W);
}

static void test_plant_step_regen_at_full_soc_stays_at_one(void)
{
    static plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, params(), 20.0, 1.0, 0.85, 0.0));
    plant_cmd_t regen = {.motor_torque_req_Nm = {-60.0, -60.0}};
    for (int k = 0; k < 400; k++) {
        (void)plant_step(&pl, &regen, TICK_S);
        TEST_ASSERT_TRUE(pl.soc <= 1.0);
    }
    TEST_ASSERT_TRUE(pl.e.chem_in_J > 0.0); /* it did push charge (a controller would not) */
    TEST_ASSERT_EQUAL_DOUBLE(1.0, pl.soc);
}

static void test_plant_step_current_heats_pack_ambient_cools_it(void)
{
    static plant_t pl;
    const plant_params_t *p = params();
    double cells = (double)p->cells_series * p->cells_parallel;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 0.0, 0.4, 0.85, 0.0));
    plant_cmd_t drive = {.motor_torque_req_Nm = {80.0, 80.0}};
    for (int k = 0; k < 2000; k++) {
        (void)plant_step(&pl, &drive, TICK_S);
    }
    /* 10 s against a 6000 s time constant: the rise is the I^2 R heat over
     * the heat capacity, the cooling by less than 10 s / tau of it. */
    double rise = pl.e.battery_loss_J / (cells * p->cell_heat_capacity_J_per_K);
    double tau_s = p->cell_heat_capacity_J_per_K / p->cell_conductance_W_per_K;
    TEST_ASSERT_TRUE(rise > 0.0);
    TEST_ASSERT_DOUBLE_WITHIN(rise * 10.0 / tau_s, 25.0 + rise, pl.battery_temp_C);

    /* At rest, no current: exponential decay toward ambient over 100 s. */
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 0.0, 0.4, 0.85, 0.0));
    pl.battery_temp_C = 35.0;
    plant_cmd_t idle = {0};
    for (int k = 0; k < 20000; k++) {
        (void)plant_step(&pl, &idle, TICK_S);
    }
    TEST_ASSERT_DOUBLE_WITHIN(1e-3, 25.0 + 10.0 * exp(-100.0 / tau_s), pl.battery_temp_C);
}

static void test_plant_set_battery_temp_out_of_range_rejected(void)
{
    static plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, params(), 0.0, 0.4, 0.85, 0.0));
    TEST_ASSERT_EQUAL_DOUBLE(PLANT_BATTERY_TEMP_DEFAULT_C, pl.battery_temp_C);
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_set_battery_temp(&pl, PLANT_BATTERY_TEMP_MIN_C - 0.1));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_set_battery_temp(&pl, PLANT_BATTERY_TEMP_MAX_C + 0.1));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_set_battery_temp(&pl, NAN));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_NULL, plant_set_battery_temp(NULL, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_set_battery_temp(&pl, -10.0));
    TEST_ASSERT_EQUAL_DOUBLE(-10.0, pl.ambient_temp_C);
}

/* Drive the circuit to p_kPa with the wheels following it (no ABS), 2 s. */
static void settle_circuit(plant_t *pl, plant_cmd_t *cmd, double p_kPa)
{
    cmd->hyd_pressure_req_kPa[0] = p_kPa;
    cmd->hyd_pressure_req_kPa[1] = p_kPa;
    for (int k = 0; k < 400; k++) {
        TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(pl, cmd, TICK_S));
    }
}

/* Largest rise and fall (kPa) of any wheel pressure over one tick under cmd, for ticks ticks. */
static void wheel_steps(plant_t *pl, const plant_cmd_t *cmd, int ticks, double *rise, double *fall)
{
    *rise = 0.0;
    *fall = 0.0;
    for (int k = 0; k < ticks; k++) {
        double before[PLANT_WHEELS];
        memcpy(before, pl->wheel_pressure_kPa, sizeof before);
        TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(pl, cmd, TICK_S));
        for (int i = 0; i < PLANT_WHEELS; i++) {
            double d = pl->wheel_pressure_kPa[i] - before[i];
            *rise = fmax(*rise, d);
            *fall = fmax(*fall, -d);
        }
    }
}

static void test_plant_step_abs_release_then_exit_wheel_pressure_within_valve_rates(void)
{
    const plant_params_t *p = params();
    static plant_t pl;
    plant_cmd_t cmd = {0};
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 0.0, 0.5, 0.85, 0.0));
    settle_circuit(&pl, &cmd, 8000.0);
    TEST_ASSERT_DOUBLE_WITHIN(1.0, 8000.0, pl.wheel_pressure_kPa[2]);
    /* ABS on every wheel, cap 0: the outlet valves release at most at their rate. */
    cmd.abs_active_mask = 0xFu;
    double rise, fall;
    wheel_steps(&pl, &cmd, 200, &rise, &fall);
    TEST_ASSERT_TRUE(fall > 0.5 * p->abs_valve_release_rate_kPa_per_s * TICK_S); /* it did release fast */
    TEST_ASSERT_TRUE(fall <= p->abs_valve_release_rate_kPa_per_s * TICK_S * (1.0 + 1e-12));
    TEST_ASSERT_DOUBLE_WITHIN(1.0, 0.0, pl.wheel_pressure_kPa[2]);
    /* ABS exit with the circuit at 8 MPa: the wheels come back through the inlets at the apply rate, no jump. */
    cmd.abs_active_mask = 0u;
    wheel_steps(&pl, &cmd, 200, &rise, &fall);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, p->abs_valve_apply_rate_kPa_per_s * TICK_S, rise);
    TEST_ASSERT_EQUAL_DOUBLE(pl.hyd_pressure_kPa[PLANT_AXLE_REAR], pl.wheel_pressure_kPa[2]);
}

static void test_plant_step_abs_cap_above_circuit_wheel_never_above_circuit(void)
{
    const plant_params_t *p = params();
    static plant_t pl;
    plant_cmd_t cmd = {0};
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 0.0, 0.5, 0.85, 0.0));
    settle_circuit(&pl, &cmd, 3000.0);
    cmd.abs_active_mask = 0xFu;
    for (int i = 0; i < PLANT_WHEELS; i++) {
        cmd.abs_cap_kPa[i] = 12000.0;
    }
    for (int k = 0; k < 100; k++) {
        TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(&pl, &cmd, TICK_S));
        for (int i = 0; i < PLANT_WHEELS; i++) {
            TEST_ASSERT_TRUE(pl.wheel_pressure_kPa[i] <= pl.hyd_pressure_kPa[i / 2] + 1e-9);
        }
    }
}

static void test_plant_step_push_through_falling_circuit_wheel_follows_within_release_rate(void)
{
    const plant_params_t *p = params();
    static plant_t pl;
    plant_cmd_t cmd = {0};
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 0.0, 0.5, 0.85, 0.0));
    cmd.hyd_push_through = true;
    cmd.driver_mcp_kPa = 10000.0;
    double rise, fall;
    wheel_steps(&pl, &cmd, 400, &rise, &fall);
    TEST_ASSERT_TRUE(rise <= p->abs_valve_apply_rate_kPa_per_s * TICK_S * (1.0 + 1e-12));
    cmd.driver_mcp_kPa = 0.0;
    wheel_steps(&pl, &cmd, 400, &rise, &fall);
    TEST_ASSERT_TRUE(fall <= p->abs_valve_release_rate_kPa_per_s * TICK_S * (1.0 + 1e-12));
    for (int i = 0; i < PLANT_WHEELS; i++) {
        TEST_ASSERT_EQUAL_DOUBLE(pl.hyd_pressure_kPa[i / 2], pl.wheel_pressure_kPa[i]);
    }
}

/* Calm ticks (one 5 ms substep): cruising, gentle braking and standstill;
 * not under ABS, past PLANT_CALM_SLIP, nor near the envelope's cut-off. */
static void test_plant_tick_is_calm_cruise_and_standstill_true_abs_slip_envelope_end_false(void)
{
    const plant_params_t *p = params();
    static plant_t pl;
    plant_cmd_t cmd = {0};
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 50.0 / 3.6, 0.4, 0.85, 0.0));
    TEST_ASSERT_TRUE(plant_tick_is_calm(&pl, &cmd));
    cmd.abs_active_mask = 1u << 2;
    TEST_ASSERT_FALSE(plant_tick_is_calm(&pl, &cmd));
    cmd.abs_active_mask = 0u;
    /* One wheel just inside, then just outside the slip limit. */
    const double v = pl.v_mps;
    pl.w_radps[3] = v * (1.0 - 0.99 * PLANT_CALM_SLIP) / p->wheel_radius_m;
    TEST_ASSERT_TRUE(plant_tick_is_calm(&pl, &cmd));
    pl.w_radps[3] = v * (1.0 - 1.01 * PLANT_CALM_SLIP) / p->wheel_radius_m;
    TEST_ASSERT_FALSE(plant_tick_is_calm(&pl, &cmd));
    /* A motor at the envelope's last speed. */
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 50.0 / 3.6, 0.4, 0.85, 0.0));
    pl.motor_speed_radps[PLANT_AXLE_REAR] = p->env_speed_rpm[PLANT_ENV_POINTS - 1] * 6.283185307179586 / 60.0;
    TEST_ASSERT_FALSE(plant_tick_is_calm(&pl, &cmd));
    /* Standstill: the slip floor keeps it calm. */
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, p, 0.0, 0.4, 0.85, 0.0));
    TEST_ASSERT_TRUE(plant_tick_is_calm(&pl, &cmd));
}

/* A uniform substep set for a convergence check applies to calm ticks too:
 * a calm cruise tick then gives the same bits as with the calm substep
 * equal to it. */
static void test_plant_set_substep_calm_tick_integrated_at_that_substep(void)
{
    const plant_params_t *p = params();
    static plant_t a;
    static plant_t b;
    plant_cmd_t cmd = {0};
    cmd.motor_torque_req_Nm[PLANT_AXLE_FRONT] = 20.0;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&a, p, 50.0 / 3.6, 0.4, 0.85, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&b, p, 50.0 / 3.6, 0.4, 0.85, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_set_substep(&b, PLANT_SUBSTEP_S));
    TEST_ASSERT_TRUE(plant_tick_is_calm(&a, &cmd));
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(&a, &cmd, TICK_S));
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(&b, &cmd, TICK_S));
    /* Five 1 ms substeps against one of 5 ms: close (a smooth tick), not equal. */
    TEST_ASSERT_TRUE(a.v_mps != b.v_mps);
    TEST_ASSERT_DOUBLE_WITHIN(1e-4 * b.v_mps, b.v_mps, a.v_mps);
    TEST_ASSERT_DOUBLE_WITHIN(1e-3 * fabs(b.motor_torque_Nm[0]), b.motor_torque_Nm[0], a.motor_torque_Nm[0]);
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, 0.0, plant_energy_residual_J(&a));
}

/* The MF 5.2 coefficients of tables/ma2020.toml [tyre] (TUM FTM's passenger-car
 * tyre file) and its unloaded radius, restated here as the reference. */
#define MF_PDX1 1.5
#define MF_PDX2 (-0.04)
#define MF_PKX1 30.7
#define MF_PKX2 0.27
#define MF_PKX3 0.13
#define MF_PTX1 0.75
#define MA2020_R0_M 0.2876

static void test_plant_tyre_at_load_magic_any_load_nominal_shape_no_lag(void)
{
    const plant_params_t *p = params();
    const double loads[] = {0.3, 1.0, 1.7};
    for (size_t i = 0; i < sizeof loads / sizeof loads[0]; i++) {
        double peak, b, lam;
        plant_tyre_at_load(p, PLANT_TYRE_MAGIC, loads[i] * p->tyre_fz_nominal_N, 20.0, 0.001, &peak, &b, &lam);
        TEST_ASSERT_EQUAL_DOUBLE(1.0, peak);
        TEST_ASSERT_EQUAL_DOUBLE(p->tyre_B, b);
        TEST_ASSERT_EQUAL_DOUBLE(1.0, lam);
    }
}

static void test_plant_tyre_at_load_mf52_heavier_wheel_lower_adhesion_stiffness_per_mf52(void)
{
    const plant_params_t *p = params();
    const double fz0 = p->tyre_fz_nominal_N;
    double peak, b, lam;
    /* At the nominal load the shape is the dry one exactly. */
    plant_tyre_at_load(p, PLANT_TYRE_MF52, fz0, 20.0, 0.001, &peak, &b, &lam);
    TEST_ASSERT_EQUAL_DOUBLE(1.0, peak);
    TEST_ASSERT_EQUAL_DOUBLE(p->tyre_B, b);
    /* Relaxation length pTx1 R0 there: lam = v dt / (sigma + v dt). */
    const double sigma0 = MF_PTX1 * MA2020_R0_M;
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 20.0 * 0.001 / (sigma0 + 20.0 * 0.001), lam);
    /* 50 % more load: the adhesion coefficient falls by pDx2 / pDx1 x 0.5 and
     * the slip stiffness per newton of load (B C D / F_z) follows pKx. */
    double peak_hi, b_hi, lam_hi;
    plant_tyre_at_load(p, PLANT_TYRE_MF52, 1.5 * fz0, 20.0, 0.001, &peak_hi, &b_hi, &lam_hi);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 1.0 + MF_PDX2 / MF_PDX1 * 0.5, peak_hi);
    const double stiffness_share = (1.0 + MF_PKX2 / MF_PKX1 * 0.5) * exp(MF_PKX3 * 0.5);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, stiffness_share, b_hi * peak_hi / p->tyre_B);
    /* A heavier wheel grips less per newton but more in all; a lighter one the reverse. */
    double peak_lo, b_lo, lam_lo;
    plant_tyre_at_load(p, PLANT_TYRE_MF52, 0.5 * fz0, 20.0, 0.001, &peak_lo, &b_lo, &lam_lo);
    TEST_ASSERT_TRUE(peak_hi < 1.0 && peak_lo > 1.0);
    TEST_ASSERT_TRUE(1.5 * peak_hi > 1.0 && 0.5 * peak_lo < 1.0);
    /* The relaxation length grows with the load: the heavier tyre lags more. */
    TEST_ASSERT_TRUE(lam_hi < lam && lam < lam_lo);
}

static void test_plant_set_tyre_model_unknown_or_without_params_rejected(void)
{
    static plant_t pl;
    static plant_params_t bare;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, params(), 20.0, 0.4, 0.85, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_TYRE_MAGIC, pl.tyre_model);
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_set_tyre_model(&pl, 7));
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_set_tyre_model(&pl, PLANT_TYRE_MF52));
    bare = *params();
    bare.tyre_relax_length_m = 0.0;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, &bare, 20.0, 0.4, 0.85, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_PARAM, plant_set_tyre_model(&pl, PLANT_TYRE_MF52));
    TEST_ASSERT_EQUAL_INT(PLANT_ERR_NULL, plant_set_tyre_model(NULL, PLANT_TYRE_MAGIC));
}

/* The car's tyre force (braking +) one step of dt_s after every wheel is
 * given a braking slip of 0.02 at 20 m/s, and after 0.3 s of a 2000 kPa brake. */
static void tyre_force_after(int model, double dt_s, double *first_N, double *settled_N)
{
    static plant_t pl;
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, params(), 20.0, 0.4, 0.85, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_set_tyre_model(&pl, model));
    for (int i = 0; i < PLANT_WHEELS; i++) {
        pl.w_radps[i] = 0.98 * 20.0 / params()->wheel_radius_m;
    }
    plant_cmd_t none = {0};
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(&pl, &none, dt_s));
    *first_N = -(pl.fx_N[0] + pl.fx_N[1] + pl.fx_N[2] + pl.fx_N[3]);
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_init(&pl, params(), 20.0, 0.4, 0.85, 0.0));
    TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_set_tyre_model(&pl, model));
    plant_cmd_t brake = {.hyd_pressure_req_kPa = {2000.0, 2000.0}};
    for (int k = 0; k < 60; k++) {
        TEST_ASSERT_EQUAL_INT(PLANT_OK, plant_step(&pl, &brake, TICK_S));
    }
    *settled_N = -(pl.fx_N[0] + pl.fx_N[1] + pl.fx_N[2] + pl.fx_N[3]);
}

static void test_plant_step_mf52_slip_step_force_follows_over_relaxation_length(void)
{
    /* A slip step: the magic tyre's force is there at once, the MF 5.2 tyre's
     * has moved v dt / (sigma + v dt) of the way (sigma = pTx1 R0 at the
     * nominal load, which every ma2020 wheel carries at rest: a = b). Once
     * settled the two carry the same force: the lag changes when, not what. */
    const double dt = 1e-4;
    const double lam = 20.0 * dt / (MF_PTX1 * MA2020_R0_M + 20.0 * dt);
    double magic_first, magic_settled, mf52_first, mf52_settled;
    tyre_force_after(PLANT_TYRE_MAGIC, dt, &magic_first, &magic_settled);
    tyre_force_after(PLANT_TYRE_MF52, dt, &mf52_first, &mf52_settled);
    TEST_ASSERT_TRUE(magic_first > 0.0);
    TEST_ASSERT_DOUBLE_WITHIN(0.1 * lam, lam, mf52_first / magic_first);
    TEST_ASSERT_DOUBLE_WITHIN(0.01 * magic_settled, magic_settled, mf52_settled);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_plant_env_torque_Nm_between_and_beyond_breakpoints_interpolates_then_zero);
    RUN_TEST(test_plant_init_at_speed_regen_avail_within_envelope_and_current_limit);
    RUN_TEST(test_plant_step_held_brake_at_standstill_stays_still);
    RUN_TEST(test_plant_step_hard_brake_locks_without_reversing_balance_closes);
    RUN_TEST(test_plant_step_drive_then_regen_energy_balance_closes);
    RUN_TEST(test_plant_init_bad_params_rejected);
    RUN_TEST(test_plant_charge_derate_soc_taper_linear_to_zero_at_full);
    RUN_TEST(test_plant_charge_derate_cold_zero_below_min_linear_to_full);
    RUN_TEST(test_plant_cell_resistance_ohm_cold_follows_arrhenius);
    RUN_TEST(test_plant_bms_limits_full_or_cold_gives_zero);
    RUN_TEST(test_plant_bms_limits_cut_off_near_gives_voltage_limit);
    RUN_TEST(test_plant_step_regen_at_full_soc_stays_at_one);
    RUN_TEST(test_plant_step_current_heats_pack_ambient_cools_it);
    RUN_TEST(test_plant_set_battery_temp_out_of_range_rejected);
    RUN_TEST(test_plant_step_abs_release_then_exit_wheel_pressure_within_valve_rates);
    RUN_TEST(test_plant_step_abs_cap_above_circuit_wheel_never_above_circuit);
    RUN_TEST(test_plant_step_push_through_falling_circuit_wheel_follows_within_release_rate);
    RUN_TEST(test_plant_tick_is_calm_cruise_and_standstill_true_abs_slip_envelope_end_false);
    RUN_TEST(test_plant_set_substep_calm_tick_integrated_at_that_substep);
    RUN_TEST(test_plant_tyre_at_load_magic_any_load_nominal_shape_no_lag);
    RUN_TEST(test_plant_tyre_at_load_mf52_heavier_wheel_lower_adhesion_stiffness_per_mf52);
    RUN_TEST(test_plant_set_tyre_model_unknown_or_without_params_rejected);
    RUN_TEST(test_plant_step_mf52_slip_step_force_follows_over_relaxation_length);
    return UNITY_END();
}
