/* SPDX-License-Identifier: MIT */
/*
 * Drive-cycle speed traces: loads and validates a drive-cycle CSV once
 * before a SIL run and gives the target speed and acceleration (and the
 * road grade, when the cycle has it) by linear interpolation at any time,
 * for the cycle driver and the plant every tick.
 *
 * The CSV: a header naming the columns, then one row per sample. Columns
 * time_s (strictly increasing) and speed_mps or speed_kmh (>= 0) are
 * required, grade_pct (road grade in percent, + uphill, within
 * +-CYCLE_GRADE_MAX_PCT) is used when present, any other column is
 * ignored (its values are not read). A UTF-8 byte order mark, CRLF line
 * ends, blanks around fields and trailing empty lines are accepted. The
 * samples live on the heap (host side only), up to CYCLE_MAX_POINTS; the
 * cycle may last at most CYCLE_DURATION_MAX_S, the bound of sil --max-time.
 */
#ifndef CYCLE_H
#define CYCLE_H

#include <stdbool.h>
#include <stddef.h>

#define CYCLE_OK 0
#define CYCLE_ERR_IO (-1)
#define CYCLE_ERR_FORMAT (-2)
#define CYCLE_ERR_NOMEM (-3)

#define CYCLE_DURATION_MAX_S 1.0e6    /* = the --max-time bound (sil.c): last minus first time_s */
#define CYCLE_MAX_POINTS 10000000u    /* 1e6 s at 10 Hz; the longest standard cycle has 1875 rows */
#define CYCLE_GRADE_MAX_PCT 50.0      /* = the --grade-pct bound (sil.c) */
#define CYCLE_KMH_PER_MPS 3.6

typedef struct {
    size_t count;
    size_t cap;          /* allocated samples */
    bool has_grade;      /* the file had a grade_pct column */
    double *time_s;      /* [count], strictly increasing */
    double *speed_mps;   /* [count], finite, >= 0 */
    double *grade_pct;   /* [count] when has_grade, else NULL */
} cycle_t;

/* Parse path into *c (zero-initialised or from an earlier cycle_load: its
 * samples are freed). On error returns a negative CYCLE_ERR_* and writes
 * `FILE:LINE: field: problem` into err; *c is then empty. */
int cycle_load(const char *path, cycle_t *c, char *err, size_t err_len);

/* Free the samples; *c is empty afterwards. */
void cycle_free(cycle_t *c);

/* Target speed (m/s) and its slope (m/s^2) at time_s; held constant (slope
 * 0) outside the trace. */
void cycle_target(const cycle_t *c, double time_s, double *speed_mps, double *accel_mps2);

/* cycle_target with *cursor (0 at first) kept between calls: the same
 * answer, found at once when time_s moves forward by less than a sample. */
void cycle_target_at(const cycle_t *c, double time_s, size_t *cursor, double *speed_mps, double *accel_mps2);

/* Road grade (%) at time_s, interpolated as the speed, held outside the
 * trace; 0 for a cycle without grade_pct. */
double cycle_grade_pct(const cycle_t *c, double time_s);

/* cycle_grade_pct with a cursor, as cycle_target_at. */
double cycle_grade_pct_at(const cycle_t *c, double time_s, size_t *cursor);

/* Distance (m, >= 0) the target speed of cycle_target covers from from_s to
 * to_s (>= from_s; 0 otherwise): the exact integral of the interpolated trace. */
double cycle_distance_m(const cycle_t *c, double from_s, double to_s);

#endif /* CYCLE_H */
