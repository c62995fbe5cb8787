/* SPDX-License-Identifier: MIT */
#include "bound.h"

#include <math.h>
#include <stdbool.h>

#include "plant.h"

#define RPM_PER_RADPS (60.0 / 6.283185307179586)
#define BISECT_ITERATIONS 40
#define GOLDEN_ITERATIONS 30

static double axle_ratio(const plant_params_t *p, int axle)
{
    return axle == PLANT_AXLE_FRONT ? p->gear_ratio_front : p->gear_ratio_rear;
}

/* DC power (W, + into the battery) of one axle braking its wheels with
 * force_N (>= 0); false if the motor cannot (envelope, inverter current,
 * below cut-off). A direct motor spinning idle still draws its losses; the
 * CVT path's clutch opens at zero force. */
static bool axle_dc_W(const plant_params_t *p, int axle, double cutoff_rpm, double v_mps, double force_N,
                      double v_bus_V, double *dc_W)
{
    const double wm = axle_ratio(p, axle) * v_mps / p->wheel_radius_m;
    const bool cvt = axle == PLANT_AXLE_FRONT && p->cvt_ratio > 0.0;
    double t_m = 0.0;
    if (force_N > 0.0) {
        if (wm * RPM_PER_RADPS <= cutoff_rpm) {
            return false;
        }
        t_m = plant_regen_torque_for_wheel_Nm(p, axle, force_N * p->wheel_radius_m);
        if (t_m > plant_env_torque_Nm(p, axle, wm * RPM_PER_RADPS)) {
            return false;
        }
    } else if (cvt) {
        *dc_W = 0.0;
        return true;
    }
    const double p_e = -t_m * wm + plant_motor_loss_W(p, axle, -t_m, wm);
    const double i = plant_inverter_current_A(p, p_e, v_bus_V);
    if (-i > p->inverter_regen_current_max_A) {
        return false;
    }
    *dc_W = -i * v_bus_V;
    return true;
}

/* Largest force in [0, f_hi] the axle can take (feasibility is monotone). */
static double axle_force_max_N(const plant_params_t *p, int axle, double cutoff_rpm, double v_mps, double f_hi,
                               double v_bus_V)
{
    double dc;
    if (axle_dc_W(p, axle, cutoff_rpm, v_mps, f_hi, v_bus_V, &dc)) {
        return f_hi;
    }
    double lo = 0.0;
    double hi = f_hi;
    for (int k = 0; k < BISECT_ITERATIONS; k++) {
        double mid = 0.5 * (lo + hi);
        if (axle_dc_W(p, axle, cutoff_rpm, v_mps, mid, v_bus_V, &dc)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

typedef struct {
    const plant_params_t *p;
    double cutoff_rpm;
    double v_mps;
    double force_N;
    double v_bus_V;
    double front_max_N;
} ctx_t;

/* Both axles with rear force fr: the front takes the rest of the braking
 * up to its maximum, or nothing if that is better (friction does the rest). */
static double total_dc_W(const ctx_t *c, double fr)
{
    double dc_r = 0.0;
    if (!axle_dc_W(c->p, PLANT_AXLE_REAR, c->cutoff_rpm, c->v_mps, fr, c->v_bus_V, &dc_r)) {
        return -INFINITY;
    }
    double ff = fmin(c->force_N - fr, c->front_max_N);
    double dc_f = 0.0;
    double dc_f0 = 0.0;
    (void)axle_dc_W(c->p, PLANT_AXLE_FRONT, c->cutoff_rpm, c->v_mps, 0.0, c->v_bus_V, &dc_f0);
    if (ff > 0.0 && axle_dc_W(c->p, PLANT_AXLE_FRONT, c->cutoff_rpm, c->v_mps, ff, c->v_bus_V, &dc_f)) {
        dc_f0 = fmax(dc_f0, dc_f);
    }
    return dc_r + dc_f0;
}

double bound_power_W(const plant_params_t *p, double regen_cutoff_rpm, double v_mps, double force_N,
                     double v_bus_V, double accept_W, double rear_allow_N)
{
    if (!(force_N > 0.0) || !(v_mps > 0.0)) {
        return 0.0;
    }
    const double z = force_N / (p->mass_kg * p->gravity_mps2);
    const double rear_share = (p->cg_to_front_m - z * p->cg_height_m) / p->wheelbase_m;
    const double rear_i = fmin(force_N, fmax(fmax(0.0, force_N * rear_share), rear_allow_N));
    ctx_t c = {p, regen_cutoff_rpm, v_mps, force_N, v_bus_V, 0.0};
    c.front_max_N = axle_force_max_N(p, PLANT_AXLE_FRONT, regen_cutoff_rpm, v_mps, force_N, v_bus_V);
    const double rear_max = axle_force_max_N(p, PLANT_AXLE_REAR, regen_cutoff_rpm, v_mps, rear_i, v_bus_V);

    double best_x = 0.0;
    double best = total_dc_W(&c, 0.0);
    for (int k = 1; k <= BOUND_REAR_STEPS; k++) {
        double x = rear_max * (double)k / BOUND_REAR_STEPS;
        double v = total_dc_W(&c, x);
        if (v > best) {
            best = v;
            best_x = x;
        }
    }
    const double step = rear_max / BOUND_REAR_STEPS;
    double a = fmax(0.0, best_x - step);
    double b = fmin(rear_max, best_x + step);
    const double g = 0.6180339887498949;
    double x1 = b - g * (b - a);
    double x2 = a + g * (b - a);
    double f1 = total_dc_W(&c, x1);
    double f2 = total_dc_W(&c, x2);
    for (int k = 0; k < GOLDEN_ITERATIONS; k++) {
        if (f1 >= f2) {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = total_dc_W(&c, x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = total_dc_W(&c, x2);
        }
    }
    best = fmax(best, fmax(f1, f2));
    return fmin(best, accept_W);
}
