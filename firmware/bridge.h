/* SPDX-License-Identifier: MIT */
/*
 * Handover bridge of the control tick: when the diagnostics take regen out
 * of a healthy motor (battery, demand or speed information lost: the motor
 * itself still works; not an inverter fault nor a failed torque monitor), the hydraulics are asked for the whole demand at
 * once, and the motor keeps braking what the hydraulics have not yet built
 * (the ABS's model of the wheel pressures), never more than it gave the
 * tick before, so the handover has no deceleration hole of the hydraulics'
 * lag. Called by brake_ctrl_step() after the ABS stage; pure.
 */
#ifndef BRIDGE_H
#define BRIDGE_H

#include "abs.h"
#include "brake_calib.h"
#include "brake_io.h"
#include "brake_tick.h"

/* Raise t->reg_*_mNm and t->reg_*_N of an axle whose healthy motor the
 * diagnostics cut to last tick's torque (t->prev_*) scaled by the share of
 * the demand the modelled pressures of abs do not yet give; not in
 * emergency or under slip control; then trim the rear to the guard. */
void bridge_apply(const brake_calib_t *calib, const brake_inputs_t *in, const abs_state_t *abs, brake_tick_t *t);

#endif /* BRIDGE_H */
