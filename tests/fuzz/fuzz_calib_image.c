/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target: arbitrary bytes as a calibration image (the `.cal` text
 * tools/gen_tables.py --image writes) through the host's parser,
 * vehicle_load_image_stream() (host_sim/vehicle_load.h), fed from memory.
 * Built with clang -fsanitize=fuzzer,address,undefined.
 *
 * Invariants for ANY input, abort() on violation:
 * - the parser returns VEHICLE_LOAD_OK or a negative VEHICLE_LOAD_ERR_*,
 *   and on error a one-line message that names the image;
 * - an image it accepts passes brake_ctrl_init, and the controller then runs
 *   a braking stop on it (pedal ramp at a fixed speed, one wheel sliding)
 *   with pressures in 0..hyd_pressure_max_kPa and no sanitizer report.
 */
#define _GNU_SOURCE
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "brake_ctrl.h"
#include "vehicle_load.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define SHOWN "fuzz.cal"
#define STOP_TICKS 40u

static void check(bool ok, int line, const char *what)
{
    if (!ok) {
        fprintf(stderr, "fuzz_calib_image.c:%d: invariant violated: %s\n", line, what);
        abort();
    }
}
#define CHECK(cond) check((cond), __LINE__, #cond)

static void run_stop(const brake_calib_t *c)
{
    static brake_ctrl_t st;
    CHECK(brake_ctrl_init(&st, c) == BRAKE_OK);
    brake_inputs_t in;
    memset(&in, 0, sizeof in);
    in.motor_speed_front_rpm = 3000;
    in.motor_speed_rear_rpm = 3000;
    in.motor_regen_avail_front_mNm = 90000;
    in.motor_regen_avail_rear_mNm = 90000;
    in.bms_charge_power_limit_W = 60000;
    in.bms_charge_current_limit_mA = 150000;
    in.bms_pack_voltage_mV = 350000;
    in.bms_soc_permille = 500;
    uint32_t now_us = 0u;
    for (uint32_t k = 0u; k < STOP_TICKS; k++) {
        in.now_us = now_us;
        in.brake_pedal_permille = (int32_t)(k * 1000u / STOP_TICKS);
        in.brake_pedal_b_permille = in.brake_pedal_permille;
        in.master_cyl_pressure_kPa = (int32_t)(k * 16000u / STOP_TICKS);
        for (unsigned w = 0u; w < BRAKE_WHEELS; w++) {
            in.wheel_speed_mradps[w] = 80000;
        }
        in.wheel_speed_mradps[BRAKE_WHEEL_RL] = (k > STOP_TICKS / 2u) ? 20000 : 80000;
        in.accel_long_mmps2 = -(int32_t)(k * 200u);
        brake_outputs_t out;
        CHECK(brake_ctrl_step(&st, &in, &out) == BRAKE_OK);
        CHECK(out.hyd_pressure_front_kPa >= 0 && out.hyd_pressure_front_kPa <= c->hyd_pressure_max_kPa);
        CHECK(out.hyd_pressure_rear_kPa >= 0 && out.hyd_pressure_rear_kPa <= c->hyd_pressure_max_kPa);
        /* the tick as calibrated; a huge tick_us wraps the clock, which the HAL's does too */
        now_us += c->tick_us;
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0u) {
        return 0; /* fmemopen needs a non-empty buffer; the empty image is in the unit tests */
    }
    FILE *f = fmemopen((void *)(uintptr_t)data, size, "r");
    if (f == NULL) {
        return 0;
    }
    static vehicle_load_t v;
    char err[512];
    err[0] = '\0';
    const int rc = vehicle_load_image_stream(f, SHOWN, &v, err, sizeof err);
    fclose(f);
    CHECK(rc == VEHICLE_LOAD_OK || rc == VEHICLE_LOAD_ERR_FORMAT || rc == VEHICLE_LOAD_ERR_REJECTED);
    if (rc != VEHICLE_LOAD_OK) {
        CHECK(strncmp(err, SHOWN, strlen(SHOWN)) == 0);
        CHECK(strchr(err, '\n') == NULL);
        return 0;
    }
    run_stop(&v.calib);
    return 0;
}
