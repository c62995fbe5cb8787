/* SPDX-License-Identifier: MIT */
#include "pushthru.h"

#include "diag.h"
#include "fxp.h"

void pushthru_init(pushthru_state_t *s)
{
    *s = (pushthru_state_t){0};
}

bool pushthru_due(const brake_calib_t *calib, pushthru_state_t *s, bool armed, bool demand_timed_out,
                  uint32_t dt_us)
{
    if (!armed) {
        *s = (pushthru_state_t){0};
    } else if (demand_timed_out) {
        if (!s->timing) {
            /* The first timed-out tick starts the hold. */
            s->timing = true;
            s->lost_us = 0u;
        } else {
            s->lost_us = (s->lost_us > UINT32_MAX - dt_us) ? UINT32_MAX : s->lost_us + dt_us;
        }
    } else {
        /* Frames are back but DEMAND_LOST has not healed: the hold does
         * not run on, and push-through, once reached, stays. */
    }
    return armed && s->timing && s->lost_us >= calib->demand_hold_us;
}

void pushthru_tick(const brake_calib_t *calib, pushthru_state_t *s, hyd_state_t *h, const brake_inputs_t *in,
                   brake_tick_t *t)
{
    /* The hold starts when the demand times out, or when the deceleration
     * monitor's fault is active (latched: the hold then runs on). */
    const bool timed_out = (in->inputs_lost_mask & BRAKE_LOST_DEMAND) != 0u ||
                           (t->diag_active_mask & DIAG_BIT(DIAG_ID_DECEL)) != 0u;
    t->push_through = pushthru_due(calib, s, t->push_through_armed, timed_out, t->dt_us) || t->push_through_now;
    if (t->push_through) {
        /* The driver's master-cylinder pressure brakes through the open
         * isolation valves: the VCU asks for nothing. */
        t->p_front_kPa = 0;
        t->p_rear_kPa = 0;
        t->hyd_front_N = 0;
        t->hyd_rear_N = 0;
        t->reg_front_mNm = 0;
        t->reg_rear_mNm = 0;
        t->reg_front_N = 0;
        t->reg_rear_N = 0;
        /* Both circuits have the master cylinder's pressure: the slew starts
         * from it when the VCU takes over again (the frames are back by
         * then, so the value is fresh), and braking does not dip. */
        const int32_t p_mcp_kPa = fxp_clamp_i32(in->master_cyl_pressure_kPa, 0, calib->hyd_pressure_max_kPa);
        h->p_front_kPa = p_mcp_kPa;
        h->p_rear_kPa = p_mcp_kPa;
        h->regen_drop_filt_mN = 0;
    }
}
