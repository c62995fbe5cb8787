/* SPDX-License-Identifier: MIT */
/*
 * Front/rear and regen/hydraulic split of the braking demand by curve I
 * (Ma & Sun 2020, section III.B, eqs 7-20): motors first, front axle on curve
 * I, hydraulic make-up at the fixed ratio beta_b, rear motor up to curve I;
 * point B (eq 20) when curve I cannot be met, point C with regen off. Called
 * once per tick by brake_ctrl_step() in normal braking; pure.
 *
 * Integer rules: the curve-I rear force is F_RI = floor(F (1 - s)) and the
 * front gets the remainder F_FI = F - F_RI; every rear hydraulic share is a
 * floor and the front hydraulic share the remainder. Rounding so only ever
 * moves force to the front (below curve I), and the four outputs sum to the
 * demand exactly.
 */
#ifndef DISTRIB_H
#define DISTRIB_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_err.h"
#include "brake_calib.h"

/* Which branch of the paper's algorithm produced the split. */
#define DISTRIB_CASE_ZERO 0u      /* no demand */
#define DISTRIB_CASE_1 1u         /* eqs 9-12: both motors on curve I, no hydraulic */
#define DISTRIB_CASE_2_1 2u       /* eqs 13-15: front motor short, hydraulic at beta_b */
#define DISTRIB_CASE_2_2_A 3u     /* eqs 16-19: rear motor short, more hydraulic, still point A */
#define DISTRIB_CASE_2_2_B 4u     /* eq 20: point B, motors at max, rest at beta_b */
#define DISTRIB_CASE_HYD_ONLY 5u  /* point C: regen off */
#define DISTRIB_CASE_INFEASIBLE 6u /* beta_b below curve I: point C is above it (flagged) */

/* Tolerance of the curve-I check: integer rounding of a re-split may put 1 N
 * more on the rear than floor(F (1 - s)). */
#define DISTRIB_CURVE_I_TOL_N 1

typedef struct {
    int32_t reg_front_N;      /* F_reg1, >= 0 */
    int32_t reg_rear_N;       /* F_reg2, >= 0 */
    int32_t hyd_front_N;      /* F_hyF, >= 0 */
    int32_t hyd_rear_N;       /* F_hyR, >= 0 */
    int32_t curve_i_front_N;  /* F_FI, ideal front force for the demand */
    int32_t curve_i_rear_N;   /* F_RI */
    uint8_t case_id;          /* DISTRIB_CASE_* */
    bool above_curve_i;       /* only when the calibration makes curve I infeasible */
} distrib_t;

/* Ideal front share s(z) of the total braking force, Q15, from the calib
 * table interpolated at z_q15 (clamped at the table ends). */
int32_t distrib_curve_i_front_share_q15(const brake_calib_t *calib, int32_t z_q15);

/* The paper's split for demand force_N (>= 0) with front share s (Q15, 0 ..
 * 1.0), available regen tyre forces (N, negative taken as 0) and beta_b (Q15,
 * strictly inside 0 .. 1.0). 64-bit products, no overflow for int32 inputs.
 * Returns BRAKE_OK or BRAKE_ERR_NULL. */
int distrib_split(int32_t force_N, int32_t front_share_q15, int32_t reg_max_front_N,
                  int32_t reg_max_rear_N, int32_t beta_b_q15, distrib_t *out);

/* distrib_split with s = s(z) from the calibration and beta_b given. */
int distrib_curve_i(const brake_calib_t *calib, int32_t z_q15, int32_t force_N,
                    int32_t reg_max_front_N, int32_t reg_max_rear_N, int32_t beta_b_q15,
                    distrib_t *out);

/* Point C: all of force_N (>= 0) hydraulic at beta_b; rear = floor(F (1 -
 * beta_b)), front the remainder. Emergency braking and regen off. */
void distrib_hydraulic_only(int32_t force_N, int32_t beta_b_q15, distrib_t *out);

/* Largest rear axle force (N) with rear <= floor((front + rear)(1 - s)) +
 * tol_N, i.e. at or below curve I for front share s within tol_N (>= 0);
 * 64-bit products, saturated; s == 0 means no limit (INT32_MAX). */
int32_t distrib_rear_max_N(int32_t force_front_N, int32_t front_share_q15, int32_t tol_N);

/* True if the rear share of force_front_N + force_rear_N exceeds the curve-I
 * rear share at z by more than DISTRIB_CURVE_I_TOL_N (for tests and
 * diagnostics). */
bool distrib_rear_above_curve_i(int32_t z_q15, int32_t force_front_N, int32_t force_rear_N,
                                const brake_calib_t *calib);

#endif /* DISTRIB_H */
