/* SPDX-License-Identifier: MIT */
#include "thermal.h"

#include <math.h>

double thermal_decay(double dt_s, double r_K_per_W, double c_J_per_K)
{
    return exp(-dt_s / (r_K_per_W * c_J_per_K));
}

double thermal_step_C(double temp_C, double loss_W, double coolant_C, double r_K_per_W, double decay)
{
    const double steady_C = coolant_C + loss_W * r_K_per_W;
    return steady_C + (temp_C - steady_C) * decay;
}

double thermal_derate(double temp_C, double start_C, double limit_C)
{
    if (temp_C <= start_C) {
        return 1.0;
    }
    if (temp_C >= limit_C) {
        return 0.0;
    }
    return (limit_C - temp_C) / (limit_C - start_C);
}
