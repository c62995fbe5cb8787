/* SPDX-License-Identifier: MIT */
/*
 * build/host/brake_ecu: the firmware's ECU application (firmware/ecu.h) as a
 * Linux process on hal/linux, talking CAN frames over the LCM lockstep
 * transport or raw SocketCAN on an interface (--link vcan; hal_linux.h). Per plant message for tick k: time = k x tick_us,
 * every received frame to ecu_rx_frame(), ecu_step(), every transmit frame
 * to hal_can_send(), one reply. The calibration comes from --vehicle like
 * the SIL's (host loader; the control path is firmware only). Bad options:
 * one line on stderr, exit status 2.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ecu.h"
#include "hal.h"
#include "hal_linux.h"
#include "sil.h"
#include "vehicle_load.h"

#define EXIT_USAGE 2
#define ERR_LEN 1024
#define WAIT_MS 1000

static const char usage[] =
    "usage: brake_ecu [--link lcm|vcan] (--lcm-url URL | --can-if NAME) --session N [--vehicle NAME|FILE]\n"
    "                 [--strategy S] [--hydraulic M] [--rear-limit L] [--idle-s S]\n"
    "The brake controller as a separate ECU process, lockstep over LCM or SocketCAN\n"
    "(started by sil --link lcm|vcan).\n";

static vehicle_load_t veh;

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
    long long session = -1;
    long long idle_s = 10;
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
        } else if (strcmp(opt, "--session") == 0) {
            if (!parse_ll(val, 0, INT64_MAX, &session)) {
                return fail("--session: not a whole number >= 0");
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
    static ecu_t ecu;
    if (ecu_init(&ecu, &veh.calib) != ECU_OK) {
        return fail("calib: rejected by brake_ctrl_init");
    }
    if (vcan && hal_linux_can_open(can_if, (uint32_t)session) != HAL_OK) {
        snprintf(err, sizeof err, "--can-if: cannot open SocketCAN interface '%.40s'", can_if);
        return fail(err);
    }
    if (!vcan && hal_linux_lcm_open(url, (int64_t)session) != HAL_OK) {
        snprintf(err, sizeof err, "--lcm-url: cannot open LCM at '%.200s'", url);
        return fail(err);
    }
    long long idle_ms = 0;
    unsigned long long ticks = 0;
    int status = 0;
    for (;;) {
        int64_t tick = 0;
        const int rc = vcan ? hal_linux_can_wait(WAIT_MS, &tick) : hal_linux_lcm_wait(WAIT_MS, &tick);
        if (rc == HAL_LINUX_END) {
            break;
        }
        if (rc == HAL_ERR_EMPTY) {
            idle_ms += WAIT_MS;
            if (idle_ms >= idle_s * 1000) {
                fprintf(stderr, "brake_ecu: no plant frames for %lld s, exiting\n", idle_s);
                status = 1;
                break;
            }
            continue;
        }
        if (rc != HAL_OK) {
            fprintf(stderr, "brake_ecu: %s receive failed\n", link);
            status = 1;
            break;
        }
        idle_ms = 0;
        const uint32_t now_us = (uint32_t)((uint64_t)tick * veh.calib.tick_us);
        hal_linux_set_time_us(now_us);
        hal_can_frame_t f;
        while (hal_can_receive(&f) == HAL_OK) {
            (void)ecu_rx_frame(&ecu, &f, hal_time_now_us());
        }
        brake_outputs_t out;
        hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
        (void)ecu_step(&ecu, now_us, &out, tx);
        for (unsigned i = 0; i < CAN_MSGS_TX_COUNT; i++) {
            (void)hal_can_send(&tx[i]);
        }
        hal_brake_lamp_set(out.brake_lamp_on);
        hal_watchdog_kick();
        if ((vcan ? hal_linux_can_publish(tick) : hal_linux_lcm_publish(tick)) != HAL_OK) {
            fprintf(stderr, "brake_ecu: %s publish failed\n", link);
            status = 1;
            break;
        }
        ticks++;
    }
    const can_msgs_e2e_counters_t *c = &ecu.counters;
    fprintf(stderr,
            "brake_ecu: %llu ticks; rx errors: crc %u, counter %u, dlc %u, timeouts %u, unknown ids %u\n", ticks,
            (unsigned)c->crc_errors, (unsigned)c->counter_errors, (unsigned)c->dlc_errors, (unsigned)c->timeouts,
            (unsigned)c->unknown_ids);
    if (vcan) {
        hal_linux_can_close();
    } else {
        hal_linux_lcm_close();
    }
    return status;
}
