/* SPDX-License-Identifier: MIT */
/*
 * build/host/bench: (1) controller step cost: the brake_inputs_t of a UDDS
 * closed-loop run are recorded, then replayed through brake_ctrl_step() in a
 * tight loop, 15 times; median (min, max) ns per step. (2) SIL speed on the
 * same cycle: simulated seconds per wall second, median of 5 runs.
 * Prints a small table, or JSON with --json. --pacing S instead measures the
 * machine's own timer jitter for the real-time link mode (tools/link_bench.py):
 * S seconds of a bare periodic loop at the calibration's tick (clock_nanosleep
 * TIMER_ABSTIME on CLOCK_MONOTONIC, as sil and brake_ecu --timing realtime
 * use), wake-up lateness p50/p99/max and the periods woken later than half a
 * tick (the margin each direction of the real-time link has).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cycle.h"
#include "sil.h"
#include "vehicle_load.h"

#define BENCH_MAX_TICKS 600000u   /* 50 min of 5 ms ticks; UDDS needs 273 800 */
#define STEP_REPEATS 15
#define SIL_REPEATS 5
#define ERR_LEN 1024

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
        } else if (strcmp(argv[i], "--cycle") == 0 && i + 1 < argc) {
            cycle_path = argv[++i];
        } else if (strcmp(argv[i], "--vehicle") == 0 && i + 1 < argc) {
            vehicle = argv[++i];
        } else if (strcmp(argv[i], "--help") == 0) {
            printf("usage: bench [--json] [--cycle FILE] [--vehicle NAME|FILE] [--pacing S]\n"
                   "controller step cost (median of %d replays) and SIL speed (median of %d runs);\n"
                   "--pacing S: timer jitter of a bare loop at the control tick for S seconds instead\n",
                   STEP_REPEATS, SIL_REPEATS);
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
               "\"ideal_motor_first\": %.2f, \"efficiency\": %.2f}}\n",
               cycle_path, recorded_count, med_ns, ns_per_step[0], ns_per_step[STEP_REPEATS - 1], med_rate,
               sil_rate[0], sil_rate[SIL_REPEATS - 1], strat_ns[0], strat_ns[1], strat_ns[2]);
    } else {
        printf("bench on %s (%zu controller ticks)\n", cycle_path, recorded_count);
        printf("| measure | median | min | max |\n|---|---|---|---|\n");
        printf("| brake_ctrl_step (ns/step, %d replays) | %.1f | %.1f | %.1f |\n", STEP_REPEATS, med_ns,
               ns_per_step[0], ns_per_step[STEP_REPEATS - 1]);
        printf("| SIL speed (simulated s / wall s, %d runs) | %.1f | %.1f | %.1f |\n", SIL_REPEATS, med_rate,
               sil_rate[0], sil_rate[SIL_REPEATS - 1]);
        for (size_t q = 0; q < sizeof strategies; q++) {
            printf("| brake_ctrl_step, strategy %s (ns/step, median of %d replays) | %.1f | | |\n",
                   sil_strategy_name(strategies[q]), STEP_REPEATS, strat_ns[q]);
        }
    }
    return 0;
}
