/* SPDX-License-Identifier: MIT */
#include "regen.h"

#include "diag.h"
#include "fxp.h"
#include "limit.h"
#include "mode.h"

/* A rise of the demand beyond this in one tick (N; any car: a full stop
 * demand is below 30 kN) is followed only up to it, which keeps the
 * share's product within 64 bits with room. */
#define REGEN_RISE_MAX_N 1000000

void regen_init(const brake_calib_t *calib, regen_state_t *r)
{
    *r = (regen_state_t){0};
    regen_set_calib(calib, r);
}

void regen_set_calib(const brake_calib_t *calib, regen_state_t *r)
{
    r->rampout_front_ms_mmps2_per_rpm = limit_rampout_ms_mmps2_per_rpm(calib, calib->gear_ratio_front_milli);
    r->rampout_rear_ms_mmps2_per_rpm = limit_rampout_ms_mmps2_per_rpm(calib, calib->gear_ratio_rear_milli);
}

/* The tick's deceleration for the ramp-out (mm/s^2, >= 0): the demanded
 * z g, or the accelerometer's if it shows more (road load, a trailing
 * friction brake). */
static int32_t rampout_decel_mmps2(const brake_tick_t *t)
{
    const int32_t demanded_mmps2 = fxp_q15_mul_floor_pos(BRAKE_GRAVITY_mmps2, fxp_max_i32(t->dem.z_q15, 0));
    const int32_t measured_mmps2 =
        (t->accel_mmps2 == BRAKE_ACCEL_UNKNOWN_mmps2) ? 0 : fxp_sat_i32(-(int64_t)t->accel_mmps2);
    return fxp_max_i32(demanded_mmps2, measured_mmps2);
}

/* One axle's availability capped at what its slew can still ramp out. */
static void cap_rampout(const brake_calib_t *calib, int32_t k_ms_mmps2_per_rpm, int32_t speed_rpm, int32_t decel_mmps2,
                        int axle, int32_t *torque_mNm, int32_t *force_N, uint32_t *flags)
{
    const int32_t cap_mNm = limit_rampout_cap_mNm(calib, k_ms_mmps2_per_rpm, speed_rpm, decel_mmps2);
    if (cap_mNm < *torque_mNm) {
        *torque_mNm = cap_mNm;
        *force_N = limit_force_from_torque_N(calib, cap_mNm, axle);
        *flags |= LIMIT_FLAG_SPEED_FADE;
    }
}

void regen_available(const brake_calib_t *calib, const regen_state_t *r, const brake_inputs_t *in, brake_tick_t *t)
{
    (void)limit_regen(calib, in->motor_speed_front_rpm, in->motor_speed_rear_rpm, in->motor_regen_avail_front_mNm,
                      in->motor_regen_avail_rear_mNm, in->motor_fault_front, in->motor_fault_rear,
                      limit_battery_power_W(in->bms_charge_power_limit_W, in->bms_pack_voltage_mV,
                                            in->bms_charge_current_limit_mA),
                      &t->lim);
    /* The slew ramps regen out before the cut-off drops it: the hydraulics
     * take it over at the rate they are built for, not in one tick. */
    const int32_t decel_mmps2 = rampout_decel_mmps2(t);
    cap_rampout(calib, r->rampout_front_ms_mmps2_per_rpm, in->motor_speed_front_rpm, decel_mmps2, LIMIT_AXLE_FRONT,
                &t->lim.torque_front_mNm, &t->lim.force_front_N, &t->lim.flags);
    cap_rampout(calib, r->rampout_rear_ms_mmps2_per_rpm, in->motor_speed_rear_rpm, decel_mmps2, LIMIT_AXLE_REAR,
                &t->lim.torque_rear_mNm, &t->lim.force_rear_N, &t->lim.flags);
    /* So does a wheel under slip control, at once (the motor would work
     * against the valves through the differential); the hydraulic make-up
     * takes it over. */
    if (t->diag_off_front || (t->abs_prev_mask & BRAKE_WHEELS_FRONT_MASK) != 0u) {
        t->lim.torque_front_mNm = 0;
        t->lim.force_front_N = 0;
    }
    if (t->diag_off_rear || (t->abs_prev_mask & BRAKE_WHEELS_REAR_MASK) != 0u) {
        t->lim.torque_rear_mNm = 0;
        t->lim.force_rear_N = 0;
    }
}

/* cur moved toward target by at most up (rising) or down (falling). */
static int32_t slew_up_down(int32_t cur, int32_t target, int32_t up, int32_t down)
{
    return (target > cur) ? fxp_slew_i32(cur, target, up) : fxp_slew_i32(cur, target, down);
}

/* Add to each axle's rising step its share of the demand's rise since the
 * last tick, in proportion to the axles' target forces (force = torque x
 * ratio / (r eff), the common factor cancels). */
static void follow_demand(const brake_calib_t *calib, const regen_state_t *r, const brake_tick_t *t,
                          int32_t *up_front_mNm, int32_t *up_rear_mNm)
{
    const int32_t rise_N = fxp_min_i32(t->dem.force_N - r->dem_prev_N, REGEN_RISE_MAX_N);
    if (rise_N <= 0) {
        return;
    }
    const int64_t wf = (int64_t)fxp_max_i32(t->target_front_mNm, 0) * calib->gear_ratio_front_milli;
    const int64_t wr = (int64_t)fxp_max_i32(t->target_rear_mNm, 0) * calib->gear_ratio_rear_milli;
    if (wf + wr <= 0) {
        return;
    }
    const int32_t rise_front_N = (int32_t)(((int64_t)rise_N * wf) / (wf + wr));
    *up_front_mNm += limit_torque_from_force_mNm(calib, rise_front_N, LIMIT_AXLE_FRONT);
    *up_rear_mNm += limit_torque_from_force_mNm(calib, rise_N - rise_front_N, LIMIT_AXLE_REAR);
}

void regen_slew(const brake_calib_t *calib, const regen_state_t *r, brake_tick_t *t)
{
    t->prev_front_mNm = r->front_mNm;
    t->prev_rear_mNm = r->rear_mNm;
    /* Rear motor lost: the front keeps at most the regen it had, and the
     * hydraulics take the lost part; ramping the front in while the
     * hydraulics release would overlap them by their 30 ms of extra lag and
     * over-brake. (Front lost: the rear cannot take more anyway, curve I.) */
    if ((t->diag_active_mask & DIAG_BIT(DIAG_ID_INV_REAR)) != 0u) {
        t->target_front_mNm = fxp_min_i32(t->target_front_mNm, r->front_mNm);
    }
    t->reg_front_mNm = 0;
    t->reg_rear_mNm = 0;
    if (t->mode != BRAKE_MODE_EMERGENCY) {
        /* Ramps are for comfort only: what the motor cannot give now is
         * dropped at once and the hydraulic make-up takes it over. */
        const int32_t step_mNm = limit_step_for_dt(calib->regen_torque_rate_mNm_per_s, t->dt_us);
        int32_t up_front_mNm = step_mNm;
        int32_t up_rear_mNm = step_mNm;
        follow_demand(calib, r, t, &up_front_mNm, &up_rear_mNm);
        t->reg_front_mNm =
            fxp_min_i32(slew_up_down(r->front_mNm, t->target_front_mNm, up_front_mNm, step_mNm), t->lim.torque_front_mNm);
        t->reg_rear_mNm =
            fxp_min_i32(slew_up_down(r->rear_mNm, t->target_rear_mNm, up_rear_mNm, step_mNm), t->lim.torque_rear_mNm);
    }
    t->reg_front_N = limit_force_from_torque_N(calib, t->reg_front_mNm, LIMIT_AXLE_FRONT);
    t->reg_rear_N = limit_force_from_torque_N(calib, t->reg_rear_mNm, LIMIT_AXLE_REAR);
    /* The ramp down is for the hydraulics to take over; regen the driver no
     * longer asks for at all (a released pedal) only over-brakes: never more
     * than the demand, both axles cut by one factor (a lower strength moves
     * curve I's share to the rear, so the split stays below it). */
    const int32_t reg_N = t->reg_front_N + t->reg_rear_N;
    const int32_t dem_N = fxp_max_i32(t->dem.force_N, 0);
    if (reg_N > dem_N) {
        const int32_t k_q15 = fxp_muldiv_round_sat(dem_N, FXP_Q15_ONE, reg_N);
        t->reg_front_mNm = fxp_q15_mul_floor_pos(t->reg_front_mNm, k_q15);
        t->reg_rear_mNm = fxp_q15_mul_floor_pos(t->reg_rear_mNm, k_q15);
        t->reg_front_N = limit_force_from_torque_N(calib, t->reg_front_mNm, LIMIT_AXLE_FRONT);
        t->reg_rear_N = limit_force_from_torque_N(calib, t->reg_rear_mNm, LIMIT_AXLE_REAR);
    }
}

void regen_commit(regen_state_t *r, const brake_tick_t *t)
{
    r->front_mNm = t->reg_front_mNm;
    r->rear_mNm = t->reg_rear_mNm;
    r->dem_prev_N = t->dem.force_N;
}
