/* SPDX-License-Identifier: MIT */
/*
 * Input monitors of the control tick (diag.h): raise each fault's condition
 * from the inputs (lost CAN inputs, the demand vote's verdicts (vote.h),
 * wheel speed dropouts, inverter faults, last tick's curve-I self-check),
 * debounce them, and turn the active faults' reactions into the tick's
 * regen cuts, safe state and wheels to ignore.
 * Each wheel speed is also checked against its axle's motor speed: behind
 * an open differential (w_left + w_right) / 2 = motor speed / gear ratio
 * holds at every instant, slip or not, so a residual beyond the sensors'
 * resolution and sampling skew means one of the two wheel readings is
 * wrong; the wheel that deviates in the residual's direction is the
 * suspect, and a suspect that keeps its residual (faster: that does not
 * change at all, a frozen sensor) is implausible for the rest of the
 * ignition cycle. The torque each inverter reports delivering is checked
 * against the controller's requests (torque_mon.h), and so are the brake
 * circuit pressures the ESC measures, where it reports them (hyd_mon.h).
 * Called by brake_ctrl_step() right after the demand vote (monitor_step) and at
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
#include "hyd_mon.h"
#include "torque_mon.h"

/* A wheel that falls by 3.3 rad/s in one 5 ms tick (~200 m/s^2 on a 0.3 m
 * tyre, ten times what braking can do to a wheel) while another turns
 * faster than 3 rad/s (~1 m/s) has lost its sensor. */
#define MONITOR_WHEEL_JUMP_mradps 3300
#define MONITOR_WHEEL_MOVING_mradps 3000
/* Wheel speed of one motor rpm through a gear of 1000 milli:
 * 2 pi / 60 rad/s = 104.7198 mrad/s, x1000 for the milli ratio (rounded:
 * 2e-6 relative, far below the sensors' resolution). */
#define MONITOR_MRADPS_PER_RPM_MILLI 104720
/* Axle residual (w_left + w_right - 2 x motor / ratio) a healthy axle stays
 * within: the wheel readings' 1 mrad/s LSB (2 x 0.5), the motor speed's
 * 1 rpm LSB (2 x 0.5 rpm x 104.7 / 5.46 = 19 mrad/s at the smallest ratio
 * of both calibrations) and one 5 ms frame period of skew between the
 * wheel and inverter frames at the largest car deceleration, 1.2 g on the
 * smaller 0.280 m tyre: 2 x 42 rad/s^2 x 5 ms = 420 mrad/s. Sum 440,
 * rounded up. A frozen wheel of a z 0.35 stop crosses it after
 * 500 / (3.43 m/s^2 / 0.280 m x 5 ms) = 9 ticks. */
#define MONITOR_AXLE_RESIDUAL_mradps 500
/* A reading that moves by at most one LSB in a tick is frozen: any wheel
 * whose car decelerates faster than 0.2 m/s^2 (a light brake) changes by
 * 0.2 / 0.335 x 5 ms = 3 mrad/s per tick or more. */
#define MONITOR_WHEEL_FROZEN_mradps 1
/* Suspect and frozen for 4 ticks in a row (20 ms, four wheel frames): a
 * wheel under slip or ABS control changes every frame, and four frames
 * rule out a single repeated frame. Brings a frozen wheel of a z 0.35
 * stop to (9 + 4) x 5 = 65 ms. */
#define MONITOR_FROZEN_TICKS 4u
/* Suspect without being frozen for 40 ticks in a row (200 ms): longer than
 * half an ABS cycle (>= 4 Hz, 125 ms), so a skew transient of a wheel
 * spinning back up under ABS does not reach it, while a sensor that reads
 * plausibly moving but wrong (offset, wrong tone wheel) still does. */
#define MONITOR_IMPLAUSIBLE_TICKS 40u

/* State slice of brake_ctrl_t. */
typedef struct {
    diag_t diag;                              /* faults, debounce, counters */
    int32_t wheel_prev_mradps[BRAKE_WHEELS];  /* last tick's wheel speeds (0 before the first) */
    uint8_t wheel_lost_mask;                  /* bit BRAKE_WHEEL_*: speed sensor dropped out */
    uint8_t wheel_out_mask;                   /* bit BRAKE_WHEEL_*: lost since DIAG_ID_WHEEL_SPEED_LOST became
                                               * active; out of the speed reference until it heals */
    uint8_t wheel_implausible_mask;           /* bit BRAKE_WHEEL_*: failed the axle check (until init) */
    uint8_t frozen_ticks[BRAKE_WHEELS];       /* ticks in a row suspect and frozen */
    uint8_t suspect_ticks[BRAKE_WHEELS];      /* ticks in a row suspect */
    uint8_t occ_next;                         /* next DIAG_ID_* to report its counter */
    bool self_check_failed;                   /* last tick's curve-I self-check (guard.h) */
    torque_mon_t torque;                      /* delivered-torque monitor (requests and their model) */
    hyd_mon_t hyd;                            /* circuit-pressure monitor (requests and their model) */
} monitor_state_t;

/* Reset m: no fault, no wheel lost. */
void monitor_init(monitor_state_t *m);

/* Monitors of one tick: sets t->diag_active_mask, t->safe_state,
 * t->diag_off_* and t->wheel_ignore_mask. */
void monitor_step(const brake_calib_t *calib, monitor_state_t *m, const brake_inputs_t *in, brake_tick_t *t);

/* End of the tick: keep the self-check's verdict and the motor and pressure
 * requests of out for the next tick's monitors and write the diagnostic outputs of out (masks and one fault's
 * occurrence counter per tick in turn). */
void monitor_report(monitor_state_t *m, bool self_check_failed, brake_outputs_t *out);

#endif /* MONITOR_H */
