/* SPDX-License-Identifier: MIT */
/*
 * Delivered-torque monitor: each inverter reports the shaft torque it gives
 * (brake_inputs_t.motor_torque_actual_*_mNm); this module predicts what it
 * should give from the controller's own requests through a model of the
 * inverter's response (first order, the calibration's motor_tau_us), and reports each
 * axle whose delivered torque lies outside the band around that prediction.
 * A frame of transport skew is allowed (the prediction of this tick or of
 * the last one may hold), and so are the inverter's documented limits: less
 * regen than requested down to the regen it reports available, and less
 * drive torque than requested (envelope, battery): less drive is never a
 * hazard. More drive, less braking or more braking than requested is.
 * An axle whose inverter reports a fault or whose status timed out is not
 * judged (DIAG_ID_INV_* has it). Called by monitor_step() (the check) and
 * monitor_report() (the requests that leave this tick); the debounce and
 * latch are the diagnostics table's (DIAG_ID_TORQUE_FRONT / _REAR).
 */
#ifndef TORQUE_MON_H
#define TORQUE_MON_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_io.h"

/* Band around the prediction: automotive traction inverters specify their
 * torque accuracy as +-5 % of the request or +-5 Nm at low torque,
 * whichever is larger; the relative part is doubled for the error of a
 * first-order model of the real current loop (and rotor-temperature drift
 * of the torque constant). The CAN step of the reported torque (0.256 Nm)
 * and one slew step of the request (500 Nm/s x 5 ms = 2.5 Nm) lie inside
 * the absolute part. A motor giving 50 % or 150 % of its request leaves the
 * band by far more than either part. */
#define TORQUE_MON_BAND_ABS_mNm 5000
#define TORQUE_MON_BAND_REL_q15 3277 /* 0.10 */

/* Axle bits of torque_mon_check's result. */
#define TORQUE_MON_FRONT (1u << 0)
#define TORQUE_MON_REAR (1u << 1)
#define TORQUE_MON_AXLES 2u

typedef struct {
    int32_t cmd_mNm[TORQUE_MON_AXLES];   /* request that left last tick (front, rear) */
    int32_t model_mNm[TORQUE_MON_AXLES]; /* predicted delivered torque */
} torque_mon_t;

/* Reset s: no request, nothing delivered. */
void torque_mon_init(torque_mon_t *s);

/* One step of the response model: model_mNm moved toward cmd_mNm over
 * dt_us, first order with time constant tau_us (the calibration's
 * motor_tau_us; the step is fxp_lag's). */
int32_t torque_mon_lag_mNm(int32_t model_mNm, int32_t cmd_mNm, uint32_t tau_us, uint32_t dt_us);

/* The request that takes a delivered torque model_mNm to 0 within one tick
 * of dt_us by the same model (a request of the opposite sign while the
 * lag decays; 0 from dt = 2 tau on). The traction stage uses it to take a
 * drive torque out at once. */
int32_t torque_mon_zeroing_mNm(int32_t model_mNm, uint32_t tau_us, uint32_t dt_us);

/* True if delivered_mNm lies outside the band around the predictions
 * [lo_mNm, hi_mNm] (either bound in either order), given the regen the
 * inverter reports available (>= 0); see the module comment. */
bool torque_mon_deviates(int32_t lo_mNm, int32_t hi_mNm, int32_t delivered_mNm, int32_t regen_avail_mNm);

/* Advance the model by dt_us (lag tau_us) and judge this tick's reported
 * torques: TORQUE_MON_FRONT / _REAR bits of the axles outside the band. */
uint8_t torque_mon_check(torque_mon_t *s, const brake_inputs_t *in, uint32_t tau_us, uint32_t dt_us);

/* Keep the requests this tick sends (shaft torque, > 0 drive) for the
 * next tick's check. */
void torque_mon_commit(torque_mon_t *s, int32_t front_mNm, int32_t rear_mNm);

#endif /* TORQUE_MON_H */
