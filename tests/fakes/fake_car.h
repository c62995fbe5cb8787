/* SPDX-License-Identifier: MIT */
/*
 * The car of the firmware tests that run the whole controller step at a
 * speed: after each step it decelerates as the commanded braking forces of
 * the step's outputs say (a = F / m with the calibration's weight), so its
 * wheel speeds, motor speeds and longitudinal accelerometer agree with
 * each other and with the forces, as on a real car, and the deceleration
 * monitor (firmware/decel_mon.h) sees a healthy car. A car that is not
 * braked keeps its speeds and acceleration reading.
 */
#ifndef FAKE_CAR_H
#define FAKE_CAR_H

#include <stdint.h>

#include "brake_calib.h"
#include "brake_io.h"

/* A healthy car braked at 60 km/h on calib_fixture_ma2020(): z about 0.2 by the
 * master-cylinder pressure and both pedal-travel sensors (the fixture's pedal
 * map gives z 0.1 at 200 and 0.3 at 400 permille), wheels and motors at that
 * speed, motors and battery able to take all the regen. */
brake_inputs_t fake_car_braking_60kmh(void);

/* Move in's wheel and motor speeds and accelerometer on by dt_us under the
 * braking forces of out (regen plus hydraulic, both axles). */
void fake_car_follow(const brake_calib_t *cal, const brake_outputs_t *out, uint32_t dt_us, brake_inputs_t *in);

#endif /* FAKE_CAR_H */
