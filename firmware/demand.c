/* SPDX-License-Identifier: MIT */
#include "demand.h"

#include "fxp.h"

int demand_compute(const brake_calib_t *calib, int32_t master_cyl_pressure_kPa,
                   int32_t brake_pedal_permille, demand_t *out)
{
    return demand_compute_source(calib, (calib != NULL) ? calib->demand_source : 0u, master_cyl_pressure_kPa,
                                 brake_pedal_permille, out);
}

int demand_compute_source(const brake_calib_t *calib, uint8_t source, int32_t master_cyl_pressure_kPa,
                          int32_t brake_pedal_permille, demand_t *out)
{
    if (out == NULL) {
        return BRAKE_ERR_NULL;
    }
    out->z_q15 = 0;
    out->force_N = 0;
    out->flags = 0u;
    if (calib == NULL) {
        return BRAKE_ERR_NULL;
    }

    const int32_t *axis;
    const uint16_t *z_table;
    int32_t input;
    if (source == CALIB_DEMAND_SRC_MCP) {
        axis = calib->demand_mcp_kPa;
        z_table = calib->demand_mcp_z_q15;
        input = master_cyl_pressure_kPa;
    } else if (source == CALIB_DEMAND_SRC_PEDAL) {
        axis = calib->demand_pedal_permille;
        z_table = calib->demand_pedal_z_q15;
        input = brake_pedal_permille;
    } else {
        return BRAKE_ERR_DEMAND_SOURCE;
    }

    /* Beyond the top the driver asks for more than the map knows: report it
     * so a stuck or miscalibrated sensor is visible, but brake at the top. */
    if (input > axis[CALIB_DEMAND_POINTS - 1u]) {
        out->flags |= DEMAND_SATURATED;
    }
    const int32_t z = fxp_interp1d_i32_u16(axis, z_table, CALIB_DEMAND_POINTS, input);
    out->z_q15 = fxp_clamp_i32(z, 0, FXP_Q15_ONE);
    out->force_N = fxp_max_i32(fxp_q15_mul_sat(calib->weight_N, out->z_q15), 0);
    return BRAKE_OK;
}
