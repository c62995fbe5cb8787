/* SPDX-License-Identifier: MIT */
#include "../fakes/calib_fixture.h"
#include "distrib.h"
#include "fxp.h"
#include "unity.h"

static brake_calib_t cal;

/* Worked examples use F = 10000 N, s = 0.6 (19661) and beta_b = 0.75:
 * F_RI = floor(10000 * (32768 - 19661) / 32768) = floor(3999.9) = 3999,
 * F_FI = 10000 - 3999 = 6001. */
#define F_N 10000
#define S_Q15 19661
#define BETA CALIB_FIXTURE_BETA_B_q15

void setUp(void)
{
    cal = calib_fixture_ma2020();
}
void tearDown(void) {}

static void assert_split(const distrib_t *d, int32_t reg1, int32_t reg2, int32_t hyf, int32_t hyr,
                         uint8_t case_id)
{
    TEST_ASSERT_EQUAL_INT32(reg1, d->reg_front_N);
    TEST_ASSERT_EQUAL_INT32(reg2, d->reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(hyf, d->hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(hyr, d->hyd_rear_N);
    TEST_ASSERT_EQUAL_UINT8(case_id, d->case_id);
}

static void test_distrib_split_curve_i_targets_floor_rear(void)
{
    distrib_t d;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(F_N, S_Q15, 0, 0, BETA, &d));
    TEST_ASSERT_EQUAL_INT32(6001, d.curve_i_front_N);
    TEST_ASSERT_EQUAL_INT32(3999, d.curve_i_rear_N);
}

static void test_distrib_split_case1_both_motors_strong_point_a_no_hydraulic(void)
{
    distrib_t d;
    /* eqs 9-12: max F_regF 7000 >= F_FI 6001 -> F_reg1 = 6001, F_hyF = 0;
     * max F_regR 5000 >= F_RI 3999 -> F_reg2 = 3999, F_hyR = 0 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(F_N, S_Q15, 7000, 5000, BETA, &d));
    assert_split(&d, 6001, 3999, 0, 0, DISTRIB_CASE_1);
    TEST_ASSERT_FALSE(d.above_curve_i);
}

static void test_distrib_split_case2_1_front_short_point_a(void)
{
    distrib_t d;
    /* eq 13: F_hyF = 6001 - 4000 = 2001; eq 14: F_hyR = floor(2001 * 0.25 /
     * 0.75) = floor(667.0) = 667; 5000 + 667 >= 3999, so eq 15: F_reg2 =
     * 3999 - 667 = 3332; F_reg1 = 4000. Front 6001, rear 3999. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(F_N, S_Q15, 4000, 5000, BETA, &d));
    assert_split(&d, 4000, 3332, 2001, 667, DISTRIB_CASE_2_1);
    TEST_ASSERT_FALSE(d.above_curve_i);
}

static void test_distrib_split_case2_2a_rear_short_point_a(void)
{
    distrib_t d;
    /* eqs 13-14 as above give F_hyR 667; 2500 + 667 < 3999, so eq 16: F_reg2
     * = 2500; eq 17: F_hyR = 3999 - 2500 = 1499; eq 18: F_hyF = 1499 * 0.75 /
     * 0.25 = 4497 <= F_FI and 4000 + 4497 >= 6001, so eq 19: F_reg1 = 6001 -
     * 4497 = 1504. Front 6001, rear 3999. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(F_N, S_Q15, 4000, 2500, BETA, &d));
    assert_split(&d, 1504, 2500, 4497, 1499, DISTRIB_CASE_2_2_A);
}

static void test_distrib_split_case2_2b_both_short_point_b_below_curve_i(void)
{
    distrib_t d;
    /* eq 17: F_hyR = 3999 - 1000 = 2999; eq 18: F_hyF = 8997 > F_FI 6001, so
     * eq 20: F_reg1 = 4000, F_reg2 = 1000, rest 5000 at beta_b: F_hyR =
     * floor(5000 * 0.25) = 1250, F_hyF = 3750. Rear 2250 < F_RI 3999. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(F_N, S_Q15, 4000, 1000, BETA, &d));
    assert_split(&d, 4000, 1000, 3750, 1250, DISTRIB_CASE_2_2_B);
    TEST_ASSERT_FALSE(d.above_curve_i);
}

static void test_distrib_split_case1_weak_rear_adds_hydraulic_point_a(void)
{
    distrib_t d;
    /* Front motor covers F_FI but the rear motor (3000) cannot cover F_RI
     * (eq 11 fails): F_hyR = 3999 - 3000 = 999, F_hyF = 2997, F_reg1 = 6001 -
     * 2997 = 3004. Still point A. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(F_N, S_Q15, 9000, 3000, BETA, &d));
    assert_split(&d, 3004, 3000, 2997, 999, DISTRIB_CASE_2_2_A);
}

static void test_distrib_split_case1_very_weak_rear_front_takes_rest(void)
{
    distrib_t d;
    /* F_hyR = 2999 would need F_hyF = 8997 > F_FI: point B, front motor
     * takes 9000 N, rear 1000 N, no hydraulic (front heavy, below curve I). */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(F_N, S_Q15, 9500, 1000, BETA, &d));
    assert_split(&d, 9000, 1000, 0, 0, DISTRIB_CASE_2_2_B);
}

static void test_distrib_split_regen_off_gives_exact_point_c(void)
{
    distrib_t d;
    distrib_t c;
    /* rear floor(10000 * 0.25) = 2500, front 7500 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(F_N, S_Q15, 0, 0, BETA, &d));
    distrib_hydraulic_only(F_N, BETA, &c);
    assert_split(&d, 0, 0, 7500, 2500, DISTRIB_CASE_2_2_B);
    TEST_ASSERT_EQUAL_INT32(c.hyd_front_N, d.hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(c.hyd_rear_N, d.hyd_rear_N);
    for (int32_t f = 0; f <= 13633; f += 11) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_curve_i(&cal, 3277, f, 0, 0, BETA, &d));
        distrib_hydraulic_only(f, BETA, &c);
        TEST_ASSERT_EQUAL_INT32(c.hyd_front_N, d.hyd_front_N);
        TEST_ASSERT_EQUAL_INT32(c.hyd_rear_N, d.hyd_rear_N);
        TEST_ASSERT_EQUAL_INT32(0, d.reg_front_N + d.reg_rear_N);
    }
}

static void test_distrib_split_beta_below_curve_i_flags_infeasible(void)
{
    distrib_t d;
    /* beta_b 0.5 < s 0.6: F_hyF 6001 needs F_hyR 6001 > F_RI 3999; meets the
     * demand at point C and reports it */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(F_N, S_Q15, 0, 0, 16384, &d));
    TEST_ASSERT_EQUAL_UINT8(DISTRIB_CASE_INFEASIBLE, d.case_id);
    TEST_ASSERT_TRUE(d.above_curve_i);
    TEST_ASSERT_EQUAL_INT32(F_N, d.reg_front_N + d.reg_rear_N + d.hyd_front_N + d.hyd_rear_N);
}

static void test_distrib_split_zero_demand_gives_zero(void)
{
    distrib_t d;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(0, S_Q15, 5000, 5000, BETA, &d));
    assert_split(&d, 0, 0, 0, 0, DISTRIB_CASE_ZERO);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_split(-5, S_Q15, 5000, 5000, BETA, &d));
    assert_split(&d, 0, 0, 0, 0, DISTRIB_CASE_ZERO);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, distrib_split(F_N, S_Q15, 1, 1, BETA, NULL));
}

static void test_distrib_curve_i_paper_z010_at_80kmh_pure_regen(void)
{
    distrib_t d;
    /* z = 0.10 (3277), F = 1363 N, s(0.1) = 17121 (0.5225): F_RI =
     * floor(1363 * 15647 / 32768) = 650, F_FI = 713; 840 N per motor at
     * ~4140 rpm covers both: case (1). */
    TEST_ASSERT_EQUAL_INT32(17121, distrib_curve_i_front_share_q15(&cal, 3277));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_curve_i(&cal, 3277, 1363, 840, 840, BETA, &d));
    assert_split(&d, 713, 650, 0, 0, DISTRIB_CASE_1);
}

static void test_distrib_curve_i_paper_z035_at_80kmh_point_b(void)
{
    distrib_t d;
    /* z = 0.35 (11469), F = 4772 N, s = 18964: F_RI = floor(4772 * 13804 /
     * 32768) = 2010, F_FI = 2762; F_hyF = 1922, F_hyR = 640, 840 + 640 <
     * 2010; eq 17: 1170, eq 18: 3510 > 2762, so eq 20: both motors 840 N,
     * rest 3092 N: F_hyR = 773, F_hyF = 2319. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, distrib_curve_i(&cal, 11469, 4772, 840, 840, BETA, &d));
    assert_split(&d, 840, 840, 2319, 773, DISTRIB_CASE_2_2_B);
}

static void test_distrib_hydraulic_only_splits_at_beta(void)
{
    distrib_t d;
    /* 1363 N: rear floor(340.75) = 340, front 1023 */
    distrib_hydraulic_only(1363, BETA, &d);
    assert_split(&d, 0, 0, 1023, 340, DISTRIB_CASE_HYD_ONLY);
    distrib_hydraulic_only(0, BETA, &d);
    assert_split(&d, 0, 0, 0, 0, DISTRIB_CASE_ZERO);
}

static void test_distrib_rear_above_curve_i_tolerance_one_newton(void)
{
    /* z 0.1: s = 17121; total 1363: curve-I rear floor(650.85) = 650 */
    TEST_ASSERT_FALSE(distrib_rear_above_curve_i(3277, 713, 650, &cal));
    TEST_ASSERT_FALSE(distrib_rear_above_curve_i(3277, 712, 651, &cal));
    TEST_ASSERT_TRUE(distrib_rear_above_curve_i(3277, 711, 652, &cal));
    TEST_ASSERT_FALSE(distrib_rear_above_curve_i(3277, 1363, 0, &cal));
    TEST_ASSERT_FALSE(distrib_rear_above_curve_i(3277, 0, 0, &cal));
    TEST_ASSERT_TRUE(distrib_rear_above_curve_i(3277, 0, 2, &cal));
}

static void test_distrib_rear_max_N_matches_checker(void)
{
    const int32_t s = distrib_curve_i_front_share_q15(&cal, 3277);
    for (int32_t front = 0; front <= 5000; front += 3) {
        const int32_t r = distrib_rear_max_N(front, s, DISTRIB_CURVE_I_TOL_N);
        TEST_ASSERT_FALSE(distrib_rear_above_curve_i(3277, front, r, &cal));
        TEST_ASSERT_TRUE(distrib_rear_above_curve_i(3277, front, r + 1, &cal));
    }
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, distrib_rear_max_N(100, 0, 0));
}

static void test_distrib_rear_max_N_zero_tolerance_is_floor_of_curve_i(void)
{
    const int32_t s = distrib_curve_i_front_share_q15(&cal, 3277);
    /* by definition: r <= floor((front + r)(1 - s)) and r + 1 is not */
    for (int32_t front = 0; front <= 5000; front += 7) {
        const int32_t r = distrib_rear_max_N(front, s, 0);
        const int64_t t_ok = (int64_t)front + r;
        const int64_t t_bad = t_ok + 1;
        TEST_ASSERT_TRUE(r <= (int32_t)((t_ok * (FXP_Q15_ONE - s)) >> 15));
        TEST_ASSERT_TRUE(r + 1 > (int32_t)((t_bad * (FXP_Q15_ONE - s)) >> 15));
    }
    /* front 713: rear 651 gives total 1364 and floor(1364 * 15647 / 32768) =
     * floor(651.33) = 651, so allowed; 652 gives floor(651.8) = 651, not */
    TEST_ASSERT_EQUAL_INT32(651, distrib_rear_max_N(713, s, 0));
}

/* Property over a grid: every split sums to the demand, is non-negative,
 * never uses more regen than available and is never above curve I. */
static void test_distrib_curve_i_grid_sum_exact_never_above_curve_i(void)
{
    static const int32_t regs[] = {0, 1, 150, 400, 840, 1300, 1920, 5000};
    const size_t nr = sizeof regs / sizeof regs[0];
    distrib_t d;
    for (int32_t z = 0; z < 22938; z += 331) {
        const int32_t f = fxp_q15_mul_sat(CALIB_FIXTURE_WEIGHT_N, z);
        for (size_t i = 0u; i < nr; i++) {
            for (size_t j = 0u; j < nr; j++) {
                TEST_ASSERT_EQUAL_INT(BRAKE_OK,
                                      distrib_curve_i(&cal, z, f, regs[i], regs[j], BETA, &d));
                TEST_ASSERT_EQUAL_INT32(f, d.reg_front_N + d.reg_rear_N + d.hyd_front_N +
                                               d.hyd_rear_N);
                TEST_ASSERT_TRUE(d.reg_front_N >= 0 && d.reg_rear_N >= 0);
                TEST_ASSERT_TRUE(d.hyd_front_N >= 0 && d.hyd_rear_N >= 0);
                TEST_ASSERT_TRUE(d.reg_front_N <= regs[i] && d.reg_rear_N <= regs[j]);
                TEST_ASSERT_TRUE(d.reg_rear_N + d.hyd_rear_N <= d.curve_i_rear_N);
                TEST_ASSERT_FALSE(d.above_curve_i);
                TEST_ASSERT_FALSE(distrib_rear_above_curve_i(
                    z, d.reg_front_N + d.hyd_front_N, d.reg_rear_N + d.hyd_rear_N, &cal));
            }
        }
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_distrib_split_curve_i_targets_floor_rear);
    RUN_TEST(test_distrib_split_case1_both_motors_strong_point_a_no_hydraulic);
    RUN_TEST(test_distrib_split_case2_1_front_short_point_a);
    RUN_TEST(test_distrib_split_case2_2a_rear_short_point_a);
    RUN_TEST(test_distrib_split_case2_2b_both_short_point_b_below_curve_i);
    RUN_TEST(test_distrib_split_case1_weak_rear_adds_hydraulic_point_a);
    RUN_TEST(test_distrib_split_case1_very_weak_rear_front_takes_rest);
    RUN_TEST(test_distrib_split_regen_off_gives_exact_point_c);
    RUN_TEST(test_distrib_split_beta_below_curve_i_flags_infeasible);
    RUN_TEST(test_distrib_split_zero_demand_gives_zero);
    RUN_TEST(test_distrib_curve_i_paper_z010_at_80kmh_pure_regen);
    RUN_TEST(test_distrib_curve_i_paper_z035_at_80kmh_point_b);
    RUN_TEST(test_distrib_hydraulic_only_splits_at_beta);
    RUN_TEST(test_distrib_rear_above_curve_i_tolerance_one_newton);
    RUN_TEST(test_distrib_rear_max_N_matches_checker);
    RUN_TEST(test_distrib_rear_max_N_zero_tolerance_is_floor_of_curve_i);
    RUN_TEST(test_distrib_curve_i_grid_sum_exact_never_above_curve_i);
    return UNITY_END();
}
