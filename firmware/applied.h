/* SPDX-License-Identifier: MIT */
/*
 * Observer of the braking forces the actuators actually apply, and the trim
 * of the rear command that keeps them on the rear limit. The commanded split
 * is never above curve I, but the motors answer within ~10 ms and the
 * hydraulics within ~40 ms: when regen moves from the front motor to the
 * front hydraulics (the low-speed fade, a harder pedal), the applied front
 * force trails its command while the rear motor's does not, and the applied
 * rear force rises above curve I. The observer models each axle's motor
 * force and circuit pressure as first-order lags of their commands
 * (calib->motor_tau_us, calib->hyd_tau_us, the pressure rate limit), and the
 * hydraulic stage cuts the rear regen until the force predicted one tick
 * ahead is within the guard (guard.h) at the predicted front force; the
 * make-up takes over what it cuts. brake_ctrl_step() advances the observer
 * first in the tick (applied_advance), hyd_step() trims
 * (applied_trim_rear_regen), and brake_ctrl_step() keeps the tick's final
 * commands (applied_commit).
 */
#ifndef APPLIED_H
#define APPLIED_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_tick.h"

/* State slice of brake_ctrl_t: the modelled applied state now, and the
 * commands acting on it since the last tick. */
typedef struct {
    int32_t motor_front_mN;   /* modelled regen tyre force of each motor */
    int32_t motor_rear_mN;
    int32_t p_front_Pa;       /* modelled circuit pressure of each axle */
    int32_t p_rear_Pa;
    int32_t cmd_motor_front_N; /* last tick's final commands */
    int32_t cmd_motor_rear_N;
    int32_t cmd_p_front_kPa;
    int32_t cmd_p_rear_kPa;
    int32_t rear_request_model_prev_mNm; /* the torque monitor's rear model last tick (shaft, < 0 regen) */
    bool rear_not_following;   /* the rear reports more regen than its requests allow: it is not
                                * coming down with its request (applied_measure) */
} applied_state_t;

/* How far a rear motor's reported regen may lie above its requests' model
 * before it counts as not following its request: the inverter's specified
 * torque accuracy, +-5 % of the request or +-5 Nm at low torque, whichever
 * is larger (the torque monitor's band doubles the relative part for its
 * model's error; here the one-tick skew of a late frame is allowed
 * separately, and the report's rounding, half a 0.256 Nm bus step, and the
 * model's bilinear step, 0.7 % of one tick's change, lie inside 5 Nm). */
#define APPLIED_FOLLOW_ABS_mNm 5000
#define APPLIED_FOLLOW_REL_q15 1638 /* 0.05 */

/* The model's step factors over one calibrated tick (calib->tick_us),
 * computed once per tick by applied_consts(): the prediction and the trim
 * passes share them instead of dividing again. */
typedef struct {
    int32_t alpha_motor_q15;  /* applied_alpha_q15(motor_tau_us, tick_us) */
    int32_t alpha_hyd_q15;    /* applied_alpha_q15(hyd_tau_us, tick_us) */
    int32_t rate_Pa;          /* the hydraulic unit's pressure rate over one tick */
} applied_consts_t;

/* Modelled applied axle forces (N), front and rear. */
typedef struct {
    int32_t front_N;
    int32_t rear_N;
} applied_forces_t;

/* The braking force the model says the wheels apply now, both axles
 * together (N, >= 0 while braking), split into the motors' regen and the
 * hydraulics' part: their tolerances differ (decel_mon.h). */
typedef struct {
    int32_t motor_N;
    int32_t hyd_N;
} applied_total_t;

/* Step factor of a first-order lag of tau_us over dt_us, Q15: the bilinear
 * 2 dt / (2 tau + dt), which is never below the exact 1 - exp(-dt / tau),
 * so a rising rear is never predicted short. 1.0 for tau_us = 0. */
int32_t applied_alpha_q15(uint32_t tau_us, uint32_t dt_us);

/* Correct the motor forces by what the inverters report delivering
 * (in->motor_torque_actual_*_mNm, regen < 0), where the inverter is
 * trusted (no fault, status not lost): the front no higher and the rear no
 * lower than reported, so a motor that gives less at the front or more at
 * the rear than asked is trimmed against at once, before the torque monitor
 * takes it out. A rear that reports more regen than both this tick's and the
 * last tick's response to its requests (the torque monitor's model,
 * rear_request_model_mNm: shaft torque, regen < 0) by more than the
 * inverter's accuracy (APPLIED_FOLLOW_ABS_mNm, APPLIED_FOLLOW_REL_q15)
 * is not following its request (a
 * motor at its envelope that a gain fault keeps there): then the prediction
 * does not let it come down (applied_predict), and the trim takes the whole
 * rear regen request out, which the make-up hands to the hydraulics; a
 * faulty motor then shows its deviation to the torque monitor at once.
 * Call after applied_advance(). */
void applied_measure(const brake_calib_t *calib, applied_state_t *a, const brake_inputs_t *in,
                     int32_t rear_request_model_mNm);

/* The step factors of calib's tick for applied_predict / _trim_rear_regen. */
applied_consts_t applied_consts(const brake_calib_t *calib);

/* Advance the model by dt_us under the commands kept by applied_commit(). */
void applied_advance(const brake_calib_t *calib, applied_state_t *a, uint32_t dt_us);

/* The axle forces the model predicts one calibrated tick ahead if the
 * tick's commands in t (regen forces, pressures) are applied. */
applied_forces_t applied_predict(const brake_calib_t *calib, const applied_state_t *a, const applied_consts_t *k,
                                 const brake_tick_t *t);

/* If the predicted rear force is above the guard at the predicted front
 * force (curve I at the highest of t->dem.z_q15, the predicted and the
 * commanded total's strength; R13-H at the commanded one, or the larger of
 * the other two if that is lower) and rear regen
 * is left, cut t->reg_rear_mNm / t->reg_rear_N (not below 0) so the
 * predicted rear falls by the excess. Returns true if it cut. Not in
 * BRAKE_MODE_DRIVE. */
bool applied_trim_rear_regen(const brake_calib_t *calib, const applied_state_t *a, const applied_consts_t *k,
                             brake_tick_t *t);

/* The modelled applied force of a now (regen and hydraulic parts, N,
 * truncated: pressures in whole kPa; each saturates at the int32 range). */
applied_total_t applied_total(const brake_calib_t *calib, const applied_state_t *a);

/* Keep the tick's final regen forces and pressures for the next advance. */
void applied_commit(applied_state_t *a, const brake_tick_t *t);

#endif /* APPLIED_H */
