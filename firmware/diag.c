/* SPDX-License-Identifier: MIT */
#include "diag.h"

#include <stddef.h>

#include "vote.h"

/* Debounce and heal times are in controller ticks (5 ms for both calibrations). */
const diag_def_t diag_table[DIAG_ID_COUNT] = {
    /* The last valid brake demand is held for calib->demand_hold_us with the
     * hardware split only, then the driver's master-cylinder pressure is
     * pushed through; no traction. A bus that comes back heals after 200 ms
     * of valid frames (a real-time host link can miss a few periods). */
    [DIAG_ID_DEMAND_LOST] = {DIAG_ID_DEMAND_LOST, DIAG_SEV_SAFE,
                             DIAG_REACT_SAFE_STATE | DIAG_REACT_TRACTION_OFF | DIAG_REACT_PUSH_THROUGH, false, 1u,
                             40u},
    /* The vote debounces (VOTE_DEBOUNCE_TICKS) and leaves the outvoted
     * source out of the demand until init: active at once, latched. The two
     * agreeing sources still confirm each other, so braking and regen go on
     * as demanded; a second sensor fault is then DEMAND_IMPLAUSIBLE. */
    [DIAG_ID_DEMAND_SENSOR] = {DIAG_ID_DEMAND_SENSOR, DIAG_SEV_DEGRADED, DIAG_REACT_NONE, true, 1u, 0u},
    /* A dropout is a jump no wheel can make, a lost frame is timed out
     * already: no further debounce; heal after 200 ms of plausible readings. */
    [DIAG_ID_WHEEL_SPEED_LOST] = {DIAG_ID_WHEEL_SPEED_LOST, DIAG_SEV_DEGRADED,
                                  DIAG_REACT_SPEED_FALLBACK | DIAG_REACT_REGEN_OFF_FRONT | DIAG_REACT_REGEN_OFF_REAR,
                                  false, 1u, 40u},
    [DIAG_ID_INV_FRONT] = {DIAG_ID_INV_FRONT, DIAG_SEV_DEGRADED, DIAG_REACT_REGEN_OFF_FRONT, false, 1u, 20u},
    [DIAG_ID_INV_REAR] = {DIAG_ID_INV_REAR, DIAG_SEV_DEGRADED, DIAG_REACT_REGEN_OFF_REAR, false, 1u, 20u},
    [DIAG_ID_BMS_LOST] = {DIAG_ID_BMS_LOST, DIAG_SEV_DEGRADED, DIAG_REACT_REGEN_OFF_FRONT | DIAG_REACT_REGEN_OFF_REAR,
                          false, 1u, 20u},
    /* The ECU reports the acceleration unknown (ecu.h), or the deceleration
     * monitor found it contradicting the wheel speeds (decel_mon.h: it
     * debounces and keeps the verdict until init itself); the ABS reference
     * then follows the fastest wheel. */
    [DIAG_ID_ACCEL_LOST] = {DIAG_ID_ACCEL_LOST, DIAG_SEV_DEGRADED, DIAG_REACT_NONE, false, 1u, 20u},
    [DIAG_ID_CURVE_I] = {DIAG_ID_CURVE_I, DIAG_SEV_SAFE, DIAG_REACT_SAFE_STATE, true, 1u, 0u},
    /* The monitor debounces per wheel (MONITOR_FROZEN_TICKS,
     * MONITOR_IMPLAUSIBLE_TICKS) and keeps the wheel out until init: active
     * at once, latched. Reaction as a lost wheel. */
    [DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE] = {DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE, DIAG_SEV_DEGRADED,
                                         DIAG_REACT_SPEED_FALLBACK | DIAG_REACT_REGEN_OFF_FRONT |
                                             DIAG_REACT_REGEN_OFF_REAR,
                                         true, 1u, 0u},
    /* No two demand sources agree: no reading is confirmed, so no regen that
     * a wrong demand could put on the wrong axle; hydraulics at beta_b on the
     * vote's bounded demand (vote.h). Debounced as an outvoted source
     * (VOTE_DEBOUNCE_TICKS), latched: two sensors are wrong. */
    [DIAG_ID_DEMAND_IMPLAUSIBLE] = {DIAG_ID_DEMAND_IMPLAUSIBLE, DIAG_SEV_SAFE, DIAG_REACT_SAFE_STATE, true, 4u, 0u},
    /* A motor whose delivered torque stays outside torque_mon.h's band for
     * 4 ticks (20 ms, four status frames: one late or repeated frame is
     * not a fault) gives no more regen or traction for the ignition cycle:
     * a motor that once disobeyed cannot be trusted to blend. The
     * deceleration it cost is back within 100 ms (detection ~20-40 ms,
     * then the 40 ms hydraulic make-up). */
    [DIAG_ID_TORQUE_FRONT] = {DIAG_ID_TORQUE_FRONT, DIAG_SEV_DEGRADED, DIAG_REACT_REGEN_OFF_FRONT, true, 4u, 0u},
    [DIAG_ID_TORQUE_REAR] = {DIAG_ID_TORQUE_REAR, DIAG_SEV_DEGRADED, DIAG_REACT_REGEN_OFF_REAR, true, 4u, 0u},
    /* A tick that overran or a calibration that fails its CRC means the
     * controller's own timing or data cannot be trusted: one occurrence is
     * enough (no debounce), and nothing it computes may take over again in
     * this ignition cycle (latched). The safe state needs no regen and no
     * timing-critical blending; on the VCU the missing watchdog kicks then
     * reset the board within the watchdog time (board.h). */
    [DIAG_ID_EXEC] = {DIAG_ID_EXEC, DIAG_SEV_SAFE, DIAG_REACT_SAFE_STATE, true, 1u, 0u},
    /* Frames lost or not sent: the E2E checks catch every message that
     * stops, but regen depends on frames both ways (inverter commands out,
     * status in), so it is taken out while the bus is in trouble and the
     * hydraulics, which take their own frame, make up for it. At once (a
     * bus-off drops every frame), healed after 200 ms of a clean bus, like
     * DEMAND_LOST, so a bus that recovers gives regen back. */
    [DIAG_ID_CAN_BUS] = {DIAG_ID_CAN_BUS, DIAG_SEV_DEGRADED, DIAG_REACT_REGEN_OFF_FRONT | DIAG_REACT_REGEN_OFF_REAR,
                         false, 1u, 40u},
    /* A modulator that builds another pressure than asked breaks the blend
     * (the make-up is wrong by the difference) and may brake one axle too
     * much or too little, shifting the split toward curve I or past it.
     * Push-through opens the isolation valves, past the modulator: the
     * driver's master-cylinder pressure reaches both circuits and the
     * calipers split it at beta_b, below curve I, so braking follows the
     * pedal by the brake's own mechanical path and no regen is left whose
     * split could go wrong (safe state). At once: the demand is valid, so
     * there is nothing to hold (DEMAND_LOST's hold is for a demand that is
     * not known), and every tick of waiting brakes with the wrong pressure.
     * Debounced over 4 ticks (20 ms, four pressure frames: one late or
     * repeated frame is not a fault), as the torque monitor. Latched: once
     * pushed through, the modulator no longer acts, so nothing could show
     * it healed, and a modulator that once disobeyed cannot be trusted to
     * blend in this ignition cycle. */
    [DIAG_ID_HYD_PRESSURE] = {DIAG_ID_HYD_PRESSURE, DIAG_SEV_SAFE, DIAG_REACT_SAFE_STATE | DIAG_REACT_PUSH_THROUGH_NOW,
                              true, 4u, 0u},
    /* The car decelerates outside the band the modelled brake forces allow
     * (decel_mon.h) for 4 ticks (20 ms: four accelerometer frames, one
     * late frame is not a fault). Which actuator is wrong is not known
     * (the motors' own reports agree, or the torque monitor would have
     * taken them out), so no blend of them can be trusted: push-through
     * after the calibrated hold, the driver's pedal braking on the
     * brake's mechanical path at beta_b, the one way of braking that needs
     * neither the pressure control nor the motors; no traction. Regen is
     * not cut during the hold: if the hydraulics are what fails, the
     * motors are the braking that is left. Latched: an actuator that
     * braked other than it was told once (a sticking valve, a leaking
     * circuit) cannot be trusted to blend again in this ignition cycle. */
    /* Forged frames are dropped before anything reads them (ecu.h): the
     * outputs do not change, the fault is reported. A single corrupted
     * frame does not raise it (4 ticks in a row: sustained); it heals 1 s
     * after the last failure. A message whose genuine frames stop times out
     * with its own reaction. */
    [DIAG_ID_AUTH] = {DIAG_ID_AUTH, DIAG_SEV_INFO, DIAG_REACT_NONE, false, 4u, 200u},
    [DIAG_ID_DECEL] = {DIAG_ID_DECEL, DIAG_SEV_SAFE, DIAG_REACT_TRACTION_OFF | DIAG_REACT_PUSH_THROUGH, true, 4u, 0u},
};
/* The table's literal (tools read it) is the vote's debounce. */
_Static_assert(VOTE_DEBOUNCE_TICKS == 4u, "DEMAND_IMPLAUSIBLE debounces as the vote (vote.h)");

void diag_init(diag_t *d)
{
    if (d != NULL) {
        *d = (diag_t){0};
    }
}

static uint16_t inc_sat(uint16_t x)
{
    return (x < UINT16_MAX) ? (uint16_t)(x + 1u) : x;
}

uint32_t diag_update(diag_t *d, uint32_t cond_mask)
{
    if (d == NULL) {
        return 0u;
    }
    for (size_t i = 0u; i < DIAG_ID_COUNT; i++) {
        const diag_def_t *def = &diag_table[i];
        const uint32_t bit = DIAG_BIT(i);
        const bool active = (d->active_mask & bit) != 0u;
        if ((cond_mask & bit) != 0u) {
            d->absent_ticks[i] = 0u;
            d->present_ticks[i] = inc_sat(d->present_ticks[i]);
            if (!active && d->present_ticks[i] >= def->debounce_ticks) {
                d->active_mask = d->active_mask | bit;
                d->occurrences[i] = inc_sat(d->occurrences[i]);
                if (def->latched) {
                    d->latched_mask = d->latched_mask | bit;
                }
            }
        } else {
            d->present_ticks[i] = 0u;
            d->absent_ticks[i] = inc_sat(d->absent_ticks[i]);
            if (active && !def->latched && d->absent_ticks[i] >= def->heal_ticks) {
                d->active_mask = d->active_mask & ~bit;
            }
        }
    }
    return d->active_mask;
}

uint8_t diag_reactions(uint32_t active_mask)
{
    uint8_t r = DIAG_REACT_NONE;
    for (size_t i = 0u; i < DIAG_ID_COUNT; i++) {
        if ((active_mask & DIAG_BIT(i)) != 0u) {
            r = (uint8_t)(r | diag_table[i].reaction);
        }
    }
    return r;
}
