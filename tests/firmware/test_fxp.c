/* SPDX-License-Identifier: MIT */
#include "fxp.h"
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

static void test_fxp_sat_i32_beyond_range_saturates(void)
{
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_sat_i32((int64_t)INT32_MAX + 1));
    TEST_ASSERT_EQUAL_INT32(INT32_MIN, fxp_sat_i32((int64_t)INT32_MIN - 1));
    TEST_ASSERT_EQUAL_INT32(-7, fxp_sat_i32(-7));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_sat_i32(INT64_MAX));
    TEST_ASSERT_EQUAL_INT32(INT32_MIN, fxp_sat_i32(INT64_MIN));
}

static void test_fxp_sat_i16_u16_beyond_range_saturate(void)
{
    TEST_ASSERT_EQUAL_INT16(INT16_MAX, fxp_sat_i16(40000));
    TEST_ASSERT_EQUAL_INT16(INT16_MIN, fxp_sat_i16(-40000));
    TEST_ASSERT_EQUAL_INT16(-123, fxp_sat_i16(-123));
    TEST_ASSERT_EQUAL_UINT16(UINT16_MAX, fxp_sat_u16(70000));
    TEST_ASSERT_EQUAL_UINT16(0u, fxp_sat_u16(-1));
    TEST_ASSERT_EQUAL_UINT16(32768u, fxp_sat_u16(FXP_Q15_ONE));
}

static void test_fxp_clamp_i32_inside_outside_clamps(void)
{
    TEST_ASSERT_EQUAL_INT32(5, fxp_clamp_i32(5, 0, 10));
    TEST_ASSERT_EQUAL_INT32(0, fxp_clamp_i32(-5, 0, 10));
    TEST_ASSERT_EQUAL_INT32(10, fxp_clamp_i32(15, 0, 10));
    TEST_ASSERT_EQUAL_INT32(3, fxp_clamp_i32(15, 3, 1)); /* lo > hi: lo */
    TEST_ASSERT_EQUAL_INT32(2, fxp_min_i32(2, 9));
    TEST_ASSERT_EQUAL_INT32(9, fxp_max_i32(2, 9));
}

static void test_fxp_abs_sat_i32_int32_min_gives_max(void)
{
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_abs_sat_i32(INT32_MIN));
    TEST_ASSERT_EQUAL_INT32(5, fxp_abs_sat_i32(-5));
    TEST_ASSERT_EQUAL_INT32(5, fxp_abs_sat_i32(5));
}

static void test_fxp_q15_mul_sat_half_rounds_away_from_zero(void)
{
    /* 3 * 0.5 = 1.5 -> 2; -3 * 0.5 = -1.5 -> -2; 1 * 0.5 -> 1; 0.25 * 1 -> 0 */
    TEST_ASSERT_EQUAL_INT32(2, fxp_q15_mul_sat(3, FXP_Q15_HALF));
    TEST_ASSERT_EQUAL_INT32(-2, fxp_q15_mul_sat(-3, FXP_Q15_HALF));
    TEST_ASSERT_EQUAL_INT32(-2, fxp_q15_mul_sat(3, -FXP_Q15_HALF));
    TEST_ASSERT_EQUAL_INT32(1, fxp_q15_mul_sat(1, FXP_Q15_HALF));
    TEST_ASSERT_EQUAL_INT32(0, fxp_q15_mul_sat(1, 8192));
    /* just below half: 16383 / 32768 -> 0 */
    TEST_ASSERT_EQUAL_INT32(0, fxp_q15_mul_sat(1, 16383));
    /* z 0.1 (3277) of G 13633 N: 13633 * 3277 / 32768 = 1363.38 -> 1363 */
    TEST_ASSERT_EQUAL_INT32(1363, fxp_q15_mul_sat(13633, 3277));
}

static void test_fxp_q15_mul_sat_overflow_saturates(void)
{
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_q15_mul_sat(INT32_MAX, FXP_Q15_ONE));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_q15_mul_sat(INT32_MAX, 2 * FXP_Q15_ONE));
    TEST_ASSERT_EQUAL_INT32(INT32_MIN, fxp_q15_mul_sat(INT32_MIN, FXP_Q15_ONE));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_q15_mul_sat(INT32_MIN, -FXP_Q15_ONE));
    TEST_ASSERT_EQUAL_INT32(INT32_MIN, fxp_q15_mul_sat(INT32_MAX, -2 * FXP_Q15_ONE));
}

static void test_fxp_div_round_sat_half_rounds_away_from_zero(void)
{
    TEST_ASSERT_EQUAL_INT32(3, fxp_div_round_sat(5, 2));   /* 2.5 */
    TEST_ASSERT_EQUAL_INT32(-3, fxp_div_round_sat(-5, 2)); /* -2.5 */
    TEST_ASSERT_EQUAL_INT32(-3, fxp_div_round_sat(5, -2));
    TEST_ASSERT_EQUAL_INT32(3, fxp_div_round_sat(-5, -2));
    TEST_ASSERT_EQUAL_INT32(1, fxp_div_round_sat(4, 3));   /* 1.33 */
    TEST_ASSERT_EQUAL_INT32(2, fxp_div_round_sat(5, 3));   /* 1.67 */
    TEST_ASSERT_EQUAL_INT32(2, fxp_div_round_sat(7, 3));   /* 2.33 */
    TEST_ASSERT_EQUAL_INT32(0, fxp_div_round_sat(1, 3));
    TEST_ASSERT_EQUAL_INT32(1073741824, fxp_div_round_sat(INT32_MAX, 2)); /* .5 up */
    TEST_ASSERT_EQUAL_INT32(-1073741824, fxp_div_round_sat(INT32_MIN, 2));
}

static void test_fxp_div_round_sat_zero_divisor_returns_named_saturation(void)
{
    TEST_ASSERT_EQUAL_INT32(FXP_DIV0_POS, fxp_div_round_sat(1, 0));
    TEST_ASSERT_EQUAL_INT32(FXP_DIV0_NEG, fxp_div_round_sat(-1, 0));
    TEST_ASSERT_EQUAL_INT32(0, fxp_div_round_sat(0, 0));
    TEST_ASSERT_EQUAL_INT32(FXP_DIV0_POS, fxp_div64_round_sat(5, 0));
    TEST_ASSERT_EQUAL_INT32(FXP_DIV0_NEG, fxp_div64_round_sat(-5, 0));
    TEST_ASSERT_EQUAL_INT32(0, fxp_div64_round_sat(0, 0));
}

static void test_fxp_div_round_sat_int32_min_by_minus_one_saturates(void)
{
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_div_round_sat(INT32_MIN, -1));
    TEST_ASSERT_EQUAL_INT32(INT32_MIN, fxp_div_round_sat(INT32_MIN, 1));
}

static void test_fxp_div64_round_sat_large_operands_round_and_saturate(void)
{
    TEST_ASSERT_EQUAL_INT32(3, fxp_div64_round_sat(5000000000000LL, 2000000000000LL)); /* 2.5 */
    TEST_ASSERT_EQUAL_INT32(-3, fxp_div64_round_sat(-5000000000000LL, 2000000000000LL));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_div64_round_sat(INT64_MAX, 1));
    TEST_ASSERT_EQUAL_INT32(INT32_MIN, fxp_div64_round_sat(INT64_MIN, 1));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_div64_round_sat(INT64_MIN, -1));
    TEST_ASSERT_EQUAL_INT32(1, fxp_div64_round_sat(INT64_MIN, INT64_MIN));
}

static void test_fxp_muldiv_round_sat_wide_product_rounds(void)
{
    /* 1e6 * 1e6 / 1e3 = 1e9, the product exceeds int32 */
    TEST_ASSERT_EQUAL_INT32(1000000000, fxp_muldiv_round_sat(1000000, 1000000, 1000));
    /* 3 * 5 / 2 = 7.5 -> 8; -7.5 -> -8 */
    TEST_ASSERT_EQUAL_INT32(8, fxp_muldiv_round_sat(3, 5, 2));
    TEST_ASSERT_EQUAL_INT32(-8, fxp_muldiv_round_sat(-3, 5, 2));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_muldiv_round_sat(INT32_MAX, INT32_MAX, 1));
    TEST_ASSERT_EQUAL_INT32(FXP_DIV0_NEG, fxp_muldiv_round_sat(-3, 5, 0));
}

static void test_fxp_lerp_i32_between_rounds_step_half_up(void)
{
    TEST_ASSERT_EQUAL_INT32(1, fxp_lerp_i32(0, 2, 0, 1, 1));  /* 0.5 -> 1 */
    TEST_ASSERT_EQUAL_INT32(0, fxp_lerp_i32(0, 2, 1, 0, 1));  /* step 0.5 -> 1 down */
    TEST_ASSERT_EQUAL_INT32(-1, fxp_lerp_i32(0, 2, 0, -1, 1));
    TEST_ASSERT_EQUAL_INT32(33, fxp_lerp_i32(0, 3, 0, 100, 1)); /* 33.3 */
    TEST_ASSERT_EQUAL_INT32(67, fxp_lerp_i32(0, 3, 0, 100, 2)); /* 66.7 */
    TEST_ASSERT_EQUAL_INT32(150, fxp_lerp_i32(-10, 10, 100, 200, 0));
}

static void test_fxp_lerp_i32_outside_clamps_to_ends(void)
{
    TEST_ASSERT_EQUAL_INT32(100, fxp_lerp_i32(0, 10, 100, 200, -5));
    TEST_ASSERT_EQUAL_INT32(200, fxp_lerp_i32(0, 10, 100, 200, 50));
    TEST_ASSERT_EQUAL_INT32(100, fxp_lerp_i32(10, 10, 100, 200, 10)); /* empty segment */
}

static void test_fxp_lerp_i32_full_range_no_overflow(void)
{
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_lerp_i32(INT32_MIN, INT32_MAX, INT32_MIN, INT32_MAX,
                                                    INT32_MAX));
    /* midpoint of the full range: x = -1 of 2^32 - 1 span */
    const int32_t mid = fxp_lerp_i32(INT32_MIN, INT32_MAX, INT32_MIN, INT32_MAX, 0);
    TEST_ASSERT_INT32_WITHIN(1, 0, mid);
    TEST_ASSERT_EQUAL_INT32(INT32_MIN,
                            fxp_lerp_i32(INT32_MIN, INT32_MAX, INT32_MAX, INT32_MIN, INT32_MAX));
}

static const int32_t xs_i32[4] = {0, 100, 200, 400};
static const int32_t ys_i32[4] = {1000, 2000, 2000, -2000};

static void test_fxp_interp1d_i32_at_breakpoints_exact(void)
{
    for (size_t i = 0u; i < 4u; i++) {
        TEST_ASSERT_EQUAL_INT32(ys_i32[i], fxp_interp1d_i32(xs_i32, ys_i32, 4u, xs_i32[i]));
    }
}

static void test_fxp_interp1d_i32_between_interpolates(void)
{
    TEST_ASSERT_EQUAL_INT32(1500, fxp_interp1d_i32(xs_i32, ys_i32, 4u, 50));
    TEST_ASSERT_EQUAL_INT32(1010, fxp_interp1d_i32(xs_i32, ys_i32, 4u, 1));
    TEST_ASSERT_EQUAL_INT32(2000, fxp_interp1d_i32(xs_i32, ys_i32, 4u, 150));
    TEST_ASSERT_EQUAL_INT32(0, fxp_interp1d_i32(xs_i32, ys_i32, 4u, 300));
    TEST_ASSERT_EQUAL_INT32(-20, fxp_interp1d_i32(xs_i32, ys_i32, 4u, 301));
}

static void test_fxp_interp1d_i32_beyond_ends_clamps(void)
{
    TEST_ASSERT_EQUAL_INT32(1000, fxp_interp1d_i32(xs_i32, ys_i32, 4u, -100));
    TEST_ASSERT_EQUAL_INT32(1000, fxp_interp1d_i32(xs_i32, ys_i32, 4u, INT32_MIN));
    TEST_ASSERT_EQUAL_INT32(-2000, fxp_interp1d_i32(xs_i32, ys_i32, 4u, 401));
    TEST_ASSERT_EQUAL_INT32(-2000, fxp_interp1d_i32(xs_i32, ys_i32, 4u, INT32_MAX));
}

static void test_fxp_interp1d_i32_short_tables_degenerate(void)
{
    TEST_ASSERT_EQUAL_INT32(0, fxp_interp1d_i32(xs_i32, ys_i32, 0u, 50));
    TEST_ASSERT_EQUAL_INT32(1000, fxp_interp1d_i32(xs_i32, ys_i32, 1u, 50));
}

static void test_fxp_interp1d_u16_between_and_ends(void)
{
    static const uint16_t x[3] = {0u, 16384u, 32768u};
    static const uint16_t y[3] = {16384u, 20000u, 24000u};
    TEST_ASSERT_EQUAL_INT32(16384, fxp_interp1d_u16(x, y, 3u, 0));
    TEST_ASSERT_EQUAL_INT32(18192, fxp_interp1d_u16(x, y, 3u, 8192));
    TEST_ASSERT_EQUAL_INT32(20000, fxp_interp1d_u16(x, y, 3u, 16384));
    TEST_ASSERT_EQUAL_INT32(24000, fxp_interp1d_u16(x, y, 3u, 40000));
    TEST_ASSERT_EQUAL_INT32(16384, fxp_interp1d_u16(x, y, 3u, -1));
}

static void test_fxp_interp1d_i32_u16_between_and_ends(void)
{
    static const int32_t x[3] = {100, 1100, 10100};
    static const uint16_t y[3] = {0u, 3277u, 32768u};
    TEST_ASSERT_EQUAL_INT32(0, fxp_interp1d_i32_u16(x, y, 3u, 0));
    TEST_ASSERT_EQUAL_INT32(1639, fxp_interp1d_i32_u16(x, y, 3u, 600)); /* 1638.5 -> 1639 */
    TEST_ASSERT_EQUAL_INT32(3277, fxp_interp1d_i32_u16(x, y, 3u, 1100));
    TEST_ASSERT_EQUAL_INT32(32768, fxp_interp1d_i32_u16(x, y, 3u, 20000));
}

static void test_fxp_interp2d_i32_grid_bilinear_and_clamped(void)
{
    static const int32_t x[2] = {0, 10};
    static const int32_t y[3] = {0, 100, 200};
    /* z[i][j] at (x[i], y[j]) */
    static const int32_t z[6] = {0, 100, 200, 1000, 1100, 1200};
    TEST_ASSERT_EQUAL_INT32(0, fxp_interp2d_i32(x, 2u, y, 3u, z, 0, 0));
    TEST_ASSERT_EQUAL_INT32(1200, fxp_interp2d_i32(x, 2u, y, 3u, z, 10, 200));
    TEST_ASSERT_EQUAL_INT32(1100, fxp_interp2d_i32(x, 2u, y, 3u, z, 10, 100));
    TEST_ASSERT_EQUAL_INT32(550, fxp_interp2d_i32(x, 2u, y, 3u, z, 5, 50));
    TEST_ASSERT_EQUAL_INT32(650, fxp_interp2d_i32(x, 2u, y, 3u, z, 5, 150));
    TEST_ASSERT_EQUAL_INT32(1200, fxp_interp2d_i32(x, 2u, y, 3u, z, 99, 999));
    TEST_ASSERT_EQUAL_INT32(0, fxp_interp2d_i32(x, 2u, y, 3u, z, -99, -999));
    TEST_ASSERT_EQUAL_INT32(150, fxp_interp2d_i32(x, 1u, y, 3u, z, 5, 150));
    TEST_ASSERT_EQUAL_INT32(0, fxp_interp2d_i32(x, 0u, y, 3u, z, 5, 150));
}

static void test_fxp_slew_i32_large_change_limited_to_step(void)
{
    TEST_ASSERT_EQUAL_INT32(1500, fxp_slew_i32(0, 95500, 1500));
    TEST_ASSERT_EQUAL_INT32(94000, fxp_slew_i32(95500, 0, 1500));
    TEST_ASSERT_EQUAL_INT32(-1500, fxp_slew_i32(0, -10000, 1500));
}

static void test_fxp_slew_i32_small_change_reaches_target(void)
{
    TEST_ASSERT_EQUAL_INT32(1000, fxp_slew_i32(0, 1000, 1500));
    TEST_ASSERT_EQUAL_INT32(1500, fxp_slew_i32(0, 1500, 1500));
    TEST_ASSERT_EQUAL_INT32(-3, fxp_slew_i32(-2, -3, 1));
}

static void test_fxp_slew_i32_negative_step_holds(void)
{
    TEST_ASSERT_EQUAL_INT32(10, fxp_slew_i32(10, 1000, -5));
    TEST_ASSERT_EQUAL_INT32(10, fxp_slew_i32(10, 1000, 0));
}

static void test_fxp_slew_i32_extremes_no_overflow(void)
{
    TEST_ASSERT_EQUAL_INT32(-1, fxp_slew_i32(INT32_MIN, INT32_MAX, INT32_MAX));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX - 1, fxp_slew_i32(-1, INT32_MAX, INT32_MAX));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_slew_i32(0, INT32_MAX, INT32_MAX));
    TEST_ASSERT_EQUAL_INT32(0, fxp_slew_i32(INT32_MAX, INT32_MIN, INT32_MAX));
}

static void test_fxp_is_increasing_equal_or_falling_is_false(void)
{
    static const int32_t up[3] = {1, 2, 3};
    static const int32_t flat[3] = {1, 2, 2};
    static const uint16_t up16[3] = {1u, 2u, 3u};
    static const uint16_t down16[3] = {3u, 2u, 4u};
    TEST_ASSERT_TRUE(fxp_is_increasing_i32(up, 3u));
    TEST_ASSERT_FALSE(fxp_is_increasing_i32(flat, 3u));
    TEST_ASSERT_TRUE(fxp_is_increasing_u16(up16, 3u));
    TEST_ASSERT_FALSE(fxp_is_increasing_u16(down16, 3u));
    TEST_ASSERT_TRUE(fxp_is_increasing_i32(flat, 1u));
}

void test_fxp_q15_mul_floor_pos_fraction_rounds_down(void)
{
    TEST_ASSERT_EQUAL_INT32(1, fxp_q15_mul_floor_pos(3, 16384));        /* 1.5 -> 1 */
    TEST_ASSERT_EQUAL_INT32(0, fxp_q15_mul_floor_pos(1, 32767));        /* 0.99997 -> 0 */
    TEST_ASSERT_EQUAL_INT32(0, fxp_q15_mul_floor_pos(0, 32768));
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, fxp_q15_mul_floor_pos(INT32_MAX, FXP_Q15_ONE)); /* x 1.0 exact */
    TEST_ASSERT_EQUAL_INT32(1073741823, fxp_q15_mul_floor_pos(INT32_MAX, 16384));     /* no overflow */
}

static void test_fxp_lag_long_tick_held_at_one(void)
{
    const fxp_lag_t half = fxp_lag(10000u, 5000u); /* dt = tau / 2: 2/5 */
    TEST_ASSERT_EQUAL_INT64(10000, half.num);
    TEST_ASSERT_EQUAL_INT64(25000, half.den);
    const fxp_lag_t longer = fxp_lag(10000u, 30000u); /* dt > 2 tau: the whole step, not more */
    TEST_ASSERT_EQUAL_INT64(50000, longer.num);
    TEST_ASSERT_EQUAL_INT64(50000, longer.den);
    const fxp_lag_t none = fxp_lag(0u, 0u);
    TEST_ASSERT_EQUAL_INT64(0, none.num);
    TEST_ASSERT_EQUAL_INT64(0, none.den);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_fxp_sat_i32_beyond_range_saturates);
    RUN_TEST(test_fxp_sat_i16_u16_beyond_range_saturate);
    RUN_TEST(test_fxp_clamp_i32_inside_outside_clamps);
    RUN_TEST(test_fxp_abs_sat_i32_int32_min_gives_max);
    RUN_TEST(test_fxp_q15_mul_sat_half_rounds_away_from_zero);
    RUN_TEST(test_fxp_q15_mul_sat_overflow_saturates);
    RUN_TEST(test_fxp_div_round_sat_half_rounds_away_from_zero);
    RUN_TEST(test_fxp_div_round_sat_zero_divisor_returns_named_saturation);
    RUN_TEST(test_fxp_div_round_sat_int32_min_by_minus_one_saturates);
    RUN_TEST(test_fxp_div64_round_sat_large_operands_round_and_saturate);
    RUN_TEST(test_fxp_muldiv_round_sat_wide_product_rounds);
    RUN_TEST(test_fxp_lerp_i32_between_rounds_step_half_up);
    RUN_TEST(test_fxp_lerp_i32_outside_clamps_to_ends);
    RUN_TEST(test_fxp_lerp_i32_full_range_no_overflow);
    RUN_TEST(test_fxp_interp1d_i32_at_breakpoints_exact);
    RUN_TEST(test_fxp_interp1d_i32_between_interpolates);
    RUN_TEST(test_fxp_interp1d_i32_beyond_ends_clamps);
    RUN_TEST(test_fxp_interp1d_i32_short_tables_degenerate);
    RUN_TEST(test_fxp_interp1d_u16_between_and_ends);
    RUN_TEST(test_fxp_interp1d_i32_u16_between_and_ends);
    RUN_TEST(test_fxp_interp2d_i32_grid_bilinear_and_clamped);
    RUN_TEST(test_fxp_slew_i32_large_change_limited_to_step);
    RUN_TEST(test_fxp_slew_i32_small_change_reaches_target);
    RUN_TEST(test_fxp_slew_i32_negative_step_holds);
    RUN_TEST(test_fxp_slew_i32_extremes_no_overflow);
    RUN_TEST(test_fxp_is_increasing_equal_or_falling_is_false);
    RUN_TEST(test_fxp_q15_mul_floor_pos_fraction_rounds_down);
    RUN_TEST(test_fxp_lag_long_tick_held_at_one);
    return UNITY_END();
}
