/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L /* getline */
#include "cycle.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define COL_NONE (-1)
#define FIELDS_MAX 64              /* columns of a cycle file */
#define UTF8_BOM "\xEF\xBB\xBF"

/* All of s (blanks already trimmed) as a finite double. */
static bool parse_number(const char *s, double *out)
{
    char *end = NULL;
    if (*s == '\0') {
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

static bool is_blank(char ch)
{
    return ch == ' ' || ch == '\t';
}

static void strip_eol(char *s)
{
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == '\n' || s[n - 1] == '\r')) {
        s[--n] = '\0';
    }
}

/* Split line in place at commas into at most max fields with the blanks
 * around each removed; the number of fields, or max + 1 when there are more. */
static size_t split_fields(char *line, char **fields, size_t max)
{
    size_t n = 0;
    char *p = line;
    for (;;) {
        char *comma = strchr(p, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        if (n == max) {
            return max + 1u;
        }
        while (is_blank(*p)) {
            p++;
        }
        size_t len = strlen(p);
        while (len > 0 && is_blank(p[len - 1])) {
            p[--len] = '\0';
        }
        fields[n++] = p;
        if (comma == NULL) {
            return n;
        }
        p = comma + 1;
    }
}

typedef struct {
    int time;
    int speed;
    bool speed_kmh;
    int grade;
    size_t n;            /* fields per row */
} columns_t;

static int parse_header(const char *path, char *line, columns_t *col, char *err, size_t err_len)
{
    char *fields[FIELDS_MAX];
    char copy[128];
    snprintf(copy, sizeof copy, "%s", line);
    const size_t n = split_fields(line, fields, FIELDS_MAX);
    if (n > FIELDS_MAX) {
        snprintf(err, err_len, "%s:1: header: more than %d columns", path, FIELDS_MAX);
        return CYCLE_ERR_FORMAT;
    }
    *col = (columns_t){.time = COL_NONE, .speed = COL_NONE, .grade = COL_NONE, .n = n};
    for (size_t i = 0; i < n; i++) {
        int *slot = NULL;
        if (strcmp(fields[i], "time_s") == 0) {
            slot = &col->time;
        } else if (strcmp(fields[i], "speed_mps") == 0 || strcmp(fields[i], "speed_kmh") == 0) {
            slot = &col->speed;
            col->speed_kmh = strcmp(fields[i], "speed_kmh") == 0;
        } else if (strcmp(fields[i], "grade_pct") == 0) {
            slot = &col->grade;
        } else {
            continue; /* another column: ignored */
        }
        if (*slot != COL_NONE) {
            snprintf(err, err_len, "%s:1: %s: column given twice (speed_mps and speed_kmh count as one)", path,
                     fields[i]);
            return CYCLE_ERR_FORMAT;
        }
        *slot = (int)i;
    }
    if (col->time == COL_NONE || col->speed == COL_NONE) {
        snprintf(err, err_len, "%s:1: %s: header has no such column (expected time_s and speed_mps or speed_kmh, "
                 "optional grade_pct; got '%.60s')", path, col->time == COL_NONE ? "time_s" : "speed_mps", copy);
        return CYCLE_ERR_FORMAT;
    }
    return CYCLE_OK;
}

static int grow(cycle_t *c)
{
    size_t cap = c->cap == 0u ? 1024u : 2u * c->cap;
    if (cap > CYCLE_MAX_POINTS) {
        cap = CYCLE_MAX_POINTS;
    }
    double *arrays[3] = {c->time_s, c->speed_mps, c->grade_pct};
    const size_t used = c->has_grade ? 3u : 2u;
    for (size_t k = 0; k < used; k++) {
        double *p = realloc(arrays[k], cap * sizeof *p);
        if (p == NULL) {
            return CYCLE_ERR_NOMEM;
        }
        arrays[k] = p;
        if (k == 0u) {
            c->time_s = p;
        } else if (k == 1u) {
            c->speed_mps = p;
        } else {
            c->grade_pct = p;
        }
    }
    c->cap = cap;
    return CYCLE_OK;
}

void cycle_free(cycle_t *c)
{
    free(c->time_s);
    free(c->speed_mps);
    free(c->grade_pct);
    *c = (cycle_t){0};
}

/* One data row into the next sample; CYCLE_OK or an error in err. */
static int parse_row(const char *path, unsigned long lineno, char *line, const columns_t *col, cycle_t *c,
                     char *err, size_t err_len)
{
    char *fields[FIELDS_MAX];
    const size_t n = split_fields(line, fields, FIELDS_MAX);
    if (n != col->n) {
        snprintf(err, err_len, "%s:%lu: row: expected %zu comma-separated fields (as the header), got %s%zu", path,
                 lineno, col->n, n > FIELDS_MAX ? "more than " : "", n > FIELDS_MAX ? (size_t)FIELDS_MAX : n);
        return CYCLE_ERR_FORMAT;
    }
    const char *speed_name = col->speed_kmh ? "speed_kmh" : "speed_mps";
    double t = 0.0;
    double v = 0.0;
    double g = 0.0;
    if (!parse_number(fields[col->time], &t)) {
        snprintf(err, err_len, "%s:%lu: time_s: not a finite number ('%.40s')", path, lineno, fields[col->time]);
        return CYCLE_ERR_FORMAT;
    }
    if (!parse_number(fields[col->speed], &v)) {
        snprintf(err, err_len, "%s:%lu: %s: not a finite number ('%.40s')", path, lineno, speed_name,
                 fields[col->speed]);
        return CYCLE_ERR_FORMAT;
    }
    if (col->grade != COL_NONE && !parse_number(fields[col->grade], &g)) {
        snprintf(err, err_len, "%s:%lu: grade_pct: not a finite number ('%.40s')", path, lineno, fields[col->grade]);
        return CYCLE_ERR_FORMAT;
    }
    if (c->count > 0 && !(t > c->time_s[c->count - 1])) {
        snprintf(err, err_len, "%s:%lu: time_s: not strictly increasing (%g after %g)", path, lineno, t,
                 c->time_s[c->count - 1]);
        return CYCLE_ERR_FORMAT;
    }
    if (c->count > 0 && t - c->time_s[0] > CYCLE_DURATION_MAX_S) {
        snprintf(err, err_len, "%s:%lu: time_s: the cycle would last %g s, longer than %g s (the --max-time bound)",
                 path, lineno, t - c->time_s[0], CYCLE_DURATION_MAX_S);
        return CYCLE_ERR_FORMAT;
    }
    if (v < 0.0) {
        snprintf(err, err_len, "%s:%lu: %s: negative (%g)", path, lineno, speed_name, v);
        return CYCLE_ERR_FORMAT;
    }
    if (!(fabs(g) <= CYCLE_GRADE_MAX_PCT)) {
        snprintf(err, err_len, "%s:%lu: grade_pct: must be within +-%g (got %g)", path, lineno, CYCLE_GRADE_MAX_PCT, g);
        return CYCLE_ERR_FORMAT;
    }
    if (c->count >= CYCLE_MAX_POINTS) {
        snprintf(err, err_len, "%s:%lu: row: more than %u samples", path, lineno, CYCLE_MAX_POINTS);
        return CYCLE_ERR_FORMAT;
    }
    if (c->count == c->cap && grow(c) != CYCLE_OK) {
        snprintf(err, err_len, "%s:%lu: row: out of memory for %zu samples", path, lineno, c->count + 1u);
        return CYCLE_ERR_NOMEM;
    }
    c->time_s[c->count] = t;
    c->speed_mps[c->count] = col->speed_kmh ? v / CYCLE_KMH_PER_MPS : v;
    if (c->has_grade) {
        c->grade_pct[c->count] = g;
    }
    c->count++;
    return CYCLE_OK;
}

static bool blank_line(const char *s)
{
    while (is_blank(*s)) {
        s++;
    }
    return *s == '\0';
}

int cycle_load(const char *path, cycle_t *c, char *err, size_t err_len)
{
    cycle_free(c);
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        snprintf(err, err_len, "%s: cycle: cannot open (%s)", path, strerror(errno));
        return CYCLE_ERR_IO;
    }
    char *line = NULL;
    size_t line_cap = 0;
    unsigned long lineno = 0;
    unsigned long blank_at = 0;
    int rc = CYCLE_OK;
    columns_t col = {0};
    while (rc == CYCLE_OK && getline(&line, &line_cap, f) >= 0) {
        lineno++;
        strip_eol(line);
        char *text = line;
        if (lineno == 1) {
            if (strncmp(text, UTF8_BOM, strlen(UTF8_BOM)) == 0) {
                text += strlen(UTF8_BOM);
            }
            rc = parse_header(path, text, &col, err, err_len);
            c->has_grade = col.grade != COL_NONE;
            continue;
        }
        if (blank_line(text)) {
            if (blank_at == 0) {
                blank_at = lineno; /* allowed only as trailing lines */
            }
            continue;
        }
        if (blank_at != 0) {
            snprintf(err, err_len, "%s:%lu: row: empty line inside the data", path, blank_at);
            rc = CYCLE_ERR_FORMAT;
            break;
        }
        rc = parse_row(path, lineno, text, &col, c, err, err_len);
    }
    free(line);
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
    if (rc != CYCLE_OK) {
        cycle_free(c);
    }
    return rc;
}

/* The segment [lo, hi] of the trace holding time_s (count >= 2, inside). */
/* The segment [lo, hi = lo + 1] holding time_s (time_s[0] < time_s <
 * time_s[count - 1]), the one bisection finds: the times rise strictly, so
 * it is the only lo with time_s[lo] <= time_s < time_s[lo + 1]. *cursor (or
 * NULL) is the last answer: a caller that walks forward in time finds its
 * segment there or in the next one without the bisection. */
static void segment(const cycle_t *c, double time_s, size_t *cursor, size_t *lo_out, size_t *hi_out)
{
    if (cursor != NULL) {
        for (size_t lo = *cursor; lo < *cursor + 2u && lo + 1u < c->count; lo++) {
            if (c->time_s[lo] <= time_s && time_s < c->time_s[lo + 1u]) {
                *cursor = lo;
                *lo_out = lo;
                *hi_out = lo + 1u;
                return;
            }
        }
    }
    size_t lo = 0;
    size_t hi = c->count - 1;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (c->time_s[mid] <= time_s) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    *lo_out = lo;
    *hi_out = hi;
    if (cursor != NULL) {
        *cursor = lo;
    }
}

double cycle_grade_pct(const cycle_t *c, double time_s)
{
    return cycle_grade_pct_at(c, time_s, NULL);
}

double cycle_grade_pct_at(const cycle_t *c, double time_s, size_t *cursor)
{
    const size_t n = c->count;
    if (!c->has_grade || n == 0) {
        return 0.0;
    }
    if (time_s <= c->time_s[0] || n == 1) {
        return c->grade_pct[0];
    }
    if (time_s >= c->time_s[n - 1]) {
        return c->grade_pct[n - 1];
    }
    size_t lo = 0;
    size_t hi = 0;
    segment(c, time_s, cursor, &lo, &hi);
    const double w = (time_s - c->time_s[lo]) / (c->time_s[hi] - c->time_s[lo]);
    return c->grade_pct[lo] + w * (c->grade_pct[hi] - c->grade_pct[lo]);
}

void cycle_target(const cycle_t *c, double time_s, double *speed_mps, double *accel_mps2)
{
    cycle_target_at(c, time_s, NULL, speed_mps, accel_mps2);
}

void cycle_target_at(const cycle_t *c, double time_s, size_t *cursor, double *speed_mps, double *accel_mps2)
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
    size_t hi = 0;
    segment(c, time_s, cursor, &lo, &hi);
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
