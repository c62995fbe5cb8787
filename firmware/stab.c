/* SPDX-License-Identifier: MIT */
#include "stab.h"

#include <stddef.h>

#include "abs.h"
#include "fxp.h"
#include "strategy.h"

void stab_tick(const brake_calib_t *calib, stab_state_t *st, const brake_inputs_t *in, brake_tick_t *t)
{
    if (calib == NULL || st == NULL || in == NULL || t == NULL) {
        return;
    }
    if (!strategy_r13h_allowed(calib) || t->dem.z_q15 <= 0) {
        /* No allowance to guard, or no braking: a new stop starts trusted. */
        st->fallback = false;
        t->rear_curve_i = false;
        return;
    }
    bool unstable = (t->abs_prev_mask != 0u) || (t->diag_active_mask != 0u) || (t->wheel_ignore_mask != 0u);
    if (!unstable && t->v_est_mmps >= ABS_V_FLOOR_mmps) {
        /* Slip depth (V - v) / V compared without a division (the step's
         * budget): all against the same reference V, both sides in nm/s
         * times Q15 (v = omega r / ABS_NMPS_PER_MMPS). */
        const int32_t *w = in->wheel_speed_mradps;
        const int64_t w_front_mradps = fxp_min_i32(w[BRAKE_WHEEL_FL], w[BRAKE_WHEEL_FR]);
        const int64_t w_rear_mradps = fxp_min_i32(w[BRAKE_WHEEL_RL], w[BRAKE_WHEEL_RR]);
        const int64_t w_slowest_mradps = (w_front_mradps < w_rear_mradps) ? w_front_mradps : w_rear_mradps;
        const int64_t radius_um_q15 = (int64_t)calib->wheel_radius_um * FXP_Q15_ONE;
        const int64_t v_ref_nmps = (int64_t)t->v_est_mmps * ABS_NMPS_PER_MMPS;
        /* rear depth - front depth > margin  <=>  (w_front - w_rear) r > margin V */
        const bool rear_first = ((w_front_mradps - w_rear_mradps) * radius_um_q15) >
                                ((int64_t)calib->stab_slip_margin_q15 * v_ref_nmps);
        /* deepest depth > low-adhesion slip  <=>  V - w_slowest r > slip V */
        const bool low_mu = ((v_ref_nmps * FXP_Q15_ONE) - (w_slowest_mradps * radius_um_q15)) >
                            ((int64_t)calib->stab_slip_low_mu_q15 * v_ref_nmps);
        unstable = rear_first || low_mu;
    }
    st->fallback = st->fallback || unstable;
    t->rear_curve_i = st->fallback;
}
