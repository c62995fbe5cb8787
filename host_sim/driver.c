/* SPDX-License-Identifier: MIT */
#include "driver.h"

#include <math.h>
#include <stddef.h>

#define Q15_ONE 32768.0
#define RPM_PER_RADPS (60.0 / 6.283185307179586)

static double clamp(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* Inverse of a piecewise-linear, non-decreasing z(x) table: the smallest x
 * reaching z. Flat segments (dead bands) are skipped. */
static double invert_table_i32(const int32_t *x, const uint16_t *zq, int n, double z)
{
    double target = z * Q15_ONE;
    if (target <= (double)zq[0]) {
        return (double)x[0];
    }
    for (int i = 1; i < n; i++) {
        double z0 = (double)zq[i - 1];
        double z1 = (double)zq[i];
        if (target <= z1 && z1 > z0) {
            return (double)x[i - 1] + (target - z0) / (z1 - z0) * (double)(x[i] - x[i - 1]);
        }
    }
    return (double)x[n - 1];
}

void driver_pedal_for_z(const brake_calib_t *calib, double z, double *mcp_kPa, double *pedal_permille)
{
    if (!(z > 0.0)) {
        *mcp_kPa = 0.0;
        *pedal_permille = 0.0;
        return;
    }
    *mcp_kPa = invert_table_i32(calib->demand_mcp_kPa, calib->demand_mcp_z_q15, CALIB_DEMAND_POINTS, z);
    *pedal_permille =
        invert_table_i32(calib->demand_pedal_permille, calib->demand_pedal_z_q15, CALIB_DEMAND_POINTS, z);
}

int driver_init_brake(driver_t *d, const brake_calib_t *calib, const plant_params_t *p, double z, double v0_mps,
                      bool launch, double ramp_s)
{
    if (d == NULL || calib == NULL || p == NULL || !(z >= 0.0 && z <= 1.0) || !(v0_mps > 0.0) ||
        !(ramp_s >= 0.0)) {
        return DRIVER_ERR_PARAM;
    }
    *d = (driver_t){0};
    d->calib = calib;
    d->p = p;
    d->z = z;
    d->v0_mps = v0_mps;
    d->phase = launch ? DRIVER_PHASE_LAUNCH : DRIVER_PHASE_BRAKE;
    d->brake_start_s = 0.0;
    d->ramp_s = ramp_s;
    return DRIVER_OK;
}

void driver_brake_step(driver_t *d, double time_s, double v_mps, sensors_pedals_t *out)
{
    *out = (sensors_pedals_t){0};
    if (d->phase == DRIVER_PHASE_LAUNCH) {
        if (v_mps < d->v0_mps) {
            out->accel_pedal_permille = 1000.0;
            return;
        }
        d->phase = DRIVER_PHASE_BRAKE;
        d->brake_start_s = time_s;
    }
    double ramp = d->ramp_s > 0.0 ? clamp((time_s - d->brake_start_s) / d->ramp_s, 0.0, 1.0) : 1.0;
    double mcp = 0.0;
    double pedal = 0.0;
    driver_pedal_for_z(d->calib, d->z, &mcp, &pedal);
    out->master_cyl_pressure_kPa = ramp * mcp;
    out->brake_pedal_permille = ramp * pedal;
    out->z_driver = ramp * d->z;
}

int driver_init_cycle(driver_t *d, const brake_calib_t *calib, const plant_params_t *p)
{
    if (d == NULL || calib == NULL || p == NULL) {
        return DRIVER_ERR_PARAM;
    }
    *d = (driver_t){0};
    d->calib = calib;
    d->p = p;
    return DRIVER_OK;
}

static double road_load_N(const plant_params_t *p, double v)
{
    double aero = 0.5 * p->air_density_kgpm3 * p->drag_coeff * p->frontal_area_m2 * v * v;
    double roll = v > 0.05 ? p->rolling_coeff * p->mass_kg * p->gravity_mps2 : 0.0;
    return aero + roll;
}

static double drive_force_max_N(const plant_params_t *p, double v)
{
    double w_wheel = v / p->wheel_radius_m;
    double tf = plant_env_torque_Nm(p, PLANT_AXLE_FRONT, w_wheel * p->gear_ratio_front * RPM_PER_RADPS);
    double tr = plant_env_torque_Nm(p, PLANT_AXLE_REAR, w_wheel * p->gear_ratio_rear * RPM_PER_RADPS);
    return (tf * p->gear_ratio_front + tr * p->gear_ratio_rear) * p->gear_eff / p->wheel_radius_m;
}

void driver_cycle_step(driver_t *d, double v_target_mps, double a_target_mps2, double v_mps, double dt_s,
                       sensors_pedals_t *out)
{
    const plant_params_t *p = d->p;
    double g2 = p->gear_ratio_front * p->gear_ratio_front + p->gear_ratio_rear * p->gear_ratio_rear;
    double j_total = 4.0 * p->wheel_inertia_kgm2 + p->motor_inertia_kgm2 * g2;
    double m_eff = p->mass_kg + j_total / (p->wheel_radius_m * p->wheel_radius_m);
    double z_target = 0.0;
    double accel_target = 0.0;
    bool hold = v_target_mps < 0.01 && a_target_mps2 <= 0.0 && v_mps < 0.5;
    if (hold) {
        d->integ_mps2 = 0.0;
        z_target = DRIVER_HOLD_Z;
    } else {
        double err = v_target_mps - v_mps;
        d->integ_mps2 = clamp(d->integ_mps2 + DRIVER_KI_PER_S2 * err * dt_s, -DRIVER_INTEG_MAX_MPS2,
                              DRIVER_INTEG_MAX_MPS2);
        double a_cmd = a_target_mps2 + DRIVER_KP_PER_S * err + d->integ_mps2;
        double force = m_eff * a_cmd + road_load_N(p, v_target_mps);
        if (force >= 0.0) {
            double fmax = drive_force_max_N(p, v_mps);
            accel_target = fmax > 0.0 ? clamp(force / fmax * 1000.0, 0.0, 1000.0) : 0.0;
        } else {
            z_target = clamp(-force / (p->mass_kg * p->gravity_mps2), 0.0, 1.0);
        }
    }
    double dz = DRIVER_Z_RATE_PER_S * dt_s;
    d->z_cmd = clamp(z_target, d->z_cmd - dz, d->z_cmd + dz);
    double da = DRIVER_ACCEL_RATE_PERMILLE_PER_S * dt_s;
    d->accel_cmd_permille = clamp(accel_target, d->accel_cmd_permille - da, d->accel_cmd_permille + da);
    *out = (sensors_pedals_t){0};
    driver_pedal_for_z(d->calib, d->z_cmd, &out->master_cyl_pressure_kPa, &out->brake_pedal_permille);
    out->accel_pedal_permille = d->accel_cmd_permille;
    out->z_driver = d->z_cmd;
}
