/* SPDX-License-Identifier: MIT */
#include "fake_car.h"

#include "calib_fixture.h"
#include "fxp.h"
#include "monitor.h"

#define G_mmps2 9807

#define SPEED_60KMH_mmps 16667
#define MCP_AT_Z1_kPa 10000 /* the fixture's MCP map: 100 kPa dead band, then z 1.0 per 10 MPa */
#define Z_020_q15 6554      /* 0.2 */
#define PEDAL_Z020_permille 300
#define REGEN_AVAIL_mNm 200000
#define MRAD_PER_REV 6283

brake_inputs_t fake_car_braking_60kmh(void)
{
    brake_inputs_t in = {0};
    in.master_cyl_pressure_kPa = 100 + fxp_muldiv_round_sat(Z_020_q15, MCP_AT_Z1_kPa, FXP_Q15_ONE);
    in.brake_pedal_permille = PEDAL_Z020_permille;
    in.brake_pedal_b_permille = PEDAL_Z020_permille;
    const int32_t w = fxp_muldiv_round_sat(SPEED_60KMH_mmps, 1000000, CALIB_FIXTURE_RADIUS_um);
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        in.wheel_speed_mradps[i] = w;
    }
    const int32_t rpm = fxp_muldiv_round_sat(w, 60 * CALIB_FIXTURE_RATIO_milli, MRAD_PER_REV * 1000);
    in.motor_speed_front_rpm = rpm;
    in.motor_speed_rear_rpm = rpm;
    in.motor_regen_avail_front_mNm = REGEN_AVAIL_mNm;
    in.motor_regen_avail_rear_mNm = REGEN_AVAIL_mNm;
    in.bms_charge_power_limit_W = 100000;
    in.bms_charge_current_limit_mA = 500000;
    in.bms_pack_voltage_mV = 144000;
    in.bms_soc_permille = 400;
    return in;
}

void fake_car_follow(const brake_calib_t *cal, const brake_outputs_t *out, uint32_t dt_us, brake_inputs_t *in)
{
    const int64_t force_N = (int64_t)out->force_regen_front_N + out->force_regen_rear_N + out->force_hyd_front_N +
                            out->force_hyd_rear_N;
    if (force_N <= 0 || cal->weight_N <= 0) {
        return;
    }
    const int64_t decel_mmps2 = (force_N * G_mmps2) / cal->weight_N;
    /* Each wheel slows by the car's dv over the tyre radius (rounded). */
    const int64_t dv_nmps = (decel_mmps2 * (int64_t)dt_us); /* mm/s^2 x us = nm/s */
    const int64_t dw_mradps = (dv_nmps + cal->wheel_radius_um / 2) / cal->wheel_radius_um;
    for (int i = 0; i < BRAKE_WHEELS; i++) {
        const int64_t w = (int64_t)in->wheel_speed_mradps[i] - dw_mradps;
        in->wheel_speed_mradps[i] = (int32_t)((w > 0) ? w : 0);
    }
    const int64_t w_front = ((int64_t)in->wheel_speed_mradps[0] + in->wheel_speed_mradps[1]) / 2;
    const int64_t w_rear = ((int64_t)in->wheel_speed_mradps[2] + in->wheel_speed_mradps[3]) / 2;
    in->motor_speed_front_rpm = (int32_t)((w_front * cal->gear_ratio_front_milli) / MONITOR_MRADPS_PER_RPM_MILLI);
    in->motor_speed_rear_rpm = (int32_t)((w_rear * cal->gear_ratio_rear_milli) / MONITOR_MRADPS_PER_RPM_MILLI);
    in->accel_long_mmps2 = (int32_t)-decel_mmps2;
}
