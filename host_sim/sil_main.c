/* SPDX-License-Identifier: MIT */
/*
 * build/host/sil: command-line front end of the SIL (sil.h). Parses the
 * options, loads the vehicle and the cycle, runs, writes the summary JSON and
 * the trace CSV. Every error is one line `sil: <file>: <field>: <problem>`
 * or `sil: --option: <problem>` on stderr, exit status 2, no output files.
 * main() is a thin wrapper of sil_cli_run (sil_cli.h), which the shared
 * library (host_sim/lib/sil_lib.c, build/host/libbrakesim.so) calls as well.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdarg.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "sil_cli.h"
#include "keyfile.h"
#include "cycle.h"
#include "driver.h"
#include "link.h"
#include "link_lcm.h"
#include "link_vcan.h"
#include "mf4_export.h"
#include "outfile.h"
#include "report.h"
#include "rt_sched.h"
#include "sil.h"
#include "vehicle_load.h"

#define EXIT_USAGE 2
#define ERR_LEN 1024
#define PROGRESS_AFTER_S 2.0     /* wall clock: a shorter run prints no progress */
#define PROGRESS_PERIOD_S 0.5    /* wall clock between progress lines */
#define PROGRESS_POLL_TICKS 256u /* ticks between clock reads */
#define OPT_TABLE_MAX 40         /* single-valued options of the tables in main */

static const char usage[] =
    "usage: sil [options] (--brake-z Z [--v0-kmh V] [--launch] | --cycle FILE)\n"
    "Closed-loop run of the brake controller on the host plant.\n"
    "  --brake-z Z         constant braking strength 0 < Z <= 1 until standstill\n"
    "  --v0-kmh V          speed at brake start (default 80)\n"
    "  --launch            accelerate from rest with full pedal to V first (paper's test)\n"
    "  --ramp-s S          brake pedal apply time (default 0.3; 0 = step, as the paper)\n"
    "  --cycle FILE        drive cycle CSV: header time_s,speed_mps (or speed_kmh), optional\n"
    "                      grade_pct (road grade per sample, interpolated; then no --grade-pct);\n"
    "                      more columns are ignored, a UTF-8 BOM and blanks after commas are\n"
    "                      accepted; at most 1e6 s long (as --max-time) and 1e7 rows\n"
    "  --vehicle NAME|FILE vehicle name, .cal image or calibration source (default ma2020)\n"
    "  --set KEY=VALUE     replace a calibration source value (keys as in the TOML, e.g.\n"
    "                      hydraulic.beta_b=0.78; repeatable): the generator compiles and checks\n"
    "                      the source (a NAME: tables/NAME.toml) with it\n"
    "  --strategy NAME     braking strategy: curve_i, efficiency, ideal_motor_first\n"
    "                      (default: the calibration's)\n"
    "  --hydraulic MODE    fixed (one circuit, beta_b) or independent (front and rear\n"
    "                      pressures set separately; default: the calibration's)\n"
    "  --rear-limit L      curve-i (rear never above curve I) or r13h (below z 0.15 the\n"
    "                      efficiency strategy may brake the rear above curve I within\n"
    "                      R13-H; default: the calibration's)\n"
    "  --no-road-load      no aerodynamic drag nor rolling resistance (Yang 2020 section 5.1)\n"
    "  --tyre MODEL        magic (default: the Magic Formula at mu F_z, the force at the wheel's\n"
    "                      slip) or mf52 (adds MF 5.2's load sensitivity and longitudinal\n"
    "                      relaxation length, [tyre] mf_p*; not yet what the results rest on)\n"
    "  --surface S         road surface: dry, wet or snow, the tyre's Magic Formula shape for it\n"
    "                      ([tyre] mf_* for dry, wet_mf_* and snow_mf_*; default dry)\n"
    "  --mu MU             tyre-road peak adhesion at the tyre's nominal load (default: 0.85 on\n"
    "                      dry, the surface's wet_mu or snow_mu on the others)\n"
    "  --mu-left MU        adhesion of the left wheels (split mu; default --mu)\n"
    "  --mu-right MU       adhesion of the right wheels (split mu; default --mu)\n"
    "  --soc0 SOC          initial state of charge 0..1 (default 0.40)\n"
    "  --battery-temp-c T  initial pack and ambient temperature in degC, -40..60 (default 25);\n"
    "                      the BMS derates charge when cold and accepts none below the\n"
    "                      calibration's charge_temp_min_C\n"
    "  --motor-temp-c T    initial temperature of both motors and both inverters in degC,\n"
    "                      -40..200 (default: the calibration's coolant_temp_C); a hot part\n"
    "                      derates its regen torque (thermal.* in the vehicle file)\n"
    "  --grade-pct G       road grade in percent, + uphill (default 0)\n"
    "  --mass-scale S      the plant's mass times S, 0.5..2 (a laden or light car); the\n"
    "                      calibration, its mass included, stays as it is (default 1)\n"
    "  --max-time S        stop after S simulated seconds (default: cycle length, or 600)\n"
    "  --substep-s S       integrate every tick in plant substeps of S s, 0 < S <= 0.005, for\n"
    "                      convergence checks (default: 1 ms, and a calm tick, with no ABS, every\n"
    "                      wheel's slip under 0.05, the hydraulics settled and no motor at its\n"
    "                      envelope's cut-off, in one 5 ms substep)\n"
    "  --summary-json FILE write the run summary (atomic: temp file + rename; a device, FIFO or\n"
    "                      symlink target is written in place, never replaced; - is stdout)\n"
    "  --trace-csv FILE    write a per-tick trace (as --summary-json)\n"
    "  --trace-mf4 FILE    write the per-tick trace as ASAM MDF 4 (tools/trace_mf4.py, asammdf:\n"
    "                      units from the column names, vehicle and calibration in the header)\n"
    "  --quiet             no progress line (shown on a terminal when a run takes over 2 s)\n"
    "  --trace-every N     trace every N-th tick (default 1)\n"
    "  --ctrl-trace-csv F  write the controller's inputs (after --fault) and commands per traced\n"
    "                      tick (atomic; rows join the trace's on time_s)\n"
    "  --link L            controller exchange: inproc (CAN frames in this process), lcm\n"
    "                      (CAN frames over LCM to build/host/brake_ecu) or vcan (raw\n"
    "                      SocketCAN frames to build/host/brake_ecu); default:\n"
    "                      brake_ctrl_step called directly\n"
    "  --timing T          for --link lcm|vcan: lockstep (default; deterministic) or realtime\n"
    "                      (paced at 1x wall clock; prints and records latency p50/p99/max and\n"
    "                      deadline misses; a late reply keeps the last actuator outputs)\n"
    "  --rt-priority N     for --timing realtime: SCHED_FIFO at priority N (1..99, default 80)\n"
    "                      with locked memory, for this plant and the ECU; 0: neither. What the\n"
    "                      system refuses is named on stderr and the run goes on without it\n"
    "  --ecu-cpu K         for --timing realtime: run the ECU on CPU K only (default: any)\n"
    "  --key-file K        for --link inproc|lcm|vcan: authenticate every frame both ways with the\n"
    "                      SecOC keys of K (tools/secoc_keys.py generate K; docs/SECURITY.md)\n"
    "  --freshness-dir D   with --key-file: the folder that keeps the senders' freshness\n"
    "                      reservations across runs, D/nodes.fv (the plant's) and D/vcu.fv (the\n"
    "                      ECU's); created if missing; default K.freshness beside the key file.\n"
    "                      One run at a time per folder\n"
    "  --ecu-trace-csv F   for --link lcm|vcan: the ECU's own per-step record (brake_ecu\n"
    "                      --trace-csv: F.tmp flushed per row, F when the ECU ends)\n"
    "  --xcp-udp HOST:PORT for --link lcm|vcan: the ECU serves a calibration tool there (brake_ecu\n"
    "                      --xcp-udp: XCP on UDP, A2L build/host/brake_ecu.a2l)\n"
    "  --ecu PATH          ECU program for --link lcm|vcan (default: brake_ecu beside sil)\n"
    "  --lcm-url URL       LCM URL for --link lcm (default udpm://239.255.76.67:PORT?ttl=0)\n"
    "  --can-if NAME       SocketCAN interface for --link vcan (default vcan0)\n"
    "  --fault K[=V]@T[:D] inject sensor/actuator fault K from T s (for D s; default: to the end);\n"
    "                      repeat to combine up to 8: mcp-zero, wheel-fl-zero .. wheel-rr-zero,\n"
    "                      wheel-fl-stuck .. wheel-rr-stuck, pedal-a-high, pedal-a-zero, pedal-b-high,\n"
    "                      pedal-b-zero, pedal-a-open, pedal-b-open, mcp-open (the sensor's wire open:\n"
    "                      no reading), accel-stuck,\n"
    "                      inv-front, inv-rear, and with a value: mcp-gain=G, mcp-offset=KPA,\n"
    "                      motor-front-gain=G, motor-rear-gain=G, hyd-front-gain=G, hyd-rear-gain=G\n"
    "                      (0 <= G <= 10; docs/FAULT_MATRIX.md)\n"
    "  --link-fault K@T:D  with --link: inject fault K from T s for D s into the frames the\n"
    "                      plant sends (inv-front-stop, inv-rear-stop, bms-crc, bms-stale, bms-dlc,\n"
    "                      bms-stop, demand-stop, accel-stop, wheels-front-stop, hyd-pressure-stop,\n"
    "                      unknown-ids)\n"
    "  --help              this text\n"
    "An option that takes one value may be given once (--fault repeats).\n"
    "With an output on stdout (-) the report lines go to stderr. SIGINT, SIGTERM and SIGHUP\n"
    "remove the temporary files of the outputs.\n"
    "Errors: one line on stderr, exit status 2, no output files. A cycle the car did not follow\n"
    "(more than 2 % of its distance short or 1 m/s RMS off) gives one 'sil: warning:' line (exit 0).\n";

static cycle_t cycle_store;       /* large: static, not on the stack */
static vehicle_load_t vehicle_store;
/* The run's outputs: set by sil_cli_run on every call, before anything else. */
static const sil_cli_io_t *cli_io;
/* The freshness reservations' locks (--key-file), released when a run ends. */
static fv_file_t nodes_fv = {.lock_fd = -1};
static fv_file_t vcu_fv = {.lock_fd = -1};

typedef struct {
    report_trace_t trace;
    bool tracing;
    report_trace_t ctrl_trace;   /* --ctrl-trace-csv (f NULL: none) */
    report_trace_t mf4_trace;    /* the CSV --trace-mf4 is converted from, when --trace-csv is not a file */
    bool progress;
    double total_s;              /* simulated seconds of the run, for the progress line */
    double wall0_s;              /* monotonic clock at the run's start */
    double next_progress_wall_s;
    bool progress_shown;
    double now_s;                /* simulated time of the last tick */
    int io_error;
} run_ctx_t;

static double wall_s(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Simulated time of total, % and speed over real time, on one updated line. */
static void show_progress(run_ctx_t *c, double now_s, bool final)
{
    const double wall = wall_s();
    if (wall < c->next_progress_wall_s && !final) {
        return;
    }
    c->next_progress_wall_s = wall + PROGRESS_PERIOD_S;
    const double elapsed = wall - c->wall0_s;
    const double pct = c->total_s > 0.0 ? 100.0 * now_s / c->total_s : 0.0;
    fprintf(stderr, "\rsil: %.0f / %.0f s simulated, %3.0f %%, %.1fx real time ", now_s, c->total_s, pct,
            elapsed > 0.0 ? now_s / elapsed : 0.0);
    c->progress_shown = true;
}

static int fail(const char *msg)
{
    if (cli_io->err != NULL) {
        snprintf(cli_io->err, cli_io->err_len, "sil: %s", msg);
    } else {
        fprintf(stderr, "sil: %s\n", msg);
    }
    return EXIT_USAGE;
}

/* The results' lines to f (stdout for the CLI, stderr when an output is on
 * stdout); dropped when f is NULL (the library without io->out). */
static void say(FILE *f, const char *fmt, ...)
{
    if (f != NULL) {
        va_list ap;
        va_start(ap, fmt);
        (void)vfprintf(f, fmt, ap);
        va_end(ap);
    }
}

/* Warnings (stderr for the CLI; dropped when cli_io->diag is NULL). */
static void note(const char *fmt, ...)
{
    if (cli_io->diag != NULL) {
        va_list ap;
        va_start(ap, fmt);
        (void)vfprintf(cli_io->diag, fmt, ap);
        va_end(ap);
    }
}

static int on_tick(const sil_tick_t *t, void *user)
{
    run_ctx_t *c = user;
    if (c->tracing && report_trace_row(&c->trace, t) != REPORT_OK) {
        c->io_error = 1;
        return 1;
    }
    if (report_ctrl_trace_row(&c->ctrl_trace, t) != REPORT_OK) {
        c->io_error = 2;
        return 1;
    }
    if (report_trace_row(&c->mf4_trace, t) != REPORT_OK) {
        c->io_error = 3;
        return 1;
    }
    c->now_s = t->now_s;
    if (c->progress && t->tick % PROGRESS_POLL_TICKS == 0u) {
        show_progress(c, t->now_s, false);
    }
    return 0;
}

/* Remove both traces' temporaries (error paths; safe when not open). */
static void abort_traces(run_ctx_t *c)
{
    report_trace_abort(&c->trace);
    report_trace_abort(&c->ctrl_trace);
    report_trace_abort(&c->mf4_trace);
}

static int cli_body(int argc, char **argv)
{
    char err[ERR_LEN];
    const char *vehicle = "ma2020";
    const char *strategy = NULL;
    const char *hydraulic = NULL;
    const char *rear_limit = NULL;
    bool no_road_load = false;
    const char *cycle_path = NULL;
    const char *summary_path = NULL;
    const char *trace_path = NULL;
    const char *ctrl_trace_path = NULL;
    const char *rt_priority_s = NULL;
    const char *key_file = NULL;
    const char *fv_dir = NULL;
    const char *ecu_cpu_s = NULL;
    const char *link = NULL;
    const char *ecu_path = NULL;
    const char *lcm_url = NULL;
    const char *can_if = NULL;
    const char *fault_spec = NULL;
    const char *sensor_fault_specs[SIL_FAULTS_MAX];
    const char *calib_sets[VEHICLE_LOAD_SETS_MAX];
    size_t calib_set_count = 0u;
    size_t sensor_fault_count = 0;
    const char *timing_name = NULL;
    const char *ecu_trace = NULL;
    double z = NAN;
    double v0_kmh = 80.0;
    double mu = NAN;
    const char *surface = NULL;
    const char *tyre_name = NULL;
    double mu_left = NAN;
    double battery_temp_C = NAN;
    double motor_temp_C = NAN;
    double mass_scale = NAN;
    double mu_right = NAN;
    double soc0 = 0.40;
    double grade = 0.0;
    double max_time = 0.0;
    double every = 1.0;
    double ramp_s = DRIVER_RAMP_S;
    double substep_s = NAN;
    bool launch = false;
    bool quiet = false;
    const char *mf4_path = NULL;
    /* Which single-valued options were given: a second one is an error. A
     * new option in str_opts or num_opts gets the check by being there; a
     * repeatable one is parsed before the tables, as --fault is. */
    bool str_seen[OPT_TABLE_MAX] = {false};
    bool num_seen[OPT_TABLE_MAX] = {false};
    bool grade_given = false;
    const char *xcp_udp = NULL;

    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i];
        if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
            fputs(usage, stdout);
            return 0;
        }
        if (strcmp(opt, "--launch") == 0) {
            launch = true;
            continue;
        }
        if (strcmp(opt, "--no-road-load") == 0) {
            no_road_load = true;
            continue;
        }
        if (strcmp(opt, "--quiet") == 0) {
            quiet = true;
            continue;
        }
        /* --fault repeats: every one given is injected. */
        if (strcmp(opt, "--fault") == 0) {
            if (i + 1 >= argc) {
                return fail("--fault: needs a value");
            }
            if (sensor_fault_count == SIL_FAULTS_MAX) {
                snprintf(err, sizeof err, "--fault: at most %d faults in one run (the next is '%.60s')",
                         SIL_FAULTS_MAX, argv[i + 1]);
                return fail(err);
            }
            sensor_fault_specs[sensor_fault_count++] = argv[++i];
            continue;
        }
        /* --set repeats: every override goes to the generator (vehicle_load_with). */
        if (strcmp(opt, "--set") == 0) {
            if (i + 1 >= argc) {
                return fail("--set: needs KEY=VALUE");
            }
            if (calib_set_count == VEHICLE_LOAD_SETS_MAX) {
                snprintf(err, sizeof err, "--set: at most %d overrides", VEHICLE_LOAD_SETS_MAX);
                return fail(err);
            }
            calib_sets[calib_set_count++] = argv[++i];
            continue;
        }
        const char *str_opts[] = {"--vehicle", "--strategy", "--cycle", "--summary-json", "--trace-csv",
                                  "--hydraulic", "--link", "--ecu", "--lcm-url", "--link-fault",
                                  "--can-if", "--rear-limit", "--timing", "--ecu-trace-csv", "--ctrl-trace-csv",
                                  "--rt-priority", "--ecu-cpu", "--key-file", "--freshness-dir",
                                  "--trace-mf4", "--xcp-udp", "--surface", "--tyre"};
        const char **str_dst[] = {&vehicle, &strategy, &cycle_path, &summary_path, &trace_path, &hydraulic,
                                  &link, &ecu_path, &lcm_url, &fault_spec, &can_if, &rear_limit, &timing_name,
                                  &ecu_trace, &ctrl_trace_path, &rt_priority_s, &ecu_cpu_s, &key_file,
                                  &fv_dir, &mf4_path, &xcp_udp, &surface, &tyre_name};
        const char *num_opts[] = {"--brake-z", "--v0-kmh", "--mu", "--soc0", "--grade-pct", "--max-time",
                                  "--trace-every", "--ramp-s", "--mu-left", "--mu-right", "--battery-temp-c",
                                  "--motor-temp-c", "--mass-scale", "--substep-s"};
        double *num_dst[] = {&z, &v0_kmh, &mu, &soc0, &grade, &max_time, &every, &ramp_s, &mu_left, &mu_right,
                             &battery_temp_C, &motor_temp_C, &mass_scale, &substep_s};
        _Static_assert(sizeof str_opts / sizeof str_opts[0] <= OPT_TABLE_MAX, "str_seen too small");
        _Static_assert(sizeof num_opts / sizeof num_opts[0] <= OPT_TABLE_MAX, "num_seen too small");
        _Static_assert(sizeof str_opts / sizeof str_opts[0] == sizeof str_dst / sizeof str_dst[0], "str tables");
        _Static_assert(sizeof num_opts / sizeof num_opts[0] == sizeof num_dst / sizeof num_dst[0], "num tables");
        bool known = false;
        for (size_t k = 0; k < sizeof str_opts / sizeof str_opts[0] && !known; k++) {
            if (strcmp(opt, str_opts[k]) == 0) {
                if (i + 1 >= argc) {
                    snprintf(err, sizeof err, "%s: needs a value", opt);
                    return fail(err);
                }
                if (str_seen[k]) {
                    snprintf(err, sizeof err, "%s: given twice (it takes one value)", opt);
                    return fail(err);
                }
                str_seen[k] = true;
                *str_dst[k] = argv[++i];
                known = true;
            }
        }
        for (size_t k = 0; k < sizeof num_opts / sizeof num_opts[0] && !known; k++) {
            if (strcmp(opt, num_opts[k]) == 0) {
                if (i + 1 >= argc) {
                    snprintf(err, sizeof err, "%s: needs a value", opt);
                    return fail(err);
                }
                if (num_seen[k]) {
                    snprintf(err, sizeof err, "%s: given twice (it takes one value)", opt);
                    return fail(err);
                }
                num_seen[k] = true;
                grade_given = grade_given || num_dst[k] == &grade;
                if (!cli_parse_double(argv[i + 1], num_dst[k])) {
                    snprintf(err, sizeof err, "%s: not a finite number '%.40s'", opt, argv[i + 1]);
                    return fail(err);
                }
                i++;
                known = true;
            }
        }
        if (!known) {
            snprintf(err, sizeof err, "%.80s: unknown option (see --help)", opt);
            return fail(err);
        }
    }
    if (strategy != NULL && sil_strategy_id(strategy) < 0) {
        snprintf(err, sizeof err, "--strategy: unknown strategy '%.40s' (known: %s)", strategy, SIL_STRATEGY_NAMES);
        return fail(err);
    }
    if (hydraulic != NULL && strcmp(hydraulic, "fixed") != 0 && strcmp(hydraulic, "independent") != 0) {
        snprintf(err, sizeof err, "--hydraulic: unknown mode '%.40s' (known: fixed, independent)", hydraulic);
        return fail(err);
    }
    if (!isnan(mu_left) && !(mu_left > 0.0 && mu_left <= 2.0)) {
        snprintf(err, sizeof err, "--mu-left: must be in (0, 2] (got %g)", mu_left);
        return fail(err);
    }
    if (!isnan(mass_scale) && !(mass_scale >= 0.5 && mass_scale <= 2.0)) {
        snprintf(err, sizeof err, "--mass-scale: must be in [0.5, 2] (got %g)", mass_scale);
        return fail(err);
    }
    if (!isnan(substep_s) && !(substep_s > 0.0 && substep_s <= PLANT_SUBSTEP_MAX_S)) {
        snprintf(err, sizeof err, "--substep-s: must be in (0, %g] (got %g)", PLANT_SUBSTEP_MAX_S, substep_s);
        return fail(err);
    }
    if (!isnan(mu_right) && !(mu_right > 0.0 && mu_right <= 2.0)) {
        snprintf(err, sizeof err, "--mu-right: must be in (0, 2] (got %g)", mu_right);
        return fail(err);
    }
    if (tyre_name != NULL && strcmp(tyre_name, "magic") != 0 && strcmp(tyre_name, "mf52") != 0) {
        snprintf(err, sizeof err, "--tyre: unknown model '%.40s' (known: magic, mf52)", tyre_name);
        return fail(err);
    }
    if (surface != NULL && strcmp(surface, "dry") != 0 && strcmp(surface, "wet") != 0 &&
        strcmp(surface, "snow") != 0) {
        snprintf(err, sizeof err, "--surface: unknown surface '%.40s' (known: dry, wet, snow)", surface);
        return fail(err);
    }
    if (rear_limit != NULL && strcmp(rear_limit, "curve-i") != 0 && strcmp(rear_limit, "r13h") != 0) {
        snprintf(err, sizeof err, "--rear-limit: unknown limit '%.40s' (known: curve-i, r13h)", rear_limit);
        return fail(err);
    }
    if (link != NULL && strcmp(link, "inproc") != 0 && strcmp(link, "lcm") != 0 && strcmp(link, "vcan") != 0) {
        snprintf(err, sizeof err, "--link: unknown link '%.40s' (known: inproc, lcm, vcan)", link);
        return fail(err);
    }
    const bool vcan = link != NULL && strcmp(link, "vcan") == 0;
    if (ecu_path != NULL && (link == NULL || strcmp(link, "inproc") == 0)) {
        return fail("--ecu: --ecu needs --link lcm or --link vcan");
    }
    if (lcm_url != NULL && (link == NULL || strcmp(link, "lcm") != 0)) {
        return fail("--lcm-url: --lcm-url needs --link lcm");
    }
    if (can_if != NULL && !vcan) {
        return fail("--can-if: --can-if needs --link vcan");
    }
    const bool ecu_link = link != NULL && strcmp(link, "inproc") != 0;
    int timing = LINK_TIMING_LOCKSTEP;
    if (timing_name != NULL) {
        timing = link_timing_kind(timing_name);
        if (timing < 0) {
            snprintf(err, sizeof err, "--timing: unknown timing '%.40s' (known: %s)", timing_name, LINK_TIMING_NAMES);
            return fail(err);
        }
        if (timing == LINK_TIMING_REALTIME && !ecu_link) {
            return fail("--timing: realtime needs --link lcm or --link vcan");
        }
    }
    if (ecu_trace != NULL && !ecu_link) {
        return fail("--ecu-trace-csv: needs --link lcm or --link vcan");
    }
    if (xcp_udp != NULL && !ecu_link) {
        return fail("--xcp-udp: needs --link lcm or --link vcan (the ECU process serves it)");
    }
    long rt_priority = RT_SCHED_PRIO_DEFAULT;
    long ecu_cpu = RT_SCHED_NO_CPU;
    if ((rt_priority_s != NULL || ecu_cpu_s != NULL) && timing != LINK_TIMING_REALTIME) {
        return fail(rt_priority_s != NULL ? "--rt-priority: needs --timing realtime"
                                          : "--ecu-cpu: needs --timing realtime");
    }
    if (rt_priority_s != NULL && !cli_parse_long(rt_priority_s, 0, RT_SCHED_PRIO_MAX, &rt_priority)) {
        return fail("--rt-priority: not a whole number in 0..99");
    }
    if (ecu_cpu_s != NULL && !cli_parse_long(ecu_cpu_s, 0, RT_SCHED_CPU_MAX, &ecu_cpu)) {
        return fail("--ecu-cpu: not a whole number in 0..1023");
    }
    bool plant_fifo = false;
    if (timing == LINK_TIMING_REALTIME) {
        /* The plant paces the bench: it asks for the same scheduling as the
         * ECU, before the link opens, so the link library's receive thread
         * inherits it. */
        char why[512];
        plant_fifo = (rt_sched_setup((int)rt_priority, RT_SCHED_NO_CPU, why, sizeof why) & RT_SCHED_FIFO) != 0u;
        if (why[0] != '\0') {
            note("sil: real time: %s; running without it\n", why);
        }
    }
    if (ecu_trace != NULL && ((summary_path != NULL && strcmp(ecu_trace, summary_path) == 0) ||
                              (trace_path != NULL && strcmp(ecu_trace, trace_path) == 0))) {
        return fail("--ecu-trace-csv: same file as --summary-json or --trace-csv");
    }
    link_fault_t fault = {0};
    double fault_t0 = 0.0;
    double fault_dur = 0.0;
    if (fault_spec != NULL) {
        char kind[32];
        int used = 0;
        if (link == NULL) {
            return fail("--link-fault: needs --link inproc, lcm or vcan");
        }
        if (sscanf(fault_spec, "%31[a-z-]@%lf:%lf%n", kind, &fault_t0, &fault_dur, &used) != 3 ||
            fault_spec[used] != '\0' || !(fault_t0 >= 0.0 && fault_t0 <= 1e6) || !(fault_dur > 0.0 && fault_dur <= 1e6)) {
            snprintf(err, sizeof err, "--link-fault: expected KIND@T:D with T >= 0, D > 0 (got '%.60s')", fault_spec);
            return fail(err);
        }
        fault.kind = link_fault_kind(kind);
        if (fault.kind < 0) {
            snprintf(err, sizeof err, "--link-fault: unknown fault '%.40s' (known: %s)", kind, LINK_FAULT_NAMES);
            return fail(err);
        }
        if (link_fault_forges(fault.kind) && key_file == NULL) {
            snprintf(err, sizeof err, "--link-fault: %s forges authenticated frames: it needs --key-file", kind);
            return fail(err);
        }
    }
    static keyfile_keys_t keys;
    uint32_t nodes_fv_base = 0;
    uint32_t vcu_fv_base = 0;
    char fv_dir_buf[REPORT_PATH_MAX];
    char vcu_fv_path[REPORT_PATH_MAX + 16];
    if (fv_dir != NULL && key_file == NULL) {
        return fail("--freshness-dir: needs --key-file");
    }
    if (key_file != NULL) {
        if (link == NULL) {
            return fail("--key-file: needs --link inproc, lcm or vcan");
        }
        if (keyfile_load(key_file, &keys, err, sizeof err) != KEYFILE_OK) {
            char line[ERR_LEN];
            snprintf(line, sizeof line, "--key-file: %.1000s", err);
            return fail(line);
        }
        if (fv_dir == NULL) {
            snprintf(fv_dir_buf, sizeof fv_dir_buf, "%.*s.freshness", (int)(sizeof fv_dir_buf - 16u), key_file);
            fv_dir = fv_dir_buf;
        }
        if (mkdir(fv_dir, 0700) != 0 && errno != EEXIST) {
            snprintf(err, sizeof err, "--freshness-dir: %.1000s: %s", fv_dir, strerror(errno));
            return fail(err);
        }
        char path[REPORT_PATH_MAX + 16];
        char why[ERR_LEN / 2];
        snprintf(path, sizeof path, "%.*s/nodes.fv", REPORT_PATH_MAX - 1, fv_dir);
        snprintf(vcu_fv_path, sizeof vcu_fv_path, "%.*s/vcu.fv", REPORT_PATH_MAX - 1, fv_dir);
        if (fv_file_open(&nodes_fv, path, &nodes_fv_base, why, sizeof why) != FV_FILE_OK) {
            snprintf(err, sizeof err, "--freshness-dir: %s", why);
            return fail(err);
        }
        /* The ECU process locks its own file; in-process, this one does. */
        if (strcmp(link, "inproc") == 0 && fv_file_open(&vcu_fv, vcu_fv_path, &vcu_fv_base, why, sizeof why) != FV_FILE_OK) {
            snprintf(err, sizeof err, "--freshness-dir: %s", why);
            return fail(err);
        }
    }
    static sil_fault_t sensor_faults[SIL_FAULTS_MAX];
    for (size_t k = 0; k < sensor_fault_count; k++) {
        char why[ERR_LEN / 2];
        if (sil_fault_parse(sensor_fault_specs[k], &sensor_faults[k], why, sizeof why) != SIL_OK) {
            snprintf(err, sizeof err, "--fault: %s", why);
            return fail(err);
        }
    }
    if ((cycle_path != NULL) == !isnan(z)) {
        return fail("--brake-z: give exactly one of --brake-z and --cycle");
    }
    if (!(every >= 1.0 && every <= 1e6 && every == floor(every))) {
        return fail("--trace-every: must be a whole number >= 1");
    }
    if (max_time < 0.0) {
        return fail("--max-time: must be >= 0");
    }
    if (summary_path != NULL && trace_path != NULL && strcmp(summary_path, trace_path) == 0) {
        return fail("--trace-csv: same file as --summary-json");
    }
    if (ctrl_trace_path != NULL && ((summary_path != NULL && strcmp(ctrl_trace_path, summary_path) == 0) ||
                                    (trace_path != NULL && strcmp(ctrl_trace_path, trace_path) == 0) ||
                                    (ecu_trace != NULL && strcmp(ctrl_trace_path, ecu_trace) == 0))) {
        return fail("--ctrl-trace-csv: same file as --summary-json, --trace-csv or --ecu-trace-csv");
    }
    if (mf4_path != NULL && ((summary_path != NULL && strcmp(mf4_path, summary_path) == 0) ||
                             (trace_path != NULL && strcmp(mf4_path, trace_path) == 0) ||
                             (ctrl_trace_path != NULL && strcmp(mf4_path, ctrl_trace_path) == 0) ||
                             (ecu_trace != NULL && strcmp(mf4_path, ecu_trace) == 0))) {
        return fail("--trace-mf4: same file as another output");
    }

    if (calib_set_count > 0u && ecu_link) {
        return fail("--set: not with an ECU link (the ECU process loads --vehicle itself): write an image with "
                    "tools/gen_tables.py --image OUT SRC --set ... and pass it as --vehicle");
    }
    if (vehicle_load_with(vehicle, calib_sets, calib_set_count, &vehicle_store, err, sizeof err) != VEHICLE_LOAD_OK) {
        return fail(err);
    }
    /* Options act on the SIL's copy of the calibration and plant. */
    if (strategy != NULL) {
        vehicle_store.calib.strategy = (uint8_t)sil_strategy_id(strategy);
    }
    if (hydraulic != NULL) {
        const bool indep = strcmp(hydraulic, "independent") == 0;
        vehicle_store.calib.hyd_mode = indep ? CALIB_HYD_INDEPENDENT : CALIB_HYD_FIXED;
        vehicle_store.plant.hyd_mode = indep ? PLANT_HYD_INDEPENDENT : PLANT_HYD_FIXED;
    }
    if (rear_limit != NULL) {
        vehicle_store.calib.rear_limit =
            strcmp(rear_limit, "r13h") == 0 ? CALIB_REAR_LIMIT_R13H : CALIB_REAR_LIMIT_CURVE_I;
    }
    vehicle_load_reseal(&vehicle_store); /* the SIL's copy carries a valid CRC, as the image would */
    if (no_road_load) {
        vehicle_store.plant.drag_coeff = 0.0;
        vehicle_store.plant.rolling_coeff = 0.0;
    }
    if (!isnan(mass_scale)) {
        vehicle_store.plant.mass_kg *= mass_scale; /* the plant's only: the controller keeps its calibration */
    }
    /* The road: its Magic Formula shape in the plant's tyre, its adhesion the default mu. */
    double mu_surface = SIL_MU_DRY_DEFAULT;
    if (surface != NULL && strcmp(surface, "wet") == 0) {
        vehicle_store.plant.tyre_B = vehicle_store.plant.tyre_wet_B;
        vehicle_store.plant.tyre_C = vehicle_store.plant.tyre_wet_C;
        vehicle_store.plant.tyre_E = vehicle_store.plant.tyre_wet_E;
        mu_surface = vehicle_store.plant.tyre_wet_mu;
    } else if (surface != NULL && strcmp(surface, "snow") == 0) {
        vehicle_store.plant.tyre_B = vehicle_store.plant.tyre_snow_B;
        vehicle_store.plant.tyre_C = vehicle_store.plant.tyre_snow_C;
        vehicle_store.plant.tyre_E = vehicle_store.plant.tyre_snow_E;
        mu_surface = vehicle_store.plant.tyre_snow_mu;
    }
    if (isnan(mu)) {
        mu = mu_surface;
    }
    sil_config_t cfg = {
        .calib = &vehicle_store.calib,
        .plant = &vehicle_store.plant,
        .vehicle = vehicle_store.calib.name[0] != '\0' ? vehicle_store.calib.name : vehicle,
        .calib_source = vehicle_store.source,
        .strategy = strategy,
        .scenario = cycle_path != NULL ? SIL_SCENARIO_CYCLE : SIL_SCENARIO_BRAKE_Z,
        .z = z,
        .v0_kmh = v0_kmh,
        .launch = launch,
        .ramp_s = ramp_s,
        .cycle = NULL,
        .cycle_name = cycle_path,
        .mu = mu,
        .surface = surface != NULL ? surface : "dry",
        .tyre_model = tyre_name != NULL && strcmp(tyre_name, "mf52") == 0 ? PLANT_TYRE_MF52 : PLANT_TYRE_MAGIC,
        .fault_count = sensor_fault_count,
        .mu_left = isnan(mu_left) ? 0.0 : mu_left,
        .mu_right = isnan(mu_right) ? 0.0 : mu_right,
        .soc0 = soc0,
        .battery_temp_set = !isnan(battery_temp_C),
        .battery_temp_C = isnan(battery_temp_C) ? 0.0 : battery_temp_C,
        .motor_temp_set = !isnan(motor_temp_C),
        .motor_temp_C = isnan(motor_temp_C) ? 0.0 : motor_temp_C,
        .grade_pct = grade,
        .max_time_s = max_time,
        .plant_substep_s = isnan(substep_s) ? 0.0 : substep_s,
        .with_bound = true,
    };
    memcpy(cfg.faults, sensor_faults, sensor_fault_count * sizeof sensor_faults[0]);
    if (cycle_path != NULL) {
        if (cycle_load(cycle_path, &cycle_store, err, sizeof err) != CYCLE_OK) {
            return fail(err);
        }
        cfg.cycle = &cycle_store;
        if (cycle_store.has_grade && grade_given) {
            snprintf(err, sizeof err, "--grade-pct: %.900s has its own grade_pct column", cycle_path);
            return fail(err);
        }
    }
    if (summary_path != NULL && outfile_check(summary_path, err, sizeof err) != OUTFILE_OK) {
        return fail(err);
    }
    if (mf4_path != NULL && outfile_check(mf4_path, err, sizeof err) != OUTFILE_OK) {
        return fail(err);
    }
    if (ecu_trace != NULL && outfile_check(ecu_trace, err, sizeof err) != OUTFILE_OK) {
        return fail(err);
    }

    static run_ctx_t ctx;
    ctx.progress = !quiet && cli_io->progress && isatty(STDERR_FILENO) != 0;
    ctx.total_s = max_time > 0.0 ? max_time
                                 : (cycle_path != NULL ? cycle_store.time_s[cycle_store.count - 1u] - cycle_store.time_s[0]
                                                       : SIL_MAX_TIME_BRAKE_S);
    ctx.wall0_s = wall_s();
    ctx.next_progress_wall_s = ctx.wall0_s + PROGRESS_AFTER_S;
    if (trace_path != NULL) {
        if (report_trace_open(&ctx.trace, trace_path, (unsigned)every, err, sizeof err) != REPORT_OK) {
            return fail(err);
        }
        ctx.tracing = true;
    }
    if (trace_path == NULL && cli_io->trace != NULL) {
        report_trace_attach(&ctx.trace, cli_io->trace, (unsigned)every); /* the library's stream */
        ctx.tracing = true;
    }
    /* --trace-mf4 converts the trace CSV after the run: --trace-csv's file
     * when it is one, else a private temporary CSV. */
    char mf4_csv[REPORT_PATH_MAX + 64];
    int mf4_csv_slot = -1;
    mf4_csv[0] = '\0';
    if (mf4_path != NULL) {
        if (ctx.tracing && ctx.trace.out.kind == OUTFILE_KIND_ATOMIC) {
            snprintf(mf4_csv, sizeof mf4_csv, "%s", ctx.trace.out.path);
        } else {
            const char *tmpdir = getenv("TMPDIR");
            snprintf(mf4_csv, sizeof mf4_csv, "%.*s/sil_mf4_XXXXXX", REPORT_PATH_MAX - 1,
                     (tmpdir != NULL && *tmpdir != '\0') ? tmpdir : "/tmp");
            mf4_csv_slot = outfile_register_tmp(mf4_csv);
            const int fd = mkstemp(mf4_csv);
            outfile_unregister_tmp(mf4_csv_slot);
            mf4_csv_slot = fd >= 0 ? outfile_register_tmp(mf4_csv) : -1;
            if (fd < 0) {
                abort_traces(&ctx);
                snprintf(err, sizeof err, "--trace-mf4: cannot create a temporary trace (%s)", strerror(errno));
                return fail(err);
            }
            (void)close(fd);
            if (report_trace_open(&ctx.mf4_trace, mf4_csv, (unsigned)every, err, sizeof err) != REPORT_OK) {
                (void)unlink(mf4_csv);
                abort_traces(&ctx);
                return fail(err);
            }
        }
    }
    if (ctrl_trace_path != NULL &&
        report_ctrl_trace_open(&ctx.ctrl_trace, ctrl_trace_path, (unsigned)every, err, sizeof err) != REPORT_OK) {
        abort_traces(&ctx);
        return fail(err);
    }
    report_trace_set_calib(&ctx.trace, cfg.calib); /* the calibration ID on every row */
    report_trace_set_calib(&ctx.ctrl_trace, cfg.calib);
    static link_inproc_t inproc;
    link_lcm_t *lcm_link = NULL;
    link_vcan_t *vcan_link = NULL;
    link_plant_t *plant_side = NULL;
    const double tick_s = (double)cfg.calib->tick_us * 1e-6;
    fault.tick_from = (uint64_t)ceil(fault_t0 / tick_s - 1e-9);
    fault.tick_to = fault.tick_from + (uint64_t)ceil(fault_dur / tick_s - 1e-9);
    cfg.link_demand_stop = fault.kind == LINK_FAULT_DEMAND_STOP;
    cfg.link_demand_stop_tick = fault.tick_from;
    char ecu_default[REPORT_PATH_MAX];
    if (link != NULL && strcmp(link, "inproc") == 0) {
        if (link_inproc_init(&inproc, cfg.calib) != LINK_OK) {
            return fail("calib: rejected by the ECU application");
        }
        if (key_file != NULL && link_inproc_auth(&inproc, keys.rx, keys.tx, vcu_fv_base, &vcu_fv, nodes_fv_base,
                                                 &nodes_fv) != LINK_OK) {
            return fail("--key-file: the keys were refused, or the freshness reservation cannot be stored");
        }
        cfg.ctrl = link_inproc_step;
        cfg.ctrl_user = &inproc;
        plant_side = &inproc.plant;
    } else if (link != NULL) {
        if (ecu_path == NULL) {
            const char *slash = strrchr(argv[0], '/');
            snprintf(ecu_default, sizeof ecu_default, "%.*sbrake_ecu", slash != NULL ? (int)(slash - argv[0] + 1) : 0,
                     argv[0]);
            ecu_path = ecu_default;
        }
        const char *extra[24] = {"--vehicle", vehicle};
        size_t ne = 2;
        if (strategy != NULL) {
            extra[ne++] = "--strategy";
            extra[ne++] = strategy;
        }
        if (hydraulic != NULL) {
            extra[ne++] = "--hydraulic";
            extra[ne++] = hydraulic;
        }
        if (rear_limit != NULL) {
            extra[ne++] = "--rear-limit";
            extra[ne++] = rear_limit;
        }
        if (ecu_trace != NULL) {
            extra[ne++] = "--trace-csv";
            extra[ne++] = ecu_trace;
        }
        char prio_arg[24];
        char cpu_arg[24];
        if (timing == LINK_TIMING_REALTIME) {
            snprintf(prio_arg, sizeof prio_arg, "%ld", rt_priority);
            extra[ne++] = "--rt-priority";
            extra[ne++] = prio_arg;
            if (ecu_cpu >= 0) {
                snprintf(cpu_arg, sizeof cpu_arg, "%ld", ecu_cpu);
                extra[ne++] = "--cpu";
                extra[ne++] = cpu_arg;
            }
        }
        if (xcp_udp != NULL) {
            extra[ne++] = "--xcp-udp";
            extra[ne++] = xcp_udp;
        }
        if (key_file != NULL) {
            extra[ne++] = "--key-file";
            extra[ne++] = key_file;
            extra[ne++] = "--freshness-file";
            extra[ne++] = vcu_fv_path;
        }
        extra[ne] = NULL;
        if (vcan) {
            vcan_link = link_vcan_open(can_if, ecu_path, extra, timing, cfg.calib->tick_us, err, sizeof err);
        } else {
            lcm_link = link_lcm_open(lcm_url, ecu_path, extra, timing, cfg.calib->tick_us, err, sizeof err);
        }
        if (lcm_link == NULL && vcan_link == NULL) {
            abort_traces(&ctx);
            return fail(err);
        }
        if (vcan) {
            cfg.ctrl = link_vcan_step;
            cfg.ctrl_user = vcan_link;
            plant_side = link_vcan_plant(vcan_link);
        } else {
            cfg.ctrl = link_lcm_step;
            cfg.ctrl_user = lcm_link;
            plant_side = link_lcm_plant(lcm_link);
        }
        if (key_file != NULL && link_plant_auth(plant_side, keys.rx, keys.tx, nodes_fv_base, &nodes_fv) != LINK_OK) {
            abort_traces(&ctx);
            return fail("--key-file: the keys were refused, or the freshness reservation cannot be stored");
        }
    }
    if (plant_side != NULL) {
        plant_side->fault = fault;
    }
    sil_summary_t s;
    int rc = sil_run(&cfg, on_tick, &ctx, &s, err, sizeof err);
    can_msgs_e2e_counters_t ecu_cnt = {0};
    if (plant_side != NULL) {
        ecu_cnt = plant_side->ecu_counters;
    }
    const bool realtime = timing == LINK_TIMING_REALTIME;
    if (realtime && rc == SIL_OK) {
        (void)(vcan ? link_vcan_rt_finish(vcan_link) : link_lcm_rt_finish(lcm_link));
    }
    report_realtime_t rt = {.link = link, .plant_fifo = plant_fifo};
    const int rt_rc = !realtime ? LINK_RT_OK
                                : (vcan ? link_vcan_rt_stats(vcan_link, &rt.stats)
                                        : link_lcm_rt_stats(lcm_link, &rt.stats));
    if (lcm_link != NULL) {
        (void)link_lcm_close(lcm_link);
    }
    if (vcan_link != NULL) {
        (void)link_vcan_close(vcan_link);
    }
    if (ctx.progress_shown) {
        show_progress(&ctx, ctx.now_s, true); /* where the run ended */
        fputc('\n', stderr);
    }
    if (rc != SIL_OK || rt_rc != LINK_RT_OK) {
        abort_traces(&ctx);
        if (mf4_csv_slot >= 0) {
            (void)unlink(mf4_csv);
        }
        if (rc == SIL_OK) {
            return fail("--timing: out of memory for the latency record");
        }
        if (ctx.io_error != 0) {
            const char *which = ctx.io_error == 1 ? trace_path : (ctx.io_error == 2 ? ctrl_trace_path : mf4_csv);
            snprintf(err, sizeof err, "%.900s: cannot write the trace", which);
        }
        return fail(err);
    }
    /* Every output written whole first (a file into its temporary), then
     * all put in place: when one fails, none is, and files keep their old
     * contents (a device, FIFO or stdout keeps what it was given). */
    static outfile_t summary_out;
    static outfile_t mf4_out;
    int out_rc = REPORT_OK;
    outfile_t *const traces[] = {&ctx.trace.out, &ctx.ctrl_trace.out, &ctx.mf4_trace.out};
    for (size_t k = 0; k < sizeof traces / sizeof traces[0] && out_rc == REPORT_OK; k++) {
        out_rc = outfile_finish(traces[k], err, sizeof err) == OUTFILE_OK ? REPORT_OK : REPORT_ERR_IO;
    }
    if (out_rc == REPORT_OK && mf4_path != NULL) {
        char scenario[REPORT_PATH_MAX + 32];
        if (cycle_path != NULL) {
            snprintf(scenario, sizeof scenario, "cycle %.*s", REPORT_PATH_MAX - 1, cycle_path);
        } else {
            snprintf(scenario, sizeof scenario, "brake_z %g from %g km/h", z, v0_kmh);
        }
        const mf4_export_meta_t meta = {.vehicle = cfg.vehicle, .source_hash = cfg.calib->source_hash,
                                        .calib_crc32 = cfg.calib->crc32, .scenario = scenario};
        /* The trace CSV, complete in its (not yet renamed) temporary. */
        const char *csv = mf4_csv_slot >= 0 ? ctx.mf4_trace.out.tmp : ctx.trace.out.tmp;
        out_rc = outfile_open_for_child(&mf4_out, mf4_path, err, sizeof err) == OUTFILE_OK &&
                         mf4_export_run(csv, outfile_child_path(&mf4_out), &meta, err, sizeof err) == MF4_EXPORT_OK
                     ? REPORT_OK
                     : REPORT_ERR_IO;
    }
    report_trace_abort(&ctx.mf4_trace); /* the private CSV's temporary, done with */
    if (mf4_csv_slot >= 0) {
        (void)unlink(mf4_csv);
        outfile_unregister_tmp(mf4_csv_slot);
    }
    if (out_rc == REPORT_OK && summary_path != NULL) {
        out_rc = outfile_open(&summary_out, summary_path, err, sizeof err) == OUTFILE_OK ? REPORT_OK : REPORT_ERR_IO;
        if (out_rc == REPORT_OK) {
            report_summary_json_to(summary_out.f, &cfg, &s, realtime ? &rt : NULL);
            out_rc = outfile_finish(&summary_out, err, sizeof err) == OUTFILE_OK ? REPORT_OK : REPORT_ERR_IO;
        }
    }
    outfile_t *const placed[] = {&ctx.trace.out, &ctx.ctrl_trace.out, &mf4_out, &summary_out};
    for (size_t k = 0; k < sizeof placed / sizeof placed[0] && out_rc == REPORT_OK; k++) {
        out_rc = outfile_place(placed[k], err, sizeof err) == OUTFILE_OK ? REPORT_OK : REPORT_ERR_IO;
    }
    if (out_rc != REPORT_OK) {
        for (size_t k = 0; k < sizeof placed / sizeof placed[0]; k++) {
            outfile_abort(placed[k]);
            outfile_unlink_committed(placed[k]); /* placed before a later rename failed */
        }
        return fail(err);
    }
    if (cli_io->summary != NULL) {
        report_summary_json_to(cli_io->summary, &cfg, &s, realtime ? &rt : NULL);
    }
    /* The report lines go where no output does. */
    const bool out_on_stdout = (summary_path != NULL && outfile_is_stdout(summary_path)) ||
                               (trace_path != NULL && outfile_is_stdout(trace_path)) ||
                               (ctrl_trace_path != NULL && outfile_is_stdout(ctrl_trace_path)) ||
                               (mf4_path != NULL && outfile_is_stdout(mf4_path));
    FILE *msg = out_on_stdout ? cli_io->diag : cli_io->out;
    if (s.scenario == SIL_SCENARIO_CYCLE && !s.cycle_followed) {
        note("sil: warning: %s did not follow %s: %.2f %% of the distance short (limit %.1f %%), speed miss %.2f m/s "
             "RMS (limit %.1f m/s), %.2f m/s max\n",
             cfg.vehicle, cycle_path, s.distance_shortfall_pct, SIL_TRACE_SHORTFALL_MAX_PCT, s.trace_miss_rms_mps,
             SIL_TRACE_MISS_RMS_MAX_MPS, s.trace_miss_max_mps);
    }
    if (s.scenario == SIL_SCENARIO_CYCLE) {
        /* On a cycle the conventional figure leads: recovered over the braking at the wheels. */
        say(msg, "sil: %s %s: recovered %.2f kJ, %.2f %% of the braking at the wheels (%.2f kJ), %.2f %% of the "
               "1/2 m v^2 drops (%.2f kJ), friction %.2f kJ, curve-I violation %.3f s, energy balance error %.4f %%\n",
               cfg.vehicle, cycle_path, s.recovered_energy_J / 1e3, s.recovery_of_wheel_braking_pct,
               s.wheel_braking_energy_J / 1e3, s.recovery_pct, s.kinetic_energy_J / 1e3, s.friction_energy_J / 1e3,
               s.curve_i_violation_s, s.energy_balance_error_pct);
    } else {
        say(msg, "sil: %s brake_z: E_k %.2f kJ, recovered %.2f kJ (%.2f %%), friction %.2f kJ, curve-I violation "
               "%.3f s, energy balance error %.4f %%\n",
               cfg.vehicle, s.kinetic_energy_J / 1e3, s.recovered_energy_J / 1e3, s.recovery_pct,
               s.friction_energy_J / 1e3, s.curve_i_violation_s, s.energy_balance_error_pct);
    }
    if (plant_side != NULL) {
        say(msg, "sil: link %s: ECU rx errors crc %u, counter %u, dlc %u, timeouts %u, unknown ids %u\n", link,
               (unsigned)ecu_cnt.crc_errors, (unsigned)ecu_cnt.counter_errors, (unsigned)ecu_cnt.dlc_errors,
               (unsigned)ecu_cnt.timeouts, (unsigned)ecu_cnt.unknown_ids);
        if (plant_side->auth.enabled) {
            /* In process the ECU's own count; over LCM the ECU prints its count when it ends. */
            if (strcmp(link, "inproc") == 0) {
                say(msg, "sil: link %s: authenticated; forged or replayed frames sent %llu, dropped by the ECU %u\n",
                       link, (unsigned long long)plant_side->auth.forged, (unsigned)inproc.ecu.secoc.auth_errors);
            } else {
                say(msg, "sil: link %s: authenticated; forged or replayed frames sent %llu\n", link,
                       (unsigned long long)plant_side->auth.forged);
            }
            const link_auth_t *pa = &plant_side->auth;
            say(msg, "sil: link %s: the nodes dropped %llu of the VCU's frames unauthenticated", link,
                   (unsigned long long)pa->nodes_rejected);
            if (pa->nodes_auth_first_tick >= 0) {
                say(msg, "; they reported the attack from %.3f s for %llu ticks",
                       (double)(pa->nodes_auth_first_tick + 1) * tick_s, (unsigned long long)pa->nodes_auth_ticks);
            }
            say(msg, "\n");
        }
    }
    if (realtime) {
        const link_rt_stats_t *st = &rt.stats;
        say(msg, "sil: realtime %s: %llu ticks of %u us, latency p50 %lld us, p99 %lld us, max %lld us "
               "(-1: an unanswered tick), deadline misses %llu, unanswered %llu\n",
               link, (unsigned long long)st->ticks, (unsigned)st->tick_us, (long long)st->p50_us,
               (long long)st->p99_us, (long long)st->max_us, (unsigned long long)st->misses,
               (unsigned long long)st->unanswered);
    }
    return 0;
}

int sil_cli_run(int argc, char **argv, const sil_cli_io_t *io)
{
    cli_io = io;
    const int rc = cli_body(argc, argv);
    if (io->calib_crc32 != NULL) {
        *io->calib_crc32 = vehicle_store.calib.crc32;
    }
    fv_file_close(&nodes_fv);
    fv_file_close(&vcu_fv);
    cli_io = NULL;
    return rc;
}

#ifndef SIL_CLI_NO_MAIN
int main(int argc, char **argv)
{
    const sil_cli_io_t io = {.out = stdout, .diag = stderr, .progress = true};
    /* The program's own signal handling (the library's host keeps its own). */
    outfile_cleanup_on_signal();
    return sil_cli_run(argc, argv, &io);
}
#endif
