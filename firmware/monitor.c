/* SPDX-License-Identifier: MIT */
#include "monitor.h"

#include <stddef.h>

#include "fxp.h"
#include "vote.h"

void monitor_init(monitor_state_t *m)
{
    *m = (monitor_state_t){0};
    diag_init(&m->diag);
    torque_mon_init(&m->torque);
    hyd_mon_init(&m->hyd);
}

/* Wheel speed dropout: a wheel falls to zero from above
 * MONITOR_WHEEL_JUMP in one tick (no wheel decelerates that fast) while
 * another still turns; it stays lost while it reads zero. A timed-out frame
 * loses its pair. Keeps the speeds for the next tick. */
static uint8_t wheels_lost(monitor_state_t *m, const brake_inputs_t *in)
{
    int32_t w_max = 0;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        w_max = fxp_max_i32(w_max, in->wheel_speed_mradps[i]);
    }
    uint8_t wl = 0u;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        const uint8_t bit = (uint8_t)(1u << i);
        const int32_t w = in->wheel_speed_mradps[i];
        const bool zero = w <= 0 && w_max > MONITOR_WHEEL_MOVING_mradps;
        const bool jump = (int64_t)m->wheel_prev_mradps[i] - w > MONITOR_WHEEL_JUMP_mradps;
        if (zero && (jump || (m->wheel_lost_mask & bit) != 0u)) {
            wl |= bit;
        }
        m->wheel_prev_mradps[i] = w;
    }
    if ((in->inputs_lost_mask & BRAKE_LOST_WHEELS_FRONT) != 0u) {
        wl |= (uint8_t)BRAKE_WHEELS_FRONT_MASK;
    }
    if ((in->inputs_lost_mask & BRAKE_LOST_WHEELS_REAR) != 0u) {
        wl |= (uint8_t)BRAKE_WHEELS_REAR_MASK;
    }
    return wl;
}

static uint8_t inc_sat_u8(uint8_t x)
{
    return (x < UINT8_MAX) ? (uint8_t)(x + 1u) : x;
}

/* The suspect wheel of axle a (index 2a or 2a+1) from the kinematic
 * identity of its differential, or BRAKE_WHEELS for none: the residual is
 * within MONITOR_AXLE_RESIDUAL, or both wheels deviate alike (the motor
 * speed itself is off). */
static size_t axle_suspect(int32_t ratio_milli, int32_t motor_rpm, const int32_t w_mradps[2])
{
    const int64_t w_axle = ((int64_t)motor_rpm * MONITOR_MRADPS_PER_RPM_MILLI) / fxp_max_i32(ratio_milli, 1);
    const int64_t dev_l = (int64_t)w_mradps[0] - w_axle;
    const int64_t dev_r = (int64_t)w_mradps[1] - w_axle;
    const int64_t res = dev_l + dev_r;
    size_t s = BRAKE_WHEELS;
    if (res > MONITOR_AXLE_RESIDUAL_mradps) {
        s = (dev_l > dev_r) ? 0u : ((dev_r > dev_l) ? 1u : BRAKE_WHEELS);
    } else if (-res > MONITOR_AXLE_RESIDUAL_mradps) {
        s = (dev_l < dev_r) ? 0u : ((dev_r < dev_l) ? 1u : BRAKE_WHEELS);
    } else {
        /* plausible */
    }
    return s;
}

/* Wheels that failed the axle check (monitor.h), before this tick's speeds
 * replace the previous ones. An axle whose inverter is faulty or silent
 * has no trusted motor speed, one whose wheel frame timed out only stale
 * speeds (WHEEL_SPEED_LOST has them): it is not checked, its counters
 * restart. */
static uint8_t wheels_implausible(const brake_calib_t *calib, monitor_state_t *m, const brake_inputs_t *in)
{
    const int32_t ratio[2] = {calib->gear_ratio_front_milli, calib->gear_ratio_rear_milli};
    const int32_t rpm[2] = {in->motor_speed_front_rpm, in->motor_speed_rear_rpm};
    const uint8_t lost = in->inputs_lost_mask;
    const bool trusted[2] = {!in->motor_fault_front && (lost & (BRAKE_LOST_INV_FRONT | BRAKE_LOST_WHEELS_FRONT)) == 0u,
                             !in->motor_fault_rear && (lost & (BRAKE_LOST_INV_REAR | BRAKE_LOST_WHEELS_REAR)) == 0u};
    uint8_t bad = m->wheel_implausible_mask;
    for (size_t a = 0u; a < 2u; a++) {
        const size_t s = trusted[a] ? axle_suspect(ratio[a], rpm[a], &in->wheel_speed_mradps[2u * a]) : BRAKE_WHEELS;
        for (size_t k = 0u; k < 2u; k++) {
            const size_t i = (2u * a) + k;
            const int64_t step = (int64_t)in->wheel_speed_mradps[i] - m->wheel_prev_mradps[i];
            const bool frozen = step <= MONITOR_WHEEL_FROZEN_mradps && -step <= MONITOR_WHEEL_FROZEN_mradps;
            m->suspect_ticks[i] = (s == k) ? inc_sat_u8(m->suspect_ticks[i]) : 0u;
            m->frozen_ticks[i] = (s == k && frozen) ? inc_sat_u8(m->frozen_ticks[i]) : 0u;
            if (m->frozen_ticks[i] >= MONITOR_FROZEN_TICKS || m->suspect_ticks[i] >= MONITOR_IMPLAUSIBLE_TICKS) {
                bad |= (uint8_t)(1u << i);
            }
        }
    }
    return bad;
}

void monitor_step(const brake_calib_t *calib, monitor_state_t *m, const brake_inputs_t *in, brake_tick_t *t)
{
    const uint8_t lost = in->inputs_lost_mask;
    uint32_t cond = 0u;
    if ((lost & BRAKE_LOST_DEMAND) != 0u) {
        cond |= DIAG_BIT(DIAG_ID_DEMAND_LOST);
    }
    /* The demand stage's 2oo3 vote (vote.h) debounced and latched its verdicts. */
    if (t->demand_excluded_mask != 0u) {
        cond |= DIAG_BIT(DIAG_ID_DEMAND_SENSOR);
    }
    if (t->demand_implausible) {
        cond |= DIAG_BIT(DIAG_ID_DEMAND_IMPLAUSIBLE);
    }
    m->wheel_implausible_mask = wheels_implausible(calib, m, in);
    if (m->wheel_implausible_mask != 0u) {
        cond |= DIAG_BIT(DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE);
    }
    m->wheel_lost_mask = wheels_lost(m, in);
    if (m->wheel_lost_mask != 0u) {
        cond |= DIAG_BIT(DIAG_ID_WHEEL_SPEED_LOST);
    }
    if (in->motor_fault_front || (lost & BRAKE_LOST_INV_FRONT) != 0u) {
        cond |= DIAG_BIT(DIAG_ID_INV_FRONT);
    }
    if (in->motor_fault_rear || (lost & BRAKE_LOST_INV_REAR) != 0u) {
        cond |= DIAG_BIT(DIAG_ID_INV_REAR);
    }
    const uint8_t torque_bad = torque_mon_check(&m->torque, in, calib->motor_tau_us, t->dt_us);
    t->motor_model_front_mNm = m->torque.model_mNm[0];
    t->motor_model_rear_mNm = m->torque.model_mNm[1];
    if ((torque_bad & TORQUE_MON_FRONT) != 0u) {
        cond |= DIAG_BIT(DIAG_ID_TORQUE_FRONT);
    }
    if ((torque_bad & TORQUE_MON_REAR) != 0u) {
        cond |= DIAG_BIT(DIAG_ID_TORQUE_REAR);
    }
    const bool mcp_trusted = (t->demand_excluded_mask & (1u << VOTE_SRC_MCP)) == 0u && !t->demand_implausible;
    if (hyd_mon_check(calib, &m->hyd, in, mcp_trusted, t->dt_us) != 0u) {
        cond |= DIAG_BIT(DIAG_ID_HYD_PRESSURE);
    }
    if ((lost & BRAKE_LOST_BMS) != 0u) {
        cond |= DIAG_BIT(DIAG_ID_BMS_LOST);
    }
    if ((lost & BRAKE_LOST_ACCEL) != 0u || t->accel_implausible) {
        cond |= DIAG_BIT(DIAG_ID_ACCEL_LOST);
    }
    if (t->decel_implausible) {
        cond |= DIAG_BIT(DIAG_ID_DECEL);
    }
    if (m->self_check_failed) {
        cond |= DIAG_BIT(DIAG_ID_CURVE_I);
    }
    if ((in->exec_fault_mask & (BRAKE_EXEC_TICK_OVERRUN | BRAKE_EXEC_CALIB_CRC)) != 0u) {
        cond |= DIAG_BIT(DIAG_ID_EXEC);
    }
    if ((in->exec_fault_mask & (BRAKE_EXEC_RX_OVERFLOW | BRAKE_EXEC_BUS_OFF | BRAKE_EXEC_TX_ERROR)) != 0u) {
        cond |= DIAG_BIT(DIAG_ID_CAN_BUS);
    }
    if (in->auth_rejected) {
        cond |= DIAG_BIT(DIAG_ID_AUTH);
    }
    t->diag_active_mask = diag_update(&m->diag, cond);
    const uint8_t react = diag_reactions(t->diag_active_mask);
    t->safe_state = (react & DIAG_REACT_SAFE_STATE) != 0u;
    t->traction_off = (react & DIAG_REACT_TRACTION_OFF) != 0u;
    t->push_through_armed = (react & DIAG_REACT_PUSH_THROUGH) != 0u;
    t->push_through_now = (react & DIAG_REACT_PUSH_THROUGH_NOW) != 0u;
    /* Regen taken out of an axle by the diagnostics (the safe state: both). */
    t->diag_off_front = t->safe_state || (react & DIAG_REACT_REGEN_OFF_FRONT) != 0u;
    t->diag_off_rear = t->safe_state || (react & DIAG_REACT_REGEN_OFF_REAR) != 0u;
    /* A lost wheel that reads again stays out until the diagnostic has
     * healed (its heal time of plausible readings), not only while it reads 0. */
    m->wheel_out_mask = ((t->diag_active_mask & DIAG_BIT(DIAG_ID_WHEEL_SPEED_LOST)) != 0u)
                            ? (uint8_t)(m->wheel_out_mask | m->wheel_lost_mask)
                            : 0u;
    t->wheel_ignore_mask =
        ((react & DIAG_REACT_SPEED_FALLBACK) != 0u) ? (uint8_t)(m->wheel_out_mask | m->wheel_implausible_mask) : 0u;
}

void monitor_report(monitor_state_t *m, bool self_check_failed, brake_outputs_t *out)
{
    m->self_check_failed = self_check_failed;
    torque_mon_commit(&m->torque, out->motor_torque_front_mNm, out->motor_torque_rear_mNm);
    hyd_mon_commit(&m->hyd, out);
    out->diag_active_mask = m->diag.active_mask;
    out->diag_latched_mask = m->diag.latched_mask;
    out->diag_occ_id = m->occ_next;
    out->diag_occ_count = m->diag.occurrences[m->occ_next];
    m->occ_next = (uint8_t)((m->occ_next + 1u) % DIAG_ID_COUNT);
}
