/* SPDX-License-Identifier: MIT */
/*
 * Stop lamp stage of the control tick (R13-H): lit with the braking demand,
 * and for regenerative deceleration alone a = F_regen g / G on at
 * lamp_on_decel and off below lamp_off_decel, so a regen ramp-out after the
 * pedal is released keeps it lit while it is strong. Called by
 * brake_ctrl_step() after the bridge; the hysteresis is its only state.
 */
#ifndef LAMP_H
#define LAMP_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_tick.h"


/* Update the regen hysteresis *regen_lit from the tick's regen forces;
 * returns whether the lamp is on (demand or regen). */
bool lamp_update(const brake_calib_t *calib, bool *regen_lit, const brake_tick_t *t);

#endif /* LAMP_H */
