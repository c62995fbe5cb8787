/* SPDX-License-Identifier: MIT */
#include "fxp.h"

int16_t fxp_sat_i16(int32_t x)
{
    if (x > (int32_t)INT16_MAX) {
        return INT16_MAX;
    }
    if (x < (int32_t)INT16_MIN) {
        return INT16_MIN;
    }
    return (int16_t)x;
}

uint16_t fxp_sat_u16(int32_t x)
{
    if (x > (int32_t)UINT16_MAX) {
        return UINT16_MAX;
    }
    if (x < 0) {
        return 0u;
    }
    return (uint16_t)x;
}

int32_t fxp_abs_sat_i32(int32_t x)
{
    if (x == INT32_MIN) {
        return INT32_MAX;
    }
    return (x < 0) ? -x : x;
}

/* Magnitude of a 64-bit value without overflowing on INT64_MIN. */
static uint64_t mag_u64(int64_t x)
{
    if (x >= 0) {
        return (uint64_t)x;
    }
    return (uint64_t)(-(x + 1)) + 1u;
}

/* Apply a sign to a magnitude and saturate to int32_t. */
static int32_t signed_sat(uint64_t mag, bool negative)
{
    if (negative) {
        return (mag >= (uint64_t)INT32_MAX + 1u) ? INT32_MIN : -(int32_t)mag;
    }
    return (mag >= (uint64_t)INT32_MAX) ? INT32_MAX : (int32_t)mag;
}

int32_t fxp_div64_round_sat(int64_t num, int64_t den)
{
    if (num >= (int64_t)INT32_MIN && num <= (int64_t)INT32_MAX && den >= (int64_t)INT32_MIN &&
        den <= (int64_t)INT32_MAX) {
        /* the same rounding in one 32-bit division (see fxp_muldiv_round_sat) */
        return fxp_div_round_sat((int32_t)num, (int32_t)den);
    }
    if (den == 0) {
        if (num > 0) {
            return FXP_DIV0_POS;
        }
        return (num < 0) ? FXP_DIV0_NEG : 0;
    }
    const uint64_t an = mag_u64(num);
    const uint64_t ad = mag_u64(den);
    /* an <= 2^63 and ad / 2 <= 2^62, so the sum cannot wrap. */
    const uint64_t q = (an + ad / 2u) / ad;
    return signed_sat(q, (num < 0) != (den < 0));
}

int64_t fxp_div_trunc_i64(int64_t num, int64_t den)
{
    if (num >= (int64_t)INT32_MIN && num <= (int64_t)INT32_MAX && den >= (int64_t)INT32_MIN &&
        den <= (int64_t)INT32_MAX && !(num == (int64_t)INT32_MIN && den == -1)) {
        return (int64_t)((int32_t)num / (int32_t)den);
    }
    return num / den;
}

int32_t fxp_div_round_sat(int32_t num, int32_t den)
{
    if (den == 0) {
        if (num > 0) {
            return FXP_DIV0_POS;
        }
        return (num < 0) ? FXP_DIV0_NEG : 0;
    }
    /* 32-bit unsigned magnitudes keep this a single 32-bit division. */
    const uint32_t an = (num < 0) ? (uint32_t)(-(num + 1)) + 1u : (uint32_t)num;
    const uint32_t ad = (den < 0) ? (uint32_t)(-(den + 1)) + 1u : (uint32_t)den;
    const uint32_t half = ad / 2u;
    uint32_t q = an / ad;
    if (an % ad >= ad - half) {
        q += 1u; /* remainder >= ad/2 (rounded up for odd ad): round away */
    }
    return signed_sat(q, (num < 0) != (den < 0));
}

int32_t fxp_q15_mul_sat(int32_t a, int32_t b_q15)
{
    const int64_t p = (int64_t)a * (int64_t)b_q15;
    const uint64_t m = mag_u64(p);
    const uint64_t q = (m + (uint64_t)FXP_Q15_HALF) >> FXP_Q15_SHIFT;
    return signed_sat(q, p < 0);
}

int32_t fxp_muldiv_round_sat(int32_t a, int32_t b, int32_t c)
{
    const int64_t p = (int64_t)a * (int64_t)b;
    if (p >= (int64_t)INT32_MIN && p <= (int64_t)INT32_MAX) {
        /* The same rounding in one 32-bit division: the Cortex-M4 has it in
         * hardware, a 64-bit one costs a library routine of some fifty
         * instructions, and most products here are small. */
        return fxp_div_round_sat((int32_t)p, c);
    }
    return fxp_div64_round_sat(p, (int64_t)c);
}

int32_t fxp_lerp_i32(int32_t x0, int32_t x1, int32_t y0, int32_t y1, int32_t x)
{
    if (x1 <= x0 || x <= x0) {
        return y0;
    }
    if (x >= x1) {
        return y1;
    }
    const uint32_t dx = (uint32_t)((int64_t)x1 - (int64_t)x0);
    const uint32_t t = (uint32_t)((int64_t)x - (int64_t)x0);
    const int64_t dy = (int64_t)y1 - (int64_t)y0;
    const uint64_t ady = mag_u64(dy);
    /* |dy| < 2^32 and t < 2^32, so the product fits in 64 bits unsigned. */
    const uint64_t num = ady * (uint64_t)t + (uint64_t)(dx / 2u);
    uint64_t step;
    if (num <= (uint64_t)UINT32_MAX) {
        step = (uint64_t)((uint32_t)num / dx); /* cheap path on small tables */
    } else {
        step = num / (uint64_t)dx;
    }
    /* step <= |dy|, so y stays between y0 and y1 and fits in int32. */
    const int64_t y = (dy < 0) ? (int64_t)y0 - (int64_t)step : (int64_t)y0 + (int64_t)step;
    return (int32_t)y;
}

/* Index i of the segment [xs[i], xs[i+1]] that holds x (n >= 2). */
#define FIND_SEGMENT(xs, n, x, idx)                                   \
    do {                                                              \
        (idx) = 0u;                                                   \
        while ((idx) + 2u < (n) && (int32_t)(xs)[(idx) + 1u] < (x)) { \
            (idx)++;                                                  \
        }                                                             \
    } while (0)

int32_t fxp_interp1d_i32(const int32_t *xs, const int32_t *ys, size_t n, int32_t x)
{
    if (n == 0u) {
        return 0;
    }
    if (n == 1u || x <= xs[0]) {
        return ys[0];
    }
    size_t i;
    FIND_SEGMENT(xs, n, x, i);
    return fxp_lerp_i32(xs[i], xs[i + 1u], ys[i], ys[i + 1u], x);
}

int32_t fxp_interp1d_i32_u16(const int32_t *xs, const uint16_t *ys, size_t n, int32_t x)
{
    if (n == 0u) {
        return 0;
    }
    if (n == 1u || x <= xs[0]) {
        return (int32_t)ys[0];
    }
    size_t i;
    FIND_SEGMENT(xs, n, x, i);
    return fxp_lerp_i32(xs[i], xs[i + 1u], (int32_t)ys[i], (int32_t)ys[i + 1u], x);
}

int32_t fxp_interp1d_u16(const uint16_t *xs, const uint16_t *ys, size_t n, int32_t x)
{
    if (n == 0u) {
        return 0;
    }
    if (n == 1u || x <= (int32_t)xs[0]) {
        return (int32_t)ys[0];
    }
    size_t i;
    FIND_SEGMENT(xs, n, x, i);
    return fxp_lerp_i32((int32_t)xs[i], (int32_t)xs[i + 1u], (int32_t)ys[i],
                        (int32_t)ys[i + 1u], x);
}

int32_t fxp_interp2d_i32(const int32_t *xs, size_t nx, const int32_t *ys, size_t ny,
                         const int32_t *zs, int32_t x, int32_t y)
{
    if (nx == 0u || ny == 0u) {
        return 0;
    }
    if (nx == 1u) {
        return fxp_interp1d_i32(ys, zs, ny, y);
    }
    size_t i;
    FIND_SEGMENT(xs, nx, x, i);
    const int32_t z0 = fxp_interp1d_i32(ys, &zs[i * ny], ny, y);
    const int32_t z1 = fxp_interp1d_i32(ys, &zs[(i + 1u) * ny], ny, y);
    return fxp_lerp_i32(xs[i], xs[i + 1u], z0, z1, x);
}

int32_t fxp_slew_i32(int32_t cur, int32_t target, int32_t max_step)
{
    const int64_t step = (max_step > 0) ? (int64_t)max_step : 0;
    const int64_t diff = (int64_t)target - (int64_t)cur;
    if (diff > step) {
        return (int32_t)((int64_t)cur + step);
    }
    if (diff < -step) {
        return (int32_t)((int64_t)cur - step);
    }
    return target;
}

bool fxp_is_increasing_i32(const int32_t *xs, size_t n)
{
    for (size_t i = 1u; i < n; i++) {
        if (xs[i] <= xs[i - 1u]) {
            return false;
        }
    }
    return true;
}

bool fxp_is_increasing_u16(const uint16_t *xs, size_t n)
{
    for (size_t i = 1u; i < n; i++) {
        if (xs[i] <= xs[i - 1u]) {
            return false;
        }
    }
    return true;
}
