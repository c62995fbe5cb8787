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

int32_t guard_rear_max_N(const brake_calib_t *calib, int32_t front_N, int32_t z_dem_q15,
                         int32_t z_cmd_q15, bool curve_i_only)
{
    const int32_t z_hi = fxp_max_i32(z_dem_q15, z_cmd_q15);
    const int32_t curve_i_N = distrib_rear_max_N(front_N, distrib_curve_i_front_share_q15(calib, z_hi), 0);
    if (!strategy_r13h_in_force(calib, curve_i_only)) {
        return curve_i_N;
    }
    /* The R13-H allowance is not monotonic in z (it ends at z 0.15): the
     * smaller of its values at the two strengths. */
    int32_t r13h_N = strategy_rear_r13h_max_N(calib, z_dem_q15);
    if (z_cmd_q15 != z_dem_q15) {
        r13h_N = fxp_min_i32(r13h_N, strategy_rear_r13h_max_N(calib, z_cmd_q15));
    }
    return fxp_max_i32(curve_i_N, r13h_N);
}

/* rear > max(curve I, R13-H) + tol_N, without the division of
 * guard_rear_max_N (judged several times per tick on a core without a 64-bit
 * divide): rear - tol > floor(front (1 - s) / s) holds exactly when
 * (rear - tol) s > front (1 - s), rear - tol being an integer. */
static bool rear_above_by(const brake_calib_t *calib, int32_t front_N, int32_t rear_N, int32_t z_dem_q15,
                          int32_t z_cmd_q15, int32_t tol_N, bool curve_i_only)
{
    const int64_t excess_N = (int64_t)rear_N - tol_N;
    if (strategy_r13h_in_force(calib, curve_i_only)) {
        int32_t r13h_N = strategy_rear_r13h_max_N(calib, z_dem_q15);
        if (z_cmd_q15 != z_dem_q15) {
            r13h_N = fxp_min_i32(r13h_N, strategy_rear_r13h_max_N(calib, z_cmd_q15));
        }
        if (excess_N <= r13h_N) {
            return false;
        }
    }
    const int32_t s = fxp_clamp_i32(distrib_curve_i_front_share_q15(calib, fxp_max_i32(z_dem_q15, z_cmd_q15)), 0,
                                    FXP_Q15_ONE);
    if (s == 0) {
        return false; /* no front share: no rear limit */
    }
    return (excess_N * s) > ((int64_t)fxp_max_i32(front_N, 0) * ((int64_t)FXP_Q15_ONE - s));
}

bool guard_rear_above(const brake_calib_t *calib, int32_t front_N, int32_t rear_N, int32_t z_dem_q15,
                      int32_t z_cmd_q15, bool curve_i_only)
{
    return rear_above_by(calib, front_N, rear_N, z_dem_q15, z_cmd_q15, GUARD_TOL_N, curve_i_only);
}

int32_t guard_rear_excess_N(const brake_calib_t *calib, int32_t front_N, int32_t rear_N, int32_t z_dem_q15,
                            int32_t z_cmd_q15, bool curve_i_only)
{
    if (!rear_above_by(calib, front_N, rear_N, z_dem_q15, z_cmd_q15, 0, curve_i_only)) {
        return 0;
    }
    return rear_N - guard_rear_max_N(calib, front_N, z_dem_q15, z_cmd_q15, curve_i_only);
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
    const int32_t ratio_r = calib->gear_ratio_rear_milli;
    const int32_t keep_N = fxp_max_i32(t->reg_rear_N - excess_N, 0);
    t->reg_rear_mNm = fxp_min_i32(limit_torque_from_force_mNm(calib, keep_N, ratio_r), t->reg_rear_mNm);
    t->reg_rear_N = limit_force_from_torque_N(calib, t->reg_rear_mNm, ratio_r);
    return true;
}
