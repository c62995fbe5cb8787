/* SPDX-License-Identifier: MIT */
/*
 * Diagnostics of the brake controller: one table of the faults it
 * knows (diag_table), each with a debounce (ticks its condition must hold
 * before the fault is active), a heal time (ticks without it before an
 * unlatched fault clears), a severity and a reaction; latched faults stay
 * until the controller is initialised again (ignition cycle). Every rising
 * edge of a fault counts in its occurrence counter, which only goes up
 * (saturating at UINT16_MAX). The monitor stage (monitor.c) raises the
 * conditions once per tick, calls diag_update() and turns the reactions of
 * the active faults into the tick's cuts; the state goes out in brake_outputs_t and on CAN
 * (VCU_DIAG_FAULTS). Pure but for the state it is given.
 *
 * Reactions (docs/FAULT_MATRIX.md is the table with measured results):
 * - DIAG_REACT_REGEN_OFF_FRONT / _REAR: that axle's regen torque is taken
 *   out at once; the hydraulic make-up takes it over (no deceleration hole).
 * - DIAG_REACT_SAFE_STATE: regen off on both axles and the hydraulics
 *   split at beta_b (the first paper's hardware split, below curve I).
 * - The demand vote (vote.h) needs no reaction bit: it leaves an outvoted
 *   source out of the demand itself; DEMAND_IMPLAUSIBLE adds the safe state.
 * - DIAG_REACT_SPEED_FALLBACK: a wheel speed dropped out: that wheel leaves
 *   the speed reference and its ABS control; the accelerometer-aided
 *   reference continues on the others (the fault also takes regen out: the
 *   degraded reference feeds the strategy's speed-dependent split). The
 *   same for a wheel that failed the axle check (WHEEL_SPEED_IMPLAUSIBLE);
 *   the excluded wheel's ABS channel follows its axle partner's cap
 *   (select-low, abs.h).
 * - DIAG_ID_TORQUE_FRONT / _REAR react with REGEN_OFF_FRONT / _REAR, and
 *   the traction stage gives that axle no drive torque either (a motor
 *   that delivers more than asked must not drive the car).
 * - DIAG_REACT_TRACTION_OFF: no drive torque (the accelerator travel is not
 *   the driver's).
 * - DIAG_REACT_PUSH_THROUGH: after the calibrated hold of the last brake
 *   demand, the hydraulic unit pushes the driver's master-cylinder pressure
 *   through at beta_b and the VCU requests nothing (pushthru.h).
 * - DIAG_REACT_PUSH_THROUGH_NOW: the same push-through at once, without a
 *   hold: for a fault of the modulator itself, while the driver's demand is
 *   known (pushthru.h).
 * - DIAG_ID_DECEL reacts with DIAG_REACT_PUSH_THROUGH as well: the
 *   brakes do not do what the controller tells them, so after the same
 *   hold the driver's master-cylinder pressure brakes through the open
 *   isolation valves (pushthru.h), and no traction.
 * The execution faults (DIAG_ID_EXEC, DIAG_ID_CAN_BUS) come from the board
 * through brake_inputs_t.exec_fault_mask; on the VCU a latched EXEC also
 * stops the watchdog kicks (firmware/app/app.h), so the board resets.
 */
#ifndef DIAG_H
#define DIAG_H

#include <stdbool.h>
#include <stdint.h>

/* Fault identifiers: index into diag_table, bit of the masks. */
#define DIAG_ID_DEMAND_LOST 0u      /* DRIVER_DEMAND timed out (brake demand held, then push-through; no traction) */
#define DIAG_ID_DEMAND_SENSOR 1u    /* one brake-demand source outvoted by the other two (vote.h) */
#define DIAG_ID_WHEEL_SPEED_LOST 2u /* a wheel speed dropped to zero at once, or its frame timed out */
#define DIAG_ID_INV_FRONT 3u        /* front inverter reports a fault or its status timed out */
#define DIAG_ID_INV_REAR 4u         /* rear inverter reports a fault or its status timed out */
#define DIAG_ID_BMS_LOST 5u         /* BMS limits or state timed out (charge limits 0) */
#define DIAG_ID_ACCEL_LOST 6u       /* ESC_ACCEL timed out or implausible (decel_mon.h) */
#define DIAG_ID_CURVE_I 7u          /* self-check: commanded rear share above curve I */
/* A wheel speed that contradicts its axle's motor speed (monitor.h). Its own
 * identifier, not an extension of WHEEL_SPEED_LOST: it needs a debounce and
 * latches (a frozen sensor can agree again by chance when the true speed
 * passes its value), where a dropout is certain at once and heals; and a
 * service reading tells a dead sensor or frame from a wrong reading. */
#define DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE 8u /* a wheel speed contradicts its axle's motor speed (frozen or wrong) */
#define DIAG_ID_DEMAND_IMPLAUSIBLE 9u /* no two brake-demand sources agree (vote.h) */
/* The torque an inverter reports delivering leaves the band around what its
 * request should give (torque_mon.h): more drive, less or more regen. */
#define DIAG_ID_TORQUE_FRONT 10u /* front motor delivers a torque other than its request */
#define DIAG_ID_TORQUE_REAR 11u  /* rear motor delivers a torque other than its request */
#define DIAG_ID_EXEC 12u    /* the execution cannot be trusted: a tick overran, or the calibration CRC failed */
#define DIAG_ID_CAN_BUS 13u /* the CAN bus lost frames: receive overflow, bus-off or transmit errors */
/* A brake circuit's measured pressure leaves the band around what the
 * requests should give (hyd_mon.h): the modulator builds too much or too
 * little. */
#define DIAG_ID_HYD_PRESSURE 14u /* a circuit pressure the ESC measures contradicts the requests */
/* The car decelerates other than the forces the controller applies should
 * make it (decel_mon.h): over- or under-braking. */
#define DIAG_ID_DECEL 15u /* the deceleration contradicts the modelled brake forces (over- or under-braking) */
/* Received frames fail their authentication (secoc.h, ecu.h) in consecutive
 * ticks: someone without the key is sending on the bus, or a node's key or
 * freshness is wrong. The frames themselves are already dropped. */
#define DIAG_ID_AUTH 16u /* received frames fail their authentication tick after tick (forged or replayed) */
#define DIAG_ID_COUNT 17u

/* The bit of fault id (DIAG_ID_*) in the 32-bit condition, active and
 * latched masks. The masks have room for 32 ids; VCU_DIAG_FAULTS carries
 * fewer bits (CAN_MSGS_DIAG_MASK_BITS, can_msgs.h, which asserts the table
 * fits). */
#define DIAG_MASK_BITS 32u
#define DIAG_BIT(id) ((uint32_t)((uint32_t)1u << (id)))
_Static_assert(DIAG_ID_COUNT <= DIAG_MASK_BITS, "the fault masks are 32 bits");

/* Severities */
#define DIAG_SEV_INFO 0u      /* reported only */
#define DIAG_SEV_DEGRADED 1u  /* a function is reduced (regen, speed reference) */
#define DIAG_SEV_SAFE 2u      /* safe state: hydraulic braking only */

/* Reaction bits */
#define DIAG_REACT_NONE 0u
#define DIAG_REACT_REGEN_OFF_FRONT (1u << 0)
#define DIAG_REACT_REGEN_OFF_REAR (1u << 1)
#define DIAG_REACT_SAFE_STATE (1u << 2)
#define DIAG_REACT_SPEED_FALLBACK (1u << 4)
#define DIAG_REACT_TRACTION_OFF (1u << 5)
#define DIAG_REACT_PUSH_THROUGH (1u << 6)
#define DIAG_REACT_PUSH_THROUGH_NOW (1u << 3)

typedef struct {
    uint8_t id;              /* DIAG_ID_*, equal to its index */
    uint8_t severity;        /* DIAG_SEV_* */
    uint8_t reaction;        /* DIAG_REACT_* bits */
    bool latched;            /* stays active until diag_init */
    uint16_t debounce_ticks; /* condition present this many ticks in a row: active */
    uint16_t heal_ticks;     /* condition absent this many ticks in a row: inactive (unlatched) */
} diag_def_t;

/* The table, index DIAG_ID_*. */
extern const diag_def_t diag_table[DIAG_ID_COUNT];

typedef struct {
    uint16_t present_ticks[DIAG_ID_COUNT];
    uint16_t absent_ticks[DIAG_ID_COUNT];
    uint16_t occurrences[DIAG_ID_COUNT];  /* rising edges, only go up */
    uint32_t active_mask;                 /* bit DIAG_ID_*: active now (latched ones included) */
    uint32_t latched_mask;                /* bit DIAG_ID_*: latched */
} diag_t;

/* Reset d: nothing active, counters 0. */
void diag_init(diag_t *d);

/* One tick with the monitors' conditions cond_mask (bit DIAG_ID_*).
 * Returns the active mask, or 0 for NULL. */
uint32_t diag_update(diag_t *d, uint32_t cond_mask);

/* OR of the reactions of the faults in active_mask. */
uint8_t diag_reactions(uint32_t active_mask);

#endif /* DIAG_H */
