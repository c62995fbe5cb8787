/* SPDX-License-Identifier: MIT */
/*
 * Firmware-internal: the record of one control tick that brake_ctrl_step()
 * passes by pointer along its stages (vote, decel monitor, monitor, mode, regen, strategy, hyd,
 * guard, abs, bridge, traction, lamp). Each stage reads what the earlier
 * ones wrote and fills its own fields; nothing in it outlives the tick (the
 * state that does is in brake_ctrl_t's slices). Not for callers of
 * brake_ctrl.h. The axle totals are derived, never stored, so regen and
 * hydraulic forces cannot drift apart from them.
 */
#ifndef BRAKE_TICK_H
#define BRAKE_TICK_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_io.h"
#include "demand.h"
#include "limit.h"

typedef struct {
    uint32_t dt_us;               /* time since the last tick, at most BRAKE_DT_MAX_us */

    /* Demand and monitors */
    demand_t dem;                 /* braking strength and force, after the 2oo3 vote (vote.h) */
    uint8_t demand_excluded_mask; /* bit VOTE_SRC_*: demand source outvoted and excluded */
    bool demand_implausible;      /* no two demand sources agree this tick (vote.h) */
    uint32_t diag_active_mask;    /* bit DIAG_ID_*: faults active this tick */
    bool safe_state;              /* DIAG_REACT_SAFE_STATE: hydraulic only at beta_b */
    bool traction_off;            /* DIAG_REACT_TRACTION_OFF: no drive torque */
    bool push_through_armed;      /* DIAG_REACT_PUSH_THROUGH: push through after the hold (pushthru.h) */
    bool push_through_now;        /* DIAG_REACT_PUSH_THROUGH_NOW: push through at once (pushthru.h) */
    bool push_through;            /* the hold is over: driver's pressure through, no requests */
    bool diag_off_front;          /* regen taken out of the axle by the diagnostics */
    bool diag_off_rear;
    uint8_t wheel_ignore_mask;    /* bit BRAKE_WHEEL_*: speed not trusted (speed fallback) */
    uint8_t mode;                 /* BRAKE_MODE_* of this tick */
    int32_t accel_mmps2;          /* the acceleration the controller trusts: in's, or
                                   * BRAKE_ACCEL_UNKNOWN_mmps2 once implausible (decel_mon.h) */
    bool accel_implausible;       /* the accelerometer contradicts the wheels (decel_mon.h, until init) */
    bool decel_implausible;       /* the deceleration contradicts the modelled forces (DIAG_ID_DECEL's condition) */
    int32_t v_est_mmps;           /* vehicle speed reference (abs.h) */
    uint8_t abs_prev_mask;        /* wheels under slip control since the last tick */
    bool rear_curve_i;            /* the stability guard took the R13-H rear allowance away (stab.h) */

    /* Regen */
    limit_regen_t lim;            /* regen available this tick, after the cuts */
    int32_t target_front_mNm;     /* planned regen torque magnitudes */
    int32_t target_rear_mNm;
    int32_t hyd_rear_share_q15;   /* rear share of the hydraulic make-up */
    int32_t prev_front_mNm;       /* last tick's commanded regen torque magnitudes */
    int32_t prev_rear_mNm;
    int32_t reg_front_mNm;        /* commanded regen torque magnitudes */
    int32_t reg_rear_mNm;
    int32_t reg_front_N;          /* the tyre forces they give */
    int32_t reg_rear_N;

    /* Hydraulics */
    int32_t lead_N;               /* make-up lead of a regen ramp-out */
    int32_t p_front_kPa;          /* pressure requests */
    int32_t p_rear_kPa;
    int32_t hyd_front_N;          /* axle forces the pressures give (rear rounded up) */
    int32_t hyd_rear_N;
    int32_t z_eval_q15;           /* stricter of the demanded and the commanded strength after the make-up */

    /* ABS */
    uint8_t abs_active_mask;      /* bit BRAKE_WHEEL_*: under slip control after this tick */
    int32_t abs_cap_kPa[BRAKE_WHEELS];

    /* Motor torque requests besides regen */
    int32_t trac_front_mNm;
    int32_t trac_rear_mNm;
    /* Shaft torque the inverters deliver now by the torque monitor's model
     * of their response (torque_mon.h; > 0 drive), front and rear. */
    int32_t motor_model_front_mNm;
    int32_t motor_model_rear_mNm;
} brake_tick_t;

/* Commanded front axle force: regen plus hydraulic, N. */
static inline int32_t brake_tick_front_N(const brake_tick_t *t)
{
    return t->reg_front_N + t->hyd_front_N;
}

/* Commanded rear axle force: regen plus hydraulic, N. */
static inline int32_t brake_tick_rear_N(const brake_tick_t *t)
{
    return t->reg_rear_N + t->hyd_rear_N;
}

#endif /* BRAKE_TICK_H */
