/* SPDX-License-Identifier: MIT */
/*
 * VCU measurement model: turns the plant's true state and the driver's
 * pedals into the brake_inputs_t the controller sees, once per controller
 * tick, called by the SIL loop. Wheel speeds are quantised to 1 mrad/s,
 * motor speeds to 1 rpm; the true vehicle speed is never passed on.
 */
#ifndef SENSORS_H
#define SENSORS_H

#include <stdint.h>

#include "brake_ctrl.h"
#include "plant.h"

/* Pedal state the driver model produces (the pedal simulator's pressure is
 * what the master-cylinder sensor reads). */
typedef struct {
    double master_cyl_pressure_kPa; /* >= 0 */
    double brake_pedal_permille;    /* 0..1000 */
    double accel_pedal_permille;    /* 0..1000 */
    double z_driver;                /* braking strength the driver means, 0..1 (the pedals' z): the
                                     * independent demand the fault matrix judges against */
} sensors_pedals_t;

/* Fill *in from the plant and pedals at time now_us. Values are rounded to
 * the nearest integer unit and saturated to int32. */
void sensors_measure(const plant_t *pl, const sensors_pedals_t *pedals, uint32_t now_us, brake_inputs_t *in);

/* Nearest int32 to x (half away from zero), saturated; NaN gives 0. */
int32_t sensors_round_sat_i32(double x);

#endif /* SENSORS_H */
