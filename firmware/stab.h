/* SPDX-License-Identifier: MIT */
/*
 * Stability guard of the rear allowance: where the calibration lets the
 * efficiency strategy brake the rear above curve I within R13-H
 * (strategy_r13h_allowed), this stage takes that allowance away, so that
 * the rear falls back to curve I in the same tick, when
 * - a wheel is under slip control (ABS) or any diagnostic is active, or a
 *   wheel speed is not trusted (the slips cannot be judged);
 * - a rear wheel slips more than the more slipping front wheel by
 *   calib->stab_slip_margin_q15 (the rear is taking more of its adhesion
 *   than the front: the order R13-H wants is about to go);
 * - any wheel's slip passes calib->stab_slip_low_mu_q15, the slip at which
 *   the calibration's tyre uses calib's share of the road's adhesion: the
 *   road is slippier than the allowance assumes (an estimate of low
 *   adhesion from the tyre curve, as slip grows steeply once a tyre works
 *   near its limit).
 * The fallback holds until the braking demand ends (no re-entry within a
 * stop, so the split does not chatter). Slips are judged at or above
 * ABS_V_FLOOR_mmps only, as the ABS's. Pure but for its own state slice.
 */
#ifndef STAB_H
#define STAB_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_io.h"
#include "brake_tick.h"

typedef struct {
    bool fallback;   /* the rear is held to curve I until the demand ends */
} stab_state_t;

/* t->rear_curve_i for this tick (after the monitors and the speed
 * reference, before the plan), from in's wheel speeds, t->v_est_mmps,
 * t->abs_prev_mask, t->diag_active_mask, t->wheel_ignore_mask and
 * t->dem.z_q15. */
void stab_tick(const brake_calib_t *calib, stab_state_t *st, const brake_inputs_t *in, brake_tick_t *t);

#endif /* STAB_H */
