/* SPDX-License-Identifier: MIT */
/*
 * The one rear-limit guard of the controller: how much rear axle force a
 * given front axle force allows at a braking strength, i.e. curve I, or,
 * where the calibration allows it for the efficiency strategy
 * (strategy_r13h_allowed) and the stability guard (stab.h) has not taken it
 * away this tick, the larger R13-H allowance below z 0.15
 * (strategy_rear_r13h_max_N). The hydraulic stage
 * trims to it (exactly, no tolerance), the handover bridge trims to it, and
 * brake_ctrl_step() judges BRAKE_DIAG_ABOVE_CURVE_I and the diagnostics'
 * self-check against it plus GUARD_TOL_N. Pure.
 */
#ifndef GUARD_H
#define GUARD_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_tick.h"

/* The judges' tolerance: commanded forces come from whole-kPa pressures of
 * gains up to 1.6 N/kPa, rear rounded up, plus the rounding of the split. */
#define GUARD_TOL_N 2

/* Braking strength of a total axle force_N, Q15, clamped to 0 .. 1.0. */
int32_t guard_z_of_force_q15(const brake_calib_t *calib, int32_t force_N);

/* Largest rear axle force (N) allowed with front_N at both strengths z_dem
 * and z_cmd (Q15): curve I at the higher one (the front share of curve I
 * grows with z), or, if larger, the R13-H allowance at the smaller of its
 * two values (0 unless strategy_r13h_allowed(calib), and 0 with
 * curve_i_only: the stability guard's fallback, brake_tick_t.rear_curve_i). */
int32_t guard_rear_max_N(const brake_calib_t *calib, int32_t front_N, int32_t z_dem_q15,
                         int32_t z_cmd_q15, bool curve_i_only);

/* True if rear_N exceeds guard_rear_max_N(front_N, z_dem, z_cmd) by more
 * than GUARD_TOL_N. */
bool guard_rear_above(const brake_calib_t *calib, int32_t front_N, int32_t rear_N, int32_t z_dem_q15,
                      int32_t z_cmd_q15, bool curve_i_only);

/* How far rear_N is above guard_rear_max_N(front_N, z_dem, z_cmd), N; 0 if
 * not above. */
int32_t guard_rear_excess_N(const brake_calib_t *calib, int32_t front_N, int32_t rear_N, int32_t z_dem_q15,
                            int32_t z_cmd_q15, bool curve_i_only);

/* If the tick's commanded rear force is above the guard at t->dem.z_q15 and
 * z_cmd_q15 (curve I only with t->rear_curve_i) and rear regen is left, cut the rear regen (t->reg_rear_mNm and
 * t->reg_rear_N, not below 0) by the excess. Returns true if it cut. */
bool guard_trim_rear_regen(const brake_calib_t *calib, brake_tick_t *t, int32_t z_cmd_q15);

#endif /* GUARD_H */
