/* SPDX-License-Identifier: MIT */
/*
 * Brake-blending controller: the one step function the VCU calls every
 * control tick (calib->tick_us, 5 ms for the shipped vehicles). It turns the
 * driver's demand and what the VCU can measure (brake_io.h) into front/rear
 * motor torque requests and front/rear hydraulic pressure requests, as a
 * fixed sequence of stages (calib_check, demand vote, decel monitor, monitor, mode, abs, regen,
 * strategy, hyd, guard, bridge, traction, lamp), each with its own slice of
 * brake_ctrl_t. Pure: all state is in brake_ctrl_t, time comes in with the
 * inputs, calibration is the const struct given to brake_ctrl_init().
 */
#ifndef BRAKE_CTRL_H
#define BRAKE_CTRL_H

#include <stdbool.h>
#include <stdint.h>

#include "abs.h"
#include "applied.h"
#include "brake_calib.h"
#include "brake_err.h"
#include "brake_io.h"
#include "decel_mon.h"
#include "diag.h"
#include "hyd.h"
#include "mode.h"
#include "monitor.h"
#include "pushthru.h"
#include "regen.h"
#include "stab.h"
#include "vote.h"

/* A late tick may move the actuators by at most this much time's worth of
 * slew; a stalled caller must not unlock an unlimited step. */
#define BRAKE_DT_MAX_us 100000u

typedef struct {
    const brake_calib_t *calib;
    uint8_t mode;                     /* BRAKE_MODE_* of the last tick (mode.c) */
    bool started;                     /* a tick has run: last_us is valid */
    uint32_t last_us;
    vote_state_t vote;                /* 2oo3 demand vote: excluded source, debounce */
    decel_mon_t decel;                /* deceleration monitor, accelerometer plausibility */
    monitor_state_t monitor;          /* diagnostics, wheel dropout, self-check verdict */
    regen_state_t regen;              /* commanded regen torques */
    hyd_state_t hyd;                  /* commanded pressures, ramp-out lead filter */
    pushthru_state_t pushthru;        /* hold of a lost demand (pushthru.h) */
    applied_state_t applied;          /* modelled applied forces and the commands acting on them */
    abs_state_t abs;                  /* slip control and speed reference */
    stab_state_t stab;                /* stability guard of the rear allowance */
    bool lamp_regen_lit;              /* stop lamp hysteresis on regen deceleration (lamp.c) */
} brake_ctrl_t;

/* Validate calib (calib_check.h) and reset st. Returns BRAKE_OK,
 * BRAKE_ERR_NULL or BRAKE_ERR_CALIB. */
int brake_ctrl_init(brake_ctrl_t *st, const brake_calib_t *calib);

/* Run on calib from the next step on, st's state kept (a calibration tool
 * changed the calibration or its page, calpage.h). Checked like
 * brake_ctrl_init: BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_CALIB (st keeps the
 * calibration it had). */
int brake_ctrl_calib_set(brake_ctrl_t *st, const brake_calib_t *calib);

/* One control tick. in->now_us must not go backwards. Always writes *out
 * (safe outputs if st was not initialised). Returns BRAKE_OK or an error. */
int brake_ctrl_step(brake_ctrl_t *st, const brake_inputs_t *in, brake_outputs_t *out);

#endif /* BRAKE_CTRL_H */
