/* SPDX-License-Identifier: MIT */
/*
 * build/host/bench: (1) controller step cost: the brake_inputs_t of a UDDS
 * closed-loop run are recorded, then replayed through brake_ctrl_step() in a
 * tight loop, 15 times; median (min, max) ns per step. (2) SIL speed on the
 * same cycle: simulated seconds per wall second, median of 5 runs, in this
 * process (sil_run with the recovery bound, as build/host/sil runs it, but
 * without process start-up and the summary). (3) What a user sees: the
 * whole build/host/sil process with its summary and the bound, on every
 * cycle of tables/cycles and both shipped vehicles, median of 5 runs each
 * (the runs of all cases interleaved, so a busy moment of the shared
 * machine falls on all of them alike), wall and CPU time as x real time;
 * and UDDS with SIL_BOUND=exact (the per-tick optimisation the table
 * replaces) in the same rounds, for the ratio.
 * Prints a small table, or JSON with --json. --pacing S instead measures the
 * machine's own timer jitter for the real-time link mode (tools/link_bench.py):
 * S seconds of a bare periodic loop at the calibration's tick (clock_nanosleep
 * TIMER_ABSTIME on CLOCK_MONOTONIC, as sil and brake_ecu --timing realtime
 * use), wake-up lateness p50/p99/max and the periods woken later than half a
 * tick (the margin each direction of the real-time link has).
 */
#define _GNU_SOURCE /* wait4 */
#include <dirent.h>
#include <fcntl.h>
#include <math.h>
#include <spawn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "cycle.h"
#include "sil.h"
#include "vehicle_load.h"

#define BENCH_MAX_TICKS 600000u   /* 50 min of 5 ms ticks; UDDS needs 273 800 */
#define STEP_REPEATS 15
#define SIL_REPEATS 5
#define ERR_LEN 1024
#define WHOLE_MAX_CYCLES 16       /* tables/cycles holds 8 */
#define WHOLE_VEHICLES 2
#define WHOLE_EXACT_CASES WHOLE_VEHICLES /* UDDS with SIL_BOUND=exact, per vehicle */
#define WHOLE_MAX_CASES (WHOLE_MAX_CYCLES * WHOLE_VEHICLES + WHOLE_EXACT_CASES)
#define WHOLE_MAX_RUNS 15

extern char **environ;

static brake_inputs_t recorded[BENCH_MAX_TICKS];
static size_t recorded_count;
static cycle_t cycle_store;
static vehicle_load_t vehicle_store;
static volatile int32_t sink; /* keeps the replay loop from being optimised away */

static int record(const sil_tick_t *t, void *user)
{
    (void)user;
    if (recorded_count < BENCH_MAX_TICKS) {
        recorded[recorded_count++] = *t->in;
    }
    return 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a;
    double y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Nearest-rank percentile p (0..100] of n sorted values. */
static double rank_pct(const double *sorted, size_t n, double p)
{
    size_t r = (size_t)ceil(p / 100.0 * (double)n);
    return sorted[(r == 0u ? 1u : r) - 1u];
}

static int pacing(double seconds, uint32_t tick_us, int json)
{
    const uint64_t tick_ns = (uint64_t)tick_us * 1000u;
    const size_t n = (size_t)(seconds * 1e9 / (double)tick_ns);
    if (n == 0u || n > BENCH_MAX_TICKS) {
        fprintf(stderr, "bench: --pacing: 1 tick .. %u ticks of %u us\n", BENCH_MAX_TICKS, (unsigned)tick_us);
        return 2;
    }
    static double late_us[BENCH_MAX_TICKS];
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    uint64_t next = (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
    size_t over_half = 0;
    for (size_t k = 0; k < n; k++) {
        next += tick_ns;
        const struct timespec dl = {(time_t)(next / 1000000000u), (long)(next % 1000000000u)};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &dl, NULL) != 0) {
        }
        clock_gettime(CLOCK_MONOTONIC, &ts);
        const uint64_t now = (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
        late_us[k] = (double)(now - next) / 1000.0;
        over_half += late_us[k] * 1000.0 > (double)tick_ns / 2.0 ? 1u : 0u;
    }
    qsort(late_us, n, sizeof late_us[0], cmp_double);
    const double p50 = rank_pct(late_us, n, 50.0);
    const double p99 = rank_pct(late_us, n, 99.0);
    if (json) {
        printf("{\"pacing_periods\": %zu, \"tick_us\": %u, \"late_p50_us\": %.1f, \"late_p99_us\": %.1f, "
               "\"late_max_us\": %.1f, \"late_over_half_tick\": %zu}\n",
               n, (unsigned)tick_us, p50, p99, late_us[n - 1u], over_half);
    } else {
        printf("bare %u us loop, %zu periods: wake-up lateness p50 %.1f us, p99 %.1f us, max %.1f us; "
               "%zu periods later than half a tick\n",
               (unsigned)tick_us, n, p50, p99, late_us[n - 1u], over_half);
    }
    return 0;
}

/* ---------------------------------------------------------------- whole process */

typedef struct {
    const char *vehicle;
    char cycle_name[64];
    char cycle_path[VEHICLE_LOAD_PATH_LEN + 128];
    bool exact;                      /* SIL_BOUND=exact */
    double sim_s;                    /* the cycle's length: what sil simulates */
    double wall_s[WHOLE_MAX_RUNS];
    double cpu_s[WHOLE_MAX_RUNS];    /* the child's user + system time */
} whole_case_t;

static whole_case_t whole[WHOLE_MAX_CASES];
static cycle_t whole_cycle;

static int cmp_str(const void *a, const void *b)
{
    return strcmp((const char *)a, (const char *)b);
}

/* One sil process; wall and CPU seconds, or -1 on failure. */
static int whole_run(const char *sil, const whole_case_t *c, const char *summary, double *wall_s, double *cpu_s)
{
    char *const argv[] = {(char *)sil, "--vehicle", (char *)c->vehicle, "--cycle", (char *)c->cycle_path,
                          "--summary-json", (char *)summary, NULL};
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    if (c->exact) {
        setenv("SIL_BOUND", "exact", 1);
    } else {
        unsetenv("SIL_BOUND");
    }
    const double t0 = now_s();
    pid_t pid;
    int rc = posix_spawn(&pid, sil, &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    unsetenv("SIL_BOUND");
    if (rc != 0) {
        fprintf(stderr, "bench: cannot start %s: %s\n", sil, strerror(rc));
        return -1;
    }
    int status = 0;
    struct rusage ru;
    if (wait4(pid, &status, 0, &ru) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        fprintf(stderr, "bench: %s --vehicle %s --cycle %s failed (status %d)\n", sil, c->vehicle, c->cycle_path,
                status);
        return -1;
    }
    *wall_s = now_s() - t0;
    *cpu_s = (double)ru.ru_utime.tv_sec + (double)ru.ru_utime.tv_usec * 1e-6 + (double)ru.ru_stime.tv_sec +
             (double)ru.ru_stime.tv_usec * 1e-6;
    return 0;
}

static double median_of(const double *x, int n)
{
    double s[WHOLE_MAX_RUNS];
    memcpy(s, x, (size_t)n * sizeof s[0]);
    qsort(s, (size_t)n, sizeof s[0], cmp_double);
    return s[n / 2];
}

static double min_of(const double *x, int n)
{
    double m = x[0];
    for (int i = 1; i < n; i++) {
        m = fmin(m, x[i]);
    }
    return m;
}

static double max_of(const double *x, int n)
{
    double m = x[0];
    for (int i = 1; i < n; i++) {
        m = fmax(m, x[i]);
    }
    return m;
}

/* The cases: every cycle of <root>/tables/cycles (sorted) on each vehicle,
 * then UDDS exact per vehicle. Returns the count, or -1. */
static int whole_cases(const char *root)
{
    static const char *const vehicles[WHOLE_VEHICLES] = {"ma2020", "yang2020"};
    static char names[WHOLE_MAX_CYCLES][64];
    char dir[VEHICLE_LOAD_PATH_LEN + 32];
    snprintf(dir, sizeof dir, "%s/tables/cycles", root);
    DIR *d = opendir(dir);
    if (d == NULL) {
        fprintf(stderr, "bench: %s: cannot list the cycles\n", dir);
        return -1;
    }
    int n_cyc = 0;
    for (struct dirent *e = readdir(d); e != NULL; e = readdir(d)) {
        const size_t len = strlen(e->d_name);
        if (len > 4u && len < sizeof names[0] && strcmp(e->d_name + len - 4u, ".csv") == 0 && n_cyc < WHOLE_MAX_CYCLES) {
            memcpy(names[n_cyc], e->d_name, len - 4u);
            names[n_cyc][len - 4u] = '\0';
            n_cyc++;
        }
    }
    closedir(d);
    qsort(names, (size_t)n_cyc, sizeof names[0], cmp_str);
    int n = 0;
    char err[ERR_LEN];
    for (int v = 0; v < WHOLE_VEHICLES + 1; v++) {
        for (int k = 0; k < n_cyc; k++) {
            const bool exact = v == WHOLE_VEHICLES;
            if (exact && strcmp(names[k], "udds") != 0) {
                continue;
            }
            for (int ev = 0; ev < (exact ? WHOLE_VEHICLES : 1); ev++) {
                whole_case_t *c = &whole[n++];
                c->vehicle = vehicles[exact ? ev : v];
                c->exact = exact;
                snprintf(c->cycle_name, sizeof c->cycle_name, "%.63s", names[k]);
                snprintf(c->cycle_path, sizeof c->cycle_path, "%.4127s/%.63s.csv", dir, names[k]);
                if (cycle_load(c->cycle_path, &whole_cycle, err, sizeof err) != CYCLE_OK) {
                    fprintf(stderr, "bench: %s\n", err);
                    return -1;
                }
                c->sim_s = whole_cycle.time_s[whole_cycle.count - 1u] - whole_cycle.time_s[0];
            }
        }
    }
    return n;
}

static int whole_process(const char *sil, const char *root, int runs, int json)
{
    const int n = whole_cases(root);
    if (n < 0) {
        return 2;
    }
    char summary[64];
    snprintf(summary, sizeof summary, "/tmp/bench_sil_%ld.json", (long)getpid());
    for (int r = 0; r < runs; r++) {
        for (int i = 0; i < n; i++) {
            if (whole_run(sil, &whole[i], summary, &whole[i].wall_s[r], &whole[i].cpu_s[r]) != 0) {
                (void)remove(summary);
                return 2;
            }
        }
    }
    (void)remove(summary);
    if (!json) {
        printf("\nwhole build/host/sil process with its summary and the recovery bound (%s), median of %d runs "
               "(min-max), x real time\n",
               sil, runs);
        printf("| vehicle | cycle | simulated s | wall s | x real time (wall) | x real time (CPU) |\n"
               "|---|---|---|---|---|---|\n");
    } else {
        printf(", \"whole_process\": {\"sil\": \"%s\", \"runs\": %d, \"cases\": [", sil, runs);
    }
    for (int i = 0; i < n; i++) {
        const whole_case_t *c = &whole[i];
        const double w = median_of(c->wall_s, runs);
        const double cpu = median_of(c->cpu_s, runs);
        if (json) {
            printf("%s{\"vehicle\": \"%s\", \"cycle\": \"%s\", \"bound\": \"%s\", \"simulated_s\": %.1f, "
                   "\"wall_s_median\": %.4f, \"x_real_time_median\": %.1f, \"x_real_time_min\": %.1f, "
                   "\"x_real_time_max\": %.1f, \"x_real_time_cpu_median\": %.1f}",
                   i > 0 ? ", " : "", c->vehicle, c->cycle_name, c->exact ? "exact" : "table", c->sim_s, w,
                   c->sim_s / w, c->sim_s / max_of(c->wall_s, runs), c->sim_s / min_of(c->wall_s, runs),
                   c->sim_s / cpu);
        } else {
            printf("| %s | %s%s | %.0f | %.3f | %.0f (%.0f-%.0f) | %.0f |\n", c->vehicle, c->cycle_name,
                   c->exact ? " (SIL_BOUND=exact)" : "", c->sim_s, w, c->sim_s / w, c->sim_s / max_of(c->wall_s, runs),
                   c->sim_s / min_of(c->wall_s, runs), c->sim_s / cpu);
        }
    }
    if (json) {
        printf("]}");
    }
    return 0;
}

/* build/host/sil beside this program. */
static void sil_beside(char *buf, size_t n)
{
    char self[VEHICLE_LOAD_PATH_LEN];
    ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1u);
    if (len <= 0) {
        snprintf(buf, n, "build/host/sil");
        return;
    }
    self[len] = '\0';
    char *slash = strrchr(self, '/');
    if (slash != NULL) {
        *slash = '\0';
    }
    snprintf(buf, n, "%s/sil", self);
}

int main(int argc, char **argv)
{
    char err[ERR_LEN];
    char root[VEHICLE_LOAD_PATH_LEN];
    char default_cycle[VEHICLE_LOAD_PATH_LEN + 32];
    /* Without a checkout the relative path lets the cycle loader name what is missing. */
    snprintf(default_cycle, sizeof default_cycle, "tables/cycles/udds.csv");
    if (vehicle_load_root(root, sizeof root) == VEHICLE_LOAD_OK) {
        snprintf(default_cycle, sizeof default_cycle, "%s/tables/cycles/udds.csv", root);
    }
    const char *cycle_path = default_cycle;
    const char *vehicle = "ma2020";
    int json = 0;
    double pacing_s = 0.0;
    char sil_default[VEHICLE_LOAD_PATH_LEN + 8];
    sil_beside(sil_default, sizeof sil_default);
    const char *sil_path = sil_default;
    int whole_runs = SIL_REPEATS;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--json") == 0) {
            json = 1;
        } else if (strcmp(argv[i], "--pacing") == 0 && i + 1 < argc) {
            char *end = NULL;
            pacing_s = strtod(argv[++i], &end);
            if (end == argv[i] || *end != '\0' || !(pacing_s > 0.0 && pacing_s <= 3000.0)) {
                fprintf(stderr, "bench: --pacing: seconds in (0, 3000] expected, got '%s'\n", argv[i]);
                return 2;
            }
        } else if (strcmp(argv[i], "--sil") == 0 && i + 1 < argc) {
            sil_path = argv[++i];
        } else if (strcmp(argv[i], "--whole-runs") == 0 && i + 1 < argc) {
            char *end = NULL;
            long r = strtol(argv[++i], &end, 10);
            if (end == argv[i] || *end != '\0' || r < 0 || r > WHOLE_MAX_RUNS) {
                fprintf(stderr, "bench: --whole-runs: 0 .. %d expected, got '%s'\n", WHOLE_MAX_RUNS, argv[i]);
                return 2;
            }
            whole_runs = (int)r;
        } else if (strcmp(argv[i], "--cycle") == 0 && i + 1 < argc) {
            cycle_path = argv[++i];
        } else if (strcmp(argv[i], "--vehicle") == 0 && i + 1 < argc) {
            vehicle = argv[++i];
        } else if (strcmp(argv[i], "--help") == 0) {
            printf("usage: bench [--json] [--cycle FILE] [--vehicle NAME|FILE] [--sil PATH] [--whole-runs N]\n"
                   "             [--pacing S]\n"
                   "controller step cost (median of %d replays), SIL speed in process (median of %d runs),\n"
                   "and the whole sil process (default: sil beside bench) on every cycle of tables/cycles\n"
                   "and both vehicles, median of N runs (default %d; 0: skip);\n"
                   "--pacing S: timer jitter of a bare loop at the control tick for S seconds instead\n",
                   STEP_REPEATS, SIL_REPEATS, SIL_REPEATS);
            return 0;
        } else {
            fprintf(stderr, "bench: %s: unknown option or missing value (see --help)\n", argv[i]);
            return 2;
        }
    }
    if (vehicle_load(vehicle, &vehicle_store, err, sizeof err) != VEHICLE_LOAD_OK ||
        cycle_load(cycle_path, &cycle_store, err, sizeof err) != CYCLE_OK) {
        fprintf(stderr, "bench: %s\n", err);
        return 2;
    }
    if (pacing_s > 0.0) {
        return pacing(pacing_s, vehicle_store.calib.tick_us, json);
    }
    sil_config_t cfg = {
        .calib = &vehicle_store.calib,
        .plant = &vehicle_store.plant,
        .vehicle = vehicle,
        .strategy = "curve_i",
        .scenario = SIL_SCENARIO_CYCLE,
        .cycle = &cycle_store,
        .cycle_name = cycle_path,
        .mu = 0.85,
        .soc0 = 0.40,
        .with_bound = true, /* as build/host/sil runs */
    };
    sil_summary_t s;
    double sil_rate[SIL_REPEATS];
    for (int r = 0; r < SIL_REPEATS; r++) {
        recorded_count = 0;
        double t0 = now_s();
        if (sil_run(&cfg, record, NULL, &s, err, sizeof err) != SIL_OK) {
            fprintf(stderr, "bench: %s\n", err);
            return 2;
        }
        sil_rate[r] = s.end_time_s / (now_s() - t0);
    }
    qsort(sil_rate, SIL_REPEATS, sizeof sil_rate[0], cmp_double);

    double ns_per_step[STEP_REPEATS];
    for (int r = 0; r < STEP_REPEATS; r++) {
        brake_ctrl_t st;
        brake_outputs_t out;
        if (brake_ctrl_init(&st, cfg.calib) != BRAKE_OK) {
            fprintf(stderr, "bench: %s: calib: rejected by brake_ctrl_init\n", vehicle);
            return 2;
        }
        double t0 = now_s();
        for (size_t k = 0; k < recorded_count; k++) {
            (void)brake_ctrl_step(&st, &recorded[k], &out);
            sink = out.hyd_pressure_front_kPa;
        }
        ns_per_step[r] = (now_s() - t0) * 1e9 / (double)recorded_count;
    }
    qsort(ns_per_step, STEP_REPEATS, sizeof ns_per_step[0], cmp_double);
    double med_ns = ns_per_step[STEP_REPEATS / 2];

    /* Step cost of every strategy on the same recorded inputs (open loop:
     * the inputs come from the run above, the work per step is what counts). */
    static const uint8_t strategies[] = {CALIB_STRATEGY_CURVE_I, CALIB_STRATEGY_IDEAL_MOTOR_FIRST,
                                         CALIB_STRATEGY_EFFICIENCY};
    double strat_ns[sizeof strategies];
    for (size_t q = 0; q < sizeof strategies; q++) {
        brake_calib_t cal = vehicle_store.calib;
        cal.strategy = strategies[q];
        double ns[STEP_REPEATS];
        for (int r = 0; r < STEP_REPEATS; r++) {
            brake_ctrl_t st;
            brake_outputs_t out;
            if (brake_ctrl_init(&st, &cal) != BRAKE_OK) {
                fprintf(stderr, "bench: %s: calib: strategy %s rejected by brake_ctrl_init\n", vehicle,
                        sil_strategy_name(strategies[q]));
                return 2;
            }
            double t0 = now_s();
            for (size_t k = 0; k < recorded_count; k++) {
                (void)brake_ctrl_step(&st, &recorded[k], &out);
                sink = out.hyd_pressure_front_kPa;
            }
            ns[r] = (now_s() - t0) * 1e9 / (double)recorded_count;
        }
        qsort(ns, STEP_REPEATS, sizeof ns[0], cmp_double);
        strat_ns[q] = ns[STEP_REPEATS / 2];
    }
    double med_rate = sil_rate[SIL_REPEATS / 2];
    if (json) {
        printf("{\"cycle\": \"%s\", \"steps\": %zu, \"step_ns_median\": %.2f, \"step_ns_min\": %.2f, "
               "\"step_ns_max\": %.2f, \"sil_speed_median\": %.2f, \"sil_speed_min\": %.2f, "
               "\"sil_speed_max\": %.2f, \"step_ns_median_by_strategy\": {\"curve_i\": %.2f, "
               "\"ideal_motor_first\": %.2f, \"efficiency\": %.2f}",
               cycle_path, recorded_count, med_ns, ns_per_step[0], ns_per_step[STEP_REPEATS - 1], med_rate,
               sil_rate[0], sil_rate[SIL_REPEATS - 1], strat_ns[0], strat_ns[1], strat_ns[2]);
    } else {
        printf("bench on %s (%zu controller ticks)\n", cycle_path, recorded_count);
        printf("| measure | median | min | max |\n|---|---|---|---|\n");
        printf("| brake_ctrl_step (ns/step, %d replays) | %.1f | %.1f | %.1f |\n", STEP_REPEATS, med_ns,
               ns_per_step[0], ns_per_step[STEP_REPEATS - 1]);
        printf("| SIL speed in this process, with the bound (simulated s / wall s, %d runs) | %.1f | %.1f | %.1f |\n",
               SIL_REPEATS, med_rate,
               sil_rate[0], sil_rate[SIL_REPEATS - 1]);
        for (size_t q = 0; q < sizeof strategies; q++) {
            printf("| brake_ctrl_step, strategy %s (ns/step, median of %d replays) | %.1f | | |\n",
                   sil_strategy_name(strategies[q]), STEP_REPEATS, strat_ns[q]);
        }
    }
    int rc = 0;
    if (whole_runs > 0) {
        char root_dir[VEHICLE_LOAD_PATH_LEN];
        if (vehicle_load_root(root_dir, sizeof root_dir) != VEHICLE_LOAD_OK) {
            snprintf(root_dir, sizeof root_dir, ".");
        }
        fflush(stdout);
        rc = whole_process(sil_path, root_dir, whole_runs, json);
    }
    if (json) {
        printf("}\n");
    }
    return rc;
}
