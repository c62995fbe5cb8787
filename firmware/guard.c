/* SPDX-License-Identifier: MIT */
#include "guard.h"

#include "distrib.h"
#include "fxp.h"
#include "limit.h"
#include "strategy.h"

int32_t guard_z_of_force_q15(const brake_calib_t *calib, int32_t force_N)
{
    return fxp_clamp_i32(fxp_muldiv_round_sat(force_N, FXP_Q15_ONE, calib->weight_N), 0, FXP_Q15_ONE);
}

/* The R13-H allowance as the guard takes it (N), or GUARD_NO_ALLOWANCE
 * when it is not in force: the plan's (tapered, ending at r13h_z_end) at
 * the demanded strength, and at the other strength no more than the line
 * itself allows there (it ends at R13-H's z 0.15; below z 0.10 it falls
 * with z, so either may be the smaller). Computed once per judgement: the
 * guard is judged many times a tick. */
#define GUARD_NO_ALLOWANCE (-1)
static int32_t r13h_allow_N(const brake_calib_t *calib, int32_t z_dem_q15, int32_t z_cmd_q15, bool curve_i_only)
{
    if (!strategy_r13h_in_force(calib, curve_i_only)) {
        return GUARD_NO_ALLOWANCE;
    }
    int32_t r13h_N = strategy_rear_r13h_max_N(calib, z_dem_q15);
    if (z_cmd_q15 != z_dem_q15 && r13h_N > 0) {
        r13h_N = fxp_min_i32(r13h_N, strategy_rear_r13h_line_N(calib, z_cmd_q15));
    }
    return r13h_N;
}

/* Curve I's front share at the higher of the two strengths (it grows with z). */
static int32_t share_hi_q15(const brake_calib_t *calib, int32_t z_dem_q15, int32_t z_cmd_q15)
{
    return distrib_curve_i_front_share_q15(calib, fxp_max_i32(z_dem_q15, z_cmd_q15));
}

int32_t guard_rear_max_N(const brake_calib_t *calib, int32_t front_N, int32_t z_dem_q15,
                         int32_t z_cmd_q15, bool curve_i_only)
{
    const int32_t curve_i_N = distrib_rear_max_N(front_N, share_hi_q15(calib, z_dem_q15, z_cmd_q15), 0);
    return fxp_max_i32(curve_i_N, r13h_allow_N(calib, z_dem_q15, z_cmd_q15, curve_i_only));
}

/* rear > max(curve I, allowance) + tol_N, without the division of
 * guard_rear_max_N (judged several times per tick on a core without a 64-bit
 * divide): rear - tol > floor(front (1 - s) / s) holds exactly when
 * (rear - tol) s > front (1 - s), rear - tol being an integer. */
static bool rear_above_by(int32_t front_N, int32_t rear_N, int32_t share_q15, int32_t allow_N, int32_t tol_N)
{
    const int64_t excess_N = (int64_t)rear_N - tol_N;
    if (allow_N != GUARD_NO_ALLOWANCE && excess_N <= allow_N) {
        return false;
    }
    const int32_t s = fxp_clamp_i32(share_q15, 0, FXP_Q15_ONE);
    if (s == 0) {
        return false; /* no front share: no rear limit */
    }
    return (excess_N * s) > ((int64_t)fxp_max_i32(front_N, 0) * ((int64_t)FXP_Q15_ONE - s));
}

bool guard_rear_above(const brake_calib_t *calib, int32_t front_N, int32_t rear_N, int32_t z_dem_q15,
                      int32_t z_cmd_q15, bool curve_i_only)
{
    return rear_above_by(front_N, rear_N, share_hi_q15(calib, z_dem_q15, z_cmd_q15),
                         r13h_allow_N(calib, z_dem_q15, z_cmd_q15, curve_i_only), GUARD_TOL_N);
}

int32_t guard_rear_excess_N(const brake_calib_t *calib, int32_t front_N, int32_t rear_N, int32_t z_dem_q15,
                            int32_t z_cmd_q15, bool curve_i_only)
{
    const int32_t s = share_hi_q15(calib, z_dem_q15, z_cmd_q15);
    const int32_t allow_N = r13h_allow_N(calib, z_dem_q15, z_cmd_q15, curve_i_only);
    if (!rear_above_by(front_N, rear_N, s, allow_N, 0)) {
        return 0;
    }
    return rear_N - fxp_max_i32(distrib_rear_max_N(front_N, s, 0), allow_N);
}

bool guard_trim_rear_regen(const brake_calib_t *calib, brake_tick_t *t, int32_t z_cmd_q15)
{
    if (t->reg_rear_N <= 0) {
        return false;
    }
    const int32_t excess_N =
        guard_rear_excess_N(calib, brake_tick_front_N(t), brake_tick_rear_N(t), t->dem.z_q15, z_cmd_q15, t->rear_curve_i);
    if (excess_N <= 0) {
        return false;
    }
    const int32_t keep_N = fxp_max_i32(t->reg_rear_N - excess_N, 0);
    t->reg_rear_mNm = fxp_min_i32(limit_torque_from_force_mNm(calib, keep_N, LIMIT_AXLE_REAR), t->reg_rear_mNm);
    t->reg_rear_N = limit_force_from_torque_N(calib, t->reg_rear_mNm, LIMIT_AXLE_REAR);
    return true;
}
