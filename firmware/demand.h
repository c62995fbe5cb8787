/* SPDX-License-Identifier: MIT */
/*
 * Driver braking demand of one sensor: turns the master-cylinder pressure or
 * a brake pedal travel into a braking strength z and the total braking force
 * z G the controller has to produce. The demand vote (vote.c) calls it for
 * each of its three sources once per tick; demand_compute follows
 * calib->demand_source alone.
 */
#ifndef DEMAND_H
#define DEMAND_H

#include <stdint.h>

#include "brake_err.h"
#include "brake_calib.h"

/* Flags (demand_t.flags) */
#define DEMAND_SATURATED (1u << 0) /* input above the table's last breakpoint */

typedef struct {
    int32_t z_q15;          /* braking strength, 0 .. FXP_Q15_ONE */
    int32_t force_N;        /* total braking force demanded, z * weight_N, >= 0 */
    uint32_t flags;         /* DEMAND_* */
} demand_t;

/* Look up z from the selected sensor's table (clamped at both ends, then to
 * [0, 1.0] Q15) and form force_N = round(z * weight_N), saturating. Inputs in
 * kPa or permille; below the first breakpoint is the released pedal and is
 * not flagged. Returns BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_DEMAND_SOURCE (then
 * *out is zero demand). */
int demand_compute(const brake_calib_t *calib, int32_t master_cyl_pressure_kPa,
                   int32_t brake_pedal_permille, demand_t *out);

/* As demand_compute, from the sensor source (CALIB_DEMAND_SRC_*) instead of
 * calib->demand_source (the diagnostics compare both sensors). */
int demand_compute_source(const brake_calib_t *calib, uint8_t source, int32_t master_cyl_pressure_kPa,
                          int32_t brake_pedal_permille, demand_t *out);

#endif /* DEMAND_H */
