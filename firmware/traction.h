/* SPDX-License-Identifier: MIT */
/*
 * Traction stage of the control tick: without a braking demand the motors
 * drive with the accelerator pedal's share of their envelope torque (none
 * from a faulty inverter, nor from a motor whose delivered torque failed
 * the torque monitor, DIAG_ID_TORQUE_*), and none while the driver's demand is lost
 * (DRIVER_DEMAND overdue or timed out, or DIAG_ID_DEMAND_LOST's
 * DIAG_REACT_TRACTION_OFF not yet healed); then a drive torque the
 * inverters still deliver (the torque monitor's model, brake_tick_t) is
 * taken to 0 within one tick by a request of the opposite sign.
 * Called by brake_ctrl_step() after the bridge; pure.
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

/* True while the accelerator travel in in is not the driver's: in's
 * BRAKE_LOST_DEMAND or BRAKE_LOST_DEMAND_OVERDUE set, or an active fault of
 * diag_active_mask (the tick's) has DIAG_REACT_TRACTION_OFF. */
bool traction_demand_lost(const brake_inputs_t *in, uint32_t diag_active_mask);

/* t->trac_*_mNm: traction_torque_mNm of each motor in BRAKE_MODE_DRIVE, 0
 * while braking or while traction_demand_lost(in, t->diag_active_mask). */
/* The request that takes a modelled drive torque model_mNm (> 0) to 0 in
 * one tick of dt_us through the motor's lag tau_us (torque_mon_zeroing_mNm),
 * no stronger than the motor's envelope_mNm; 0 for a model at or below 0. */
int32_t traction_zeroing_mNm(int32_t model_mNm, uint32_t tau_us, uint32_t dt_us, int32_t envelope_mNm);

void traction_tick(const brake_calib_t *calib, const brake_inputs_t *in, brake_tick_t *t);

#endif /* TRACTION_H */
