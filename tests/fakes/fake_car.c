/* SPDX-License-Identifier: MIT */
#include "fake_car.h"

#include "monitor.h"

#define G_mmps2 9807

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
