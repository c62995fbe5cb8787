/* SPDX-License-Identifier: MIT */
/*
 * Hydraulic stage of the control tick: the make-up of the demand the regen
 * does not brake, with the lead of a regen ramp-out, trimmed to the rear
 * limit (guard.h), the rear-to-front shift of independent pressures, and
 * the electronic brake force distribution while front wheels are under slip
 * control; plus the one pair of pressure <-> axle force conversions every
 * stage uses. Called once per tick by brake_ctrl_step() after the regen
 * slew (hyd_step), and by the bridge for the ABS's pressure model.
 */
#ifndef HYD_H
#define HYD_H

#include <stdbool.h>
#include <stdint.h>

#include "applied.h"
#include "brake_calib.h"
#include "brake_tick.h"
#include "fxp.h"

#define HYD_MN_PER_N 1000

/* The hydraulic lead applies to regen ramps up to this multiple of the
 * regen slew per tick: the steepest low-speed fade (full torque over the
 * fade band at z = 0.7) is about 1.3x the slew for ma2020, a dropout step
 * is the whole regen force, 20x and more. */
#define HYD_LEAD_RAMP_SLEW_MULT 4

/* Passes of the rear trims to the guard (each cuts at least 1 N; two
 * suffice in practice, the rest is margin). */
#define HYD_TRIM_PASSES 4

/* Rounding of a conversion: down and up decide on which side of curve I
 * an axle force is counted; nearest for the equivalent circuit pressure. */
typedef enum { HYD_ROUND_DOWN, HYD_ROUND_UP, HYD_ROUND_NEAREST } hyd_round_t;

/* State slice of brake_ctrl_t. */
typedef struct {
    int32_t p_front_kPa;          /* last commanded pressures (slew state) */
    int32_t p_rear_kPa;
    int32_t regen_drop_filt_mN;   /* low-passed regen lost per tick while it ramps out (lead) */
} hyd_state_t;

/* Axle force (N) of p_kPa (>= 0) on calipers of gain_mN_per_kPa (> 0),
 * rounded as asked; 64-bit product, saturated. */
static inline int32_t hyd_force_N(int32_t p_kPa, int32_t gain_mN_per_kPa, hyd_round_t round)
{
    int32_t force_N;
    if (round == HYD_ROUND_NEAREST) {
        force_N = fxp_muldiv_round_sat(p_kPa, gain_mN_per_kPa, HYD_MN_PER_N);
    } else {
        const int64_t up_mN = (round == HYD_ROUND_UP) ? ((int64_t)HYD_MN_PER_N - 1) : 0;
        const int64_t num = ((int64_t)p_kPa * gain_mN_per_kPa) + up_mN;
        /* a 32-bit division (by a constant) when it fits: the same quotient */
        force_N = ((num >= (int64_t)INT32_MIN) && (num <= (int64_t)INT32_MAX)) ? ((int32_t)num / HYD_MN_PER_N)
                                                                                : fxp_sat_i32(num / HYD_MN_PER_N);
    }
    return force_N;
}

/* Pressure (kPa) giving force_N (>= 0) on calipers of gain_mN_per_kPa
 * (> 0), rounded as asked; 64-bit product, saturated. */
static inline int32_t hyd_pressure_kPa(int32_t force_N, int32_t gain_mN_per_kPa, hyd_round_t round)
{
    int32_t p_kPa;
    if (round == HYD_ROUND_NEAREST) {
        p_kPa = fxp_muldiv_round_sat(force_N, HYD_MN_PER_N, gain_mN_per_kPa);
    } else {
        const int64_t up = (round == HYD_ROUND_UP) ? ((int64_t)gain_mN_per_kPa - 1) : 0;
        const int64_t num = ((int64_t)force_N * HYD_MN_PER_N) + up;
        /* a 32-bit division when it fits: the same quotient */
        p_kPa = ((num >= (int64_t)INT32_MIN) && (num <= (int64_t)INT32_MAX)) ? ((int32_t)num / gain_mN_per_kPa)
                                                                              : fxp_sat_i32(num / gain_mN_per_kPa);
    }
    return p_kPa;
}

/* Lead of the make-up (N, >= 0) for regen_drop_N lost since the last tick,
 * dt_us long: the low-passed loss x hyd_lag_comp_us / dt, only in
 * BRAKE_MODE_NORMAL and only for ramps no steeper than
 * HYD_LEAD_RAMP_SLEW_MULT x the regen slew. Updates h->regen_drop_filt_mN. */
int32_t hyd_lead_N(const brake_calib_t *calib, hyd_state_t *h, uint8_t mode, int32_t regen_drop_N,
                   uint32_t dt_us);

/* Hydraulic braking force (N) of wheel pressures p_kPa[BRAKE_WHEELS] (the
 * ABS's model): each wheel has half its axle's gain. */
int32_t hyd_model_N(const brake_calib_t *calib, const int32_t p_kPa[BRAKE_WHEELS]);

/* The tick's pressures and hydraulic forces (t->p_*, t->hyd_*, t->lead_N,
 * t->z_eval_q15) from its demand, mode, regen and plan; trims t->reg_rear_*
 * to the guard at the forces applied predicts (none if applied is NULL),
 * then at the commanded ones; keeps the pressures and the lead filter in h. */
void hyd_step(const brake_calib_t *calib, hyd_state_t *h, const applied_state_t *applied, brake_tick_t *t);

#endif /* HYD_H */
