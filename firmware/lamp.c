/* SPDX-License-Identifier: MIT */
#include "lamp.h"

#include "fxp.h"

bool lamp_update(const brake_calib_t *calib, bool *regen_lit, const brake_tick_t *t)
{
    const int32_t regen_decel_mmps2 =
        fxp_muldiv_round_sat(t->reg_front_N + t->reg_rear_N, BRAKE_GRAVITY_mmps2, calib->weight_N);
    if (regen_decel_mmps2 >= calib->lamp_on_decel_mmps2) {
        *regen_lit = true;
    } else if (regen_decel_mmps2 < calib->lamp_off_decel_mmps2) {
        *regen_lit = false;
    } else {
        /* between the thresholds: keep (hysteresis) */
    }
    return (t->dem.z_q15 > 0) || *regen_lit;
}
