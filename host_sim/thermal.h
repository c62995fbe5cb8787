/* SPDX-License-Identifier: MIT */
/*
 * Lumped thermal nodes of the plant's motors (winding and stator) and
 * inverters (power module), one first-order node each:
 *   C dT/dt = P_loss - (T - T_coolant) / R_th
 * advanced exactly over a step with the loss held constant (the node
 * relaxes toward T_coolant + P_loss R_th with time constant R_th C), so any
 * step length is stable. And the linear torque derating of a hot part:
 * full below its derating start, 0 at its limit.
 */
#ifndef THERMAL_H
#define THERMAL_H

/* Decay factor exp(-dt_s / (r_K_per_W c_J_per_K)) of one step (all > 0). */
double thermal_decay(double dt_s, double r_K_per_W, double c_J_per_K);

/* Node temperature (degC) after one step from temp_C with loss_W (>= 0)
 * flowing in, through r_K_per_W to coolant_C, decay from thermal_decay(). */
double thermal_step_C(double temp_C, double loss_W, double coolant_C, double r_K_per_W, double decay);

/* Torque factor 0..1 at temp_C: 1 at or below start_C, linear to 0 at
 * limit_C (> start_C), 0 above. */
double thermal_derate(double temp_C, double start_C, double limit_C);

#endif /* THERMAL_H */
