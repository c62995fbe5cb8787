/* SPDX-License-Identifier: MIT */
#include "torque_mon.h"

#include <stddef.h>

#include "fxp.h"

void torque_mon_init(torque_mon_t *s)
{
    *s = (torque_mon_t){0};
}

int32_t torque_mon_lag_mNm(int32_t model_mNm, int32_t cmd_mNm, uint32_t tau_us, uint32_t dt_us)
{
    const fxp_lag_t l = fxp_lag(tau_us, dt_us);
    const int64_t step = fxp_div64_round_sat(((int64_t)cmd_mNm - model_mNm) * l.num, l.den);
    return fxp_sat_i32((int64_t)model_mNm + step);
}

int32_t torque_mon_zeroing_mNm(int32_t model_mNm, uint32_t tau_us, uint32_t dt_us)
{
    /* torque_mon_lag_mNm's step is (cmd - model) num / den; it lands on 0
     * for cmd = model (num - den) / num. */
    const fxp_lag_t l = fxp_lag(tau_us, dt_us);
    if (l.num <= 0) {
        return 0;
    }
    return fxp_sat_i32(fxp_div64_round_sat((int64_t)model_mNm * (l.num - l.den), l.num));
}

bool torque_mon_deviates(int32_t lo_mNm, int32_t hi_mNm, int32_t delivered_mNm, int32_t regen_avail_mNm)
{
    /* The inverter gives no more regen than it reports available now (it
     * may have dropped since the request: speed, battery). */
    const int32_t regen_floor_mNm = -fxp_max_i32(regen_avail_mNm, 0);
    int32_t lo = fxp_max_i32(fxp_min_i32(lo_mNm, hi_mNm), regen_floor_mNm);
    const int32_t hi = fxp_max_i32(fxp_max_i32(lo_mNm, hi_mNm), regen_floor_mNm);
    /* Less drive torque than asked is the envelope's or the battery's, and
     * never accelerates the car: accepted down to none. */
    if (lo > 0) {
        lo = 0;
    }
    const int32_t mag_mNm = fxp_max_i32(fxp_abs_sat_i32(lo), fxp_abs_sat_i32(hi));
    const int64_t band_mNm = (int64_t)TORQUE_MON_BAND_ABS_mNm + fxp_q15_mul_sat(mag_mNm, TORQUE_MON_BAND_REL_q15);
    const bool over = ((int64_t)delivered_mNm - hi) > band_mNm;  /* more drive or less regen */
    const bool under = ((int64_t)lo - delivered_mNm) > band_mNm; /* more regen (or braking while driving) */
    return over || under;
}

uint8_t torque_mon_check(torque_mon_t *s, const brake_inputs_t *in, uint32_t tau_us, uint32_t dt_us)
{
    const uint8_t lost = in->inputs_lost_mask;
    const bool judged[TORQUE_MON_AXLES] = {!in->motor_fault_front && (lost & BRAKE_LOST_INV_FRONT) == 0u,
                                           !in->motor_fault_rear && (lost & BRAKE_LOST_INV_REAR) == 0u};
    const int32_t delivered[TORQUE_MON_AXLES] = {in->motor_torque_actual_front_mNm, in->motor_torque_actual_rear_mNm};
    const int32_t avail[TORQUE_MON_AXLES] = {in->motor_regen_avail_front_mNm, in->motor_regen_avail_rear_mNm};
    uint8_t bad = 0u;
    for (size_t a = 0u; a < TORQUE_MON_AXLES; a++) {
        /* The reported torque may be this tick's prediction or, a status
         * frame late, the last one's. */
        const int32_t prev_mNm = s->model_mNm[a];
        s->model_mNm[a] = torque_mon_lag_mNm(prev_mNm, s->cmd_mNm[a], tau_us, dt_us);
        if (judged[a] && delivered[a] != BRAKE_TORQUE_UNKNOWN_mNm && torque_mon_deviates(prev_mNm, s->model_mNm[a], delivered[a], avail[a])) {
            bad = (uint8_t)(bad | (1u << a));
        }
    }
    return bad;
}

void torque_mon_commit(torque_mon_t *s, int32_t front_mNm, int32_t rear_mNm)
{
    s->cmd_mNm[0] = front_mNm;
    s->cmd_mNm[1] = rear_mNm;
}
