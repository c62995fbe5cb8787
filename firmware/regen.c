/* SPDX-License-Identifier: MIT */
#include "regen.h"

#include "diag.h"
#include "fxp.h"
#include "limit.h"
#include "mode.h"

void regen_available(const brake_calib_t *calib, const brake_inputs_t *in, brake_tick_t *t)
{
    (void)limit_regen(calib, in->motor_speed_front_rpm, in->motor_speed_rear_rpm, in->motor_regen_avail_front_mNm,
                      in->motor_regen_avail_rear_mNm, in->motor_fault_front, in->motor_fault_rear,
                      limit_battery_power_W(in->bms_charge_power_limit_W, in->bms_pack_voltage_mV,
                                            in->bms_charge_current_limit_mA),
                      &t->lim);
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
        t->reg_front_mNm = fxp_min_i32(limit_slew_torque_mNm(calib, r->front_mNm, t->target_front_mNm, t->dt_us),
                                       t->lim.torque_front_mNm);
        t->reg_rear_mNm = fxp_min_i32(limit_slew_torque_mNm(calib, r->rear_mNm, t->target_rear_mNm, t->dt_us),
                                      t->lim.torque_rear_mNm);
    }
    t->reg_front_N = limit_force_from_torque_N(calib, t->reg_front_mNm, calib->gear_ratio_front_milli);
    t->reg_rear_N = limit_force_from_torque_N(calib, t->reg_rear_mNm, calib->gear_ratio_rear_milli);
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
        t->reg_front_N = limit_force_from_torque_N(calib, t->reg_front_mNm, calib->gear_ratio_front_milli);
        t->reg_rear_N = limit_force_from_torque_N(calib, t->reg_rear_mNm, calib->gear_ratio_rear_milli);
    }
}

void regen_commit(regen_state_t *r, const brake_tick_t *t)
{
    r->front_mNm = t->reg_front_mNm;
    r->rear_mNm = t->reg_rear_mNm;
}
