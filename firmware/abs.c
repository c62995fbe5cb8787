/* SPDX-License-Identifier: MIT */
#include "abs.h"

#include <stddef.h>

#include "distrib.h"
#include "fxp.h"

#define US_PER_S 1000000
#define US_PER_MS 1000
#define UM_PER_MM 1000
#define ABS_REAR_MASK ((uint8_t)((1u << BRAKE_WHEEL_RL) | (1u << BRAKE_WHEEL_RR)))
#define ABS_FRONT_MASK ((uint8_t)((1u << BRAKE_WHEEL_FL) | (1u << BRAKE_WHEEL_FR)))
#define ABS_ALL_MASK ((uint8_t)((1u << BRAKE_WHEELS) - 1u))
/* A released wheel has spun up once its speed falls by at least 1 / this of
 * what the accelerometer says the car's did (abs.h, anchoring). */
#define ABS_SPUN_UP_DIV 2

void abs_init(abs_state_t *st)
{
    if (st != NULL) {
        *st = (abs_state_t){0};
        st->anchor_next = (uint8_t)BRAKE_WHEEL_RL;
    }
}

int32_t abs_v_ref_mmps(const abs_state_t *st)
{
    return (st != NULL) ? st->v_ref_umps / UM_PER_MM : 0;
}

int32_t abs_decel_bound_mmps2(const brake_calib_t *calib, int32_t accel_long_mmps2)
{
    const int64_t decel = accel_long_mmps2 < 0 ? -(int64_t)accel_long_mmps2 : 0;
    const int64_t a = (decel * ABS_DECEL_MARGIN_PCT) / 100;
    return fxp_min_i32(fxp_sat_i32(a + ABS_DECEL_FLOOR_mmps2), calib->abs_decel_max_mmps2);
}

static int32_t wheel_mmps(const brake_calib_t *calib, int32_t wheel_mradps)
{
    return fxp_div64_round_sat((int64_t)wheel_mradps * calib->wheel_radius_um, ABS_NMPS_PER_MMPS);
}

/* Fastest trusted wheel (mm/s), 0 if none. */
static int32_t fastest_wheel_mmps(const brake_calib_t *calib, const int32_t wheel_mradps[BRAKE_WHEELS],
                                  uint8_t ignore_mask)
{
    int32_t v_max = 0;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        if ((ignore_mask & (1u << i)) == 0u) {
            v_max = fxp_max_i32(v_max, wheel_mmps(calib, wheel_mradps[i]));
        }
    }
    return v_max;
}

/* abs_slip_q15 of a wheel whose speed is already in mm/s. */
static int32_t slip_of_mmps_q15(int32_t wheel_mmps_v, int32_t v_ref_mmps)
{
    const int64_t den = fxp_max_i32(v_ref_mmps, ABS_V_FLOOR_mmps);
    const int64_t num = ((int64_t)wheel_mmps_v - v_ref_mmps) * FXP_Q15_ONE;
    const int64_t s = fxp_div_trunc_i64(num, den);
    return (int32_t)(s < -FXP_Q15_ONE ? -FXP_Q15_ONE : (s > FXP_Q15_ONE - 1 ? FXP_Q15_ONE - 1 : s));
}

int32_t abs_slip_q15(const brake_calib_t *calib, int32_t wheel_mradps, int32_t v_ref_mmps)
{
    return slip_of_mmps_q15(wheel_mmps(calib, wheel_mradps), v_ref_mmps);
}

/* x rounded down to a multiple of ABS_CAP_STEP_kPa, x >= 0. */
static int32_t cap_step(int32_t x)
{
    const int32_t v = fxp_max_i32(x, 0);
    return v - (v % ABS_CAP_STEP_kPa);
}

/* rate_per_s x dt, at least one cap step when the rate is > 0. */
static int32_t rate_step_kPa(int32_t rate_per_s, uint32_t dt_us)
{
    if (rate_per_s <= 0) {
        return 0;
    }
    const int32_t d = fxp_sat_i32(fxp_div_trunc_i64((int64_t)rate_per_s * (int64_t)dt_us, US_PER_S));
    return fxp_max_i32(d, ABS_CAP_STEP_kPa);
}

/* First-order model of a wheel's pressure toward target with the calibrated
 * lag and the slew limit of the pressure requests. */
static int32_t pressure_model_kPa(const brake_calib_t *c, int32_t p_est, int32_t target, uint32_t dt_us)
{
    const int64_t den = (int64_t)c->hyd_tau_us + (int64_t)dt_us;
    const int32_t diff = target - p_est;
    int32_t step = fxp_sat_i32(fxp_div_trunc_i64((int64_t)diff * (int64_t)dt_us, den));
    if (step == 0 && diff != 0) {
        step = (diff > 0) ? (int32_t)1 : (int32_t)-1; /* truncation must not leave the model short of its target */
    }
    const int32_t max_step = rate_step_kPa(c->hyd_pressure_rate_kPa_per_s, dt_us);
    return fxp_clamp_i32(p_est + fxp_clamp_i32(step, -max_step, max_step), 0, c->hyd_pressure_max_kPa);
}

/* The fastest of the wheels of mask (mm/s); 0 for none. */
static int32_t fastest_of_mmps(const int32_t v_w[BRAKE_WHEELS], uint8_t mask)
{
    int32_t v = 0;
    for (size_t k = 0u; k < BRAKE_WHEELS; k++) {
        if ((mask & (1u << k)) != 0u) {
            v = fxp_max_i32(v, v_w[k]);
        }
    }
    return v;
}

/* Reference anchoring (abs.h): start, follow and end the release of the rear
 * wheels; may set the reference to the faster released wheel's speed. */
static void anchor_update(const brake_calib_t *c, abs_state_t *st, const abs_in_t *in, const int32_t v_w[BRAKE_WHEELS],
                          bool enabled, uint32_t dt_us)
{
    const int32_t near = (int32_t)c->abs_slip_target_q15 - (int32_t)c->abs_slip_band_q15;
    if (!enabled) {
        st->anchor_mask = 0u;
        st->unsupported_us = 0u;
        st->since_anchor_us = 0u;
        return;
    }
    if (st->anchor_mask != 0u) {
        const uint8_t trusted = (uint8_t)(st->anchor_mask & (uint8_t)~in->ignore_mask);
        if (trusted == 0u) {
            st->anchor_mask = 0u; /* both rear speeds lost while released: dead reckoning only */
            return;
        }
        const int32_t v = fastest_of_mmps(v_w, trusted);
        st->anchor_us += dt_us;
        /* Spun up once it no longer gains on the car: its speed falls by at
         * least half what the accelerometer says the car's did this tick (a
         * wheel still catching up on a low-adhesion road falls slower than the
         * car); without the accelerometer, once its speed no longer rises. */
        int64_t car_change_umps = 0; /* the car's speed change this tick, um/s (mm/s^2 x us / 1000) */
        if (in->accel_long_mmps2 != BRAKE_ACCEL_UNKNOWN_mmps2 && in->accel_long_mmps2 < 0) {
            car_change_umps = ((int64_t)in->accel_long_mmps2 * (int64_t)dt_us) / US_PER_MS;
        }
        const bool spun_up = st->anchor_us >= ABS_ANCHOR_MIN_us &&
                             ABS_SPUN_UP_DIV * ((int64_t)v - (int64_t)st->anchor_prev_mmps) * UM_PER_MM <= car_change_umps;
        st->anchor_prev_mmps = v;
        if (spun_up || st->anchor_us >= ABS_ANCHOR_MAX_us) {
            /* A wheel that has spun up turns at the car's speed: the reference,
             * whichever way it had drifted. One still catching up at the
             * longest release is slower than the car: it may raise the
             * reference, never lower it. */
            const int32_t v_um = fxp_sat_i32((int64_t)v * UM_PER_MM);
            st->v_ref_umps = spun_up ? v_um : fxp_max_i32(v_um, st->v_ref_umps);
            st->anchor_mask = 0u;
            st->since_anchor_us = 0u;
        }
        return;
    }
    if (st->active_mask == 0u) {
        st->unsupported_us = 0u;
        return;
    }
    /* A wheel outside slip control rolls at a small slip and holds the
     * reference up (abs_speed_ref_update takes the fastest wheel): the
     * reference can drift low only while every trusted wheel is under it. */
    const uint8_t trusted_all = ABS_ALL_MASK & (uint8_t)~in->ignore_mask;
    if ((st->active_mask & trusted_all) == trusted_all) {
        st->since_anchor_us += dt_us;
    }
    /* Without the accelerometer the reference falls as fast as the wheels
     * (abs_decel_bound_mmps2): a wheel near it proves nothing, so every
     * unsupported interval anchors. */
    const bool blind = in->accel_long_mmps2 == BRAKE_ACCEL_UNKNOWN_mmps2;
    bool supported = false;
    for (size_t i = 0u; !blind && i < BRAKE_WHEELS; i++) {
        if ((in->ignore_mask & (1u << i)) == 0u &&
            -slip_of_mmps_q15(v_w[i], abs_v_ref_mmps(st)) < near) {
            supported = true;
        }
    }
    st->unsupported_us = supported ? 0u : st->unsupported_us + dt_us;
    const bool due = st->unsupported_us >= (blind ? ABS_ANCHOR_BLIND_us : ABS_ANCHOR_AFTER_us) ||
                     st->since_anchor_us >= ABS_ANCHOR_PERIOD_us;
    if (!due) {
        return;
    }
    uint8_t rear = (uint8_t)(ABS_REAR_MASK & (uint8_t)~in->ignore_mask);
    st->unsupported_us = 0u;
    st->since_anchor_us = 0u;
    if (rear == 0u) {
        return; /* both rear speeds lost: dead reckoning only */
    }
    if ((in->ignore_mask & ABS_FRONT_MASK) == ABS_FRONT_MASK && rear == ABS_REAR_MASK) {
        /* Both front speeds lost: the front caps follow the rear wheels under
         * control (other_axle_cap_kPa), so one rear wheel, alternately RL and
         * RR, keeps braking while the other anchors. */
        rear = (uint8_t)(1u << st->anchor_next);
        st->anchor_next = (st->anchor_next == (uint8_t)BRAKE_WHEEL_RL) ? (uint8_t)BRAKE_WHEEL_RR : (uint8_t)BRAKE_WHEEL_RL;
    }
    st->anchor_mask = rear;
    st->anchor_us = 0u;
    st->anchor_prev_mmps = fastest_of_mmps(v_w, rear);
}

static void all_inactive(const brake_calib_t *c, abs_out_t *out)
{
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        out->cap_kPa[i] = (c != NULL) ? c->hyd_pressure_max_kPa : 0;
        out->slip_q15[i] = 0;
    }
    out->active_mask = 0u;
}

int32_t abs_speed_ref_update(const brake_calib_t *calib, abs_state_t *st, const int32_t wheel_mradps[BRAKE_WHEELS],
                             uint8_t ignore_mask, int32_t accel_long_mmps2, uint32_t dt_us)
{
    if (calib == NULL || st == NULL || wheel_mradps == NULL) {
        return 0;
    }
    const int32_t v_max = fastest_wheel_mmps(calib, wheel_mradps, ignore_mask);
    /* In um/s: mm/s^2 x us / 1000 = um/s. */
    int32_t v_ref_um = fxp_sat_i32((int64_t)v_max * UM_PER_MM);
    if (st->started) {
        const int32_t fall_um = fxp_sat_i32(
            ((int64_t)abs_decel_bound_mmps2(calib, accel_long_mmps2) * (int64_t)dt_us) / US_PER_MS);
        v_ref_um = fxp_max_i32(v_ref_um, fxp_sat_i32((int64_t)st->v_ref_umps - fall_um));
    }
    st->v_ref_umps = v_ref_um;
    st->started = true;
    return abs_v_ref_mmps(st);
}

/* The cap for wheel i of an axle with no trusted speed from the other
 * axle's wheels under slip control (not the one released as anchor): they
 * brake at the road's adhesion, and the same adhesion on this axle takes
 * the pressure p_other x (load_this / load_other) x (gain_other / gain_this),
 * the loads split as curve I does at the deceleration the accelerometer
 * reads (static when it is unknown). Returns false, *cap_kPa untouched, if
 * none of them is under control. */
static bool other_axle_cap_kPa(const brake_calib_t *c, const abs_state_t *st, const abs_in_t *in,
                               const abs_out_t *out, uint8_t mask, size_t i, int32_t *cap_kPa)
{
    const bool front = i < BRAKE_WHEEL_RL;
    const size_t first = front ? (size_t)BRAKE_WHEEL_RL : (size_t)BRAKE_WHEEL_FL;
    int32_t p_other = INT32_MAX;
    for (size_t k = first; k < first + 2u; k++) {
        if ((mask & (1u << k)) != 0u && (in->ignore_mask & (1u << k)) == 0u && (st->anchor_mask & (1u << k)) == 0u) {
            p_other = fxp_min_i32(p_other, out->cap_kPa[k]);
        }
    }
    if (p_other == INT32_MAX) {
        return false;
    }
    int32_t z_q15 = 0;
    if (in->accel_long_mmps2 != BRAKE_ACCEL_UNKNOWN_mmps2 && in->accel_long_mmps2 < 0) {
        z_q15 = fxp_clamp_i32(fxp_muldiv_round_sat(-in->accel_long_mmps2, FXP_Q15_ONE, BRAKE_GRAVITY_mmps2), 0, FXP_Q15_ONE);
    }
    const int64_t share_f = distrib_curve_i_front_share_q15(c, z_q15);
    const int64_t share_r = FXP_Q15_ONE - share_f;
    const int64_t gain_f = c->hyd_gain_front_mN_per_kPa;
    const int64_t gain_r = c->hyd_gain_rear_mN_per_kPa;
    const int64_t num = front ? (gain_r * share_f) : (gain_f * share_r);
    const int64_t den = front ? (gain_f * share_r) : (gain_r * share_f);
    if (den <= 0) {
        return false;
    }
    *cap_kPa = fxp_clamp_i32(fxp_div64_round_sat((int64_t)p_other * num, den), 0, c->hyd_pressure_max_kPa);
    return true;
}

int abs_step(const brake_calib_t *calib, abs_state_t *st, const abs_in_t *in, uint32_t dt_us, abs_out_t *out)
{
    if (out == NULL) {
        return BRAKE_ERR_NULL;
    }
    if (calib == NULL || st == NULL || in == NULL) {
        all_inactive(calib, out);
        return BRAKE_ERR_NULL;
    }
    const brake_calib_t *c = calib;

    /* Each wheel's speed once (a 64-bit division each on the target). */
    int32_t v_w[BRAKE_WHEELS];
    int32_t v_max = 0;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        v_w[i] = wheel_mmps(c, in->wheel_speed_mradps[i]);
        if ((in->ignore_mask & (1u << i)) == 0u) {
            v_max = fxp_max_i32(v_max, v_w[i]);
        }
    }
    const bool sliding = in->accel_long_mmps2 < -ABS_MOVING_DECEL_mmps2;
    const bool enabled =
        in->braking && ((abs_v_ref_mmps(st) > c->abs_speed_min_mmps && v_max > c->abs_speed_min_mmps) || sliding);
    const int32_t target = c->abs_slip_target_q15;
    const int32_t band = c->abs_slip_band_q15;
    anchor_update(c, st, in, v_w, enabled, dt_us);
    const int32_t v_ref = abs_v_ref_mmps(st);
    const int32_t dump = rate_step_kPa(c->abs_dump_rate_kPa_per_s, dt_us);
    const int32_t build = rate_step_kPa(c->abs_build_rate_kPa_per_s, dt_us);
    uint8_t mask = 0u;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        const uint8_t bit = (uint8_t)(1u << i);
        const int32_t slip = slip_of_mmps_q15(v_w[i], v_ref);
        const int32_t depth_now = -slip; /* > 0: wheel slower than the car */
        const int64_t rate = st->started_wheels ? (int64_t)depth_now - st->depth_prev_q15[i] : 0;
        st->depth_prev_q15[i] = depth_now;
        const int32_t depth = fxp_clamp_i32(
            fxp_sat_i32((int64_t)depth_now + fxp_div_trunc_i64(rate * (int64_t)c->abs_predict_us,
                                                                 (int64_t)fxp_max_i32((int32_t)dt_us, 1))),
            -FXP_Q15_ONE, FXP_Q15_ONE);
        const int32_t req = fxp_clamp_i32(in->p_req_kPa[i], 0, c->hyd_pressure_max_kPa);
        out->slip_q15[i] = slip;
        if ((in->ignore_mask & bit) != 0u) {
            /* No speed, no slip control of its own: select-low after the loop
             * (released with its partner while that anchors). */
            st->anchor_mask &= (uint8_t)~bit;
            st->cap_kPa[i] = c->hyd_pressure_max_kPa;
            out->slip_q15[i] = 0;
            continue;
        }
        if ((st->anchor_mask & bit) != 0u) {
            /* Released to anchor the reference; resumes at st->cap_kPa[i]. */
            mask |= bit;
            out->cap_kPa[i] = 0;
            st->p_est_kPa[i] = pressure_model_kPa(c, st->p_est_kPa[i], 0, dt_us);
            continue;
        }
        bool active = (st->active_mask & bit) != 0u;
        int32_t cap = st->cap_kPa[i];
        if (!enabled) {
            active = false;
        } else if (!active && depth_now > (int32_t)c->abs_slip_on_q15) {
            active = true;
            cap = cap_step(fxp_min_i32(req, st->p_est_kPa[i]) - dump);
        } else if (active) {
            if (depth > target + band) {
                /* Dump from the modelled pressure (a cap above it would
                 * have to fall through the gap first), faster the deeper. */
                const int32_t over = fxp_min_i32(depth - target - band, band);
                const int32_t d = fxp_max_i32(fxp_muldiv_round_sat(dump, over, fxp_max_i32(band, 1)), ABS_CAP_STEP_kPa);
                cap = cap_step(fxp_min_i32(cap, st->p_est_kPa[i]) - d);
            } else if (depth < target - band) {
                const int32_t under = fxp_min_i32(target - band - depth, band);
                const int32_t b = fxp_max_i32(fxp_muldiv_round_sat(build, under, fxp_max_i32(band, 1)), ABS_CAP_STEP_kPa);
                cap = cap_step(fxp_min_i32(cap + b, c->hyd_pressure_max_kPa));
            } else {
                /* inside the band: hold */
            }
            if (req <= cap && depth <= target + band) {
                active = false;
            }
        } else {
            /* not under control and not slipping */
        }
        if (active) {
            mask |= bit;
            st->cap_kPa[i] = cap;
            out->cap_kPa[i] = cap;
        } else {
            st->cap_kPa[i] = c->hyd_pressure_max_kPa;
            out->cap_kPa[i] = c->hyd_pressure_max_kPa;
        }
        st->p_est_kPa[i] = pressure_model_kPa(c, st->p_est_kPa[i], fxp_min_i32(req, out->cap_kPa[i]), dt_us);
    }
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        if ((in->ignore_mask & (1u << i)) == 0u) {
            continue;
        }
        /* Select-low: a wheel without a trusted speed gets its axle
         * partner's cap (the partner's slip stands for the axle's road),
         * and is released with it while the partner anchors the speed
         * reference: held at the partner's resume cap instead, it would
         * never recover the slip the partner sheds there, and locks. With
         * both speeds of the axle untrusted (their frame lost) it gets the
         * other axle's cap carried over by the axles' loads and caliper
         * gains (other_axle_cap_kPa), or its axle's pressure while the
         * other axle is not under control. */
        const size_t j = i ^ 1u;
        int32_t cap = c->hyd_pressure_max_kPa;
        bool controlled = false;
        if ((in->ignore_mask & (1u << j)) == 0u) {
            cap = out->cap_kPa[j];
            /* Under control while its partner is: the valves apply a cap
             * only to wheels in the active mask. */
            controlled = (mask & (1u << j)) != 0u;
        } else {
            controlled = other_axle_cap_kPa(c, st, in, out, mask, i, &cap);
        }
        if (controlled) {
            mask |= (uint8_t)(1u << i);
        }
        out->cap_kPa[i] = cap;
        const int32_t req = fxp_clamp_i32(in->p_req_kPa[i], 0, c->hyd_pressure_max_kPa);
        st->p_est_kPa[i] = pressure_model_kPa(c, st->p_est_kPa[i], fxp_min_i32(req, cap), dt_us);
    }
    st->active_mask = mask;
    st->started_wheels = true;
    out->active_mask = mask;
    return BRAKE_OK;
}

void abs_tick(const brake_calib_t *calib, abs_state_t *st, const brake_inputs_t *in, brake_tick_t *t)
{
    abs_in_t abs_in = {.braking = t->dem.z_q15 > 0, .accel_long_mmps2 = t->accel_mmps2,
                       .ignore_mask = t->wheel_ignore_mask};
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        abs_in.wheel_speed_mradps[i] = in->wheel_speed_mradps[i];
        abs_in.p_req_kPa[i] = (i < BRAKE_WHEEL_RL) ? t->p_front_kPa : t->p_rear_kPa;
    }
    abs_out_t abs_out;
    (void)abs_step(calib, st, &abs_in, t->dt_us, &abs_out);
    t->abs_active_mask = abs_out.active_mask;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        t->abs_cap_kPa[i] = abs_out.cap_kPa[i];
    }
}
