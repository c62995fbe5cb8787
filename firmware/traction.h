/* SPDX-License-Identifier: MIT */
/*
 * Traction stage of the control tick: without a braking demand the motors
 * drive with the accelerator pedal's share of their envelope torque (none
 * from a faulty inverter). Called by brake_ctrl_step() after the bridge;
 * pure.
 */
#ifndef TRACTION_H
#define TRACTION_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_io.h"
#include "brake_tick.h"

#define TRACTION_PEDAL_FULL_permille 1000

/* Drive torque (mNm): accel_permille (clamped to 0 .. 1000) of
 * envelope_mNm, 0 if fault; rounded. */
int32_t traction_torque_mNm(int32_t accel_permille, int32_t envelope_mNm, bool fault);

/* t->trac_*_mNm: traction_torque_mNm of each motor in BRAKE_MODE_DRIVE, 0
 * while braking. */
void traction_tick(const brake_calib_t *calib, const brake_inputs_t *in, brake_tick_t *t);

#endif /* TRACTION_H */
