/* SPDX-License-Identifier: MIT */
#include "sil.h"

#include "bound.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "diag.h"
#include "driver.h"
#include "sensors.h"

#define KMH_PER_MPS 3.6
#define Q15_ONE 32768.0
#define V0_MAX_KMH 300.0

/* The recovery bound's table, set up again by each sil_run (bound.h). */
static bound_table_t bound_tab;

double sil_curve_i_rear_share(const plant_params_t *p, double z)
{
    double s = (p->cg_to_front_m - z * p->cg_height_m) / p->wheelbase_m;
    return s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
}

double sil_curve_i_tol_N(const plant_params_t *p)
{
    return SIL_PRESSURE_STEP_KPA * fmax(p->hyd_gain_front_N_per_kPa, p->hyd_gain_rear_N_per_kPa);
}

double sil_r13h_rear_max_N(const plant_params_t *p, double z)
{
    if (z >= SIL_R13H_Z_ORDER) {
        return 0.0;
    }
    double k_max = SIL_R13H_K_MIN + fmax(0.0, z - SIL_R13H_Z_MIN) / SIL_R13H_K_COEFF;
    return p->mass_kg * p->gravity_mps2 * sil_curve_i_rear_share(p, z) * k_max;
}

/* Index SIL_FAULT_*; the gain and offset kinds take a VALUE. */
static const struct {
    const char *name;
    bool takes_value;
} fault_defs[SIL_FAULT_KINDS] = {
    [SIL_FAULT_NONE] = {"", false},
    [SIL_FAULT_MCP_ZERO] = {"mcp-zero", false},
    [SIL_FAULT_WHEEL_FL_ZERO] = {"wheel-fl-zero", false},
    [SIL_FAULT_WHEEL_FR_ZERO] = {"wheel-fr-zero", false},
    [SIL_FAULT_WHEEL_RL_ZERO] = {"wheel-rl-zero", false},
    [SIL_FAULT_WHEEL_RR_ZERO] = {"wheel-rr-zero", false},
    [SIL_FAULT_INV_FRONT] = {"inv-front", false},
    [SIL_FAULT_INV_REAR] = {"inv-rear", false},
    [SIL_FAULT_WHEEL_FL_STUCK] = {"wheel-fl-stuck", false},
    [SIL_FAULT_WHEEL_FR_STUCK] = {"wheel-fr-stuck", false},
    [SIL_FAULT_WHEEL_RL_STUCK] = {"wheel-rl-stuck", false},
    [SIL_FAULT_WHEEL_RR_STUCK] = {"wheel-rr-stuck", false},
    [SIL_FAULT_PEDAL_A_HIGH] = {"pedal-a-high", false},
    [SIL_FAULT_PEDAL_A_ZERO] = {"pedal-a-zero", false},
    [SIL_FAULT_MCP_GAIN] = {"mcp-gain", true},
    [SIL_FAULT_MCP_OFFSET] = {"mcp-offset", true},
    [SIL_FAULT_MOTOR_FRONT_GAIN] = {"motor-front-gain", true},
    [SIL_FAULT_MOTOR_REAR_GAIN] = {"motor-rear-gain", true},
    [SIL_FAULT_HYD_FRONT_GAIN] = {"hyd-front-gain", true},
    [SIL_FAULT_HYD_REAR_GAIN] = {"hyd-rear-gain", true},
    [SIL_FAULT_ACCEL_STUCK] = {"accel-stuck", false},
    [SIL_FAULT_PEDAL_B_HIGH] = {"pedal-b-high", false},
    [SIL_FAULT_PEDAL_B_ZERO] = {"pedal-b-zero", false},
    [SIL_FAULT_PEDAL_A_OPEN] = {"pedal-a-open", false},
    [SIL_FAULT_PEDAL_B_OPEN] = {"pedal-b-open", false},
    [SIL_FAULT_MCP_OPEN] = {"mcp-open", false},
};

int sil_fault_kind(const char *name)
{
    for (int i = 1; name != NULL && i < SIL_FAULT_KINDS; i++) {
        if (strcmp(name, fault_defs[i].name) == 0) {
            return i;
        }
    }
    return -1;
}

const char *sil_fault_name(int kind)
{
    return kind > SIL_FAULT_NONE && kind < SIL_FAULT_KINDS ? fault_defs[kind].name : NULL;
}

static bool fault_is_gain(int kind)
{
    return kind == SIL_FAULT_MCP_GAIN || kind == SIL_FAULT_MOTOR_FRONT_GAIN || kind == SIL_FAULT_MOTOR_REAR_GAIN ||
           kind == SIL_FAULT_HYD_FRONT_GAIN || kind == SIL_FAULT_HYD_REAR_GAIN;
}

/* Copy s[0..n) into buf (of size cap) as a string; false if it does not fit. */
static bool copy_part(char *buf, size_t cap, const char *s, size_t n)
{
    if (n >= cap) {
        return false;
    }
    memcpy(buf, s, n);
    buf[n] = '\0';
    return true;
}

int sil_fault_parse(const char *spec, sil_fault_t *f, char *err, size_t err_len)
{
    if (spec == NULL || f == NULL || err == NULL) {
        return SIL_ERR_PARAM;
    }
    char head[SIL_FAULT_SPEC_MAX + 1] = {0};
    char num[SIL_FAULT_SPEC_MAX + 1];
    const size_t len = strlen(spec);
    const char *at = strchr(spec, '@');
    if (len > SIL_FAULT_SPEC_MAX) {
        snprintf(err, err_len, "longer than %d characters", SIL_FAULT_SPEC_MAX);
        return SIL_ERR_PARAM;
    }
    if (at == NULL) {
        snprintf(err, err_len, "expected KIND[=VALUE]@T[:D] with T >= 0, D > 0 (got '%s')", spec);
        return SIL_ERR_PARAM;
    }
    (void)copy_part(head, sizeof head, spec, (size_t)(at - spec));
    char *eq = strchr(head, '=');
    const char *value_text = NULL;
    if (eq != NULL) {
        *eq = '\0';
        value_text = eq + 1;
    }
    const int kind = sil_fault_kind(head);
    if (kind < 0) {
        snprintf(err, err_len, "unknown fault '%s' (known: %s)", head, SIL_FAULT_NAMES);
        return SIL_ERR_PARAM;
    }
    double value = NAN;
    if (fault_defs[kind].takes_value) {
        if (value_text == NULL) {
            snprintf(err, err_len, "%s: needs a value (%s=%s@T)", head, head,
                     kind == SIL_FAULT_MCP_OFFSET ? "KPA" : "G");
            return SIL_ERR_PARAM;
        }
        if (!cli_parse_double(value_text, &value)) {
            snprintf(err, err_len, "%s: value '%s' is not a finite number", head, value_text);
            return SIL_ERR_PARAM;
        }
        if (fault_is_gain(kind) && !(value >= 0.0 && value <= SIL_FAULT_GAIN_MAX)) {
            snprintf(err, err_len, "%s: gain must be in [0, %g] (got %g)", head, SIL_FAULT_GAIN_MAX, value);
            return SIL_ERR_PARAM;
        }
        if (kind == SIL_FAULT_MCP_OFFSET && !(fabs(value) <= SIL_FAULT_OFFSET_MAX_KPA)) {
            snprintf(err, err_len, "%s: offset must be within +-%g kPa (got %g)", head, SIL_FAULT_OFFSET_MAX_KPA,
                     value);
            return SIL_ERR_PARAM;
        }
    } else if (value_text != NULL) {
        snprintf(err, err_len, "%s: takes no value (got '=%s')", head, value_text);
        return SIL_ERR_PARAM;
    }
    const char *colon = strchr(at + 1, ':');
    const size_t t_len = colon != NULL ? (size_t)(colon - (at + 1)) : strlen(at + 1);
    double from_s = NAN;
    (void)copy_part(num, sizeof num, at + 1, t_len);
    if (!cli_parse_double(num, &from_s) || !(from_s >= 0.0 && from_s <= SIL_FAULT_TIME_MAX_S)) {
        snprintf(err, err_len, "%s: start time '%s' must be a number of seconds in [0, %g]", head, num,
                 SIL_FAULT_TIME_MAX_S);
        return SIL_ERR_PARAM;
    }
    double duration_s = NAN;
    if (colon != NULL &&
        (!cli_parse_double(colon + 1, &duration_s) || !(duration_s > 0.0 && duration_s <= SIL_FAULT_TIME_MAX_S))) {
        snprintf(err, err_len, "%s: duration '%s' must be a number of seconds in (0, %g]", head, colon + 1,
                 SIL_FAULT_TIME_MAX_S);
        return SIL_ERR_PARAM;
    }
    *f = (sil_fault_t){
        .kind = kind,
        .value = value,
        .from_s = from_s,
        .to_s = from_s + (colon != NULL ? duration_s : SIL_FAULT_FOREVER_S),
        .duration_s = duration_s,
    };
    return SIL_OK;
}

/* Index DIAG_ID_*, spelled as in firmware/diag.h. */
static const char *const diag_names[] = {
    [DIAG_ID_DEMAND_LOST] = "DIAG_ID_DEMAND_LOST",
    [DIAG_ID_DEMAND_SENSOR] = "DIAG_ID_DEMAND_SENSOR",
    [DIAG_ID_WHEEL_SPEED_LOST] = "DIAG_ID_WHEEL_SPEED_LOST",
    [DIAG_ID_INV_FRONT] = "DIAG_ID_INV_FRONT",
    [DIAG_ID_INV_REAR] = "DIAG_ID_INV_REAR",
    [DIAG_ID_BMS_LOST] = "DIAG_ID_BMS_LOST",
    [DIAG_ID_ACCEL_LOST] = "DIAG_ID_ACCEL_LOST",
    [DIAG_ID_CURVE_I] = "DIAG_ID_CURVE_I",
    [DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE] = "DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE",
    [DIAG_ID_DEMAND_IMPLAUSIBLE] = "DIAG_ID_DEMAND_IMPLAUSIBLE",
    [DIAG_ID_TORQUE_FRONT] = "DIAG_ID_TORQUE_FRONT",
    [DIAG_ID_TORQUE_REAR] = "DIAG_ID_TORQUE_REAR",
    [DIAG_ID_EXEC] = "DIAG_ID_EXEC",
    [DIAG_ID_CAN_BUS] = "DIAG_ID_CAN_BUS",
    [DIAG_ID_HYD_PRESSURE] = "DIAG_ID_HYD_PRESSURE",
    [DIAG_ID_DECEL] = "DIAG_ID_DECEL",
    [DIAG_ID_AUTH] = "DIAG_ID_AUTH",
};
_Static_assert(sizeof diag_names / sizeof diag_names[0] == DIAG_ID_COUNT, "one name per DIAG_ID_*");

const char *sil_diag_name(unsigned id)
{
    return id < DIAG_ID_COUNT ? diag_names[id] : NULL;
}

static bool fault_on(const sil_fault_t *f, double now_s)
{
    return f->kind != SIL_FAULT_NONE && now_s >= f->from_s && now_s < f->to_s;
}

/* Per-fault state of a run: the reading a stuck sensor keeps. */
typedef struct {
    bool held;
    int32_t value;
} fault_hold_t;

/* *x frozen at its first value while the fault is on; released after it. */
static void hold_value(fault_hold_t *h, int32_t *x)
{
    if (!h->held) {
        h->held = true;
        h->value = *x;
    }
    *x = h->value;
}

/* The fault's effect on what the controller is told (an inverter fault also
 * reports itself; the gains of the actuators are fault_gains'). Faults act in
 * command-line order, so a later one sees an earlier one's reading. */
static void fault_inputs(const sil_fault_t *f, fault_hold_t *h, double now_s, brake_inputs_t *in)
{
    if (!fault_on(f, now_s)) {
        h->held = false;
        return;
    }
    switch (f->kind) {
    case SIL_FAULT_MCP_ZERO:
        in->master_cyl_pressure_kPa = 0;
        break;
    case SIL_FAULT_WHEEL_FL_ZERO:
    case SIL_FAULT_WHEEL_FR_ZERO:
    case SIL_FAULT_WHEEL_RL_ZERO:
    case SIL_FAULT_WHEEL_RR_ZERO:
        in->wheel_speed_mradps[f->kind - SIL_FAULT_WHEEL_FL_ZERO] = 0;
        break;
    case SIL_FAULT_INV_FRONT:
        in->motor_fault_front = true;
        in->motor_regen_avail_front_mNm = 0;
        break;
    case SIL_FAULT_INV_REAR:
        in->motor_fault_rear = true;
        in->motor_regen_avail_rear_mNm = 0;
        break;
    case SIL_FAULT_WHEEL_FL_STUCK:
    case SIL_FAULT_WHEEL_FR_STUCK:
    case SIL_FAULT_WHEEL_RL_STUCK:
    case SIL_FAULT_WHEEL_RR_STUCK:
        hold_value(h, &in->wheel_speed_mradps[f->kind - SIL_FAULT_WHEEL_FL_STUCK]);
        break;
    case SIL_FAULT_PEDAL_A_HIGH:
        in->brake_pedal_permille = 1000;
        break;
    case SIL_FAULT_PEDAL_A_ZERO:
        in->brake_pedal_permille = 0;
        break;
    case SIL_FAULT_PEDAL_B_HIGH:
        in->brake_pedal_b_permille = 1000;
        break;
    case SIL_FAULT_PEDAL_B_ZERO:
        in->brake_pedal_b_permille = 0;
        break;
    case SIL_FAULT_PEDAL_A_OPEN:
        in->brake_pedal_permille = BRAKE_SENSOR_INVALID;
        break;
    case SIL_FAULT_PEDAL_B_OPEN:
        in->brake_pedal_b_permille = BRAKE_SENSOR_INVALID;
        break;
    case SIL_FAULT_MCP_OPEN:
        in->master_cyl_pressure_kPa = BRAKE_SENSOR_INVALID;
        break;
    case SIL_FAULT_MCP_GAIN:
        in->master_cyl_pressure_kPa = sensors_round_sat_i32(f->value * (double)in->master_cyl_pressure_kPa);
        break;
    case SIL_FAULT_MCP_OFFSET:
        /* A pressure sensor reads no less than its zero (below its range it
         * would report itself broken: BRAKE_SENSOR_INVALID). */
        in->master_cyl_pressure_kPa = sensors_round_sat_i32(fmax((double)in->master_cyl_pressure_kPa + f->value, 0.0));
        break;
    case SIL_FAULT_ACCEL_STUCK:
        hold_value(h, &in->accel_long_mmps2);
        break;
    default:
        break;
    }
}

/* Delivered / requested factors of the actuators (plant_t's *_gain): the
 * product of the gain faults on now, 1 without one. */
static void fault_gains(const sil_config_t *cfg, double now_s, plant_t *pl)
{
    for (int a = 0; a < PLANT_AXLES; a++) {
        pl->motor_torque_gain[a] = 1.0;
        pl->hyd_pressure_gain[a] = 1.0;
    }
    for (size_t i = 0; i < cfg->fault_count; i++) {
        const sil_fault_t *f = &cfg->faults[i];
        if (!fault_on(f, now_s)) {
            continue;
        }
        if (f->kind == SIL_FAULT_MOTOR_FRONT_GAIN || f->kind == SIL_FAULT_MOTOR_REAR_GAIN) {
            pl->motor_torque_gain[f->kind - SIL_FAULT_MOTOR_FRONT_GAIN] *= f->value;
        } else if (f->kind == SIL_FAULT_HYD_FRONT_GAIN || f->kind == SIL_FAULT_HYD_REAR_GAIN) {
            pl->hyd_pressure_gain[f->kind - SIL_FAULT_HYD_FRONT_GAIN] *= f->value;
        }
    }
}

static bool inverter_off(const sil_config_t *cfg, int kind, double now_s)
{
    for (size_t i = 0; i < cfg->fault_count; i++) {
        if (cfg->faults[i].kind == kind && fault_on(&cfg->faults[i], now_s)) {
            return true;
        }
    }
    return false;
}

static const char *const strategy_names[] = {
    [CALIB_STRATEGY_CURVE_I] = "curve_i",
    [CALIB_STRATEGY_EFFICIENCY] = "efficiency",
    [CALIB_STRATEGY_IDEAL_MOTOR_FIRST] = "ideal_motor_first",
};

int sil_strategy_id(const char *name)
{
    for (size_t i = 0; name != NULL && i < sizeof strategy_names / sizeof strategy_names[0]; i++) {
        if (strategy_names[i] != NULL && strcmp(name, strategy_names[i]) == 0) {
            return (int)i;
        }
    }
    return -1;
}

const char *sil_strategy_name(unsigned id)
{
    return id < sizeof strategy_names / sizeof strategy_names[0] ? strategy_names[id] : NULL;
}

static int check_config(const sil_config_t *c, char *err, size_t n)
{
    if (c->calib == NULL || c->plant == NULL) {
        snprintf(err, n, "vehicle: no calibration or plant given");
        return SIL_ERR_PARAM;
    }
    const char *calib_strategy = sil_strategy_name(c->calib->strategy);
    if (calib_strategy == NULL) {
        snprintf(err, n, "calib.strategy: %u is not a known strategy (%s)", (unsigned)c->calib->strategy,
                 SIL_STRATEGY_NAMES);
        return SIL_ERR_PARAM;
    }
    if (c->strategy != NULL && sil_strategy_id(c->strategy) < 0) {
        snprintf(err, n, "--strategy: unknown strategy '%s' (known: %s)", c->strategy, SIL_STRATEGY_NAMES);
        return SIL_ERR_PARAM;
    }
    if (c->strategy != NULL && strcmp(c->strategy, calib_strategy) != 0) {
        snprintf(err, n, "--strategy: '%s' but the calibration selects '%s'", c->strategy, calib_strategy);
        return SIL_ERR_PARAM;
    }
    if (!(c->mu > 0.0 && c->mu <= 2.0)) {
        snprintf(err, n, "--mu: must be in (0, 2] (got %g)", c->mu);
        return SIL_ERR_PARAM;
    }
    if (!(c->mu_left == 0.0 || (c->mu_left > 0.0 && c->mu_left <= 2.0))) {
        snprintf(err, n, "--mu-left: must be in (0, 2] (got %g)", c->mu_left);
        return SIL_ERR_PARAM;
    }
    if (!(c->mu_right == 0.0 || (c->mu_right > 0.0 && c->mu_right <= 2.0))) {
        snprintf(err, n, "--mu-right: must be in (0, 2] (got %g)", c->mu_right);
        return SIL_ERR_PARAM;
    }
    if (!(c->soc0 >= 0.0 && c->soc0 <= 1.0)) {
        snprintf(err, n, "--soc0: must be in [0, 1] (got %g)", c->soc0);
        return SIL_ERR_PARAM;
    }
    if (c->battery_temp_set &&
        !(c->battery_temp_C >= PLANT_BATTERY_TEMP_MIN_C && c->battery_temp_C <= PLANT_BATTERY_TEMP_MAX_C)) {
        snprintf(err, n, "--battery-temp-c: must be in [%g, %g] degC (got %g)", PLANT_BATTERY_TEMP_MIN_C,
                 PLANT_BATTERY_TEMP_MAX_C, c->battery_temp_C);
        return SIL_ERR_PARAM;
    }
    if (c->motor_temp_set &&
        !(c->motor_temp_C >= PLANT_MOTOR_TEMP_MIN_C && c->motor_temp_C <= PLANT_MOTOR_TEMP_MAX_C)) {
        snprintf(err, n, "--motor-temp-c: must be in [%g, %g] degC (got %g)", PLANT_MOTOR_TEMP_MIN_C,
                 PLANT_MOTOR_TEMP_MAX_C, c->motor_temp_C);
        return SIL_ERR_PARAM;
    }
    if (!(fabs(c->grade_pct) <= CYCLE_GRADE_MAX_PCT)) {
        snprintf(err, n, "--grade-pct: must be within +-%g (got %g)", CYCLE_GRADE_MAX_PCT, c->grade_pct);
        return SIL_ERR_PARAM;
    }
    if (!(c->max_time_s <= CYCLE_DURATION_MAX_S) || isnan(c->max_time_s)) {
        snprintf(err, n, "--max-time: must be <= %g s (got %g)", CYCLE_DURATION_MAX_S, c->max_time_s);
        return SIL_ERR_PARAM;
    }
    if (c->fault_count > SIL_FAULTS_MAX) {
        snprintf(err, n, "--fault: at most %d faults (got %zu)", SIL_FAULTS_MAX, c->fault_count);
        return SIL_ERR_PARAM;
    }
    for (size_t i = 0; i < c->fault_count; i++) {
        if (sil_fault_name(c->faults[i].kind) == NULL) {
            snprintf(err, n, "--fault: unknown fault id %d", c->faults[i].kind);
            return SIL_ERR_PARAM;
        }
    }
    if (c->calib->tick_us == 0u) {
        snprintf(err, n, "calib.tick_us: must be > 0");
        return SIL_ERR_CALIB;
    }
    if (c->scenario == SIL_SCENARIO_BRAKE_Z) {
        if (!(c->z > 0.0 && c->z <= 1.0)) {
            snprintf(err, n, "--brake-z: must be in (0, 1] (got %g)", c->z);
            return SIL_ERR_PARAM;
        }
        if (!(c->ramp_s >= 0.0 && c->ramp_s <= 10.0)) {
            snprintf(err, n, "--ramp-s: must be in [0, 10] (got %g)", c->ramp_s);
            return SIL_ERR_PARAM;
        }
        if (!(c->v0_kmh > 0.0 && c->v0_kmh <= V0_MAX_KMH)) {
            snprintf(err, n, "--v0-kmh: must be in (0, %g] (got %g)", V0_MAX_KMH, c->v0_kmh);
            return SIL_ERR_PARAM;
        }
    } else if (c->scenario == SIL_SCENARIO_CYCLE) {
        if (c->cycle == NULL || c->cycle->count < 2) {
            snprintf(err, n, "--cycle: no drive cycle loaded");
            return SIL_ERR_PARAM;
        }
    } else {
        snprintf(err, n, "scenario: unknown scenario %d", c->scenario);
        return SIL_ERR_PARAM;
    }
    return SIL_OK;
}

/* Tyre force (N, + braking) the actuator requests ask for, with the plant's
 * own path efficiencies (the gear's, and a CVT front's with its drag) and
 * hydraulic gains: the independent view of what the controller commanded. */
static void commanded_forces(const plant_t *pl, const brake_outputs_t *out, double *front_N, double *rear_N)
{
    const plant_params_t *p = pl->p;
    double t_req[PLANT_AXLES] = {out->motor_torque_front_mNm / 1000.0, out->motor_torque_rear_mNm / 1000.0};
    double ratio[PLANT_AXLES] = {p->gear_ratio_front, p->gear_ratio_rear};
    double f[PLANT_AXLES];
    for (int a = 0; a < PLANT_AXLES; a++) {
        const double factor = plant_path_factor(p, a, t_req[a], t_req[a] * pl->motor_speed_radps[a] >= 0.0);
        f[a] = -t_req[a] * ratio[a] * factor / p->wheel_radius_m;
    }
    double p_front = out->hyd_pressure_front_kPa;
    double p_rear = p->hyd_mode == PLANT_HYD_FIXED ? p_front : (double)out->hyd_pressure_rear_kPa;
    /* Each wheel has half its axle's gain; the ABS caps the wheels it controls. */
    double h[PLANT_AXLES] = {0.0, 0.0};
    for (int i = 0; i < PLANT_WHEELS; i++) {
        double pw = i < 2 ? p_front : p_rear;
        if ((out->abs_active_mask & (1u << (unsigned)i)) != 0u) {
            pw = fmin(pw, (double)out->abs_cap_kPa[i]);
        }
        h[i < 2 ? PLANT_AXLE_FRONT : PLANT_AXLE_REAR] += 0.5 * pw;
    }
    *front_N = f[PLANT_AXLE_FRONT] + h[PLANT_AXLE_FRONT] * p->hyd_gain_front_N_per_kPa;
    *rear_N = f[PLANT_AXLE_REAR] + h[PLANT_AXLE_REAR] * p->hyd_gain_rear_N_per_kPa;
}

static bool rear_above_curve_i(const plant_params_t *p, double z, double front_N, double rear_N)
{
    double total = front_N + rear_N;
    return rear_N > sil_curve_i_rear_share(p, z) * total + sil_curve_i_tol_N(p);
}

int sil_run(const sil_config_t *cfg, sil_tick_fn cb, void *user, sil_summary_t *s, char *err, size_t err_len)
{
    if (cfg == NULL || s == NULL || err == NULL) {
        return SIL_ERR_PARAM;
    }
    int rc = check_config(cfg, err, err_len);
    if (rc != SIL_OK) {
        return rc;
    }
    const brake_calib_t *calib = cfg->calib;
    const plant_params_t *p = cfg->plant;
    brake_ctrl_t ctrl;
    int crc = brake_ctrl_init(&ctrl, calib);
    if (crc != BRAKE_OK) {
        snprintf(err, err_len, "calib: rejected by brake_ctrl_init (error %d)", crc);
        return SIL_ERR_CALIB;
    }

    bool is_cycle = cfg->scenario == SIL_SCENARIO_CYCLE;
    double v0_mps = cfg->v0_kmh / KMH_PER_MPS;
    double t0_cycle = is_cycle ? cfg->cycle->time_s[0] : 0.0;
    double v_start = is_cycle ? cfg->cycle->speed_mps[0] : (cfg->launch ? 0.0 : v0_mps);
    plant_t pl;
    /* A cycle with a grade_pct column sets the grade every tick; --grade-pct is then not given. */
    const bool cycle_grade = is_cycle && cfg->cycle->has_grade;
    const double grade0_pct = cycle_grade ? cycle_grade_pct(cfg->cycle, t0_cycle) : cfg->grade_pct;
    if (plant_init(&pl, p, v_start, cfg->soc0, cfg->mu, grade0_pct) != PLANT_OK) {
        snprintf(err, err_len, "plant: parameters rejected by plant_init");
        return SIL_ERR_CALIB;
    }
    if (cfg->battery_temp_set && plant_set_battery_temp(&pl, cfg->battery_temp_C) != PLANT_OK) {
        snprintf(err, err_len, "--battery-temp-c: rejected by the plant (got %g)", cfg->battery_temp_C);
        return SIL_ERR_PARAM;
    }
    if (cfg->motor_temp_set && plant_set_motor_temp(&pl, cfg->motor_temp_C) != PLANT_OK) {
        snprintf(err, err_len, "--motor-temp-c: rejected by the plant (got %g)", cfg->motor_temp_C);
        return SIL_ERR_PARAM;
    }
    /* Split mu: the left wheels (FL, RL) and the right wheels (FR, RR). */
    const double mu_side[2] = {cfg->mu_left > 0.0 ? cfg->mu_left : cfg->mu,
                               cfg->mu_right > 0.0 ? cfg->mu_right : cfg->mu};
    for (int i = 0; i < PLANT_WHEELS; i++) {
        pl.mu[i] = mu_side[i % 2];
    }
    if (plant_set_tyre_model(&pl, cfg->tyre_model) != PLANT_OK) {
        snprintf(err, err_len, "--tyre: the vehicle's parameters have no MF 5.2 nominal load or relaxation length");
        return SIL_ERR_PARAM;
    }
    if (cfg->plant_substep_s > 0.0 && plant_set_substep(&pl, cfg->plant_substep_s) != PLANT_OK) {
        snprintf(err, err_len, "plant: substep %g s rejected", cfg->plant_substep_s);
        return SIL_ERR_PARAM;
    }
    driver_t drv;
    if (is_cycle) {
        (void)driver_init_cycle(&drv, calib, p);
    } else {
        (void)driver_init_brake(&drv, calib, p, cfg->z, v0_mps, cfg->launch, cfg->ramp_s);
    }

    *s = (sil_summary_t){0};
    s->scenario = cfg->scenario;
    s->z = cfg->z;
    s->v0_kmh = cfg->v0_kmh;
    s->mu = cfg->mu;
    s->mu_left = mu_side[0];
    s->mu_right = mu_side[1];
    s->soc0 = cfg->soc0;
    s->grade_pct = cycle_grade ? NAN : cfg->grade_pct; /* null in the summary: the cycle's own grades */
    s->launch = cfg->launch;
    s->regen_off_time_s = -1.0;
    s->t_demand_lost_s = NAN;
    for (int a = 0; a < PLANT_AXLES; a++) {
        s->motor_temp_max_C[a] = pl.motor_temp_C[a];
        s->inverter_temp_max_C[a] = pl.inverter_temp_C[a];
    }
    for (size_t i = 0; i < SIL_FAULTS_MAX; i++) {
        s->faults[i] = (sil_fault_result_t){.detected_id = -1, .t_detect_s = NAN,
                                            .curve_i_violation_actual_after_detect_s = 0.0};
    }
    fault_hold_t holds[SIL_FAULTS_MAX] = {{0}};
    uint32_t diag_prev_mask = 0u;
    bool demand_lost = false;
    bool demand_loss_seen = false; /* the controller reports it: BRAKE_LOST_DEMAND or DIAG_ID_DEMAND_LOST */

    /* The recovery bound: tabulated (bound.h), or the exact optimisation per
     * tick when the config or SIL_BOUND=exact in the environment asks. */
    const bool r13h_bound = calib->rear_limit == CALIB_REAR_LIMIT_R13H;
    const char *bound_env = getenv(SIL_BOUND_ENV);
    const bool bound_exact = cfg->bound_exact || (bound_env != NULL && strcmp(bound_env, "exact") == 0);
    if (cfg->with_bound && !bound_exact) {
        (void)bound_table_init(&bound_tab, p, (double)calib->regen_cutoff_rpm,
                               r13h_bound ? sil_r13h_rear_max_N : NULL, SIL_R13H_Z_ORDER);
    }

    const double dt = (double)calib->tick_us * 1e-6;
    double max_time = cfg->max_time_s;
    if (max_time <= 0.0) {
        max_time = is_cycle ? cfg->cycle->time_s[cfg->cycle->count - 1] - t0_cycle : SIL_MAX_TIME_BRAKE_S;
    }
    const uint64_t max_ticks = (uint64_t)ceil(max_time / dt - 1e-9);

    bool brake_phase_seen = false;
    double lock_run_s[PLANT_WHEELS] = {0.0, 0.0, 0.0, 0.0};
    double x_brake_start = 0.0;
    double ke_avail = 0.0;
    double miss_sq_s = 0.0; /* integral of (target - actual speed)^2, m^2/s */
    double miss_max = 0.0;
    brake_inputs_t in;
    brake_outputs_t out;
    size_t cycle_cursor = 0u; /* the trace's segment at the tick's start (speed and grade) */
    size_t miss_cursor = 0u;  /* and at its end */
    for (uint64_t k = 0; k < max_ticks; k++) {
        double now_s = (double)k * dt;
        /* uint32 microsecond clock wraps after ~71 min, as on the VCU: deliberate. */
        uint32_t now_us = (uint32_t)(k * (uint64_t)calib->tick_us);
        sensors_pedals_t pedals;
        if (is_cycle) {
            double vt = 0.0;
            double at = 0.0;
            cycle_target_at(cfg->cycle, t0_cycle + now_s, &cycle_cursor, &vt, &at);
            driver_cycle_step(&drv, vt, at, pl.v_mps, dt, &pedals);
            if (cycle_grade) {
                plant_set_grade_pct(&pl, cycle_grade_pct_at(cfg->cycle, t0_cycle + now_s, &cycle_cursor));
            }
        } else {
            driver_brake_step(&drv, now_s, pl.v_mps, &pedals);
        }
        bool braking = is_cycle ? false : drv.phase == DRIVER_PHASE_BRAKE;
        if (braking && !brake_phase_seen) {
            brake_phase_seen = true;
            s->brake_start_s = now_s;
            s->v_brake_start_mps = pl.v_mps;
            x_brake_start = pl.x_m;
            s->kinetic_energy_J = 0.5 * p->mass_kg * pl.v_mps * pl.v_mps;
        }
        sensors_measure(&pl, &pedals, now_us, &in);
        for (size_t i = 0; i < cfg->fault_count; i++) {
            fault_inputs(&cfg->faults[i], &holds[i], now_s, &in);
        }
        if (cfg->ctrl != NULL) {
            if (cfg->ctrl(cfg->ctrl_user, k, &in, &out, err, err_len) != 0) {
                return SIL_ERR_CTRL;
            }
            crc = BRAKE_OK;
        } else {
            crc = brake_ctrl_step(&ctrl, &in, &out);
        }
        if (crc != BRAKE_OK) {
            snprintf(err, err_len, "controller: brake_ctrl_step returned %d at %.3f s", crc, now_s);
            return SIL_ERR_CTRL;
        }
        if (is_cycle) {
            braking = out.mode != BRAKE_MODE_DRIVE;
        }
        plant_cmd_t cmd = {
            .motor_torque_req_Nm = {out.motor_torque_front_mNm / 1000.0, out.motor_torque_rear_mNm / 1000.0},
            .hyd_pressure_req_kPa = {(double)out.hyd_pressure_front_kPa, (double)out.hyd_pressure_rear_kPa},
            .hyd_push_through = out.hyd_push_through,
            .driver_mcp_kPa = pedals.master_cyl_pressure_kPa,
            .abs_active_mask = out.abs_active_mask,
        };
        for (int i = 0; i < PLANT_WHEELS; i++) {
            cmd.abs_cap_kPa[i] = (double)out.abs_cap_kPa[i];
        }
        if (inverter_off(cfg, SIL_FAULT_INV_FRONT, now_s)) {
            cmd.motor_torque_req_Nm[PLANT_AXLE_FRONT] = 0.0;
        }
        if (inverter_off(cfg, SIL_FAULT_INV_REAR, now_s)) {
            cmd.motor_torque_req_Nm[PLANT_AXLE_REAR] = 0.0;
        }
        fault_gains(cfg, now_s, &pl);
        double cmd_front = 0.0;
        double cmd_rear = 0.0;
        commanded_forces(&pl, &out, &cmd_front, &cmd_rear);
        double v_prev = pl.v_mps;
        plant_energy_t e_prev = pl.e;
        (void)plant_step(&pl, &cmd, dt);
        double t_end = now_s + dt;

        if (braking) {
            s->recovered_energy_J += pl.e.terminal_in_J - e_prev.terminal_in_J;
            s->recovered_charge_J += pl.e.terminal_charge_J - e_prev.terminal_charge_J;
            s->friction_energy_J += pl.e.friction_brake_J - e_prev.friction_brake_J;
        }
        if (is_cycle && pl.v_mps < v_prev) {
            ke_avail += 0.5 * p->mass_kg * (v_prev * v_prev - pl.v_mps * pl.v_mps);
        }
        if (is_cycle) {
            double v_target = 0.0;
            double a_unused = 0.0;
            cycle_target_at(cfg->cycle, t0_cycle + t_end, &miss_cursor, &v_target, &a_unused);
            const double miss = v_target - pl.v_mps;
            miss_sq_s += miss * miss * dt;
            miss_max = fmax(miss_max, fabs(miss));
        }
        /* While the ABS holds a wheel at its adhesion limit, the distribution
         * is the road's, not the strategy's: curve I is judged without it. */
        const bool abs_acting = out.abs_active_mask != 0u;
        if (out.force_demand_N > 0 && out.mode != BRAKE_MODE_DRIVE && !abs_acting) {
            const double z_cmd = out.z_q15 / Q15_ONE;
            if (rear_above_curve_i(p, z_cmd, cmd_front, cmd_rear)) {
                s->curve_i_violation_s += dt;
                if (cmd_rear > sil_r13h_rear_max_N(p, z_cmd) + sil_curve_i_tol_N(p)) {
                    s->r13h_violation_s += dt;
                }
            }
        }
        double f_app_front = pl.axle_brake_force_N[PLANT_AXLE_FRONT];
        double f_app_rear = pl.axle_brake_force_N[PLANT_AXLE_REAR];
        double f_app = f_app_front + f_app_rear;
        /* At standstill the brakes only hold: no distribution to judge. */
        if (braking && f_app > sil_curve_i_tol_N(p) && pl.v_mps > DRIVER_STOP_MPS && !abs_acting) {
            /* Lock order follows the braking actually applied: z from the applied total. */
            double z_app = f_app / (p->mass_kg * p->gravity_mps2);
            if (rear_above_curve_i(p, z_app, f_app_front, f_app_rear)) {
                s->curve_i_violation_actual_s += dt;
                s->curve_i_above_z_actual_max = fmax(s->curve_i_above_z_actual_max, z_app);
                if (f_app_rear > sil_r13h_rear_max_N(p, z_app) + sil_curve_i_tol_N(p)) {
                    s->r13h_violation_actual_s += dt;
                }
                for (size_t i = 0; i < cfg->fault_count; i++) {
                    if (s->faults[i].detected_id >= 0) {
                        s->faults[i].curve_i_violation_actual_after_detect_s += dt;
                    }
                }
            }
            double excess = f_app_rear - sil_curve_i_rear_share(p, z_app) * f_app;
            if (excess > s->curve_i_excess_actual_max_N) {
                s->curve_i_excess_actual_max_N = excess;
            }
        }
        if (cfg->with_bound && braking && f_app > 0.0) {
            double accept_A = 0.0;
            double accept_W = 0.0;
            plant_bms_limits(&pl, &accept_A, &accept_W);
            const double v_bound = 0.5 * (v_prev + pl.v_mps);
            if (bound_exact) {
                const double rear_allow_N = r13h_bound ? sil_r13h_rear_max_N(p, f_app / (p->mass_kg * p->gravity_mps2))
                                                       : 0.0;
                s->bound_energy_J += bound_power_W(p, (double)calib->regen_cutoff_rpm, v_bound, f_app,
                                                   pl.battery_voltage_V, accept_W, rear_allow_N) *
                                     dt;
            } else {
                s->bound_energy_J += bound_table_power_W(&bound_tab, v_bound, f_app, pl.battery_voltage_V, accept_W) * dt;
            }
        }
        if (braking && pl.v_mps > PLANT_V_FLOOR_MPS) {
            for (int i = 0; i < PLANT_WHEELS; i++) {
                double a = fabs(pl.slip[i]);
                double *mx = i < 2 ? &s->max_abs_slip_front : &s->max_abs_slip_rear;
                if (a > *mx) {
                    *mx = a;
                }
            }
        }
        if (out.motor_torque_front_mNm < 0 || out.motor_torque_rear_mNm < 0) {
            s->regen_off_time_s = t_end;
        }
        if (out.mode == BRAKE_MODE_EMERGENCY) {
            s->emergency_s += dt;
        }
        for (int a = 0; a < PLANT_AXLES; a++) {
            s->motor_temp_max_C[a] = fmax(s->motor_temp_max_C[a], pl.motor_temp_C[a]);
            s->inverter_temp_max_C[a] = fmax(s->inverter_temp_max_C[a], pl.inverter_temp_C[a]);
        }
        if (pl.thermal_derate[PLANT_AXLE_FRONT] < 1.0 || pl.thermal_derate[PLANT_AXLE_REAR] < 1.0) {
            s->regen_derated_s += dt;
        }
        if (out.abs_active_mask != 0u) {
            s->abs_active_s += dt;
        }
        /* Wheel lock: a wheel turning below SIL_LOCK_SLIP of the car's speed
         * while the car moves faster than SIL_LOCK_V_MIN_MPS; the longest
         * uninterrupted spell of any wheel. */
        for (int i = 0; i < PLANT_WHEELS; i++) {
            const bool locked = pl.v_mps > SIL_LOCK_V_MIN_MPS &&
                                pl.w_radps[i] * p->wheel_radius_m < (1.0 - SIL_LOCK_SLIP) * pl.v_mps;
            lock_run_s[i] = locked ? lock_run_s[i] + dt : 0.0;
            s->wheel_lock_max_s = fmax(s->wheel_lock_max_s, lock_run_s[i]);
        }
        /* Yaw moment of the left/right difference of the tyre forces (fx < 0 braking). */
        if (braking) {
            const double mz = 0.5 * (p->track_front_m * (pl.fx_N[BRAKE_WHEEL_FR] - pl.fx_N[BRAKE_WHEEL_FL]) +
                                     p->track_rear_m * (pl.fx_N[BRAKE_WHEEL_RR] - pl.fx_N[BRAKE_WHEEL_RL]));
            s->yaw_moment_max_Nm = fmax(s->yaw_moment_max_Nm, fabs(mz));
        }
        s->diag_flags_seen |= out.diag_flags;
        /* A fault counts as detected by the first diagnostic that becomes
         * active at or after its start (the lowest id of a tick's rises). */
        const uint32_t rose = out.diag_active_mask & ~diag_prev_mask;
        diag_prev_mask = out.diag_active_mask;
        for (size_t i = 0; rose != 0u && i < cfg->fault_count; i++) {
            if (s->faults[i].detected_id >= 0 || now_s < cfg->faults[i].from_s) {
                continue;
            }
            for (unsigned id = 0; id < DIAG_ID_COUNT; id++) {
                if ((rose & (1u << id)) != 0u) {
                    s->faults[i] = (sil_fault_result_t){.detected_id = (int)id, .t_detect_s = now_s,
                                                        .curve_i_violation_actual_after_detect_s = 0.0};
                    break;
                }
            }
        }
        if (!demand_lost && ((in.inputs_lost_mask & BRAKE_LOST_DEMAND) != 0u ||
                             (cfg->link_demand_stop && k >= cfg->link_demand_stop_tick))) {
            demand_lost = true;
            s->t_demand_lost_s = now_s;
        }
        /* Traction counts from the tick the controller sees the loss: behind
         * a link that is the timeout, E2E_TIMEOUT_PERIODS after the fault's
         * start, and until then the ECU rightly drives on the last valid
         * demand. */
        if (demand_lost && !demand_loss_seen) {
            demand_loss_seen = (in.inputs_lost_mask & BRAKE_LOST_DEMAND) != 0u ||
                               (out.diag_active_mask & (1u << DIAG_ID_DEMAND_LOST)) != 0u;
        }
        if (demand_loss_seen) {
            const double traction_Nm = (fmax(0.0, (double)out.motor_torque_front_mNm) +
                                        fmax(0.0, (double)out.motor_torque_rear_mNm)) /
                                       1000.0;
            s->traction_after_demand_loss_max_Nm = fmax(s->traction_after_demand_loss_max_Nm, traction_Nm);
        }
        s->diag_faults_seen |= out.diag_active_mask;
        s->ticks = k + 1;
        s->end_time_s = t_end;

        if (cb != NULL) {
            sil_tick_t t = {
                .tick = k,
                .now_s = now_s,
                .in = &in,
                .out = &out,
                .plant = &pl,
                .speed_mps = pl.v_mps,
                .decel_mps2 = -pl.accel_mps2,
                .brake_force_front_N = f_app_front,
                .brake_force_rear_N = f_app_rear,
                .cmd_force_front_N = cmd_front,
                .cmd_force_rear_N = cmd_rear,
                .braking = braking,
                .z_driver = pedals.z_driver,
            };
            if (cb(&t, user) != 0) {
                snprintf(err, err_len, "callback: stopped the run at %.3f s", now_s);
                return SIL_ERR_CALLBACK;
            }
        }
        if (!is_cycle && braking && pl.v_mps < DRIVER_STOP_MPS) {
            s->stopped = true;
            break;
        }
    }

    s->trace_miss_rms_mps = NAN;
    s->trace_miss_max_mps = NAN;
    s->distance_target_m = NAN;
    s->distance_shortfall_pct = NAN;
    if (is_cycle) {
        s->kinetic_energy_J = ke_avail;
        s->stop_distance_m = pl.x_m;
        s->duration_s = s->end_time_s;
        s->trace_miss_rms_mps = s->end_time_s > 0.0 ? sqrt(miss_sq_s / s->end_time_s) : 0.0;
        s->trace_miss_max_mps = miss_max;
        s->distance_target_m = cycle_distance_m(cfg->cycle, t0_cycle, t0_cycle + s->end_time_s);
        s->distance_shortfall_pct =
            s->distance_target_m > 0.0 ? 100.0 * (s->distance_target_m - pl.x_m) / s->distance_target_m : 0.0;
        s->cycle_followed = s->distance_shortfall_pct <= SIL_TRACE_SHORTFALL_MAX_PCT &&
                            s->trace_miss_rms_mps <= SIL_TRACE_MISS_RMS_MAX_MPS;
    } else {
        s->stop_distance_m = brake_phase_seen ? pl.x_m - x_brake_start : 0.0;
        s->duration_s = brake_phase_seen ? s->end_time_s - s->brake_start_s : 0.0;
        s->decel_mean_mps2 = s->duration_s > 0.0 ? (s->v_brake_start_mps - pl.v_mps) / s->duration_s : 0.0;
    }
    s->recovery_pct = s->kinetic_energy_J > 0.0 ? 100.0 * s->recovered_energy_J / s->kinetic_energy_J : 0.0;
    s->recovery_vs_bound_pct = s->bound_energy_J > 0.0 ? 100.0 * s->recovered_energy_J / s->bound_energy_J : 0.0;
    s->energy = pl.e;
    s->wheel_braking_energy_J = pl.e.wheel_braking_J;
    s->patch_braking_energy_J = pl.e.patch_braking_J;
    s->recovery_of_wheel_braking_pct =
        s->wheel_braking_energy_J > 0.0 ? 100.0 * s->recovered_energy_J / s->wheel_braking_energy_J : 0.0;
    s->energy_residual_J = plant_energy_residual_J(&pl);
    double ref = s->kinetic_energy_J > 0.0 ? s->kinetic_energy_J : pl.e.ke_trans_init_J + pl.e.ke_rot_init_J;
    s->energy_balance_error_pct = ref > 0.0 ? 100.0 * fabs(s->energy_residual_J) / ref : 0.0;
    s->soc_end = pl.soc;
    return SIL_OK;
}
