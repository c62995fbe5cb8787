/* SPDX-License-Identifier: MIT */
/*
 * Regenerative braking limits: how much regen torque each motor may give this
 * tick (envelope, inverter report, faults, low-speed fade, battery
 * acceptance), the conversions between motor torque and tyre force, and the
 * per-tick slew limits for torque and pressure. Called once per tick by
 * brake_ctrl_step(); pure functions of calibration and inputs.
 */
#ifndef LIMIT_H
#define LIMIT_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_err.h"
#include "brake_calib.h"

/* Input magnitudes beyond these are clamped so that every product below fits
 * in 64 bits; they are far outside any passenger-car value. */
#define LIMIT_TORQUE_MAX_mNm 10000000   /* 10 kNm at a motor shaft */
#define LIMIT_FORCE_MAX_N 1000000       /* 1 MN at an axle */
#define LIMIT_SPEED_MAX_rpm 100000
#define LIMIT_RADIUS_MAX_um 2000000     /* brake_ctrl_init rejects larger radii */
#define LIMIT_RATIO_MAX_milli 100000    /* brake_ctrl_init rejects larger ratios */

/* Motor speed to shaft power: P_W = T_mNm * n_rpm * 2 pi / 60 / 1000, with
 * 2 pi / 60 approximated as 355 / 3390 (error 8e-8). */
#define LIMIT_RPM_TO_RADPS_NUM 355
#define LIMIT_RPM_TO_RADPS_DEN 3390
/* Ramp-out cap (limit_rampout_cap_mNm): times past 10 s leave regen
 * uncapped (10 s at any calibrated slew ramps out far more than a motor's
 * peak); decelerations past 3 g are taken as 3 g, which keeps
 * t_max x a within 32 bits. */
#define LIMIT_RAMPOUT_T_MAX_ms 10000
#define LIMIT_RAMPOUT_DECEL_MAX_mmps2 30000

/* Flags (limit_regen_t.flags) */
#define LIMIT_FLAG_FAULT_FRONT (1u << 0)
#define LIMIT_FLAG_FAULT_REAR (1u << 1)
#define LIMIT_FLAG_SPEED_FADE (1u << 2)      /* a motor is below regen_fade_start_rpm */
#define LIMIT_FLAG_BATTERY_LIMITED (1u << 3) /* both axles scaled to the battery limit */

typedef struct {
    int32_t torque_front_mNm; /* regen torque available at the front motor shaft, >= 0 */
    int32_t torque_rear_mNm;
    int32_t force_front_N;    /* the same as braking force at the front tyres, >= 0 */
    int32_t force_rear_N;
    int32_t fade_front_q15;   /* low-speed fade factor applied, 0 .. 1.0 */
    int32_t fade_rear_q15;
    int32_t battery_scale_q15; /* common battery factor applied, 1.0 if not limited */
    uint32_t flags;           /* LIMIT_FLAG_* */
} limit_regen_t;

/* Peak torque of a motor at |speed_rpm| from the calibration envelope (mNm,
 * interpolated, clamped at the table ends; |INT32_MIN| saturates). */
int32_t limit_envelope_front_mNm(const brake_calib_t *calib, int32_t speed_rpm);
int32_t limit_envelope_rear_mNm(const brake_calib_t *calib, int32_t speed_rpm);

/* Low-speed fade in Q15: 0 at or below regen_cutoff_rpm (so also for
 * reversing, negative speed), 1.0 at or above regen_fade_start_rpm, linear
 * and rounded half away from zero between. */
int32_t limit_fade_q15(const brake_calib_t *calib, int32_t speed_rpm);

/* Shaft power in W of torque_mNm at speed_rpm (both magnitudes, clamped to
 * LIMIT_*_MAX), rounded; 64-bit product, cannot overflow. */
int32_t limit_shaft_power_W(int32_t torque_mNm, int32_t speed_rpm);

/* Battery charge power the pack accepts now, W: min(bms power limit,
 * V * I limit) with negative inputs taken as 0; mV * mA in 64 bits. */
int32_t limit_battery_power_W(int32_t bms_charge_power_limit_W,
                               int32_t bms_pack_voltage_mV, int32_t bms_charge_current_limit_mA);

/* Axles of limit_force_from_torque_N and limit_torque_from_force_mNm. */
#define LIMIT_AXLE_FRONT 0
#define LIMIT_AXLE_REAR 1

/* Tyre force for a regen motor torque of axle (LIMIT_AXLE_*): F_N = T *
 * ratio / (eff * r), i.e. T_mNm * ratio_milli * 32768 / (eff_q15 * r_um),
 * with the axle's gear ratio and its path's regen efficiency
 * (calib->regen_eff_front_q15 at the front, gear_eff_q15 at the rear); |T|
 * clamped to LIMIT_TORQUE_MAX_mNm so the 64-bit product cannot overflow;
 * rounded. */
int32_t limit_force_from_torque_N(const brake_calib_t *calib, int32_t torque_mNm, int axle);

/* Motor torque of axle for a regen tyre force: T = F * r * eff / ratio,
 * i.e. F_N * r_um * eff_q15 / (32768 * ratio_milli); |F| clamped to
 * LIMIT_FORCE_MAX_N so the 64-bit product cannot overflow; rounded. */
int32_t limit_torque_from_force_mNm(const brake_calib_t *calib, int32_t force_N, int axle);

/* Available regen per axle this tick. Per motor: min(envelope(|rpm|),
 * inverter's reported availability) times the fade, 0 on a fault. Then if
 * the two shaft powers together exceed P_batt / regen_chain_eff, both torques
 * are scaled by the same factor P_allowed / (P_front + P_rear), rounded
 * toward zero so the pair never exceeds the battery. Returns BRAKE_OK or
 * BRAKE_ERR_NULL (then *out is all zero). */
int limit_regen(const brake_calib_t *calib, int32_t speed_front_rpm, int32_t speed_rear_rpm,
                 int32_t avail_front_mNm, int32_t avail_rear_mNm, bool fault_front, bool fault_rear,
                 int32_t battery_power_W, limit_regen_t *out);

/* Ramp-out factor of an axle (ms mm/s^2 per rpm): the time a motor at
 * n rpm takes to reach regen_cutoff_rpm at a deceleration of a mm/s^2 is
 * (n - n_cut) k / a ms, k = (2 pi / 60) r / ratio. Rounded down, at least 1,
 * saturated; 0 for a ratio <= 0. Computed once (regen_init). */
int32_t limit_rampout_ms_mmps2_per_rpm(const brake_calib_t *calib, int32_t gear_ratio_milli);

/* Largest regen torque (mNm, >= 0) the slew (regen_torque_rate_mNm_per_s)
 * can still ramp out before the motor at speed_rpm reaches
 * regen_cutoff_rpm at decel_mmps2: rate x time to cut-off (whole ms, rate
 * in whole mNm/ms), 0 at or below cut-off. LIMIT_TORQUE_MAX_mNm (no cap)
 * when not decelerating or when the time exceeds LIMIT_RAMPOUT_T_MAX_ms;
 * decelerations above LIMIT_RAMPOUT_DECEL_MAX_mmps2 count as that. 32-bit
 * division only (each tick). */
int32_t limit_rampout_cap_mNm(const brake_calib_t *calib, int32_t rampout_ms_mmps2_per_rpm, int32_t speed_rpm,
                              int32_t decel_mmps2);

/* Largest change allowed in one tick of dt_us for a rate in units per
 * second: rate * dt / 1e6, rounded, negative rate or dt gives 0; 64-bit
 * product, saturated. */
int32_t limit_step_for_dt(int32_t rate_per_s, uint32_t dt_us);

/* Regen torque magnitude moved from cur toward target by at most
 * regen_torque_rate_mNm_per_s * dt (mNm, no overflow). */
int32_t limit_slew_torque_mNm(const brake_calib_t *calib, int32_t cur_mNm, int32_t target_mNm,
                               uint32_t dt_us);

/* Pressure request moved from cur toward target by at most
 * hyd_pressure_rate_kPa_per_s * dt (kPa, no overflow). */
int32_t limit_slew_pressure_kPa(const brake_calib_t *calib, int32_t cur_kPa, int32_t target_kPa,
                                 uint32_t dt_us);

#endif /* LIMIT_H */
