/* SPDX-License-Identifier: MIT */
/*
 * build/host/brake_ecu: the firmware's application loop (firmware/app/app.h,
 * the same one as the VCU image's) as a Linux process on hal/linux, talking
 * CAN frames over LCM or raw SocketCAN on an interface (--link vcan). This
 * file is that board's start-up (hal/hal_host.h): options, the
 * calibration, the transport, the timing and the trace; the ticks are the
 * Linux HAL's. Lockstep (default): per plant message for tick k, time =
 * k x tick_us, one application tick, one reply. Real time (--timing
 * realtime): the ECU's own periodic tick at tick_us on CLOCK_MONOTONIC,
 * starting half a period after the first plant frames; each period it takes
 * whatever frames arrived, steps at hal_time_now_us() and sends its frames
 * tagged with the newest plant tick it took. It keeps running without plant
 * frames (the timeouts of firmware/ecu.h fire) until --idle-s. --trace-csv
 * records every step (ECU_TRACE_HEADER; ecu_trace.h writes it from a thread
 * of its own). The calibration comes from --vehicle
 * like the SIL's (host loader; the control path is firmware only). Bad
 * options: one line on stderr, exit status 2.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <signal.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "app.h"
#include "ecu_trace.h"
#include "keyfile.h"
#include "hal.h"
#include "hal_host.h"
#include "rt_sched.h"
#include "sil.h"
#include "vehicle_load.h"

#define EXIT_USAGE 2
#define ERR_LEN 1024
#define PATH_LEN 4096

static const char usage[] =
    "usage: brake_ecu [--link lcm|vcan] (--lcm-url URL | --can-if NAME) --session N [--vehicle NAME|FILE]\n"
    "                 [--strategy S] [--hydraulic M] [--rear-limit L] [--idle-s S]\n"
    "                 [--timing lockstep|realtime] [--rt-priority N] [--cpu K] [--trace-csv FILE]\n"
    "                 [--key-file K --freshness-file F] [--xcp-udp HOST:PORT]\n"
    "The brake controller as a separate ECU process over LCM or SocketCAN (started by\n"
    "sil --link lcm|vcan). Lockstep: one step per plant tick at tick x tick_us. Real time: its own\n"
    "periodic loop at tick_us on the monotonic clock, stepping with or without plant frames.\n"
    "  --idle-s S       exit (status 1) after S s without plant frames (default 10)\n"
    "  --rt-priority N  real time: SCHED_FIFO at priority N (1..99, default 80) with the memory\n"
    "                   locked; 0: neither. What the system refuses is named on stderr and the\n"
    "                   ECU runs on without it\n"
    "  --cpu K          real time: run on CPU K only (default: any)\n"
    "  --key-file K     authenticate every frame both ways with the SecOC keys of K\n"
    "  --freshness-file F  with --key-file: the senders' freshness reservation, kept across runs\n"
    "                   (created if missing, locked while the ECU runs; docs/SECURITY.md);\n"
    "                   a missing or malformed K or F: one line, exit 2\n"
    "  --xcp-udp HOST:PORT  serve a calibration tool (XCP on UDP, e.g. 127.0.0.1:5555): the controller\n"
    "                   runs on a RAM working copy of the calibration the tool may change (each change\n"
    "                   checked as a whole first), DAQ on the control tick; A2L: build/host/brake_ecu.a2l\n"
    "  --trace-csv FILE every step: ECU time, plant tick, error counters, timeout mask, commanded\n"
    "                   forces and actuator requests, written by a thread of its own (no I/O in\n"
    "                   the control loop) into FILE.tmp within milliseconds, renamed to FILE when\n"
    "                   the ECU ends (end of run, --idle-s, SIGTERM or SIGINT) with every row in it\n";

static vehicle_load_t veh;
static volatile sig_atomic_t stop_signal;

/* The GET_ID answer: the A2L's name (tools/gen_a2l.py, build/host/brake_ecu.a2l). */
static const char ecu_a2l_name[] = "brake_ecu";

typedef struct {
    app_t app;
    bool started;
    uint32_t first_us;               /* ECU clock of the first step */
    unsigned long long steps;
    uint32_t ok_frames[CAN_MSGS_RX_COUNT]; /* each received message's accepted frames at the last step */
} run_t;

/* File scope and external linkage: its name is the A2L's symbol for every
 * calibration and measurement address (the application is its first
 * member); a static one would be renamed by the link-time optimiser
 * (ecu_run.lto_priv.0) and the A2L generator would not find it. */
run_t ecu_run;
_Static_assert(offsetof(run_t, app) == 0u, "the A2L's addresses start at ecu_run.app");

static void on_signal(int sig)
{
    stop_signal = sig;
}

static bool stop_asked(void)
{
    return stop_signal != 0;
}

/* hal_tick_done's hook, after each application tick and before its reply
 * (tagged plant_tick) goes out: counts the step and writes its trace row. */
static void on_tick(void *user, int64_t plant_tick, uint32_t new_ticks)
{
    run_t *r = user;
    const app_t *a = &r->app;
    if (!r->started) {
        r->started = true;
        r->first_us = a->now_us;
    }
    r->steps++;
    /* Messages that got a valid frame this step (bit CAN_MSGS_RX_*): what a
     * message's timeout is timed from. */
    unsigned rx_ok_mask = 0u;
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        if (a->ecu.rx[i].ok_frames != r->ok_frames[i]) {
            rx_ok_mask |= 1u << i;
            r->ok_frames[i] = a->ecu.rx[i].ok_frames;
        }
    }
    const can_msgs_e2e_counters_t *c = &a->ecu.counters;
    const brake_outputs_t *out = &a->out;
    const ecu_trace_row_t row = {
        .ecu_time_us = (uint32_t)(a->now_us - r->first_us),
        .plant_tick = plant_tick,
        .plant_ticks_new = new_ticks,
        .rx_frames = (uint32_t)a->rx_frames,
        .timeout_mask = (uint32_t)c->timeout_mask,
        .crc_errors = (uint32_t)c->crc_errors,
        .counter_errors = (uint32_t)c->counter_errors,
        .dlc_errors = (uint32_t)c->dlc_errors,
        .timeouts = (uint32_t)c->timeouts,
        .unknown_ids = (uint32_t)c->unknown_ids,
        .mode = (uint32_t)out->mode,
        .force_N = {out->force_demand_N, out->force_regen_front_N, out->force_regen_rear_N, out->force_hyd_front_N,
                    out->force_hyd_rear_N},
        .motor_torque_mNm = {out->motor_torque_front_mNm, out->motor_torque_rear_mNm},
        .hyd_pressure_kPa = {out->hyd_pressure_front_kPa, out->hyd_pressure_rear_kPa},
        .hyd_push_through = out->hyd_push_through ? 1u : 0u,
        .rx_ok_mask = rx_ok_mask,
    };
    ecu_trace_push(&row); /* no I/O here: the trace writer thread formats it */
}

/* The exit status for why the loop ended, with its one line on stderr. */
static int run_status(long long idle_s)
{
    switch (hal_host_stop_reason()) {
    case HAL_HOST_STOP_IDLE:
        fprintf(stderr, "brake_ecu: no plant frames for %lld s, exiting\n", idle_s);
        return 1;
    case HAL_HOST_STOP_RX:
        fprintf(stderr, "brake_ecu: receive failed\n");
        return 1;
    case HAL_HOST_STOP_TX:
        fprintf(stderr, "brake_ecu: publish failed\n");
        return 1;
    default:
        return 0;
    }
}

static int fail(const char *msg)
{
    fprintf(stderr, "brake_ecu: %s\n", msg);
    return EXIT_USAGE;
}

static bool parse_ll(const char *s, long long lo, long long hi, long long *out)
{
    char *end = NULL;
    errno = 0;
    long long v = strtoll(s, &end, 10);
    if (end == s || *end != '\0' || errno != 0 || v < lo || v > hi) {
        return false;
    }
    *out = v;
    return true;
}

int main(int argc, char **argv)
{
    const char *url = NULL;
    const char *link = "lcm";
    const char *can_if = NULL;
    const char *vehicle = "ma2020";
    const char *strategy = NULL;
    const char *hydraulic = NULL;
    const char *rear_limit = NULL;
    const char *timing = "lockstep";
    const char *trace_path = NULL;
    const char *key_file = NULL;
    const char *fv_path = NULL;
    const char *xcp_udp = NULL;
    long long session = -1;
    long long idle_s = 10;
    long long rt_priority = RT_SCHED_PRIO_DEFAULT;
    long long cpu = RT_SCHED_NO_CPU;
    char err[ERR_LEN];
    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i];
        if (strcmp(opt, "--help") == 0) {
            fputs(usage, stdout);
            return 0;
        }
        if (i + 1 >= argc) {
            snprintf(err, sizeof err, "%.80s: needs a value (see --help)", opt);
            return fail(err);
        }
        const char *val = argv[++i];
        if (strcmp(opt, "--lcm-url") == 0) {
            url = val;
        } else if (strcmp(opt, "--link") == 0) {
            link = val;
        } else if (strcmp(opt, "--can-if") == 0) {
            can_if = val;
        } else if (strcmp(opt, "--vehicle") == 0) {
            vehicle = val;
        } else if (strcmp(opt, "--strategy") == 0) {
            strategy = val;
        } else if (strcmp(opt, "--hydraulic") == 0) {
            hydraulic = val;
        } else if (strcmp(opt, "--rear-limit") == 0) {
            rear_limit = val;
        } else if (strcmp(opt, "--timing") == 0) {
            timing = val;
        } else if (strcmp(opt, "--trace-csv") == 0) {
            trace_path = val;
        } else if (strcmp(opt, "--key-file") == 0) {
            key_file = val;
        } else if (strcmp(opt, "--freshness-file") == 0) {
            fv_path = val;
        } else if (strcmp(opt, "--xcp-udp") == 0) {
            xcp_udp = val;
        } else if (strcmp(opt, "--session") == 0) {
            if (!parse_ll(val, 0, INT64_MAX, &session)) {
                return fail("--session: not a whole number >= 0");
            }
        } else if (strcmp(opt, "--rt-priority") == 0) {
            if (!parse_ll(val, 0, RT_SCHED_PRIO_MAX, &rt_priority)) {
                return fail("--rt-priority: not a whole number in 0..99");
            }
        } else if (strcmp(opt, "--cpu") == 0) {
            if (!parse_ll(val, 0, RT_SCHED_CPU_MAX, &cpu)) {
                return fail("--cpu: not a whole number in 0..1023");
            }
        } else if (strcmp(opt, "--idle-s") == 0) {
            if (!parse_ll(val, 1, 3600, &idle_s)) {
                return fail("--idle-s: not a whole number in 1..3600");
            }
        } else {
            snprintf(err, sizeof err, "%.80s: unknown option (see --help)", opt);
            return fail(err);
        }
    }
    const bool vcan = strcmp(link, "vcan") == 0;
    if (!vcan && strcmp(link, "lcm") != 0) {
        return fail("--link: unknown link (known: lcm, vcan)");
    }
    const bool realtime = strcmp(timing, "realtime") == 0;
    if (!realtime && strcmp(timing, "lockstep") != 0) {
        snprintf(err, sizeof err, "--timing: unknown timing '%.40s' (known: lockstep, realtime)", timing);
        return fail(err);
    }
    if (vcan && (can_if == NULL || session < 0 || session > UINT32_MAX)) {
        return fail("--can-if: --link vcan needs --can-if and --session (0..4294967295)");
    }
    if (!vcan && (url == NULL || session < 0)) {
        return fail("--lcm-url: --lcm-url and --session are required");
    }
    if (vehicle_load(vehicle, &veh, err, sizeof err) != VEHICLE_LOAD_OK) {
        return fail(err);
    }
    if (strategy != NULL) {
        const int id = sil_strategy_id(strategy);
        if (id < 0) {
            snprintf(err, sizeof err, "--strategy: unknown strategy '%.40s' (known: %s)", strategy, SIL_STRATEGY_NAMES);
            return fail(err);
        }
        veh.calib.strategy = (uint8_t)id;
    }
    if (hydraulic != NULL) {
        if (strcmp(hydraulic, "fixed") != 0 && strcmp(hydraulic, "independent") != 0) {
            return fail("--hydraulic: unknown mode (known: fixed, independent)");
        }
        veh.calib.hyd_mode = strcmp(hydraulic, "independent") == 0 ? CALIB_HYD_INDEPENDENT : CALIB_HYD_FIXED;
    }
    if (rear_limit != NULL) {
        if (strcmp(rear_limit, "curve-i") != 0 && strcmp(rear_limit, "r13h") != 0) {
            return fail("--rear-limit: unknown limit (known: curve-i, r13h)");
        }
        veh.calib.rear_limit = strcmp(rear_limit, "r13h") == 0 ? CALIB_REAR_LIMIT_R13H : CALIB_REAR_LIMIT_CURVE_I;
    }
    if (strategy != NULL || hydraulic != NULL || rear_limit != NULL) {
        vehicle_load_reseal(&veh);
    }
    run_t *const run_p = &ecu_run;
    if (app_init(&run_p->app, &veh.calib) != (int)BRAKE_OK) {
        return fail("calib: rejected (CRC or brake_ctrl_init)");
    }
    if (key_file == NULL && fv_path != NULL) {
        return fail("--freshness-file: needs --key-file");
    }
    static keyfile_keys_t keys;
    if (key_file != NULL) {
        char why[ERR_LEN];
        if (keyfile_load(key_file, &keys, why, sizeof why) != KEYFILE_OK) {
            snprintf(err, sizeof err, "--key-file: %.1000s", why);
            return fail(err);
        }
        if (fv_path == NULL) {
            memset(&keys, 0, sizeof keys);
            return fail("--freshness-file: needed with --key-file (the senders' freshness, kept across runs)");
        }
        if (hal_host_fv_file_open(fv_path, why, sizeof why) != HAL_OK) {
            memset(&keys, 0, sizeof keys);
            snprintf(err, sizeof err, "--freshness-file: %.1000s", why);
            return fail(err);
        }
    }
    if (realtime) {
        /* Before the transport opens: threads it starts (LCM's receive
         * thread) inherit the scheduling, and the pages are locked from here on. */
        char why[ERR_LEN];
        const unsigned granted = rt_sched_setup((int)rt_priority, (int)cpu, why, sizeof why);
        if (why[0] != '\0') {
            fprintf(stderr, "brake_ecu: real time: %s; running without it\n", why);
        }
        hal_host_rt_granted((granted & RT_SCHED_FIFO) != 0u);
    }
    if (vcan && hal_host_open_can(can_if, (uint32_t)session) != HAL_OK) {
        snprintf(err, sizeof err, "--can-if: cannot open SocketCAN interface '%.40s'", can_if);
        return fail(err);
    }
    if (!vcan && hal_host_open_lcm(url, (int64_t)session) != HAL_OK) {
        snprintf(err, sizeof err, "--lcm-url: cannot open LCM at '%.200s'", url);
        return fail(err);
    }
    if (xcp_udp != NULL) {
        /* HOST:PORT: the last colon splits them. */
        char host[64];
        const char *colon = strrchr(xcp_udp, ':');
        long long port = 0;
        if (colon == NULL || (size_t)(colon - xcp_udp) >= sizeof host || !parse_ll(colon + 1, 1, 65535, &port)) {
            hal_host_close();
            return fail("--xcp-udp: not HOST:PORT (an IPv4 address and a port 1..65535)");
        }
        memcpy(host, xcp_udp, (size_t)(colon - xcp_udp));
        host[colon - xcp_udp] = '\0';
        if (hal_host_open_xcp_udp(host, (uint16_t)port, err, sizeof err) != HAL_OK) {
            hal_host_close();
            return fail(err);
        }
        if (app_xcp_start(&run_p->app, ecu_a2l_name, (uint32_t)(sizeof ecu_a2l_name - 1u)) != (int)BRAKE_OK) {
            hal_host_close();
            return fail("--xcp-udp: the calibration tool's pages or regions could not be set up");
        }
    }
    if (key_file != NULL) {
        /* Authentication starts once the transport is open: its first
         * synchronisation request goes out now. */
        const int rc = app_secoc_start(&run_p->app, keys.rx, keys.tx);
        memset(&keys, 0, sizeof keys);
        if (rc != (int)BRAKE_OK) {
            hal_host_close();
            return fail(rc == (int)BRAKE_ERR_IO ? "--freshness-file: the reservation cannot be stored"
                                                : "--key-file: the keys were refused");
        }
    }
    if (trace_path != NULL && ecu_trace_open(trace_path, !realtime, err, sizeof err) != ECU_TRACE_OK) {
        hal_host_close();
        return fail(err);
    }
    (void)hal_host_timing_set(realtime, (uint32_t)idle_s); /* idle_s checked above: 1..3600 */
    hal_host_tick_hook_set(on_tick, run_p);
    hal_host_stop_query_set(stop_asked);
    /* No SA_RESTART: a signal ends the sleep or the wait, and the loop ends cleanly. */
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    (void)sigemptyset(&sa.sa_mask);
    (void)sigaction(SIGTERM, &sa, NULL);
    (void)sigaction(SIGINT, &sa, NULL);

    (void)app_run(&run_p->app); /* ends with the reason in hal_host_stop_reason() */
    int status = run_status(idle_s);
    const can_msgs_e2e_counters_t *c = &run_p->app.ecu.counters;
    fprintf(stderr,
            "brake_ecu: %llu %s; rx errors: crc %u, counter %u, dlc %u, timeouts %u, unknown ids %u\n", run_p->steps,
            realtime ? "periods" : "ticks", (unsigned)c->crc_errors, (unsigned)c->counter_errors,
            (unsigned)c->dlc_errors, (unsigned)c->timeouts, (unsigned)c->unknown_ids);
    if (run_p->app.ecu.secoc.enabled) {
        fprintf(stderr, "brake_ecu: authenticated; frames dropped unauthenticated %u\n",
                (unsigned)run_p->app.ecu.secoc.auth_errors);
    }
    if (realtime) {
        hal_host_rt_stats_t rs;
        hal_host_rt_stats(&rs);
        fprintf(stderr,
                "brake_ecu: real time%s: %llu periods ended after their deadline, %llu began a period or more "
                "late; worst end %llu us after its period began%s\n",
                rs.fifo ? " (SCHED_FIFO)" : "", (unsigned long long)rs.deadline_misses,
                (unsigned long long)rs.overruns, (unsigned long long)rs.worst_end_us,
                stop_signal != 0 ? "; stopped by a signal" : "");
    }
    if (ecu_trace_close(err, sizeof err) != ECU_TRACE_OK) {
        fprintf(stderr, "brake_ecu: %s\n", err);
        status = 1;
    }
    hal_host_close();
    return status;
}
