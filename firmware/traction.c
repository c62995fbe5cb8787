/* SPDX-License-Identifier: MIT */
#include "traction.h"

#include "fxp.h"
#include "limit.h"
#include "mode.h"

int32_t traction_torque_mNm(int32_t accel_permille, int32_t envelope_mNm, bool fault)
{
    if (fault) {
        return 0;
    }
    const int32_t a = fxp_clamp_i32(accel_permille, 0, TRACTION_PEDAL_FULL_permille);
    return fxp_muldiv_round_sat(a, envelope_mNm, TRACTION_PEDAL_FULL_permille);
}

void traction_tick(const brake_calib_t *calib, const brake_inputs_t *in, brake_tick_t *t)
{
    t->trac_front_mNm = 0;
    t->trac_rear_mNm = 0;
    if (t->mode == BRAKE_MODE_DRIVE) {
        t->trac_front_mNm = traction_torque_mNm(in->accel_pedal_permille,
                                                limit_envelope_front_mNm(calib, in->motor_speed_front_rpm),
                                                in->motor_fault_front);
        t->trac_rear_mNm = traction_torque_mNm(in->accel_pedal_permille,
                                               limit_envelope_rear_mNm(calib, in->motor_speed_rear_rpm),
                                               in->motor_fault_rear);
    }
}
