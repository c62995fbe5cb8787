/* SPDX-License-Identifier: MIT */
/*
 * The drive-cycle reader (host_sim/cycle.c) on files written here: columns
 * found by header name with a BOM, blanks and extra columns; speed_kmh
 * converted; grade_pct interpolated like the speed and held outside the
 * trace; more samples than the old fixed limit (growth on the heap, freed
 * again: run under ASan too); the duration bound of --max-time; errors
 * naming file, line and field.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cycle.h"
#include "unity.h"

static char path[64];
static cycle_t cyc;
static char err[512];

void setUp(void)
{
    snprintf(path, sizeof path, "/tmp/test_cycle_%ld.csv", (long)getpid());
    err[0] = '\0';
}

void tearDown(void)
{
    cycle_free(&cyc);
    (void)unlink(path);
}

static void write_file(const char *text)
{
    FILE *f = fopen(path, "w");
    TEST_ASSERT_NOT_NULL(f);
    fputs(text, f);
    fclose(f);
}

static void test_cycle_load_bom_blanks_extra_columns_reads_by_name(void)
{
    write_file("\xEF\xBB\xBFnote, speed_kmh ,time_s,grade_pct\r\na, 36 , 0 ,2\r\nb,72,10, -4\r\n\r\n");
    TEST_ASSERT_EQUAL_INT(CYCLE_OK, cycle_load(path, &cyc, err, sizeof err));
    TEST_ASSERT_EQUAL_size_t(2, cyc.count);
    TEST_ASSERT_TRUE(cyc.has_grade);
    TEST_ASSERT_EQUAL_DOUBLE(36.0 / 3.6, cyc.speed_mps[0]);
    TEST_ASSERT_EQUAL_DOUBLE(72.0 / 3.6, cyc.speed_mps[1]);
    TEST_ASSERT_EQUAL_DOUBLE(10.0, cyc.time_s[1]);
}

static void test_cycle_grade_pct_interpolated_and_held_outside(void)
{
    write_file("time_s,speed_mps,grade_pct\n0,0,2\n10,5,-4\n20,5,6\n");
    TEST_ASSERT_EQUAL_INT(CYCLE_OK, cycle_load(path, &cyc, err, sizeof err));
    TEST_ASSERT_EQUAL_DOUBLE(2.0, cycle_grade_pct(&cyc, -1.0));
    TEST_ASSERT_EQUAL_DOUBLE(2.0, cycle_grade_pct(&cyc, 0.0));
    TEST_ASSERT_EQUAL_DOUBLE(-1.0, cycle_grade_pct(&cyc, 5.0));  /* halfway from 2 to -4 */
    TEST_ASSERT_EQUAL_DOUBLE(-4.0, cycle_grade_pct(&cyc, 10.0));
    TEST_ASSERT_EQUAL_DOUBLE(1.0, cycle_grade_pct(&cyc, 15.0));
    TEST_ASSERT_EQUAL_DOUBLE(6.0, cycle_grade_pct(&cyc, 99.0));
}

/* The cursor variants give cycle_target's and cycle_grade_pct's answers
 * bit for bit, walking forward by less than a sample, by several samples,
 * backwards, and outside the trace. */
static void test_cycle_target_at_any_walk_same_as_bisection(void)
{
    write_file("time_s,speed_kmh,grade_pct\n0,0,0\n1,3.6,1\n2.5,7.2,-2\n3,7.2,0\n7,0,4\n8,10,4\n");
    TEST_ASSERT_EQUAL_INT(CYCLE_OK, cycle_load(path, &cyc, err, sizeof err));
    const double times[] = {-1.0, 0.0, 0.001, 0.5, 0.999, 1.0, 1.2, 2.5, 2.9, 6.99, 7.0, 7.5, 8.0, 9.0,
                            0.2, 3.0, 2.0, 7.9, 0.0, 1.5};
    size_t cur = 0u;
    size_t grade_cur = 0u;
    for (size_t i = 0; i < sizeof times / sizeof times[0]; i++) {
        double v0 = 0.0, a0 = 0.0, v1 = -1.0, a1 = -1.0;
        cycle_target(&cyc, times[i], &v0, &a0);
        cycle_target_at(&cyc, times[i], &cur, &v1, &a1);
        TEST_ASSERT_EQUAL_MEMORY(&v0, &v1, sizeof v0);
        TEST_ASSERT_EQUAL_MEMORY(&a0, &a1, sizeof a0);
        const double g0 = cycle_grade_pct(&cyc, times[i]);
        const double g1 = cycle_grade_pct_at(&cyc, times[i], &grade_cur);
        TEST_ASSERT_EQUAL_MEMORY(&g0, &g1, sizeof g0);
    }
    /* A 5 ms walk over the whole trace. */
    cur = 0u;
    for (int k = -10; k < 1810; k++) {
        const double t = (double)k * 0.005;
        double v0 = 0.0, a0 = 0.0, v1 = -1.0, a1 = -1.0;
        cycle_target(&cyc, t, &v0, &a0);
        cycle_target_at(&cyc, t, &cur, &v1, &a1);
        TEST_ASSERT_EQUAL_MEMORY(&v0, &v1, sizeof v0);
        TEST_ASSERT_EQUAL_MEMORY(&a0, &a1, sizeof a0);
    }
}

static void test_cycle_grade_pct_without_column_is_zero(void)
{
    write_file("time_s,speed_mps\n0,0\n10,5\n");
    TEST_ASSERT_EQUAL_INT(CYCLE_OK, cycle_load(path, &cyc, err, sizeof err));
    TEST_ASSERT_FALSE(cyc.has_grade);
    TEST_ASSERT_NULL(cyc.grade_pct);
    TEST_ASSERT_EQUAL_DOUBLE(0.0, cycle_grade_pct(&cyc, 5.0));
}

static void test_cycle_load_many_rows_all_kept_in_order(void)
{
    FILE *f = fopen(path, "w");
    TEST_ASSERT_NOT_NULL(f);
    fputs("time_s,speed_mps\n", f);
    const size_t n = 50000u; /* past the old 8192 and several heap growths */
    for (size_t i = 0; i < n; i++) {
        fprintf(f, "%zu,%zu\n", i, i % 30u);
    }
    fclose(f);
    TEST_ASSERT_EQUAL_INT(CYCLE_OK, cycle_load(path, &cyc, err, sizeof err));
    TEST_ASSERT_EQUAL_size_t(n, cyc.count);
    TEST_ASSERT_EQUAL_DOUBLE((double)(n - 1u), cyc.time_s[n - 1u]);
    TEST_ASSERT_EQUAL_DOUBLE((double)((n - 1u) % 30u), cyc.speed_mps[n - 1u]);
    /* loading again frees the first samples (ASan: no leak) */
    TEST_ASSERT_EQUAL_INT(CYCLE_OK, cycle_load(path, &cyc, err, sizeof err));
    TEST_ASSERT_EQUAL_size_t(n, cyc.count);
}

static void test_cycle_load_longer_than_max_time_bound_rejected_with_line(void)
{
    write_file("time_s,speed_mps\n5,0\n1000005,0\n1000005.5,0\n");
    TEST_ASSERT_EQUAL_INT(CYCLE_ERR_FORMAT, cycle_load(path, &cyc, err, sizeof err));
    char want[128];
    snprintf(want, sizeof want, "%s:4: time_s: the cycle would last", path);
    TEST_ASSERT_EQUAL_INT(0, strncmp(err, want, strlen(want)));
    TEST_ASSERT_EQUAL_size_t(0, cyc.count);   /* an error leaves the cycle empty */
    TEST_ASSERT_NULL(cyc.time_s);
}

static void test_cycle_load_exactly_max_time_bound_accepted(void)
{
    write_file("time_s,speed_mps\n5,0\n1000005,0\n");
    TEST_ASSERT_EQUAL_INT(CYCLE_OK, cycle_load(path, &cyc, err, sizeof err));
}

static void test_cycle_load_bad_grade_named_with_line_and_field(void)
{
    write_file("time_s,speed_mps,grade_pct\n0,0,0\n1,1,50.5\n");
    TEST_ASSERT_EQUAL_INT(CYCLE_ERR_FORMAT, cycle_load(path, &cyc, err, sizeof err));
    char want[128];
    snprintf(want, sizeof want, "%s:3: grade_pct: must be within +-50 (got 50.5)", path);
    TEST_ASSERT_EQUAL_STRING(want, err);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_cycle_load_bom_blanks_extra_columns_reads_by_name);
    RUN_TEST(test_cycle_grade_pct_interpolated_and_held_outside);
    RUN_TEST(test_cycle_target_at_any_walk_same_as_bisection);
    RUN_TEST(test_cycle_grade_pct_without_column_is_zero);
    RUN_TEST(test_cycle_load_many_rows_all_kept_in_order);
    RUN_TEST(test_cycle_load_longer_than_max_time_bound_rejected_with_line);
    RUN_TEST(test_cycle_load_exactly_max_time_bound_accepted);
    RUN_TEST(test_cycle_load_bad_grade_named_with_line_and_field);
    return UNITY_END();
}
