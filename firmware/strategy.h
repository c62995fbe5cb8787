/* SPDX-License-Identifier: MIT */
/*
 * Braking strategy: the plan of regen and hydraulic forces per axle for one
 * tick of normal braking, chosen by calib->strategy. CALIB_STRATEGY_CURVE_I
 * is Ma & Sun 2020 (distrib_split); CALIB_STRATEGY_IDEAL_MOTOR_FIRST is the
 * curve-I split with each axle's motor first and the hydraulics making up
 * each axle (with fixed beta_b hardware that is exactly distrib_split);
 * CALIB_STRATEGY_EFFICIENCY is Yang et al. 2020 section 4.2.2: at z <=
 * eff_z_split the regen force is split by the optimal rear share q of the
 * calibrated map, guarded by R13-H (rear never above curve I, or with
 * calib->rear_limit CALIB_REAR_LIMIT_R13H below z 0.15 within
 * strategy_rear_r13h_max_N; front adhesion utilisation within the
 * minimum-braking line), no hydraulic unless the
 * motors cannot meet the demand; above it ideal_motor_first, with the motors
 * fading out linearly between eff_z_fade and z_emergency_on. Called once
 * per tick by brake_ctrl_step(); pure.
 *
 * Integer rules as distrib.h: rear forces are floors, fronts the remainder,
 * so rounding only moves force to the front and the four forces sum to the
 * demand.
 */
#ifndef STRATEGY_H
#define STRATEGY_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_err.h"
#include "brake_calib.h"
#include "brake_tick.h"
#include "distrib.h"

/* R13-H minimum braking for an axle using adhesion k, 0.2 <= k <= 0.8:
 * z >= 0.10 + coeff (k - 0.20) (coeff is calib->r13h_k_coeff_q15). */
#define STRATEGY_R13H_K_MIN_q15 6554 /* 0.20 */
#define STRATEGY_R13H_Z_MIN_q15 3277 /* 0.10 */
/* R13-H front-before-rear lock order holds for 0.15 <= z <= 0.8. */
#define STRATEGY_R13H_Z_ORDER_q15 4915 /* 0.15 */
/* The rear allowance is planned this far (per mille: 1 %) inside the R13-H
 * line: a design margin for the applied-force observer's model of the
 * actuators, whose predicted rear the plant's can exceed by a few newtons. */
#define STRATEGY_R13H_MARGIN_PERMILLE 10
/* The allowance above curve I is at most this (N) in the taper's 32-bit
 * product: far above any car's (a 3.5 t car's rear load times the
 * line's k at z 0.15 is about 2 kN above curve I). */
#define STRATEGY_R13H_ABOVE_MAX_N 65535
#define STRATEGY_PERMILLE 1000

typedef struct {
    distrib_t split;              /* regen and hydraulic forces per axle, N */
    int32_t hyd_rear_share_q15;   /* rear share of the hydraulic make-up, 0 .. 1.0 */
} strategy_plan_t;

/* Plan for demand force_N (>= 0) at braking strength z_q15 (0 .. 1.0),
 * vehicle speed speed_mmps and available regen tyre forces (N, < 0 taken as
 * 0). Every product is 64-bit; no overflow for int32 inputs. Returns
 * BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_STRATEGY. */
int strategy_plan(const brake_calib_t *calib, int32_t z_q15, int32_t force_N, int32_t speed_mmps,
                  int32_t reg_max_front_N, int32_t reg_max_rear_N, strategy_plan_t *out);

/* strategy_plan with the stability guard's verdict (stab.h): with
 * rear_curve_i the efficiency strategy keeps the rear at or below curve I
 * even where R13-H would allow more. */
int strategy_plan_guarded(const brake_calib_t *calib, int32_t z_q15, int32_t force_N, int32_t speed_mmps,
                          int32_t reg_max_front_N, int32_t reg_max_rear_N, bool rear_curve_i, strategy_plan_t *out);

/* Whether the calibration lets the rear above curve I within R13-H: its
 * rear_limit is CALIB_REAR_LIMIT_R13H and its strategy the efficiency one
 * (curve_i and ideal_motor_first keep curve I as a hard limit). */
bool strategy_r13h_allowed(const brake_calib_t *calib);

/* Whether the allowance is in force this tick: allowed, and the stability
 * guard has not taken it away (rear_curve_i, brake_tick_t.rear_curve_i). */
bool strategy_r13h_in_force(const brake_calib_t *calib, bool rear_curve_i);

/* Optimal rear share q (Q15, 0 .. 1.0) at speed_mmps and total regen force
 * force_N: bilinear in the calibrated map, clamped at its edges, rounding
 * as fxp_interp2d_i32 (error below 1 LSB). */
int32_t strategy_q_rear_q15(const brake_calib_t *calib, int32_t speed_mmps, int32_t force_N);

/* Largest front axle force (N, >= 0) R13-H allows at z_q15: adhesion
 * utilisation k_f = F_f / F_z1 <= 0.20 + max(0, z - 0.10) / coeff, with
 * F_z1 = G s(z) (the curve-I front share is F_z1 / G); rounded down,
 * saturated. */
int32_t strategy_front_max_N(const brake_calib_t *calib, int32_t z_q15);

/* Rear axle force (N, >= 0) calib->rear_limit allows regardless of curve I
 * at z_q15: 0 unless strategy_r13h_allowed(calib), or at z >= 0.15 (R13-H's
 * front-before-rear band) or at z >= calib->r13h_z_end_q15 (the allowance
 * ends early enough that a hand-over's over-braking stays below 0.15); below
 * it, rear
 * adhesion utilisation k_r = F_r / F_z2 <= 0.20 + max(0, z - 0.10) / coeff
 * (the minimum-braking line, as strategy_front_max_N), F_z2 = G (1 - s(z));
 * rounded down, saturated. */
int32_t strategy_rear_r13h_max_N(const brake_calib_t *calib, int32_t z_q15);

/* The R13-H minimum-braking line itself as the guard holds the rear to it
 * at a commanded or predicted strength (N, >= 0): as
 * strategy_rear_r13h_max_N's line with its design margin, up to R13-H's
 * z 0.15, without the plan's taper and early end (those are the plan's
 * margin for the strength the actuators may yet add). 0 unless
 * strategy_r13h_allowed(calib). */
int32_t strategy_rear_r13h_line_N(const brake_calib_t *calib, int32_t z_q15);

/* Motor fade factor of the efficiency strategy (Q15): 1.0 up to eff_z_fade,
 * linear to 0 at z_emergency_on, 0 beyond; rounded as fxp_lerp_i32. */
int32_t strategy_fade_q15(const brake_calib_t *calib, int32_t z_q15);

/* Curve-I split with each axle's motor first and each axle's hydraulic
 * making up its curve-I force (independent hydraulics). force_N >= 0,
 * front_share_q15 0 .. 1.0, regen maxima < 0 taken as 0. */
void strategy_ideal_motor_first(int32_t force_N, int32_t front_share_q15, int32_t reg_max_front_N,
                                int32_t reg_max_rear_N, distrib_t *out);

/* Plan stage of brake_ctrl_step(): t->target_*_mNm (within t->lim) and
 * t->hyd_rear_share_q15 from the tick's demand, mode, speed and available
 * regen. Regen only in BRAKE_MODE_NORMAL outside the safe state; else the
 * targets are 0 and the make-up is split at beta_b (with independent
 * pressures in emergency: at curve I). */
void strategy_tick(const brake_calib_t *calib, brake_tick_t *t);

#endif /* STRATEGY_H */
