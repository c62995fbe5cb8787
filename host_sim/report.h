/* SPDX-License-Identifier: MIT */
/*
 * Output files of a SIL run: the summary JSON (once, at the end) and the
 * per-tick trace CSV (one row every N ticks, from the tick callback). Both
 * are written through outfile.h: a regular file to `<path>.tmp`, flushed,
 * fsync'ed and renamed, so a reader never sees a partial file and a failed
 * run leaves nothing behind; a device, FIFO or symlink target in place;
 * "-" to standard output.
 */
#ifndef REPORT_H
#define REPORT_H

#include <stdio.h>

#include "link_rt.h"
#include "outfile.h"
#include "sil.h"

#define REPORT_OK 0
#define REPORT_ERR_IO (-1)
#define REPORT_PATH_MAX OUTFILE_PATH_MAX

/* Both traces end with the calibration's ID (report_trace_set_calib): its
 * source hash (decimal) and layout version, the same on every row, so that
 * readers that take columns by name keep working and a trace cut out of a
 * file still says which calibration it ran on. */
#define REPORT_TRACE_CALIB_COLUMNS "calib_source_hash,calib_layout_version"

#define REPORT_TRACE_HEADER                                                                                  \
    "time_s,speed_mps,speed_est_mps,z_demand,mode,motor_torque_front_Nm,motor_torque_rear_Nm,"               \
    "hyd_pressure_front_kPa,hyd_pressure_rear_kPa,force_regen_front_N,force_regen_rear_N,force_hyd_front_N," \
    "force_hyd_rear_N,force_demand_N,brake_force_front_N,brake_force_rear_N,battery_current_A,"              \
    "battery_voltage_V,battery_energy_J,soc,slip_fl,slip_fr,slip_rl,slip_rr,abs_active,diag_active,"     \
    "z_driver,wheel_pressure_fl_kPa,wheel_pressure_fr_kPa,wheel_pressure_rl_kPa,wheel_pressure_rr_kPa,"    \
    "regen_avail_front_Nm,regen_avail_rear_Nm,thermal_derate_front,thermal_derate_rear,"                 \
    "motor_temp_front_C,motor_temp_rear_C,inverter_temp_front_C,inverter_temp_rear_C,"                     \
    REPORT_TRACE_CALIB_COLUMNS

/* The controller's side of a tick (sil --ctrl-trace-csv): the inputs it was
 * given (after the injected sensor faults; with --link, what the SIL hands
 * the link, before the ECU's CAN timeouts) and the actuator commands it gave
 * (before the injected actuator faults). time_s is the trace's (the end of
 * the tick), so its rows join the trace's. */
#define REPORT_CTRL_TRACE_HEADER                                                                              \
    "time_s,master_cyl_pressure_kPa,brake_pedal_permille,brake_pedal_b_permille,accel_pedal_permille,"         \
    "wheel_speed_fl_mradps,"                                                                                \
    "wheel_speed_fr_mradps,wheel_speed_rl_mradps,wheel_speed_rr_mradps,accel_long_mmps2,motor_fault_front," \
    "motor_fault_rear,inputs_lost_mask,motor_torque_front_cmd_Nm,motor_torque_rear_cmd_Nm,"                  \
    "hyd_pressure_front_cmd_kPa,hyd_pressure_rear_cmd_kPa,diag_active,hyd_push_through,"                   \
    REPORT_TRACE_CALIB_COLUMNS

typedef struct {
    outfile_t out;                /* out.f NULL: not open */
    unsigned every;               /* ticks between rows, >= 1 */
    uint32_t calib_source_hash;   /* REPORT_TRACE_CALIB_COLUMNS (0 until report_trace_set_calib) */
    uint16_t calib_layout_version;
} report_trace_t;

/* The calibration ID the rows of t carry (call after opening). */
void report_trace_set_calib(report_trace_t *t, const brake_calib_t *calib);

/* Write the summary of a finished run to path atomically. Returns REPORT_OK
 * or REPORT_ERR_IO with `<path>: <problem>` in err. After "ticks":
 * "t_demand_lost_s" (null: DRIVER_DEMAND never lost), "traction_after_demand_loss_max_Nm"
 * (always a number, 0 when never lost) and "faults": one object per cfg->faults[i]
 * {kind, value (null: none), t_inject_s, duration_s (null: to the end),
 * detected (DIAG_ID_* name or null), t_detect_s (null with detected null)}. */
int report_write_summary_json(const char *path, const sil_config_t *cfg, const sil_summary_t *s, char *err,
                              size_t err_len);

/* The figures of a --timing realtime run (sil --link lcm|vcan). */
typedef struct {
    const char *link;            /* "lcm" or "vcan" */
    bool plant_fifo;             /* the plant side got SCHED_FIFO (hal/rt_sched.h) */
    link_rt_stats_t stats;
} report_realtime_t;

/* As report_write_summary_json, plus a "realtime" object (before "energy")
 * when rt is not NULL: link, plant_sched_fifo, tick_us, ticks, answered,
 * deadline_misses, unanswered, latency_p50_us, latency_p99_us,
 * latency_max_us (null when the rank falls on an unanswered tick) and
 * latency_histogram ({bin_us, counts}: link_rt_stats_t's hist). */
int report_write_summary_json_rt(const char *path, const sil_config_t *cfg, const sil_summary_t *s,
                                 const report_realtime_t *rt, char *err, size_t err_len);

/* The same summary written to an open file f (its write errors show in
 * ferror(f)): for a caller that puts several outputs in place together. */
void report_summary_json_to(FILE *f, const sil_config_t *cfg, const sil_summary_t *s, const report_realtime_t *rt);

/* Write the trace (header, then report_trace_row's rows) to the open stream
 * f instead of a file: commit flushes it, neither commit nor abort closes it
 * (outfile_attach; the library's io->trace). */
void report_trace_attach(report_trace_t *t, FILE *f, unsigned every);

/* Open path (outfile_open) and write the header; every >= 1. */
int report_trace_open(report_trace_t *t, const char *path, unsigned every, char *err, size_t err_len);

/* Append the tick as a row if tick % every == 0. */
int report_trace_row(report_trace_t *t, const sil_tick_t *tick);

/* Open path with REPORT_CTRL_TRACE_HEADER; every >= 1. Commit and
 * abort as for the trace. */
int report_ctrl_trace_open(report_trace_t *t, const char *path, unsigned every, char *err, size_t err_len);

/* Append the tick's controller inputs and commands if tick % every == 0. */
int report_ctrl_trace_row(report_trace_t *t, const sil_tick_t *tick);

/* Flush and put in place (outfile_commit). On failure the temporary is removed. */
int report_trace_commit(report_trace_t *t, char *err, size_t err_len);

/* Close and remove the temporary (error paths). Safe to call twice. */
void report_trace_abort(report_trace_t *t);

#endif /* REPORT_H */
