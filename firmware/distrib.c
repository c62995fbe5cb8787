/* SPDX-License-Identifier: MIT */
#include "distrib.h"

#include <stddef.h>

#include "fxp.h"

int32_t distrib_curve_i_front_share_q15(const brake_calib_t *calib, int32_t z_q15)
{
    return fxp_interp1d_u16(calib->curve_i_z_q15, calib->curve_i_front_share_q15,
                            CALIB_CURVE_I_POINTS, z_q15);
}

void distrib_hydraulic_only(int32_t force_N, int32_t beta_b_q15, distrib_t *out)
{
    if (out == NULL) {
        return;
    }
    const int32_t f = fxp_max_i32(force_N, 0);
    const int32_t beta = fxp_clamp_i32(beta_b_q15, 0, FXP_Q15_ONE);
    *out = (distrib_t){0};
    out->hyd_rear_N = fxp_q15_mul_floor_pos(f, FXP_Q15_ONE - beta);
    out->hyd_front_N = f - out->hyd_rear_N;
    out->curve_i_front_N = out->hyd_front_N;
    out->curve_i_rear_N = out->hyd_rear_N;
    out->case_id = (f > 0) ? DISTRIB_CASE_HYD_ONLY : DISTRIB_CASE_ZERO;
}

/* Eq 20 (point B): rear motor at its maximum, front motor at its maximum as
 * far as the demand needs it, the rest hydraulic at beta_b. */
static void point_b(int32_t f, int32_t reg_max_front, int32_t reg_rear, int32_t beta,
                    distrib_t *out)
{
    out->reg_rear_N = reg_rear;
    out->reg_front_N = fxp_min_i32(reg_max_front, f - reg_rear);
    const int32_t h = f - out->reg_front_N - out->reg_rear_N;
    out->hyd_rear_N = fxp_q15_mul_floor_pos(h, FXP_Q15_ONE - beta);
    out->hyd_front_N = h - out->hyd_rear_N;
}

int distrib_split(int32_t force_N, int32_t front_share_q15, int32_t reg_max_front_N,
                  int32_t reg_max_rear_N, int32_t beta_b_q15, distrib_t *out)
{
    if (out == NULL) {
        return BRAKE_ERR_NULL;
    }
    *out = (distrib_t){0};
    const int32_t f = fxp_max_i32(force_N, 0);
    const int32_t s = fxp_clamp_i32(front_share_q15, 0, FXP_Q15_ONE);
    /* beta_b strictly inside (0, 1) keeps eqs 14 and 18 finite. */
    const int32_t beta = fxp_clamp_i32(beta_b_q15, 1, FXP_Q15_ONE - 1);
    const int32_t one_minus_beta = FXP_Q15_ONE - beta;
    /* A motor cannot brake harder than the whole demand; capping here keeps
     * every sum below within int32. */
    const int32_t reg_f = fxp_clamp_i32(reg_max_front_N, 0, f);
    const int32_t reg_r = fxp_clamp_i32(reg_max_rear_N, 0, f);

    if (f == 0) {
        out->case_id = DISTRIB_CASE_ZERO;
        return BRAKE_OK;
    }
    const int32_t f_ri = fxp_q15_mul_floor_pos(f, FXP_Q15_ONE - s);
    const int32_t f_fi = f - f_ri;
    out->curve_i_front_N = f_fi;
    out->curve_i_rear_N = f_ri;

    /* Eq 13 (zero in case (1), eq 10) and eq 14, rear share floored. */
    const int32_t hy_f0 = fxp_max_i32(f_fi - reg_f, 0);
    const int32_t hy_r0 = (int32_t)(((int64_t)hy_f0 * one_minus_beta) / beta);

    if (reg_r + hy_r0 >= f_ri) {
        if (hy_r0 > f_ri) {
            /* beta_b below curve I: even without rear regen the front
             * make-up overloads the rear; meet the demand and flag it. */
            point_b(f, reg_f, 0, beta, out);
            out->case_id = DISTRIB_CASE_INFEASIBLE;
        } else {
            /* Eqs 9-12 or 13-15: point A. */
            out->reg_front_N = f_fi - hy_f0;
            out->hyd_front_N = hy_f0;
            out->hyd_rear_N = hy_r0;
            out->reg_rear_N = f_ri - hy_r0;
            out->case_id = (hy_f0 == 0) ? DISTRIB_CASE_1 : DISTRIB_CASE_2_1;
        }
    } else {
        /* Eqs 16-18: rear motor at max, rear hydraulic up to curve I, front
         * hydraulic follows at beta_b. Case (1) with a weak rear motor (eq 11
         * does not hold) lands here too, with hy_f0 = 0. */
        const int32_t hy_r = f_ri - reg_r;
        const int32_t hy_f = fxp_div64_round_sat((int64_t)hy_r * beta, one_minus_beta);
        if (hy_f <= f_fi && f_fi - hy_f <= reg_f) {
            /* Eq 19: point A. */
            out->reg_front_N = f_fi - hy_f;
            out->reg_rear_N = reg_r;
            out->hyd_front_N = hy_f;
            out->hyd_rear_N = hy_r;
            out->case_id = DISTRIB_CASE_2_2_A;
        } else {
            point_b(f, reg_f, reg_r, beta, out);
            out->case_id = DISTRIB_CASE_2_2_B;
        }
    }
    out->above_curve_i = (out->reg_rear_N + out->hyd_rear_N) > f_ri;
    return BRAKE_OK;
}

int distrib_curve_i(const brake_calib_t *calib, int32_t z_q15, int32_t force_N,
                    int32_t reg_max_front_N, int32_t reg_max_rear_N, int32_t beta_b_q15,
                    distrib_t *out)
{
    if (calib == NULL) {
        if (out != NULL) {
            *out = (distrib_t){0};
        }
        return BRAKE_ERR_NULL;
    }
    return distrib_split(force_N, distrib_curve_i_front_share_q15(calib, z_q15), reg_max_front_N,
                         reg_max_rear_N, beta_b_q15, out);
}

int32_t distrib_rear_max_N(int32_t force_front_N, int32_t front_share_q15, int32_t tol_N)
{
    const int32_t s = fxp_clamp_i32(front_share_q15, 0, FXP_Q15_ONE);
    if (s == 0) {
        return INT32_MAX;
    }
    /* rear - tol <= floor((front + rear)(1 - s)) solved for rear (the
     * floor drops out because rear - tol is an integer). */
    const int64_t front = fxp_max_i32(force_front_N, 0);
    const int64_t tol = fxp_max_i32(tol_N, 0);
    const int64_t num = (front + tol) * (FXP_Q15_ONE - s);
    /* a 32-bit division when it fits (judged many times a tick): the same quotient */
    int64_t r;
    if (num <= (int64_t)INT32_MAX) {
        const int32_t q = (int32_t)num / s;
        r = q;
    } else {
        r = num / s;
    }
    return fxp_sat_i32(r + tol);
}

bool distrib_rear_above_curve_i(int32_t z_q15, int32_t force_front_N, int32_t force_rear_N,
                                const brake_calib_t *calib)
{
    const int32_t s = distrib_curve_i_front_share_q15(calib, z_q15);
    int64_t total = (int64_t)force_front_N + (int64_t)force_rear_N;
    if (total < 0) {
        total = 0;
    }
    const int64_t rear_i = (total * (FXP_Q15_ONE - s)) >> FXP_Q15_SHIFT;
    return (int64_t)force_rear_N > rear_i + DISTRIB_CURVE_I_TOL_N;
}
