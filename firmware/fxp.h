/* SPDX-License-Identifier: MIT */
/*
 * Fixed-point helpers: Q15 arithmetic, saturation, rounded division, table
 * interpolation and rate limiting. Called from every controller module on
 * every tick; pure functions without state. Rounding is round half away from
 * zero everywhere unless a prototype says otherwise, so that positive and
 * negative quantities are treated symmetrically. No routine has undefined
 * behaviour for any argument value: products are formed in 64 bits and
 * results saturate to the return type.
 */
#ifndef FXP_H
#define FXP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Q15: value = raw / 32768. 1.0 is representable in int32_t and uint16_t. */
#define FXP_Q15_SHIFT 15
#define FXP_Q15_ONE 32768
#define FXP_Q15_HALF 16384

/* What the divisions return for a zero divisor (saturated toward the sign
 * of the numerator; 0 / 0 is 0). */
#define FXP_DIV0_POS INT32_MAX
#define FXP_DIV0_NEG INT32_MIN

/* Saturate a 64-bit value to int32_t range. Inline, as the other
 * one-comparison helpers below: the controller calls them hundreds of times
 * a step, and on the target a call costs more than the comparison. */
static inline int32_t fxp_sat_i32(int64_t x)
{
    const int64_t hi = (int64_t)INT32_MAX;
    const int64_t lo = (int64_t)INT32_MIN;
    return (int32_t)((x > hi) ? hi : ((x < lo) ? lo : x));
}

/* Saturate an int32_t to int16_t range. */
int16_t fxp_sat_i16(int32_t x);

/* Saturate an int32_t to uint16_t range (negative gives 0). */
uint16_t fxp_sat_u16(int32_t x);

/* Clamp x to [lo, hi]; if lo > hi the result is lo. */
static inline int32_t fxp_clamp_i32(int32_t x, int32_t lo, int32_t hi)
{
    int32_t r = x;
    if (r > hi) {
        r = hi;
    }
    if (r < lo) {
        r = lo;
    }
    return r;
}

/* Smaller / larger of a and b (exact, cannot overflow). */
static inline int32_t fxp_min_i32(int32_t a, int32_t b)
{
    return (a < b) ? a : b;
}

static inline int32_t fxp_max_i32(int32_t a, int32_t b)
{
    return (a > b) ? a : b;
}

/* |x|, saturating: |INT32_MIN| gives INT32_MAX. */
int32_t fxp_abs_sat_i32(int32_t x);

/* a * b_q15 / 32768: the result has a's unit; 64-bit product, rounded half
 * away from zero, saturated to int32_t. */
int32_t fxp_q15_mul_sat(int32_t a, int32_t b_q15);

/* floor(x * q_q15 / 32768) for x >= 0 and 0 <= q_q15 <= 32768, in x's unit:
 * the shift of a non-negative 64-bit product is a floor, and the result is
 * at most x, so it cannot overflow. Inline: it sits on the step's hot path. */
static inline int32_t fxp_q15_mul_floor_pos(int32_t x, int32_t q_q15)
{
    return (int32_t)(((int64_t)x * (int64_t)q_q15) >> FXP_Q15_SHIFT);
}

/* One step of a first-order lag of time constant tau over dt, 1 - exp(-dt/tau),
 * as the bilinear (Tustin) fraction num / den = 2 dt / (2 tau + dt): within
 * 0.7 % of the exact step at dt = tau / 2. num is held at den from dt = 2 tau
 * on, so one long tick cannot overshoot the target. Every lag model of the
 * controller (torque_mon.h, applied.h) takes its step from here. */
typedef struct {
    int64_t num; /* 0 .. den */
    int64_t den; /* 2 tau + dt, us; 0 only for tau = dt = 0 */
} fxp_lag_t;

static inline fxp_lag_t fxp_lag(uint32_t tau_us, uint32_t dt_us)
{
    fxp_lag_t l;
    l.den = (2 * (int64_t)tau_us) + (int64_t)dt_us;
    l.num = 2 * (int64_t)dt_us;
    if (l.num > l.den) {
        l.num = l.den;
    }
    return l;
}

/* num / den rounded half away from zero, int32 only; den == 0 gives
 * FXP_DIV0_POS / FXP_DIV0_NEG / 0 by the sign of num; INT32_MIN / -1
 * saturates to INT32_MAX. */
/* num / den truncated toward zero, as C's 64-bit division (den != 0), in
 * one 32-bit division when both fit: the Cortex-M4 divides 32 bits in
 * hardware and 64 bits in a library routine of some fifty instructions. */
int64_t fxp_div_trunc_i64(int64_t num, int64_t den);

int32_t fxp_div_round_sat(int32_t num, int32_t den);

/* As fxp_div_round_sat for 64-bit operands, result saturated to int32_t.
 * Uses a 64-bit division: keep it out of loops. */
int32_t fxp_div64_round_sat(int64_t num, int64_t den);

/* a * b / c with a 64-bit product, rounded half away from zero and saturated
 * to int32_t; c == 0 behaves as in fxp_div_round_sat. */
int32_t fxp_muldiv_round_sat(int32_t a, int32_t b, int32_t c);

/* Linear interpolation of y over [x0, x1] at x, clamped to the segment ends;
 * the step from y0 is rounded half up in magnitude (half away from y0, the
 * same on rising and falling segments); never overflows (the result lies
 * between y0 and y1). x1 <= x0 returns y0. */
int32_t fxp_lerp_i32(int32_t x0, int32_t x1, int32_t y0, int32_t y1, int32_t x);

/* Table lookup with linear interpolation over a strictly increasing axis xs
 * of n points, clamped to ys[0] / ys[n-1] beyond the ends, rounded as
 * fxp_lerp_i32. n == 0 returns 0. Variants differ only in element types. */
int32_t fxp_interp1d_i32(const int32_t *xs, const int32_t *ys, size_t n, int32_t x);
int32_t fxp_interp1d_i32_u16(const int32_t *xs, const uint16_t *ys, size_t n, int32_t x);
int32_t fxp_interp1d_u16(const uint16_t *xs, const uint16_t *ys, size_t n, int32_t x);

/* Bilinear interpolation on a grid: zs[i * ny + j] is the value at (xs[i],
 * ys[j]); both axes strictly increasing; clamped at the edges; first along y
 * on the two bracketing rows, then along x, each step rounded as
 * fxp_lerp_i32 (total error below 1 unit). nx or ny == 0 returns 0. */
int32_t fxp_interp2d_i32(const int32_t *xs, size_t nx, const int32_t *ys, size_t ny,
                         const int32_t *zs, int32_t x, int32_t y);

/* Move cur toward target by at most max_step (max_step < 0 acts as 0);
 * the difference is formed in 64 bits, so no overflow for any input. */
int32_t fxp_slew_i32(int32_t cur, int32_t target, int32_t max_step);

/* True if xs[0..n-1] is strictly increasing (n <= 1 is true). */
bool fxp_is_increasing_i32(const int32_t *xs, size_t n);
bool fxp_is_increasing_u16(const uint16_t *xs, size_t n);

#endif /* FXP_H */
