/* SPDX-License-Identifier: MIT */
#include "bound.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>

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
    double front_idle_dc_W;          /* the front with no force: the same for every rear force */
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
    double dc_f0 = c->front_idle_dc_W;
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
    ctx_t c = {p, regen_cutoff_rpm, v_mps, force_N, v_bus_V, 0.0, 0.0};
    c.front_max_N = axle_force_max_N(p, PLANT_AXLE_FRONT, regen_cutoff_rpm, v_mps, force_N, v_bus_V);
    (void)axle_dc_W(p, PLANT_AXLE_FRONT, regen_cutoff_rpm, v_mps, 0.0, v_bus_V, &c.front_idle_dc_W);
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

/* ---------------------------------------------------------------- table */

#define TABLE_FULL_SLOTS (BOUND_TABLE_SLOTS / 4u * 3u)
#define HASH_MULT 2654435761u /* Knuth's multiplicative hash */

static double env_end_rpm(const plant_params_t *p)
{
    return p->env_speed_rpm[PLANT_ENV_POINTS - 1];
}

int bound_table_init(bound_table_t *t, const plant_params_t *p, double regen_cutoff_rpm,
                     bound_rear_allow_fn rear_allow, double z_step)
{
    t->p = p;
    t->cutoff_rpm = regen_cutoff_rpm;
    t->rear_allow = rear_allow;
    t->weight_N = p->mass_kg * p->gravity_mps2;
    t->z_step = rear_allow != NULL ? z_step : -1.0;
    t->z_step_node = -1;
    t->dz = BOUND_TABLE_DZ;
    if (t->z_step > 0.0) {
        /* A node on the step: the cells either side interpolate one branch each. */
        const double n = fmax(1.0, round(t->z_step / BOUND_TABLE_DZ));
        t->dz = t->z_step / n;
        t->z_step_node = (int)n;
    }
    double ocv_mid = p->cell_ocv_V[PLANT_OCV_POINTS / 2];
    t->dvbus_V = BOUND_TABLE_DVBUS_REL * ocv_mid * (double)p->cells_series;
    for (int a = 0; a < 2; a++) {
        const double m_per_v = axle_ratio(p, a) / p->wheel_radius_m * RPM_PER_RADPS; /* rpm per m/s */
        t->v_jump_mps[2 * a] = regen_cutoff_rpm / m_per_v;
        t->v_jump_mps[2 * a + 1] = env_end_rpm(p) / m_per_v;
    }
    t->gen++;
    if (t->gen == 0u) { /* wrapped: no slot may look current */
        for (uint32_t k = 0; k < BOUND_TABLE_SLOTS; k++) {
            t->slot[k].gen = 0u;
        }
        t->gen = 1u;
    }
    t->used = 0u;
    t->queries = 0u;
    t->exact_queries = 0u;
    t->nodes_computed = 0u;
    return 0;
}

static double allow_at(const bound_table_t *t, double z)
{
    return t->rear_allow != NULL ? t->rear_allow(t->p, z) : 0.0;
}

/* The optimum at node (iv, iz, ib); below: the node on the allowance's step
 * takes the branch below it (the left limit). */
static double node_value(const bound_table_t *t, int iv, int iz, int ib, bool below)
{
    const double v = (double)iv * BOUND_TABLE_DV_MPS;
    const double z = (double)iz * t->dz;
    const double f = iz == 0 ? BOUND_TABLE_F_MIN_N : z * t->weight_N;
    double z_allow = z;
    if (iz == t->z_step_node) {
        z_allow = below ? nextafter(t->z_step, -INFINITY) : fmax(z, t->z_step);
    }
    return bound_power_W(t->p, t->cutoff_rpm, v, f, (double)ib * t->dvbus_V, INFINITY, allow_at(t, z_allow));
}

static double node(bound_table_t *t, int iv, int iz, int ib, bool below)
{
    const bool side = below && iz == t->z_step_node;
    const uint32_t key = ((((uint32_t)iv << 10 | (uint32_t)iz) << 8 | (uint32_t)ib) << 1 | (side ? 1u : 0u)) + 1u;
    uint32_t h = (key * HASH_MULT) >> 16;
    for (;;) {
        bound_node_t *s = &t->slot[h & (BOUND_TABLE_SLOTS - 1u)];
        if (s->gen != t->gen) {
            const double v = node_value(t, iv, iz, ib, below);
            t->nodes_computed++;
            if (t->used < TABLE_FULL_SLOTS) {
                s->gen = t->gen;
                s->key = key;
                s->power_W = v;
                t->used++;
            }
            return v;
        }
        if (s->key == key) {
            return s->power_W;
        }
        h++;
    }
}

static double lerp(double a, double b, double f)
{
    return a + f * (b - a);
}

double bound_table_power_W(bound_table_t *t, double v_mps, double force_N, double v_bus_V, double accept_W)
{
    if (!(force_N > 0.0) || !(v_mps > 0.0)) {
        return 0.0;
    }
    t->queries++;
    const double z = force_N / t->weight_N;
    const double fv = v_mps / BOUND_TABLE_DV_MPS;
    const double fz = z / t->dz;
    const double fb = v_bus_V / t->dvbus_V;
    bool exact = !(fv < (double)(BOUND_TABLE_NV - 1)) || !(fz < (double)(BOUND_TABLE_NZ - 1)) ||
                 !(fb > 0.0 && fb < (double)(BOUND_TABLE_NVBUS - 1));
    const int iv = exact ? 0 : (int)fv;
    int iz = exact ? 0 : (int)fz;
    const int ib = exact ? 0 : (int)fb;
    const double v_lo = (double)iv * BOUND_TABLE_DV_MPS;
    const double v_hi = (double)(iv + 1) * BOUND_TABLE_DV_MPS;
    for (int k = 0; k < 4 && !exact; k++) {
        exact = t->v_jump_mps[k] >= v_lo && t->v_jump_mps[k] <= v_hi;
    }
    if (exact) {
        t->exact_queries++;
        return bound_power_W(t->p, t->cutoff_rpm, v_mps, force_N, v_bus_V, accept_W, allow_at(t, z));
    }
    /* The cell on the query's side of the allowance's step. */
    const bool below = t->z_step_node >= 0 && z < t->z_step;
    if (t->z_step_node >= 0) {
        if (below && iz >= t->z_step_node) {
            iz = t->z_step_node - 1;
        } else if (!below && iz < t->z_step_node) {
            iz = t->z_step_node;
        }
    }
    const double tv = fv - (double)iv;
    const double tz = fmin(1.0, fmax(0.0, fz - (double)iz));
    const double tb = fb - (double)ib;
    double c[2][2];
    for (int a = 0; a < 2; a++) {
        for (int b = 0; b < 2; b++) {
            c[a][b] = lerp(node(t, iv + a, iz + b, ib, below), node(t, iv + a, iz + b, ib + 1, below), tb);
        }
    }
    const double w = lerp(lerp(c[0][0], c[0][1], tz), lerp(c[1][0], c[1][1], tz), tv);
    return fmin(w, accept_W);
}
