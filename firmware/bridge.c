/* SPDX-License-Identifier: MIT */
#include "bridge.h"

#include "diag.h"
#include "fxp.h"
#include "guard.h"
#include "hyd.h"
#include "limit.h"
#include "mode.h"

#define BRIDGE_MN_PER_N 1000

void bridge_apply(const brake_calib_t *calib, const brake_inputs_t *in, const abs_state_t *abs, brake_tick_t *t)
{
    /* A motor that failed the torque monitor is not healthy: it does not
     * bridge (its torque is not the one asked). */
    const bool off_f = t->diag_off_front && !in->motor_fault_front &&
                       (t->diag_active_mask & DIAG_BIT(DIAG_ID_TORQUE_FRONT)) == 0u;
    const bool off_r = t->diag_off_rear && !in->motor_fault_rear &&
                       (t->diag_active_mask & DIAG_BIT(DIAG_ID_TORQUE_REAR)) == 0u;
    if ((!off_f && !off_r) || t->mode == BRAKE_MODE_EMERGENCY || t->abs_active_mask != 0u) {
        return;
    }
    const int32_t gap_N = fxp_max_i32(t->dem.force_N - hyd_model_N(calib, abs->p_est_kPa), 0);
    const int32_t prev_f_mNm = off_f ? t->prev_front_mNm : 0;
    const int32_t prev_r_mNm = off_r ? t->prev_rear_mNm : 0;
    const int32_t prev_N =
        limit_force_from_torque_N(calib, prev_f_mNm, LIMIT_AXLE_FRONT) +
        limit_force_from_torque_N(calib, prev_r_mNm, LIMIT_AXLE_REAR);
    /* The hydraulics are asked in whole kPa: a gap within one kPa of both
     * circuits' force is theirs to round, not the motors' to bridge (else a
     * newton of regen stays on for the rest of the stop). */
    const int32_t kpa_step_N =
        (calib->hyd_gain_front_mN_per_kPa + calib->hyd_gain_rear_mN_per_kPa + BRIDGE_MN_PER_N - 1) / BRIDGE_MN_PER_N;
    if (prev_N <= 0 || gap_N <= kpa_step_N) {
        return;
    }
    /* The bridge only shrinks, on each axle in the split it had, so the
     * commanded distribution moves toward beta_b. */
    const int32_t k_q15 = (gap_N >= prev_N) ? FXP_Q15_ONE : fxp_muldiv_round_sat(gap_N, FXP_Q15_ONE, prev_N);
    t->reg_front_mNm = fxp_max_i32(t->reg_front_mNm, fxp_q15_mul_floor_pos(prev_f_mNm, k_q15));
    t->reg_rear_mNm = fxp_max_i32(t->reg_rear_mNm, fxp_q15_mul_floor_pos(prev_r_mNm, k_q15));
    t->reg_front_N = limit_force_from_torque_N(calib, t->reg_front_mNm, LIMIT_AXLE_FRONT);
    t->reg_rear_N = limit_force_from_torque_N(calib, t->reg_rear_mNm, LIMIT_AXLE_REAR);
    /* The bridge is regen of an earlier split: never let it put the rear
     * above the guard at this tick's strength (as the trim), judged at the
     * strength of the total with the bridge (the stricter: a cut only
     * lowers it). */
    const int32_t z_bridge = fxp_max_i32(
        t->z_eval_q15, guard_z_of_force_q15(calib, brake_tick_front_N(t) + brake_tick_rear_N(t)));
    (void)guard_trim_rear_regen(calib, t, z_bridge);
}
