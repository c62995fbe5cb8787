/* SPDX-License-Identifier: MIT */
#include "sensors.h"

#include <math.h>

#include "can_msgs.h"

#define RPM_PER_RADPS (60.0 / 6.283185307179586)

int32_t sensors_round_sat_i32(double x)
{
    if (isnan(x)) {
        return 0;
    }
    /* round(x) >= INT32_MAX exactly when x >= INT32_MAX - 0.5, and <= INT32_MIN
     * when x <= INT32_MIN + 0.5 (halves away from zero). */
    if (x >= (double)INT32_MAX - 0.5) {
        return INT32_MAX;
    }
    if (x <= (double)INT32_MIN + 0.5) {
        return INT32_MIN;
    }
    /* Inside, round without the library call: truncate, then step away from
     * zero when the dropped part is at least a half. Both are exact here
     * (|x| < 2^31, so x - t has no rounding error): round(x)'s integer. */
    const int64_t t = (int64_t)x;
    const double frac = x - (double)t;
    return (int32_t)(t + (int64_t)(frac >= 0.5) - (int64_t)(frac <= -0.5));
}

/* The inverter reports its torque in the steps the bus carries
 * (can_msgs_torque_report_mNm): the controller sees the same value whether
 * it runs in this process or over a link. */
static int32_t reported_torque_mNm(double torque_Nm)
{
    return can_msgs_torque_report_mNm(sensors_round_sat_i32(torque_Nm * 1000.0));
}

void sensors_measure(const plant_t *pl, const sensors_pedals_t *pedals, uint32_t now_us, brake_inputs_t *in)
{
    *in = (brake_inputs_t){0};
    in->now_us = now_us;
    in->master_cyl_pressure_kPa = sensors_round_sat_i32(pedals->master_cyl_pressure_kPa);
    /* Two independent travel sensors on the one pedal: same travel, each
     * rounded on its own channel (a fault injected on one leaves the other). */
    in->brake_pedal_permille = sensors_round_sat_i32(pedals->brake_pedal_permille);
    in->brake_pedal_b_permille = sensors_round_sat_i32(pedals->brake_pedal_permille);
    in->accel_pedal_permille = sensors_round_sat_i32(pedals->accel_pedal_permille);
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in->wheel_speed_mradps[i] = sensors_round_sat_i32(pl->w_radps[i] * 1000.0);
    }
    in->motor_speed_front_rpm = sensors_round_sat_i32(pl->motor_speed_radps[PLANT_AXLE_FRONT] * RPM_PER_RADPS);
    in->motor_speed_rear_rpm = sensors_round_sat_i32(pl->motor_speed_radps[PLANT_AXLE_REAR] * RPM_PER_RADPS);
    /* Truncate toward zero: the inverter never promises more than it has. */
    in->motor_regen_avail_front_mNm = (int32_t)floor(pl->regen_avail_Nm[PLANT_AXLE_FRONT] * 1000.0);
    in->motor_regen_avail_rear_mNm = (int32_t)floor(pl->regen_avail_Nm[PLANT_AXLE_REAR] * 1000.0);
    /* The shaft torque the motor gives after its response lag (and after an
     * injected motor-*-gain fault): what an inverter estimates from its phase
     * currents and reports. */
    in->motor_torque_actual_front_mNm = reported_torque_mNm(pl->motor_torque_Nm[PLANT_AXLE_FRONT]);
    in->motor_torque_actual_rear_mNm = reported_torque_mNm(pl->motor_torque_Nm[PLANT_AXLE_REAR]);
    in->motor_fault_front = false;
    in->motor_fault_rear = false;
    double i_lim_A = 0.0;
    double p_lim_W = 0.0;
    plant_bms_limits(pl, &i_lim_A, &p_lim_W);
    in->bms_charge_power_limit_W = (int32_t)floor(p_lim_W);
    in->bms_charge_current_limit_mA = (int32_t)floor(i_lim_A * 1000.0);
    in->bms_pack_voltage_mV = sensors_round_sat_i32(pl->battery_voltage_V * 1000.0);
    in->bms_soc_permille = sensors_round_sat_i32(pl->soc * 1000.0);
    /* The ESC's circuit pressure sensors read each axle's circuit (after an
     * injected hyd-*-gain fault: the pressure the modulator really built),
     * in the bus's 1 kPa steps; an ESC without them sends nothing. */
    for (int a = 0; a < PLANT_AXLES; a++) {
        int32_t *const p_kPa = (a == PLANT_AXLE_FRONT) ? &in->hyd_circuit_front_kPa : &in->hyd_circuit_rear_kPa;
        *p_kPa = (pl->p->hyd_feedback == PLANT_HYD_FEEDBACK_CIRCUIT) ? sensors_round_sat_i32(pl->hyd_pressure_kPa[a])
                                                                      : BRAKE_PRESSURE_UNKNOWN_kPa;
    }
    /* A body-fixed accelerometer reads the specific force: dv/dt + g sin(grade). */
    in->accel_long_mmps2 = sensors_round_sat_i32((pl->accel_mps2 + pl->p->gravity_mps2 * sin(pl->grade_rad)) * 1000.0);
}
