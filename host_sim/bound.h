/* SPDX-License-Identifier: MIT */
/*
 * Recovery bound: for one instant of braking (speed, total braking force the
 * wheels apply), the most power any allocation between the two motors and
 * friction could put into the battery terminals, from the plant's own truth
 * models (motor losses, gear and CVT, inverters), within the motor envelopes,
 * the inverters' generating current, the regen cut-off speed (the paper's
 * motor protection), the battery's acceptance and curve I (rear force at most
 * the ideal rear share of the total, or a larger rear allowance the caller
 * passes: the R13-H one of --rear-limit r13h). The SIL integrates it over the run
 * (sil_summary_t.bound_energy_J). Host only, double precision.
 */
#ifndef BOUND_H
#define BOUND_H

#include "brake_calib.h"
#include "plant_params.h"

/* Grid of the rear force search (plus a golden-section refine). */
#define BOUND_REAR_STEPS 24

/* Best battery terminal power (W; may be < 0 when idle motor losses exceed
 * what regen can give) for total braking force force_N (> 0) at vehicle
 * speed v_mps (> 0), bus voltage v_bus_V and battery acceptance
 * accept_W (>= 0). regen_cutoff_rpm: no regen at or below this motor speed.
 * The rear force is at most max(curve-I rear share, rear_allow_N). */
double bound_power_W(const plant_params_t *p, double regen_cutoff_rpm, double v_mps, double force_N,
                     double v_bus_V, double accept_W, double rear_allow_N);

#endif /* BOUND_H */
