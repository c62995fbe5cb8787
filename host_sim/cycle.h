/* SPDX-License-Identifier: MIT */
/*
 * Drive-cycle speed traces: loads and validates a `time_s,speed_mps` CSV
 * once before a SIL run and gives the target speed and acceleration by
 * linear interpolation at any time, for the cycle driver every tick.
 */
#ifndef CYCLE_H
#define CYCLE_H

#include <stddef.h>

#define CYCLE_OK 0
#define CYCLE_ERR_IO (-1)
#define CYCLE_ERR_FORMAT (-2)

#define CYCLE_MAX_POINTS 8192   /* longest standard cycle has 1875 rows */
#define CYCLE_LINE_MAX 256      /* characters per row incl. newline */
#define CYCLE_HEADER "time_s,speed_mps"

typedef struct {
    size_t count;
    double time_s[CYCLE_MAX_POINTS];    /* strictly increasing */
    double speed_mps[CYCLE_MAX_POINTS]; /* finite, >= 0 */
} cycle_t;

/* Parse path into *c (large: give it static storage). On error returns a
 * negative CYCLE_ERR_* and writes `FILE:LINE: field: problem` into err. */
int cycle_load(const char *path, cycle_t *c, char *err, size_t err_len);

/* Target speed (m/s) and its slope (m/s^2) at time_s; held constant (slope
 * 0) outside the trace. */
void cycle_target(const cycle_t *c, double time_s, double *speed_mps, double *accel_mps2);

/* Distance (m, >= 0) the target speed of cycle_target covers from from_s to
 * to_s (>= from_s; 0 otherwise): the exact integral of the interpolated trace. */
double cycle_distance_m(const cycle_t *c, double from_s, double to_s);

#endif /* CYCLE_H */
