/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "report.h"

#include "strategy.h"

#include <errno.h>
#include <math.h>
#include <string.h>
#include <unistd.h>

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (const unsigned char *c = (const unsigned char *)(s != NULL ? s : ""); *c != '\0'; c++) {
        if (*c == '"' || *c == '\\') {
            fprintf(f, "\\%c", *c);
        } else if (*c < 0x20u) {
            fprintf(f, "\\u%04x", (unsigned)*c);
        } else {
            fputc(*c, f);
        }
    }
    fputc('"', f);
}

static void json_number(FILE *f, double x)
{
    if (isfinite(x)) {
        fprintf(f, "%.10g", x);
    } else {
        fputs("null", f);
    }
}

static void field_num(FILE *f, const char *key, double x, bool last)
{
    fprintf(f, "  \"%s\": ", key);
    json_number(f, x);
    fputs(last ? "\n" : ",\n", f);
}

/* The injected faults in command-line order with what the SIL saw of them. */
static void write_faults(FILE *f, const sil_config_t *cfg, const sil_summary_t *s)
{
    fputs("  \"faults\": [", f);
    for (size_t i = 0; i < cfg->fault_count && i < SIL_FAULTS_MAX; i++) {
        const sil_fault_t *ft = &cfg->faults[i];
        const sil_fault_result_t *r = &s->faults[i];
        const char *detected = r->detected_id >= 0 ? sil_diag_name((unsigned)r->detected_id) : NULL;
        fputs(i == 0 ? "\n    {\"kind\": " : ",\n    {\"kind\": ", f);
        json_string(f, sil_fault_name(ft->kind));
        fputs(", \"value\": ", f);
        json_number(f, ft->value);
        fputs(", \"t_inject_s\": ", f);
        json_number(f, ft->from_s);
        fputs(", \"duration_s\": ", f);
        json_number(f, ft->duration_s);
        fputs(", \"detected\": ", f);
        if (detected != NULL) {
            json_string(f, detected);
        } else {
            fputs("null", f);
        }
        fputs(", \"t_detect_s\": ", f);
        json_number(f, detected != NULL ? r->t_detect_s : NAN);
        fputs(", \"curve_i_violation_actual_after_detect_s\": ", f);
        json_number(f, detected != NULL ? r->curve_i_violation_actual_after_detect_s : NAN);
        fputc('}', f);
    }
    fputs(cfg->fault_count > 0 ? "\n  ],\n" : "],\n", f);
}

static void json_latency(FILE *f, const char *key, int64_t us, bool last)
{
    if (us < 0) {
        fprintf(f, "    \"%s\": null%s\n", key, last ? "" : ",");
    } else {
        fprintf(f, "    \"%s\": %lld%s\n", key, (long long)us, last ? "" : ",");
    }
}

static void write_realtime(FILE *f, const report_realtime_t *rt)
{
    const link_rt_stats_t *st = &rt->stats;
    fputs("  \"realtime\": {\n    \"link\": ", f);
    json_string(f, rt->link);
    fprintf(f, ",\n    \"plant_sched_fifo\": %s,\n", rt->plant_fifo ? "true" : "false");
    fprintf(f, "    \"tick_us\": %u,\n", (unsigned)st->tick_us);
    fprintf(f, "    \"ticks\": %llu,\n", (unsigned long long)st->ticks);
    fprintf(f, "    \"answered\": %llu,\n", (unsigned long long)st->answered);
    fprintf(f, "    \"deadline_misses\": %llu,\n", (unsigned long long)st->misses);
    fprintf(f, "    \"unanswered\": %llu,\n", (unsigned long long)st->unanswered);
    json_latency(f, "latency_p50_us", st->p50_us, false);
    json_latency(f, "latency_p99_us", st->p99_us, false);
    json_latency(f, "latency_max_us", st->max_us, false);
    fprintf(f, "    \"latency_histogram\": {\"bin_us\": %u, \"counts\": [", (unsigned)LINK_RT_HIST_BIN_US);
    for (size_t i = 0; i < LINK_RT_HIST_BINS; i++) {
        fprintf(f, "%s%llu", i == 0u ? "" : ", ", (unsigned long long)st->hist[i]);
    }
    fputs("]}\n  },\n", f);
}

int report_write_summary_json(const char *path, const sil_config_t *cfg, const sil_summary_t *s, char *err,
                              size_t err_len)
{
    return report_write_summary_json_rt(path, cfg, s, NULL, err, err_len);
}

int report_write_summary_json_rt(const char *path, const sil_config_t *cfg, const sil_summary_t *s,
                                 const report_realtime_t *rt, char *err, size_t err_len)
{
    outfile_t out;
    if (outfile_open(&out, path, err, err_len) != OUTFILE_OK) {
        return REPORT_ERR_IO;
    }
    report_summary_json_to(out.f, cfg, s, rt);
    return outfile_commit(&out, err, err_len) == OUTFILE_OK ? REPORT_OK : REPORT_ERR_IO;
}

void report_summary_json_to(FILE *f, const sil_config_t *cfg, const sil_summary_t *s, const report_realtime_t *rt)
{
    bool cycle = s->scenario == SIL_SCENARIO_CYCLE;
    fputs("{\n  \"vehicle\": ", f);
    json_string(f, cfg->vehicle);
    /* The calibration's ID: which source (and overrides) it was built from,
     * the generator's source hash, the layout, and the CRC-32 of the bytes
     * the controller ran on (after the SIL's own --strategy and similar). */
    fprintf(f, ",\n  \"calibration\": {\"source_hash\": \"0x%08x\", \"layout_version\": %u, \"crc32\": \"0x%08x\", "
               "\"source\": ",
            (unsigned)cfg->calib->source_hash, (unsigned)cfg->calib->layout_version, (unsigned)cfg->calib->crc32);
    if (cfg->calib_source != NULL) {
        json_string(f, cfg->calib_source);
    } else {
        fputs("null", f);
    }
    fputs("}", f);
    fputs(",\n  \"strategy\": ", f);
    const char *strategy = cfg->strategy != NULL ? cfg->strategy : sil_strategy_name(cfg->calib->strategy);
    json_string(f, strategy != NULL ? strategy : "unknown");
    fputs(",\n  \"hydraulic\": ", f);
    json_string(f, cfg->calib->hyd_mode == CALIB_HYD_INDEPENDENT ? "independent" : "fixed");
    fputs(",\n  \"rear_limit\": ", f);
    /* The limit in force: R13-H's allowance is the efficiency strategy's only (strategy.h). */
    json_string(f, strategy_r13h_allowed(cfg->calib) ? "r13h" : "curve-i");
    fputs(",\n  \"tyre\": ", f);
    json_string(f, cfg->tyre_model == PLANT_TYRE_MF52 ? "mf52" : "magic");
    fputs(",\n  \"surface\": ", f);
    json_string(f, cfg->surface != NULL ? cfg->surface : "dry");
    fprintf(f, ",\n  \"road_load\": %s", (cfg->plant->drag_coeff > 0.0 || cfg->plant->rolling_coeff > 0.0) ? "true" : "false");
    fputs(",\n  \"scenario\": ", f);
    json_string(f, cycle ? "cycle" : "brake_z");
    fputs(",\n  \"cycle\": ", f);
    if (cycle) {
        json_string(f, cfg->cycle_name);
    } else {
        fputs("null", f);
    }
    fputs(",\n", f);
    field_num(f, "z", cycle ? NAN : s->z, false);
    field_num(f, "v0_kmh", cycle ? NAN : s->v0_kmh, false);
    fprintf(f, "  \"launch\": %s,\n", s->launch ? "true" : "false");
    field_num(f, "mu", s->mu, false);
    field_num(f, "mu_left", s->mu_left, false);
    field_num(f, "mu_right", s->mu_right, false);
    field_num(f, "soc0", s->soc0, false);
    field_num(f, "grade_pct", s->grade_pct, false);
    fprintf(f, "  \"stopped\": %s,\n", s->stopped ? "true" : "false");
    field_num(f, "brake_start_s", s->brake_start_s, false);
    field_num(f, "v_brake_start_mps", s->v_brake_start_mps, false);
    field_num(f, "kinetic_energy_J", s->kinetic_energy_J, false);
    field_num(f, "recovered_energy_J", s->recovered_energy_J, false);
    field_num(f, "recovered_charge_J", s->recovered_charge_J, false);
    field_num(f, "bound_energy_J", cfg->with_bound ? s->bound_energy_J : NAN, false);
    field_num(f, "recovery_vs_bound_pct", cfg->with_bound ? s->recovery_vs_bound_pct : NAN, false);
    field_num(f, "recovery_pct", s->recovery_pct, false);
    field_num(f, "wheel_braking_energy_J", s->wheel_braking_energy_J, false);
    field_num(f, "patch_braking_energy_J", s->patch_braking_energy_J, false);
    field_num(f, "recovery_of_wheel_braking_pct", s->recovery_of_wheel_braking_pct, false);
    field_num(f, "trace_miss_rms_mps", cycle ? s->trace_miss_rms_mps : NAN, false);
    field_num(f, "trace_miss_max_mps", cycle ? s->trace_miss_max_mps : NAN, false);
    field_num(f, "distance_target_m", cycle ? s->distance_target_m : NAN, false);
    field_num(f, "distance_shortfall_pct", cycle ? s->distance_shortfall_pct : NAN, false);
    fprintf(f, "  \"cycle_followed\": %s,\n", cycle ? (s->cycle_followed ? "true" : "false") : "null");
    field_num(f, "friction_energy_J", s->friction_energy_J, false);
    field_num(f, "stop_distance_m", s->stop_distance_m, false);
    field_num(f, "duration_s", s->duration_s, false);
    field_num(f, "curve_i_violation_s", s->curve_i_violation_s, false);
    field_num(f, "curve_i_violation_actual_s", s->curve_i_violation_actual_s, false);
    field_num(f, "r13h_violation_actual_s", s->r13h_violation_actual_s, false);
    field_num(f, "r13h_violation_s", s->r13h_violation_s, false);
    field_num(f, "curve_i_excess_actual_max_N", s->curve_i_excess_actual_max_N, false);
    field_num(f, "curve_i_above_z_actual_max", s->curve_i_above_z_actual_max, false);
    field_num(f, "max_abs_slip_front", s->max_abs_slip_front, false);
    field_num(f, "max_abs_slip_rear", s->max_abs_slip_rear, false);
    field_num(f, "energy_balance_error_pct", s->energy_balance_error_pct, false);
    field_num(f, "energy_residual_J", s->energy_residual_J, false);
    field_num(f, "soc_end", s->soc_end, false);
    field_num(f, "regen_off_time_s", s->regen_off_time_s, false);
    field_num(f, "emergency_s", s->emergency_s, false);
    field_num(f, "abs_active_s", s->abs_active_s, false);
    field_num(f, "wheel_lock_max_s", s->wheel_lock_max_s, false);
    field_num(f, "yaw_moment_max_Nm", s->yaw_moment_max_Nm, false);
    field_num(f, "decel_mean_mps2", s->decel_mean_mps2, false);
    field_num(f, "end_time_s", s->end_time_s, false);
    fprintf(f, "  \"diag_flags_seen\": %u,\n", (unsigned)s->diag_flags_seen);
    fprintf(f, "  \"diag_faults_seen\": %u,\n", (unsigned)s->diag_faults_seen);
    fprintf(f, "  \"ticks\": %llu,\n", (unsigned long long)s->ticks);
    field_num(f, "t_demand_lost_s", s->t_demand_lost_s, false);
    field_num(f, "traction_after_demand_loss_max_Nm", s->traction_after_demand_loss_max_Nm, false);
    field_num(f, "motor_temp0_C", cfg->motor_temp_set ? cfg->motor_temp_C : cfg->plant->coolant_temp_C, false);
    field_num(f, "motor_temp_max_front_C", s->motor_temp_max_C[PLANT_AXLE_FRONT], false);
    field_num(f, "motor_temp_max_rear_C", s->motor_temp_max_C[PLANT_AXLE_REAR], false);
    field_num(f, "inverter_temp_max_front_C", s->inverter_temp_max_C[PLANT_AXLE_FRONT], false);
    field_num(f, "inverter_temp_max_rear_C", s->inverter_temp_max_C[PLANT_AXLE_REAR], false);
    field_num(f, "regen_derated_s", s->regen_derated_s, false);
    write_faults(f, cfg, s);
    if (rt != NULL) {
        write_realtime(f, rt);
    }
    const plant_energy_t *e = &s->energy;
    fputs("  \"energy\": {\n", f);
    const struct {
        const char *key;
        double v;
    } terms[] = {
        {"ke_trans_init_J", e->ke_trans_init_J}, {"ke_rot_init_J", e->ke_rot_init_J},
        {"ke_trans_end_J", e->ke_trans_J},       {"ke_rot_end_J", e->ke_rot_J},
        {"chem_out_J", e->chem_out_J},           {"chem_in_J", e->chem_in_J},
        {"battery_loss_J", e->battery_loss_J},   {"inverter_loss_J", e->inverter_loss_J},
        {"motor_loss_J", e->motor_loss_J},       {"gear_loss_J", e->gear_loss_J},
        {"rotor_gear_loss_J", e->rotor_gear_loss_J},
        {"friction_brake_J", e->friction_brake_J}, {"tyre_slip_J", e->tyre_slip_J},
        {"aero_J", e->aero_J},                   {"rolling_J", e->rolling_J},
        {"grade_J", e->grade_J},                 {"battery_terminal_in_J", e->terminal_in_J},
        {"battery_terminal_charge_J", e->terminal_charge_J}, {"residual_J", s->energy_residual_J},
    };
    size_t nt = sizeof terms / sizeof terms[0];
    for (size_t i = 0; i < nt; i++) {
        fprintf(f, "    \"%s\": ", terms[i].key);
        json_number(f, terms[i].v);
        fputs(i + 1 < nt ? ",\n" : "\n", f);
    }
    fputs("  }\n}\n", f);
}

static int trace_open(report_trace_t *t, const char *path, unsigned every, const char *header, char *err,
                      size_t err_len)
{
    *t = (report_trace_t){0};
    t->every = every == 0u ? 1u : every;
    if (outfile_open(&t->out, path, err, err_len) != OUTFILE_OK) {
        return REPORT_ERR_IO;
    }
    fputs(header, t->out.f);
    fputc('\n', t->out.f);
    return REPORT_OK;
}

void report_trace_attach(report_trace_t *t, FILE *f, unsigned every)
{
    *t = (report_trace_t){0};
    t->every = every == 0u ? 1u : every;
    outfile_attach(&t->out, f);
    fputs(REPORT_TRACE_HEADER, t->out.f);
    fputc('\n', t->out.f);
}

int report_trace_open(report_trace_t *t, const char *path, unsigned every, char *err, size_t err_len)
{
    return trace_open(t, path, every, REPORT_TRACE_HEADER, err, err_len);
}

int report_ctrl_trace_open(report_trace_t *t, const char *path, unsigned every, char *err, size_t err_len)
{
    return trace_open(t, path, every, REPORT_CTRL_TRACE_HEADER, err, err_len);
}

int report_ctrl_trace_row(report_trace_t *t, const sil_tick_t *k)
{
    FILE *f = t->out.f;
    if (f == NULL || k->tick % t->every != 0u) {
        return REPORT_OK;
    }
    const brake_inputs_t *in = k->in;
    const brake_outputs_t *o = k->out;
    fprintf(f, "%.4f,%d,%d,%d,%d,%d,%d,%d,%d,%d,%u,%u,%u,%.3f,%.3f,%d,%d,%u,%u,%u,%u\n", k->plant->time_s,
            (int)in->master_cyl_pressure_kPa, (int)in->brake_pedal_permille, (int)in->brake_pedal_b_permille,
            (int)in->accel_pedal_permille,
            (int)in->wheel_speed_mradps[BRAKE_WHEEL_FL], (int)in->wheel_speed_mradps[BRAKE_WHEEL_FR],
            (int)in->wheel_speed_mradps[BRAKE_WHEEL_RL], (int)in->wheel_speed_mradps[BRAKE_WHEEL_RR],
            (int)in->accel_long_mmps2, in->motor_fault_front ? 1u : 0u, in->motor_fault_rear ? 1u : 0u,
            (unsigned)in->inputs_lost_mask, o->motor_torque_front_mNm / 1000.0, o->motor_torque_rear_mNm / 1000.0,
            (int)o->hyd_pressure_front_kPa, (int)o->hyd_pressure_rear_kPa, (unsigned)o->diag_active_mask,
            o->hyd_push_through ? 1u : 0u, (unsigned)t->calib_source_hash, (unsigned)t->calib_layout_version);
    return ferror(f) ? REPORT_ERR_IO : REPORT_OK;
}

int report_trace_row(report_trace_t *t, const sil_tick_t *k)
{
    FILE *f = t->out.f;
    if (f == NULL || k->tick % t->every != 0u) {
        return REPORT_OK;
    }
    const plant_t *pl = k->plant;
    const brake_outputs_t *o = k->out;
    fprintf(f,
            "%.4f,%.5f,%.4f,%.5f,%u,%.4f,%.4f,%.2f,%.2f,%d,%d,%d,%d,%d,%.2f,%.2f,%.4f,%.4f,%.2f,%.6f,"
            "%.5f,%.5f,%.5f,%.5f,%u,%u,%.5f,%.2f,%.2f,%.2f,%.2f,%.4f,%.4f,%.5f,%.5f,%.3f,%.3f,%.3f,%.3f",
            pl->time_s, pl->v_mps, o->speed_est_mmps / 1000.0, o->z_q15 / 32768.0, (unsigned)o->mode,
            pl->motor_torque_Nm[PLANT_AXLE_FRONT], pl->motor_torque_Nm[PLANT_AXLE_REAR],
            pl->hyd_pressure_kPa[PLANT_AXLE_FRONT], pl->hyd_pressure_kPa[PLANT_AXLE_REAR],
            (int)o->force_regen_front_N, (int)o->force_regen_rear_N, (int)o->force_hyd_front_N,
            (int)o->force_hyd_rear_N, (int)o->force_demand_N, k->brake_force_front_N, k->brake_force_rear_N,
            pl->battery_current_A, pl->battery_voltage_V, pl->e.terminal_in_J, pl->soc, pl->slip[0],
            pl->slip[1], pl->slip[2], pl->slip[3], (unsigned)o->abs_active_mask, (unsigned)o->diag_active_mask,
            k->z_driver, pl->wheel_pressure_kPa[0], pl->wheel_pressure_kPa[1], pl->wheel_pressure_kPa[2],
            pl->wheel_pressure_kPa[3], pl->regen_avail_Nm[PLANT_AXLE_FRONT], pl->regen_avail_Nm[PLANT_AXLE_REAR],
            pl->thermal_derate[PLANT_AXLE_FRONT], pl->thermal_derate[PLANT_AXLE_REAR],
            pl->motor_temp_C[PLANT_AXLE_FRONT], pl->motor_temp_C[PLANT_AXLE_REAR],
            pl->inverter_temp_C[PLANT_AXLE_FRONT], pl->inverter_temp_C[PLANT_AXLE_REAR]);
    fprintf(f, ",%u,%u\n", (unsigned)t->calib_source_hash, (unsigned)t->calib_layout_version);
    return ferror(f) ? REPORT_ERR_IO : REPORT_OK;
}

int report_trace_commit(report_trace_t *t, char *err, size_t err_len)
{
    return outfile_commit(&t->out, err, err_len) == OUTFILE_OK ? REPORT_OK : REPORT_ERR_IO;
}

void report_trace_set_calib(report_trace_t *t, const brake_calib_t *calib)
{
    if (t != NULL && calib != NULL) {
        t->calib_source_hash = calib->source_hash;
        t->calib_layout_version = calib->layout_version;
    }
}

void report_trace_abort(report_trace_t *t)
{
    outfile_abort(&t->out);
}
