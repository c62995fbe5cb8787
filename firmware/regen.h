/* SPDX-License-Identifier: MIT */
/*
 * Regen stages of the control tick: the regen each motor may give this tick
 * (limit.h's availability, less the axles the diagnostics or the ABS take
 * regen out of), the slew of the planned torques, and keeping the
 * commanded torques for the next tick. Called by brake_ctrl_step():
 * regen_available() before the plan, regen_slew() after it, regen_commit()
 * after the handover bridge.
 */
#ifndef REGEN_H
#define REGEN_H

#include <stdint.h>

#include "brake_calib.h"
#include "brake_io.h"
#include "brake_tick.h"

/* State slice of brake_ctrl_t. */
typedef struct {
    int32_t front_mNm;            /* last commanded regen torque magnitude (slew state) */
    int32_t rear_mNm;
    int32_t dem_prev_N;           /* last tick's demanded force: a rise of the demand is followed, not slewed */
    int32_t rampout_front_ms_mmps2_per_rpm;      /* limit_rampout_ms_mmps2_per_rpm() of each axle (regen_init) */
    int32_t rampout_rear_ms_mmps2_per_rpm;
} regen_state_t;

/* r's per-calibration constants (the axles' ramp-out factors); the slew
 * state starts at zero. Called by brake_ctrl_init() after calib_check(). */
void regen_init(const brake_calib_t *calib, regen_state_t *r);

/* Only r's per-calibration constants, the slew state kept: a calibration
 * changed while running (brake_ctrl_calib_set, a calibration tool's write). */
void regen_set_calib(const brake_calib_t *calib, regen_state_t *r);

/* t->lim from the inputs: limit_regen() with the battery's charge power,
 * capped per axle by what the slew can still ramp out before regen cut-off
 * at the tick's deceleration (limit_rampout_cap_mNm: the larger of the
 * demanded z g and the accelerometer's, when known), then 0 on an axle whose
 * regen the diagnostics took out (t->diag_off_*) or with a wheel under slip
 * control (t->abs_prev_mask). */
void regen_available(const brake_calib_t *calib, const regen_state_t *r, const brake_inputs_t *in, brake_tick_t *t);

/* t->reg_* from the plan's targets t->target_*: slewed from r's last
 * torques, never above t->lim, 0 in emergency; with the rear inverter
 * faulty the front never rises. A rise also follows the demand's own rise
 * since the last tick (shared between the axles by their targets' forces):
 * regen that only follows the driver takes nothing over from the
 * hydraulics, so there is no hand-over to smooth. Copies r's torques to
 * t->prev_*. */
void regen_slew(const brake_calib_t *calib, const regen_state_t *r, brake_tick_t *t);

/* Keep the tick's commanded torques t->reg_*_mNm and demand in r. */
void regen_commit(regen_state_t *r, const brake_tick_t *t);

#endif /* REGEN_H */
