/* SPDX-License-Identifier: MIT */
/*
 * Loss of the driver's demand (DRIVER_DEMAND timed out, DIAG_ID_DEMAND_LOST
 * with DIAG_REACT_PUSH_THROUGH): the last valid brake demand is held for
 * calib->demand_hold_us after the timeout, then the hydraulic unit is told
 * to push the driver's master-cylinder pressure through to the wheel brakes
 * (brake_outputs_t.hyd_push_through, VCU_HYD_REQ): no pressure request, no
 * regen; traction is off from before the timeout (traction.h). Push-through
 * stays until DEMAND_LOST has healed. A fault of the modulator itself
 * (DIAG_REACT_PUSH_THROUGH_NOW: DIAG_ID_HYD_PRESSURE) pushes through at
 * once and for as long as it is active: the demand is then valid, so there
 * is nothing to hold, and the modulator's pressure is the one not to trust.
 * Called by brake_ctrl_step() after the bridge, before the regen state is
 * committed.
 *
 * Why this is the safe state:
 * - Hold first. A timeout says nothing about what the driver does now. For
 *   a short outage (a few lost frames, a bus-off recovery) the last valid
 *   demand is the best estimate of it, and holding it keeps the deceleration
 *   steady instead of switching valves and changing the pedal's hydraulic
 *   path for a glitch that is over in tens of milliseconds.
 * - Bounded. A held demand is not the driver's: the longer it is held, the
 *   likelier the driver has released (over-braking, braking that does not
 *   follow the demand) or started braking after coasting (loss of braking).
 *   The hold is therefore no longer than the fault-tolerant interval for a
 *   change of deceleration (0.1 s in the vehicle tables, at most 0.5 s by
 *   calib_check), and after it braking follows the driver again.
 * - Push-through at beta_b. Opening the isolation valves needs no message
 *   and no working VCU: the driver's foot alone sets the master-cylinder
 *   pressure, so braking follows the demand with the brake's own mechanical
 *   path (the ESC also falls back to it when VCU_HYD_REQ times out). The
 *   same pressure reaches both axles and the calipers' sizes split it at
 *   beta_b, which the calibration puts below curve I for every z <= 1
 *   (calib_check: the gains' share matches beta_b): the front locks first,
 *   never the rear, so the car stays stable (R13-H), with no regen whose
 *   split could shift rearward.
 * - No traction. The accelerator travel is carried by the same lost frame:
 *   without it there is no valid request to drive, and torque that the
 *   driver may already have taken back is the worst hazard (unintended
 *   acceleration). Drive torque is cut once the frame is overdue, before the
 *   timeout, so the inverter's lag has let it decay by the time the
 *   timeout is declared.
 */
#ifndef PUSHTHRU_H
#define PUSHTHRU_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_io.h"
#include "brake_tick.h"
#include "hyd.h"

/* State slice of brake_ctrl_t. */
typedef struct {
    bool timing;          /* the demand timed out since DEMAND_LOST was raised */
    uint32_t lost_us;     /* time since the first timed-out tick while timed out (saturating) */
} pushthru_state_t;

/* Reset s. */
void pushthru_init(pushthru_state_t *s);

/* True once the demand has been timed out for calib->demand_hold_us while
 * push-through is armed (t->push_through_armed); s keeps the time. */
bool pushthru_due(const brake_calib_t *calib, pushthru_state_t *s, bool armed, bool demand_timed_out,
                  uint32_t dt_us);

/* t->push_through from pushthru_due(in's BRAKE_LOST_DEMAND, or
 * DIAG_ID_DECEL active in t->diag_active_mask: the brakes do not do what
 * they are told, decel_mon.h) or t->push_through_now; while set, the
 * tick's pressure requests, hydraulic and regen forces and torques are 0
 * and the hydraulic slew state h holds in's master-cylinder pressure (the
 * circuits' pressure), so the VCU's requests take over from it. */
void pushthru_tick(const brake_calib_t *calib, pushthru_state_t *s, hyd_state_t *h, const brake_inputs_t *in,
                   brake_tick_t *t);

#endif /* PUSHTHRU_H */
