/* SPDX-License-Identifier: MIT */
#include "mode.h"

uint8_t mode_next(const brake_calib_t *calib, uint8_t prev_mode, int32_t z_q15)
{
    if (z_q15 <= 0) {
        return BRAKE_MODE_DRIVE;
    }
    if (z_q15 >= (int32_t)calib->z_emergency_on_q15) {
        return BRAKE_MODE_EMERGENCY;
    }
    if (prev_mode == BRAKE_MODE_EMERGENCY && z_q15 >= (int32_t)calib->z_emergency_off_q15) {
        return BRAKE_MODE_EMERGENCY;
    }
    return BRAKE_MODE_NORMAL;
}

bool mode_regen_allowed(uint8_t mode)
{
    return mode == BRAKE_MODE_NORMAL;
}

bool mode_hyd_apply_unlimited(uint8_t mode)
{
    return mode == BRAKE_MODE_EMERGENCY;
}
