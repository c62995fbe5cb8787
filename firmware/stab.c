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
        int32_t depth[BRAKE_WHEELS];
        for (int w = 0; w < BRAKE_WHEELS; w++) {
            /* Braking slip is negative: its depth is what the tyre is using. */
            depth[w] = fxp_max_i32(-abs_slip_q15(calib, in->wheel_speed_mradps[w], t->v_est_mmps), 0);
        }
        const int32_t front = fxp_max_i32(depth[BRAKE_WHEEL_FL], depth[BRAKE_WHEEL_FR]);
        const int32_t rear = fxp_max_i32(depth[BRAKE_WHEEL_RL], depth[BRAKE_WHEEL_RR]);
        unstable = (rear > front + (int32_t)calib->stab_slip_margin_q15) ||
                   (fxp_max_i32(front, rear) > (int32_t)calib->stab_slip_low_mu_q15);
    }
    st->fallback = st->fallback || unstable;
    t->rear_curve_i = st->fallback;
}
