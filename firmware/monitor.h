/* SPDX-License-Identifier: MIT */
/*
 * Input monitors of the control tick (diag.h): raise each fault's condition
 * from the inputs (lost CAN inputs, pedal travel against master-cylinder
 * pressure, wheel speed dropouts, inverter faults, last tick's curve-I
 * self-check), debounce them, and turn the active faults' reactions into
 * the tick's regen cuts, safe state, wheels to ignore and demand fallback.
 * Called by brake_ctrl_step() right after the demand (monitor_step) and at
 * the end of the tick (monitor_report).
 */
#ifndef MONITOR_H
#define MONITOR_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_io.h"
#include "brake_tick.h"
#include "diag.h"

/* Pedal travel and pressure may differ by 0.05 in z (the pedal simulator's
 * lag and the two maps' breakpoints). */
#define MONITOR_PEDAL_DISAGREE_q15 1638
/* A wheel that falls by 3.3 rad/s in one 5 ms tick (~200 m/s^2 on a 0.3 m
 * tyre, ten times what braking can do to a wheel) while another turns
 * faster than 3 rad/s (~1 m/s) has lost its sensor. */
#define MONITOR_WHEEL_JUMP_mradps 3300
#define MONITOR_WHEEL_MOVING_mradps 3000

/* State slice of brake_ctrl_t. */
typedef struct {
    diag_t diag;                              /* faults, debounce, counters */
    int32_t wheel_prev_mradps[BRAKE_WHEELS];  /* last tick's wheel speeds (0 before the first) */
    uint8_t wheel_lost_mask;                  /* bit BRAKE_WHEEL_*: speed sensor dropped out */
    uint8_t occ_next;                         /* next DIAG_ID_* to report its counter */
    bool self_check_failed;                   /* last tick's curve-I self-check (guard.h) */
} monitor_state_t;

/* Reset m: no fault, no wheel lost. */
void monitor_init(monitor_state_t *m);

/* Monitors of one tick: sets t->diag_active_mask, t->safe_state,
 * t->diag_off_*, t->wheel_ignore_mask, and raises t->dem to the larger
 * pedal sensor under the demand fallback. */
void monitor_step(const brake_calib_t *calib, monitor_state_t *m, const brake_inputs_t *in, brake_tick_t *t);

/* End of the tick: keep the self-check's verdict for the next tick's
 * monitors and write the diagnostic outputs of out (masks and one fault's
 * occurrence counter per tick in turn). */
void monitor_report(monitor_state_t *m, bool self_check_failed, brake_outputs_t *out);

#endif /* MONITOR_H */
