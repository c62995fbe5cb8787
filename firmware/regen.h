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
} regen_state_t;

/* t->lim from the inputs: limit_regen() with the battery's charge power,
 * then 0 on an axle whose regen the diagnostics took out (t->diag_off_*)
 * or with a wheel under slip control (t->abs_prev_mask). */
void regen_available(const brake_calib_t *calib, const brake_inputs_t *in, brake_tick_t *t);

/* t->reg_* from the plan's targets t->target_*: slewed from r's last
 * torques, never above t->lim, 0 in emergency; with the rear inverter
 * faulty the front never rises. Copies r's torques to t->prev_*. */
void regen_slew(const brake_calib_t *calib, const regen_state_t *r, brake_tick_t *t);

/* Keep the tick's commanded torques t->reg_*_mNm in r. */
void regen_commit(regen_state_t *r, const brake_tick_t *t);

#endif /* REGEN_H */
