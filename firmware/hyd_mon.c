/* SPDX-License-Identifier: MIT */
#include "hyd_mon.h"

#include <stddef.h>

#include "fxp.h"

#define HYD_MON_US_PER_S 1000000

void hyd_mon_init(hyd_mon_t *s)
{
    *s = (hyd_mon_t){0};
}

int32_t hyd_mon_lag_kPa(const brake_calib_t *calib, int32_t model_kPa, int32_t cmd_kPa, uint32_t dt_us)
{
    /* The first-order step of every lag model (fxp_lag); the modulator's
     * rate bounds it (rate x dt rounded up). */
    const fxp_lag_t l = fxp_lag(calib->hyd_tau_us, dt_us);
    if (l.den <= 0) {
        return model_kPa;
    }
    /* Rounded away from zero, so the model never stalls short of its request. */
    const int64_t gap = ((int64_t)cmd_kPa - model_kPa) * l.num;
    const int64_t step = (gap >= 0) ? ((gap + l.den - 1) / l.den) : -((-gap + l.den - 1) / l.den);
    const int64_t rate = (((int64_t)fxp_max_i32(calib->hyd_pressure_rate_kPa_per_s, 0) * (int64_t)dt_us) +
                          HYD_MON_US_PER_S - 1) /
                         HYD_MON_US_PER_S;
    const int64_t limited = (step > rate) ? rate : ((step < -rate) ? -rate : step);
    return fxp_sat_i32((int64_t)model_kPa + limited);
}

bool hyd_mon_deviates(int32_t lo_kPa, int32_t hi_kPa, int32_t measured_kPa)
{
    const int32_t lo = fxp_min_i32(lo_kPa, hi_kPa);
    const int32_t hi = fxp_max_i32(lo_kPa, hi_kPa);
    const int32_t mag_kPa = fxp_max_i32(fxp_abs_sat_i32(lo), fxp_abs_sat_i32(hi));
    const int64_t band_kPa = (int64_t)HYD_MON_BAND_ABS_kPa + fxp_q15_mul_sat(mag_kPa, HYD_MON_BAND_REL_q15);
    const bool over = ((int64_t)measured_kPa - hi) > band_kPa;  /* more pressure than asked */
    const bool under = ((int64_t)lo - measured_kPa) > band_kPa; /* less pressure than asked */
    return over || under;
}

uint8_t hyd_mon_check(const brake_calib_t *calib, hyd_mon_t *s, const brake_inputs_t *in, bool mcp_trusted,
                      uint32_t dt_us)
{
    const int32_t measured[HYD_MON_CIRCUITS] = {in->hyd_circuit_front_kPa, in->hyd_circuit_rear_kPa};
    /* Pushed through, the circuits follow the driver's pressure, which a
     * timed-out demand frame or an outvoted sensor no longer tells. */
    const bool mcp_stale = s->push_through && (!mcp_trusted || (in->inputs_lost_mask & BRAKE_LOST_DEMAND) != 0u);
    const int32_t mcp_kPa = fxp_clamp_i32(in->master_cyl_pressure_kPa, 0, calib->hyd_pressure_max_kPa);
    /* One circuit pressure (CALIB_HYD_FIXED): the front request acts on both. */
    const int32_t cmd[HYD_MON_CIRCUITS] = {
        s->cmd_kPa[0], (calib->hyd_mode == CALIB_HYD_FIXED) ? s->cmd_kPa[0] : s->cmd_kPa[1]};
    uint8_t bad = 0u;
    for (size_t c = 0u; c < HYD_MON_CIRCUITS; c++) {
        const bool known = measured[c] != BRAKE_PRESSURE_UNKNOWN_kPa;
        const int32_t prev_kPa = s->model_kPa[c];
        if (mcp_stale) {
            if (known) {
                s->model_kPa[c] = measured[c];
            }
            continue;
        }
        /* The reported pressure may be this tick's prediction or, a frame
         * late, the last one's. */
        s->model_kPa[c] = hyd_mon_lag_kPa(calib, prev_kPa, s->push_through ? mcp_kPa : cmd[c], dt_us);
        if (calib->hyd_feedback == CALIB_HYD_FEEDBACK_CIRCUIT && known &&
            hyd_mon_deviates(prev_kPa, s->model_kPa[c], measured[c])) {
            bad = (uint8_t)(bad | (1u << c));
        }
    }
    return bad;
}

void hyd_mon_commit(hyd_mon_t *s, const brake_outputs_t *out)
{
    s->cmd_kPa[0] = out->hyd_pressure_front_kPa;
    s->cmd_kPa[1] = out->hyd_pressure_rear_kPa;
    s->push_through = out->hyd_push_through;
}
