/* SPDX-License-Identifier: MIT */
#include "cycle.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static bool parse_number(const char *s, double *out)
{
    char *end = NULL;
    if (*s == '\0' || *s == ' ' || *s == '\t') {
        return false;
    }
    errno = 0;
    double x = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(x)) {
        return false;
    }
    *out = x;
    return true;
}

static void strip_eol(char *s)
{
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == '\n' || s[n - 1] == '\r')) {
        s[--n] = '\0';
    }
}

int cycle_load(const char *path, cycle_t *c, char *err, size_t err_len)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        snprintf(err, err_len, "%s: cycle: cannot open (%s)", path, strerror(errno));
        return CYCLE_ERR_IO;
    }
    char line[CYCLE_LINE_MAX];
    unsigned long lineno = 0;
    unsigned long blank_line = 0;
    int rc = CYCLE_OK;
    c->count = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        lineno++;
        if (strchr(line, '\n') == NULL && !feof(f)) {
            snprintf(err, err_len, "%s:%lu: row: line longer than %d characters", path, lineno, CYCLE_LINE_MAX - 2);
            rc = CYCLE_ERR_FORMAT;
            break;
        }
        strip_eol(line);
        if (lineno == 1) {
            if (strcmp(line, CYCLE_HEADER) != 0) {
                snprintf(err, err_len, "%s:1: header: expected '%s', got '%.60s'", path, CYCLE_HEADER, line);
                rc = CYCLE_ERR_FORMAT;
                break;
            }
            continue;
        }
        if (line[0] == '\0') {
            if (blank_line == 0) {
                blank_line = lineno; /* allowed only as trailing lines */
            }
            continue;
        }
        if (blank_line != 0) {
            snprintf(err, err_len, "%s:%lu: row: empty line inside the data", path, blank_line);
            rc = CYCLE_ERR_FORMAT;
            break;
        }
        char *comma = strchr(line, ',');
        if (comma == NULL || strchr(comma + 1, ',') != NULL) {
            snprintf(err, err_len, "%s:%lu: row: expected 2 comma-separated fields", path, lineno);
            rc = CYCLE_ERR_FORMAT;
            break;
        }
        *comma = '\0';
        double t = 0.0;
        double v = 0.0;
        if (!parse_number(line, &t)) {
            snprintf(err, err_len, "%s:%lu: time_s: not a finite number ('%.40s')", path, lineno, line);
            rc = CYCLE_ERR_FORMAT;
            break;
        }
        if (!parse_number(comma + 1, &v)) {
            snprintf(err, err_len, "%s:%lu: speed_mps: not a finite number ('%.40s')", path, lineno, comma + 1);
            rc = CYCLE_ERR_FORMAT;
            break;
        }
        if (c->count > 0 && !(t > c->time_s[c->count - 1])) {
            snprintf(err, err_len, "%s:%lu: time_s: not strictly increasing (%g after %g)", path, lineno, t,
                     c->time_s[c->count - 1]);
            rc = CYCLE_ERR_FORMAT;
            break;
        }
        if (v < 0.0) {
            snprintf(err, err_len, "%s:%lu: speed_mps: negative (%g)", path, lineno, v);
            rc = CYCLE_ERR_FORMAT;
            break;
        }
        if (c->count >= CYCLE_MAX_POINTS) {
            snprintf(err, err_len, "%s:%lu: row: more than %d samples", path, lineno, CYCLE_MAX_POINTS);
            rc = CYCLE_ERR_FORMAT;
            break;
        }
        c->time_s[c->count] = t;
        c->speed_mps[c->count] = v;
        c->count++;
    }
    if (rc == CYCLE_OK && ferror(f)) {
        snprintf(err, err_len, "%s: cycle: read error", path);
        rc = CYCLE_ERR_IO;
    }
    if (rc == CYCLE_OK && lineno == 0) {
        snprintf(err, err_len, "%s:1: header: file is empty", path);
        rc = CYCLE_ERR_FORMAT;
    }
    if (rc == CYCLE_OK && c->count < 2) {
        snprintf(err, err_len, "%s:%lu: row: need at least 2 samples, got %zu", path, lineno, c->count);
        rc = CYCLE_ERR_FORMAT;
    }
    fclose(f);
    return rc;
}

void cycle_target(const cycle_t *c, double time_s, double *speed_mps, double *accel_mps2)
{
    size_t n = c->count;
    if (n == 0) {
        *speed_mps = 0.0;
        *accel_mps2 = 0.0;
        return;
    }
    if (time_s <= c->time_s[0] || n == 1) {
        *speed_mps = c->speed_mps[0];
        *accel_mps2 = 0.0;
        return;
    }
    if (time_s >= c->time_s[n - 1]) {
        *speed_mps = c->speed_mps[n - 1];
        *accel_mps2 = 0.0;
        return;
    }
    size_t lo = 0;
    size_t hi = n - 1;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (c->time_s[mid] <= time_s) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    double span = c->time_s[hi] - c->time_s[lo];
    double slope = (c->speed_mps[hi] - c->speed_mps[lo]) / span;
    *speed_mps = c->speed_mps[lo] + slope * (time_s - c->time_s[lo]);
    *accel_mps2 = slope;
}

double cycle_distance_m(const cycle_t *c, double from_s, double to_s)
{
    if (c->count == 0 || !(to_s > from_s)) {
        return 0.0;
    }
    /* Breakpoints of the piecewise-linear target inside (from_s, to_s), with
     * the ends: the trapezoid rule is exact between them (outside the trace
     * the speed is held, also linear). */
    double d = 0.0;
    double t_prev = from_s;
    double v_prev = 0.0;
    double a_unused = 0.0;
    cycle_target(c, from_s, &v_prev, &a_unused);
    for (size_t i = 0; i <= c->count; i++) {
        double t = i < c->count ? c->time_s[i] : to_s;
        if (t <= t_prev) {
            continue;
        }
        if (t > to_s) {
            t = to_s;
        }
        double v = 0.0;
        cycle_target(c, t, &v, &a_unused);
        d += 0.5 * (v_prev + v) * (t - t_prev);
        t_prev = t;
        v_prev = v;
        if (t >= to_s) {
            break;
        }
    }
    return d;
}
