/* SPDX-License-Identifier: MIT */
/*
 * Validation of a calibration before the controller uses it: every table
 * increasing, shares and efficiencies within 0 .. 1.0, magnitudes below the
 * limits under which no product overflows, beta_b at or above curve I over
 * normal braking and agreeing with the caliper gains on one circuit, the
 * selected demand table and strategy filled in, ABS and lamp thresholds
 * consistent, caps a whole number of CAN steps. Called by brake_ctrl_init()
 * (and by the tools that load calibration images); pure.
 */
#ifndef CALIB_CHECK_H
#define CALIB_CHECK_H

#include "brake_calib.h"
#include "brake_err.h"

/* In CALIB_HYD_FIXED, gain_front / (gain_front + gain_rear) may differ from
 * beta_b by at most this much (0.01 in Q15). */
#define CALIB_CHECK_BETA_GAIN_TOL_q15 328
/* Upper bound of hyd_lag_comp_us, hyd_tau_us, motor_tau_us and abs_predict_us: a lead
 * longer than the slowest hydraulics anyone builds is a typo. */
#define CALIB_CHECK_LAG_MAX_us 200000u
/* Upper bound of demand_hold_us: 0.5 s, five times the 0.1 s the vehicle
 * tables use; beyond it a driver's change of demand is ignored for longer
 * than a reaction time. */
#define CALIB_CHECK_DEMAND_HOLD_MAX_us 500000u
/* ABS slips above 0.5 are past any tyre's optimum: a calibration typo. */
#define CALIB_CHECK_ABS_SLIP_MAX_q15 16384u

/* BRAKE_OK if calib is usable, BRAKE_ERR_CALIB if not, BRAKE_ERR_NULL for
 * NULL. */
brake_err_t calib_check(const brake_calib_t *calib);

#endif /* CALIB_CHECK_H */
