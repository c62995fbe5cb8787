/* SPDX-License-Identifier: MIT */
/*
 * Driver models for the SIL, called once per controller tick: the constant
 * braking-strength test driver (optional full-throttle launch, then a 0.3 s
 * pedal ramp to the pressure the vehicle's pedal simulator gives for z, held
 * to standstill) and the drive-cycle driver (feedforward from the target
 * acceleration plus PI on the speed error). Both press the brake through the
 * same pedal-simulator map: the inverse of the calibration's demand tables.
 */
#ifndef DRIVER_H
#define DRIVER_H

#include <stdbool.h>

#include "brake_calib.h"
#include "plant_params.h"
#include "sensors.h"

#define DRIVER_OK 0
#define DRIVER_ERR_PARAM (-2)

#define DRIVER_RAMP_S 0.3            /* default brake pedal apply time */
#define DRIVER_STOP_MPS 0.05         /* constant-z run ends below this speed */
#define DRIVER_KP_PER_S 1.5          /* speed loop: 1 m/s error asks 1.5 m/s^2 */
#define DRIVER_KI_PER_S2 0.3
#define DRIVER_INTEG_MAX_MPS2 2.0    /* anti-windup bound of the integral term */
#define DRIVER_HOLD_Z 0.10           /* brake held at standstill in a cycle */
#define DRIVER_Z_RATE_PER_S 3.0      /* how fast a human moves the brake pedal */
#define DRIVER_ACCEL_RATE_PERMILLE_PER_S 3000.0

#define DRIVER_PHASE_LAUNCH 0
#define DRIVER_PHASE_BRAKE 1

typedef struct {
    const brake_calib_t *calib;
    const plant_params_t *p;
    /* constant-z test */
    double z;
    double v0_mps;
    int phase;
    double brake_start_s;
    double ramp_s;                  /* pedal apply time, 0 = step (the paper's fixed-z runs) */
    /* cycle */
    double integ_mps2;
    double z_cmd;
    double accel_cmd_permille;
} driver_t;

/* Pedal-simulator map: master-cylinder pressure (kPa) and pedal travel
 * (permille) whose calibrated demand is braking strength z (0..1); z = 0
 * gives no pedal at all. */
void driver_pedal_for_z(const brake_calib_t *calib, double z, double *mcp_kPa, double *pedal_permille);

/* Constant-z test driver: launch first if launch is true; the pedal goes
 * from 0 to z linearly in ramp_s (>= 0, 0 = step). */
int driver_init_brake(driver_t *d, const brake_calib_t *calib, const plant_params_t *p, double z, double v0_mps,
                      bool launch, double ramp_s);

/* One tick of the constant-z driver at time_s with the true speed. */
void driver_brake_step(driver_t *d, double time_s, double v_mps, sensors_pedals_t *out);

int driver_init_cycle(driver_t *d, const brake_calib_t *calib, const plant_params_t *p);

/* One tick of the cycle driver toward target speed/acceleration; dt_s > 0. */
void driver_cycle_step(driver_t *d, double v_target_mps, double a_target_mps2, double v_mps, double dt_s,
                       sensors_pedals_t *out);

#endif /* DRIVER_H */
