/* SPDX-License-Identifier: MIT */
#include "stab.h"

#include <stddef.h>

#include "abs.h"
#include "fxp.h"
#include "strategy.h"

#define STAB_NMPS_PER_MMPS 1000000 /* mrad/s x um = nm/s */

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
         * budget): all against the same reference V, in wheel speed units,
         * v = omega r / STAB_NMPS_PER_MMPS. */
        const int32_t *w = in->wheel_speed_mradps;
        const int64_t front = fxp_min_i32(w[BRAKE_WHEEL_FL], w[BRAKE_WHEEL_FR]);
        const int64_t rear = fxp_min_i32(w[BRAKE_WHEEL_RL], w[BRAKE_WHEEL_RR]);
        const int64_t slowest = (front < rear) ? front : rear;
        const int64_t r_q15 = (int64_t)calib->wheel_radius_um * FXP_Q15_ONE;
        const int64_t v_scaled = (int64_t)t->v_est_mmps * STAB_NMPS_PER_MMPS;
        /* rear depth - front depth > margin  <=>  (w_front - w_rear) r > margin V */
        const bool rear_first = ((front - rear) * r_q15) > ((int64_t)calib->stab_slip_margin_q15 * v_scaled);
        /* deepest depth > low-adhesion slip  <=>  V - w_slowest r > slip V */
        const bool low_mu = ((v_scaled * FXP_Q15_ONE) - (slowest * r_q15)) > ((int64_t)calib->stab_slip_low_mu_q15 * v_scaled);
        unstable = rear_first || low_mu;
    }
    st->fallback = st->fallback || unstable;
    t->rear_curve_i = st->fallback;
}
