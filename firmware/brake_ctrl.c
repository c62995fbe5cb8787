/* SPDX-License-Identifier: MIT */
#include "brake_ctrl.h"

#include <stddef.h>

#include "bridge.h"
#include "brake_tick.h"
#include "calib_check.h"
#include "demand.h"
#include "distrib.h"
#include "fxp.h"
#include "guard.h"
#include "lamp.h"
#include "limit.h"
#include "pushthru.h"
#include "strategy.h"
#include "traction.h"

int brake_ctrl_init(brake_ctrl_t *st, const brake_calib_t *calib)
{
    if (st == NULL) {
        return BRAKE_ERR_NULL;
    }
    *st = (brake_ctrl_t){0};
    st->mode = BRAKE_MODE_DRIVE;
    const brake_err_t rc = calib_check(calib);
    if (rc != BRAKE_OK) {
        return (int)rc;
    }
    st->calib = calib;
    abs_init(&st->abs);
    vote_init(&st->vote);
    decel_mon_init(&st->decel);
    monitor_init(&st->monitor);
    pushthru_init(&st->pushthru);
    regen_init(calib, &st->regen);
    return BRAKE_OK;
}

int brake_ctrl_calib_set(brake_ctrl_t *st, const brake_calib_t *calib)
{
    if (st == NULL) {
        return BRAKE_ERR_NULL;
    }
    const brake_err_t rc = calib_check(calib);
    if (rc != BRAKE_OK) {
        return (int)rc;
    }
    st->calib = calib;
    regen_set_calib(calib, &st->regen); /* its ramp-out factors follow the wheel and the ratios */
    return BRAKE_OK;
}

static void safe_outputs(brake_outputs_t *out)
{
    *out = (brake_outputs_t){0};
    out->mode = BRAKE_MODE_DRIVE;
    out->diag_flags = BRAKE_DIAG_CALIB_INVALID;
}

/* Time since the last tick (one calibrated tick for the first), at most
 * BRAKE_DT_MAX_us. Unsigned subtraction is right across a wrap of now_us. */
static uint32_t tick_dt_us(brake_ctrl_t *st, uint32_t now_us)
{
    uint32_t dt_us = st->started ? (uint32_t)(now_us - st->last_us) : st->calib->tick_us;
    if (dt_us > BRAKE_DT_MAX_us) {
        dt_us = BRAKE_DT_MAX_us;
    }
    st->started = true;
    st->last_us = now_us;
    return dt_us;
}

/* BRAKE_DIAG_* of the tick. The curve-I flag is judged against the guard at
 * the demanded and at the commanded strength, the larger of the final
 * total's and the one the hydraulic stage trimmed at (the R13-H allowance is
 * not monotonic in z: a strength the trims never judged would report their
 * rounding); limit flags only mean something while regen is wanted. */
static uint32_t tick_flags(const brake_calib_t *c, const brake_inputs_t *in, const brake_tick_t *t)
{
    const int32_t front_N = brake_tick_front_N(t);
    const int32_t rear_N = brake_tick_rear_N(t);
    uint32_t flags = 0u;
    flags |= (t->abs_active_mask != 0u) ? BRAKE_DIAG_ABS_ACTIVE : 0u;
    const int32_t z_cmd_q15 = fxp_max_i32(t->z_eval_q15, guard_z_of_force_q15(c, front_N + rear_N));
    flags |= guard_rear_above(c, front_N, rear_N, t->dem.z_q15, z_cmd_q15, t->rear_curve_i) ? BRAKE_DIAG_ABOVE_CURVE_I
                                                                                          : 0u;
    flags |= in->motor_fault_front ? BRAKE_DIAG_MOTOR_FRONT_FAULT : 0u;
    flags |= in->motor_fault_rear ? BRAKE_DIAG_MOTOR_REAR_FAULT : 0u;
    flags |= ((t->dem.flags & DEMAND_SATURATED) != 0u) ? BRAKE_DIAG_DEMAND_SATURATED : 0u;
    if (t->mode == BRAKE_MODE_NORMAL) {
        flags |= ((t->lim.flags & LIMIT_FLAG_BATTERY_LIMITED) != 0u) ? BRAKE_DIAG_REGEN_BATTERY_LIMITED : 0u;
        flags |= ((t->lim.flags & LIMIT_FLAG_SPEED_FADE) != 0u) ? BRAKE_DIAG_REGEN_SPEED_FADE : 0u;
    }
    return flags;
}

static void write_outputs(const brake_calib_t *c, const brake_inputs_t *in, const brake_tick_t *t,
                          brake_outputs_t *out)
{
    out->motor_torque_front_mNm = t->trac_front_mNm - t->reg_front_mNm;
    out->motor_torque_rear_mNm = t->trac_rear_mNm - t->reg_rear_mNm;
    out->hyd_pressure_front_kPa = t->p_front_kPa;
    out->hyd_pressure_rear_kPa = t->p_rear_kPa;
    out->mode = t->mode;
    out->z_q15 = t->dem.z_q15;
    out->force_demand_N = t->dem.force_N;
    out->force_regen_front_N = t->reg_front_N;
    out->force_regen_rear_N = t->reg_rear_N;
    out->force_hyd_front_N = t->hyd_front_N;
    out->force_hyd_rear_N = t->hyd_rear_N;
    out->curve_i_front_share_q15 = distrib_curve_i_front_share_q15(c, t->dem.z_q15);
    out->speed_est_mmps = t->v_est_mmps;
    out->demand_excluded_mask = t->demand_excluded_mask;
    out->diag_flags = tick_flags(c, in, t);
    out->abs_active_mask = t->abs_active_mask;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        out->abs_cap_kPa[i] = t->abs_cap_kPa[i];
    }
}

/* The deceleration monitor's view of the last tick: the observer's force,
 * drive torque asked for or still acting, ABS, wheel faults, push-through. */
static decel_mon_ctx_t decel_ctx(const brake_ctrl_t *st, const brake_inputs_t *in)
{
    const torque_mon_t *tq = &st->monitor.torque;
    const uint32_t active = st->monitor.diag.active_mask;
    const uint32_t wheel_faults = DIAG_BIT(DIAG_ID_WHEEL_SPEED_LOST) | DIAG_BIT(DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE);
    decel_mon_ctx_t x;
    x.force = applied_total(st->calib, &st->applied);
    x.drive = tq->cmd_mNm[0] > 0 || tq->cmd_mNm[1] > 0 || tq->model_mNm[0] > 0 || tq->model_mNm[1] > 0;
    x.abs_active_mask = st->abs.active_mask;
    x.wheels_trusted = (active & wheel_faults) == 0u &&
                       (in->inputs_lost_mask & (BRAKE_LOST_WHEELS_FRONT | BRAKE_LOST_WHEELS_REAR)) == 0u;
    /* a push-through reaction's hold or push-through, or last tick's
     * push-through at once (a modulator fault): the driver's pressure brakes */
    x.push_through = st->pushthru.timing || st->monitor.hyd.push_through;
    return x;
}

int brake_ctrl_step(brake_ctrl_t *st, const brake_inputs_t *in, brake_outputs_t *out)
{
    if (out == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (st == NULL || in == NULL) {
        safe_outputs(out);
        return BRAKE_ERR_NULL;
    }
    if (st->calib == NULL) {
        safe_outputs(out);
        return BRAKE_ERR_CALIB;
    }
    const brake_calib_t *c = st->calib;
    *out = (brake_outputs_t){0};
    out->calib_source_hash = c->source_hash;
    out->calib_layout_version = c->layout_version;
    brake_tick_t t = {0};

    t.dt_us = tick_dt_us(st, in->now_us);
    (void)vote_step(c, &st->vote, in, &t);
    const decel_mon_ctx_t dctx = decel_ctx(st, in);
    decel_mon_step(c, &st->decel, in, &dctx, &t);
    monitor_step(c, &st->monitor, in, &t);
    t.mode = mode_next(c, st->mode, t.dem.z_q15);
    t.v_est_mmps = abs_speed_ref_update(c, &st->abs, in->wheel_speed_mradps, t.wheel_ignore_mask,
                                        t.accel_mmps2, t.dt_us);
    t.abs_prev_mask = st->abs.active_mask;
    stab_tick(c, &st->stab, in, &t);
    regen_available(c, &st->regen, in, &t);
    strategy_tick(c, &t);
    regen_slew(c, &st->regen, &t);
    applied_advance(c, &st->applied, t.dt_us);
    applied_measure(c, &st->applied, in, t.motor_model_rear_mNm);
    hyd_step(c, &st->hyd, &st->applied, &t);
    abs_tick(c, &st->abs, in, &t);
    bridge_apply(c, in, &st->abs, &t);
    pushthru_tick(c, &st->pushthru, &st->hyd, in, &t);
    applied_commit(&st->applied, &t);
    regen_commit(&st->regen, &t);
    traction_tick(c, in, &t);
    out->hyd_push_through = t.push_through;
    out->brake_lamp_on = lamp_update(c, &st->lamp_regen_lit, &t);
    st->mode = t.mode;
    write_outputs(c, in, &t, out);
    /* Self-check for the diagnostics (a latched safe state): the rear above
     * the guard at the demanded strength (the strategy's yardstick, as the
     * SIL judges it). BRAKE_DIAG_ABOVE_CURVE_I also judges the commanded
     * strength, which a hydraulic lead raises, and is only reported. */
    const bool self_check_failed =
        guard_rear_above(c, brake_tick_front_N(&t), brake_tick_rear_N(&t), t.dem.z_q15, t.dem.z_q15, t.rear_curve_i);
    monitor_report(&st->monitor, self_check_failed, out);
    return BRAKE_OK;
}
