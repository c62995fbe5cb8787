/* SPDX-License-Identifier: MIT */
/*
 * Operating mode of the brake controller (BRAKE_MODE_*, defined here):
 * DRIVE without braking demand, NORMAL blended braking, EMERGENCY at high
 * braking strength with hysteresis (on at z_emergency_on, off below
 * z_emergency_off). Called once per tick by brake_ctrl_step() after the
 * demand; pure, the previous mode is the only state.
 */
#ifndef MODE_H
#define MODE_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"

/* Operating modes (brake_outputs_t.mode, brake_ctrl_t.mode) */
#define BRAKE_MODE_DRIVE 0u     /* no braking demand: traction or coast */
#define BRAKE_MODE_NORMAL 1u    /* 0 < z < z_emergency_on: blended braking */
#define BRAKE_MODE_EMERGENCY 2u /* z >= z_emergency_on: regen off, hydraulic at beta_b */

/* Next mode from the previous one and the braking strength z (Q15): DRIVE if
 * z <= 0, EMERGENCY if z >= on or (previous EMERGENCY and z >= off), else
 * NORMAL. An unknown previous mode is treated as DRIVE. */
uint8_t mode_next(const brake_calib_t *calib, uint8_t prev_mode, int32_t z_q15);

/* True in NORMAL only: regen may brake. In EMERGENCY it is dropped at once;
 * in DRIVE the last regen torque only ramps out. */
bool mode_regen_allowed(uint8_t mode);

/* True in EMERGENCY: hydraulic pressure is applied without the slew limit so
 * that dropping regen never leaves a deceleration hole (release is still
 * slewed). */
bool mode_hyd_apply_unlimited(uint8_t mode);

#endif /* MODE_H */
