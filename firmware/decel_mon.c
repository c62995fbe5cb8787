/* SPDX-License-Identifier: MIT */
#include "decel_mon.h"

#include <stddef.h>

#include "fxp.h"

#define PCT 100
#define NMPS_PER_MMPS 1000000
#define US_PER_S 1000000
#define MN_PER_N 1000
#define MMPS_PER_MPS 1000

_Static_assert(DECEL_MON_WINDOW + 1u <= UINT8_MAX, "the ring index is a uint8_t");

void decel_mon_init(decel_mon_t *s)
{
    *s = (decel_mon_t){0};
}

static int64_t abs64(int64_t x)
{
    return (x < 0) ? -x : x;
}

/* Deceleration (mm/s^2) force_N gives a car of mass_pct of the design
 * full-load mass (a = F g / (G mass_pct / 100)). */
static int64_t decel_of_force(const brake_calib_t *calib, int64_t force_N, int64_t mass_pct)
{
    const int64_t w_N = (calib->weight_N > 0) ? calib->weight_N : 1;
    return (force_N * DECEL_MON_G_mmps2 * PCT) / (w_N * mass_pct);
}

decel_mon_band_t decel_mon_band(const brake_calib_t *calib, applied_total_t f, int32_t v_mmps)
{
    const int64_t hyd = fxp_max_i32(f.hyd_N, 0);
    const int64_t mot = fxp_max_i32(f.motor_N, 0);
    const int64_t lo_N = ((hyd * (PCT - DECEL_MON_HYD_TOL_PCT)) + (mot * (PCT - DECEL_MON_MOTOR_TOL_PCT))) / PCT;
    const int64_t hi_N = ((hyd * (PCT + DECEL_MON_HYD_TOL_PCT)) + (mot * (PCT + DECEL_MON_MOTOR_TOL_PCT))) / PCT;
    /* The heaviest car decelerates least, the lightest most: a = F / m. */
    const int64_t lo_car = decel_of_force(calib, lo_N, DECEL_MON_MASS_MAX_PCT);
    const int64_t hi_brake = decel_of_force(calib, hi_N, DECEL_MON_MASS_MIN_PCT);
    /* Drag in mN: 0.65 N per (m/s)^2 x v^2, v in mm/s. */
    const int64_t v = fxp_max_i32(v_mmps, 0);
    const int64_t drag_mN = (DECEL_MON_DRAG_mN_per_m2ps2 * v * v) / ((int64_t)MMPS_PER_MPS * MMPS_PER_MPS);
    const int64_t drag = decel_of_force(calib, drag_mN, DECEL_MON_MASS_MIN_PCT) / MN_PER_N;
    const int64_t hi_car = hi_brake + DECEL_MON_ROLL_mmps2 + drag;
    decel_mon_band_t b;
    b.lo_mmps2 = fxp_sat_i32(((lo_car * (PCT - DECEL_MON_ACCEL_REL_PCT)) / PCT) - DECEL_MON_ACCEL_OFFSET_mmps2);
    b.hi_mmps2 = fxp_sat_i32(((hi_car * (PCT + DECEL_MON_ACCEL_REL_PCT)) / PCT) + DECEL_MON_ACCEL_OFFSET_mmps2);
    return b;
}

int32_t decel_mon_accel_band(int32_t accel_mmps2, int32_t wheel_mmps2, int32_t v_mmps, uint32_t window_us)
{
    const int64_t win_us = (window_us > 0u) ? (int64_t)window_us : 1;
    /* speed x (steady share of the weight / stiffness) / window */
    const int64_t slip = ((int64_t)fxp_max_i32(v_mmps, 0) * DECEL_MON_STEADY_q15 * US_PER_S) /
                         ((int64_t)FXP_Q15_ONE * DECEL_MON_TYRE_STIFFNESS * win_us);
    const int64_t band = (int64_t)DECEL_MON_GRADE_mmps2 + DECEL_MON_ACCEL_OFFSET_mmps2 + DECEL_MON_QUANT_mmps2 +
                         ((abs64(accel_mmps2) * DECEL_MON_ACCEL_REL_PCT) / PCT) +
                         ((abs64(wheel_mmps2) * DECEL_MON_RADIUS_PCT) / PCT) + slip;
    return fxp_sat_i32(band);
}

/* Mean of the four wheel speeds (mm/s). */
static int32_t mean_wheel_mmps(const brake_calib_t *calib, const int32_t w_mradps[BRAKE_WHEELS])
{
    int64_t sum = 0;
    for (size_t i = 0u; i < BRAKE_WHEELS; i++) {
        sum += w_mradps[i];
    }
    return fxp_div64_round_sat((sum * calib->wheel_radius_um) / BRAKE_WHEELS, NMPS_PER_MMPS);
}

/* Distance (mm/s^2) of d from [lo, hi], 0 inside. */
static int64_t outside(int64_t d, const decel_mon_band_t *b)
{
    int64_t e = 0;
    if (d < b->lo_mmps2) {
        e = (int64_t)b->lo_mmps2 - d;
    } else if (d > b->hi_mmps2) {
        e = d - b->hi_mmps2;
    } else {
        /* inside */
    }
    return e;
}

static bool accel_known(const decel_mon_t *s, const brake_inputs_t *in)
{
    return !s->accel_implausible && (in->inputs_lost_mask & BRAKE_LOST_ACCEL) == 0u &&
           in->accel_long_mmps2 != BRAKE_ACCEL_UNKNOWN_mmps2;
}

/* Keep this tick's sample, and count it quiet or restart the phase. */
static void track(const brake_calib_t *calib, decel_mon_t *s, const brake_inputs_t *in, const decel_mon_ctx_t *ctx,
                  uint32_t dt_us, int32_t v_mmps)
{
    s->head = (uint8_t)((s->head + 1u) % (DECEL_MON_WINDOW + 1u));
    s->v_mmps[s->head] = v_mmps;
    s->accel_mmps2[s->head] = in->accel_long_mmps2;
    s->dt_us[s->head] = dt_us;
    const int32_t force_N = fxp_sat_i32((int64_t)ctx->force.motor_N + ctx->force.hyd_N);
    const int64_t steady_N = ((int64_t)calib->weight_N * DECEL_MON_STEADY_q15) / FXP_Q15_ONE;
    const bool steady = abs64((int64_t)force_N - s->force_ref_N) <= steady_N;
    const bool quiet = steady && !ctx->drive && ctx->abs_active_mask == 0u && ctx->wheels_trusted &&
                       !ctx->push_through && accel_known(s, in) && v_mmps > DECEL_MON_V_MIN_mmps;
    if (quiet) {
        s->quiet_ticks = (s->quiet_ticks < UINT16_MAX) ? (uint16_t)(s->quiet_ticks + 1u) : s->quiet_ticks;
    } else {
        s->quiet_ticks = 0u;
        s->force_ref_N = force_N;
    }
    if (ctx->drive) {
        s->drive_free_ticks = 0u;
    } else if (s->drive_free_ticks < UINT16_MAX) {
        s->drive_free_ticks = (uint16_t)(s->drive_free_ticks + 1u);
    } else {
        /* saturated */
    }
}

/* Without drive torque a car rolling forward has only rearward forces on
 * it (brakes, road load): its specific force cannot point forward. */
static bool reads_forward(const decel_mon_t *s, const brake_inputs_t *in, int32_t v_mmps)
{
    return s->drive_free_ticks >= DECEL_MON_DRIVE_SETTLE_TICKS && v_mmps > DECEL_MON_V_MIN_mmps &&
           accel_known(s, in) && in->accel_long_mmps2 > DECEL_MON_FORWARD_mmps2;
}

void decel_mon_step(const brake_calib_t *calib, decel_mon_t *s, const brake_inputs_t *in,
                    const decel_mon_ctx_t *ctx, brake_tick_t *t)
{
    const int32_t v_mmps = mean_wheel_mmps(calib, in->wheel_speed_mradps);
    track(calib, s, in, ctx, t->dt_us, v_mmps);
    bool decel_bad = false;
    bool accel_bad = reads_forward(s, in, v_mmps);
    if (s->quiet_ticks >= DECEL_MON_QUIET_TICKS) {
        /* The window: the oldest sample to the newest; the mean
         * acceleration over the samples after the oldest. */
        const size_t oldest = (s->head + 1u) % (DECEL_MON_WINDOW + 1u);
        int64_t win_us = 0;
        int64_t accel_sum = 0;
        for (size_t k = 0u; k <= DECEL_MON_WINDOW; k++) {
            if (k != oldest) {
                win_us += s->dt_us[k];
                accel_sum += s->accel_mmps2[k];
            }
        }
        win_us = (win_us > 0) ? win_us : 1;
        const int64_t d_accel = -accel_sum / (int64_t)DECEL_MON_WINDOW;
        const int64_t d_wheel = (((int64_t)s->v_mmps[oldest] - v_mmps) * US_PER_S) / win_us;
        const decel_mon_band_t b = decel_mon_band(calib, ctx->force, v_mmps);
        const int64_t gap = abs64(d_accel - d_wheel);
        const bool confirmed =
            gap <= decel_mon_accel_band(fxp_sat_i32(d_accel), fxp_sat_i32(d_wheel), v_mmps, (uint32_t)win_us) ||
            outside(d_wheel, &b) >= gap;
        accel_bad = accel_bad || !confirmed;
        decel_bad = confirmed && outside(-(int64_t)in->accel_long_mmps2, &b) > 0;
    }
    s->accel_bad_ticks = accel_bad ? (uint8_t)(s->accel_bad_ticks + ((s->accel_bad_ticks < UINT8_MAX) ? 1u : 0u)) : 0u;
    if (s->accel_bad_ticks >= DECEL_MON_ACCEL_TICKS) {
        s->accel_implausible = true;
    }
    t->accel_implausible = s->accel_implausible;
    t->decel_implausible = decel_bad;
    t->accel_mmps2 = s->accel_implausible ? BRAKE_ACCEL_UNKNOWN_mmps2 : in->accel_long_mmps2;
}
