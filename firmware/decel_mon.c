/* SPDX-License-Identifier: MIT */
#include "decel_mon.h"

#include <stddef.h>

#include "fxp.h"

#define PCT 100
#define US_PER_S 1000000
#define UM_PER_MM 1000
#define MMPS_PER_DMPS 100
#define DRAG_MN_PER_N 1000
#define DMPS2_PER_MPS2 100 /* (dm/s)^2 per (m/s)^2 */
#define RING (DECEL_MON_WINDOW_TICKS + 1u)
#define DT_MAX_us 100000u /* a sample's tick time at most, as brake_ctrl.h's BRAKE_DT_MAX_us */

_Static_assert(RING <= UINT8_MAX, "the ring index is a uint8_t");
/* The running sums cannot overflow: RING clamped accelerations, RING ticks
 * of at most BRAKE_DT_MAX_us (100 ms). */
_Static_assert((((int64_t)DECEL_MON_WINDOW_TICKS + 1) * DECEL_MON_ACCEL_CLAMP_mmps2) <= INT32_MAX,
               "the acceleration sum fits an int32");
_Static_assert((((uint64_t)DECEL_MON_WINDOW_TICKS + 1u) * DT_MAX_us) <= UINT32_MAX, "the window time fits a uint32");
/* Band arithmetic in int32: the largest force times the largest factor. */
_Static_assert((int64_t)DECEL_MON_FORCE_MAX_N * (PCT + DECEL_MON_HYD_TOL_PCT) <= INT32_MAX, "forces x pct fit");

void decel_mon_init(decel_mon_t *s)
{
    *s = (decel_mon_t){0};
}

static int64_t abs64(int64_t x)
{
    return (x < 0) ? -x : x;
}

static int32_t force_part(int32_t f_N)
{
    return fxp_clamp_i32(f_N, 0, DECEL_MON_FORCE_MAX_N);
}

decel_mon_band_x_t decel_mon_band_x(const brake_calib_t *calib, applied_total_t f, int32_t v_mmps)
{
    const int32_t hyd = force_part(f.hyd_N);
    const int32_t mot = force_part(f.motor_N);
    const int64_t w_N = (calib->weight_N > 0) ? calib->weight_N : 1;
    /* Lowest: the pads' and motors' low ends on the heaviest car, the
     * sensor's low scale, less its offset (forces floored: toward the
     * outside). a = F / m, m = weight / g: in the unit decel x weight that
     * is F x g. */
    const int32_t lo_brake_N = ((hyd * (PCT - DECEL_MON_HYD_TOL_PCT)) / PCT) +
                               ((mot * (PCT - DECEL_MON_MOTOR_TOL_PCT)) / PCT);
    const int32_t lo_N = (lo_brake_N * (PCT - DECEL_MON_ACCEL_REL_PCT)) / DECEL_MON_MASS_MAX_PCT;
    /* Highest: the high ends on the lightest car, with the road load, the
     * sensor's high scale, plus its offset (rounded up). */
    const int32_t hi_brake_N = ((hyd * (PCT + DECEL_MON_HYD_TOL_PCT)) + (mot * (PCT + DECEL_MON_MOTOR_TOL_PCT)) +
                                (PCT - 1)) / PCT;
    const int32_t v_dmps = (fxp_max_i32(v_mmps, 0) + (MMPS_PER_DMPS - 1)) / MMPS_PER_DMPS;
    const int32_t v_c = fxp_min_i32(v_dmps, 1000); /* 100 m/s: drag's int32 headroom */
    /* 0.65 N per (m/s)^2: DRAG_mN x v_dmps^2 / 100 mN, in N rounded up */
    const int32_t drag_N =
        (((DECEL_MON_DRAG_mN_per_m2ps2 * v_c * v_c) / DMPS2_PER_MPS2) + (DRAG_MN_PER_N - 1)) / DRAG_MN_PER_N;
    const int32_t hi_N = (((hi_brake_N + drag_N) * (PCT + DECEL_MON_ACCEL_REL_PCT)) + (DECEL_MON_MASS_MIN_PCT - 1)) /
                         DECEL_MON_MASS_MIN_PCT;
    const int32_t roll_mmps2 = ((DECEL_MON_ROLL_mmps2 * (PCT + DECEL_MON_ACCEL_REL_PCT)) + (PCT - 1)) / PCT;
    decel_mon_band_x_t b;
    b.lo = ((int64_t)lo_N * BRAKE_GRAVITY_mmps2) - ((int64_t)DECEL_MON_ACCEL_OFFSET_mmps2 * w_N);
    b.hi = ((int64_t)hi_N * BRAKE_GRAVITY_mmps2) + (((int64_t)roll_mmps2 + DECEL_MON_ACCEL_OFFSET_mmps2) * w_N);
    return b;
}

decel_mon_band_t decel_mon_band(const brake_calib_t *calib, applied_total_t f, int32_t v_mmps)
{
    const decel_mon_band_x_t x = decel_mon_band_x(calib, f, v_mmps);
    const int64_t w_N = (calib->weight_N > 0) ? calib->weight_N : 1;
    decel_mon_band_t b;
    b.lo_mmps2 = fxp_sat_i32(x.lo / w_N);
    b.hi_mmps2 = fxp_sat_i32(x.hi / w_N);
    return b;
}

int32_t decel_mon_accel_band(int32_t accel_mmps2, int32_t wheel_mmps2, int32_t v_mmps, uint32_t window_us)
{
    const int64_t win_us = (window_us > 0u) ? (int64_t)window_us : 1;
    /* speed x (steady share of the weight / stiffness) / window */
    const int64_t slip = ((int64_t)fxp_max_i32(v_mmps, 0) * DECEL_MON_STEADY_q15 * US_PER_S) /
                         ((int64_t)FXP_Q15_ONE * DECEL_MON_TYRE_STIFFNESS_per_slip * win_us);
    const int32_t a = fxp_clamp_i32(fxp_abs_sat_i32(accel_mmps2), 0, DECEL_MON_ACCEL_CLAMP_mmps2);
    const int32_t w = fxp_clamp_i32(fxp_abs_sat_i32(wheel_mmps2), 0, DECEL_MON_ACCEL_CLAMP_mmps2);
    const int32_t scale = (a * DECEL_MON_ACCEL_REL_PCT) / PCT;
    const int32_t radius = (w * DECEL_MON_RADIUS_PCT) / PCT;
    const int64_t band = (int64_t)DECEL_MON_GRADE_mmps2 + DECEL_MON_ACCEL_OFFSET_mmps2 + DECEL_MON_QUANT_mmps2 +
                         (int64_t)scale + (int64_t)radius + slip;
    return fxp_sat_i32(band);
}

/* Distance of x from [lo, hi] (the band's unit), 0 inside. */
static int64_t outside(int64_t x, const decel_mon_band_x_t *b)
{
    int64_t e = 0;
    if (x < b->lo) {
        e = b->lo - x;
    } else if (x > b->hi) {
        e = x - b->hi;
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

/* w_sum (four wheel speeds added, mrad/s) faster than v_mmps. */
static bool faster_than(const brake_calib_t *calib, int32_t w_sum_mradps, int32_t v_mmps)
{
    return (int64_t)w_sum_mradps * calib->wheel_radius_um >
           (int64_t)v_mmps * BRAKE_WHEELS * UM_PER_MM * UM_PER_MM;
}

/* Keep this tick's sample (the running sums drop the oldest), and count it
 * quiet or restart the phase. */
static void track(const brake_calib_t *calib, decel_mon_t *s, const brake_inputs_t *in, const decel_mon_ctx_t *ctx,
                  uint32_t dt_us, int32_t w_sum)
{
    const uint8_t next = (uint8_t)((s->head + 1u) % RING);
    const int32_t a = fxp_clamp_i32(in->accel_long_mmps2, -DECEL_MON_ACCEL_CLAMP_mmps2, DECEL_MON_ACCEL_CLAMP_mmps2);
    const uint32_t dt = (dt_us < DT_MAX_us) ? dt_us : DT_MAX_us;
    s->accel_sum_mmps2 = (s->accel_sum_mmps2 - s->accel_mmps2[next]) + a;
    s->dt_sum_us = (s->dt_sum_us - s->dt_us[next]) + dt;
    s->head = next;
    s->w_sum_mradps[next] = w_sum;
    s->accel_mmps2[next] = a;
    s->dt_us[next] = dt;
    const int32_t force_N = fxp_sat_i32((int64_t)ctx->force.motor_N + ctx->force.hyd_N);
    const int64_t steady_N = ((int64_t)calib->weight_N * DECEL_MON_STEADY_q15) / FXP_Q15_ONE;
    const bool steady = abs64((int64_t)force_N - s->force_ref_N) <= steady_N;
    const bool quiet = steady && !ctx->drive && ctx->abs_active_mask == 0u && ctx->wheels_trusted &&
                       !ctx->push_through && accel_known(s, in) && faster_than(calib, w_sum, DECEL_MON_V_MIN_mmps);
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
static bool reads_forward(const brake_calib_t *calib, const decel_mon_t *s, const brake_inputs_t *in, int32_t w_sum)
{
    return s->drive_free_ticks >= DECEL_MON_DRIVE_SETTLE_TICKS && faster_than(calib, w_sum, DECEL_MON_V_MIN_mmps) &&
           accel_known(s, in) && in->accel_long_mmps2 > DECEL_MON_FORWARD_mmps2;
}

/* The quiet tick's verdicts: *accel_bad when the accelerometer is not
 * confirmed, *decel_bad when a confirmed one is outside the band. */
static void judge(const brake_calib_t *calib, const decel_mon_t *s, const brake_inputs_t *in,
                  const decel_mon_ctx_t *ctx, bool *accel_bad, bool *decel_bad)
{
    /* The window: the oldest sample to the newest; the mean acceleration
     * over the samples after the oldest. */
    const size_t oldest = (s->head + 1u) % RING;
    const uint32_t win_raw_us = s->dt_sum_us - s->dt_us[oldest];
    const uint32_t win_us = (win_raw_us > 0u) ? win_raw_us : 1u;
    const int32_t d_accel = -(s->accel_sum_mmps2 - s->accel_mmps2[oldest]) / (int32_t)DECEL_MON_WINDOW_TICKS;
    const int32_t w_now = s->w_sum_mradps[s->head];
    const int64_t r_um = calib->wheel_radius_um;
    /* The mean wheel's speed change dw_sum / 4 x r over the window:
     * mrad/s x um / us is mm/s^2. */
    const int32_t d_wheel = fxp_sat_i32((((int64_t)s->w_sum_mradps[oldest] - w_now) * r_um) /
                                        ((int64_t)BRAKE_WHEELS * (int64_t)win_us));
    const int32_t v_mmps = fxp_sat_i32(((int64_t)w_now * r_um) / ((int64_t)BRAKE_WHEELS * UM_PER_MM * UM_PER_MM));
    const decel_mon_band_x_t b = decel_mon_band_x(calib, ctx->force, v_mmps);
    const int64_t w_N = (calib->weight_N > 0) ? calib->weight_N : 1;
    const int64_t band_x = (int64_t)decel_mon_accel_band(d_accel, d_wheel, v_mmps, win_us) * w_N;
    const int64_t gap_x = abs64((int64_t)d_accel - d_wheel) * w_N;
    const int64_t wheel_off_x = outside((int64_t)d_wheel * w_N, &b);
    /* Two against one: the accelerometer off the wheels and off the model,
     * the wheels with the model (within the grade they may add, and nearer
     * to it than to the accelerometer). */
    const bool outvoted = gap_x > band_x && outside((int64_t)d_accel * w_N, &b) > 0 &&
                          wheel_off_x <= (int64_t)DECEL_MON_GRADE_mmps2 * w_N && wheel_off_x < gap_x;
    /* Wheels slowing faster than the car reads by more than the band: the
     * slip is growing (the adhesion's limit before slip control takes over),
     * so neither the wheels nor the force the model asks for are the car's. */
    const bool sliding = ((int64_t)d_wheel - d_accel) * w_N > band_x;
    const int32_t d_now = -fxp_clamp_i32(in->accel_long_mmps2, -DECEL_MON_ACCEL_CLAMP_mmps2,
                                         DECEL_MON_ACCEL_CLAMP_mmps2);
    *accel_bad = outvoted;
    *decel_bad = !outvoted && !sliding && outside((int64_t)d_now * w_N, &b) > 0;
}

void decel_mon_step(const brake_calib_t *calib, decel_mon_t *s, const brake_inputs_t *in,
                    const decel_mon_ctx_t *ctx, brake_tick_t *t)
{
    int64_t w_sum = 0;
    for (size_t i = 0u; i < (size_t)BRAKE_WHEELS; i++) {
        w_sum += in->wheel_speed_mradps[i];
    }
    const int32_t w = fxp_sat_i32(w_sum);
    track(calib, s, in, ctx, t->dt_us, w);
    bool decel_bad = false;
    bool accel_bad = reads_forward(calib, s, in, w);
    if (s->quiet_ticks >= DECEL_MON_QUIET_TICKS) {
        bool quiet_accel_bad = false;
        judge(calib, s, in, ctx, &quiet_accel_bad, &decel_bad);
        accel_bad = accel_bad || quiet_accel_bad;
    }
    s->accel_bad_ticks = accel_bad ? (uint8_t)(s->accel_bad_ticks + ((s->accel_bad_ticks < UINT8_MAX) ? 1u : 0u)) : 0u;
    if (s->accel_bad_ticks >= DECEL_MON_ACCEL_TICKS) {
        s->accel_implausible = true;
    }
    t->accel_implausible = s->accel_implausible;
    t->decel_implausible = decel_bad;
    t->accel_mmps2 = s->accel_implausible ? BRAKE_ACCEL_UNKNOWN_mmps2 : in->accel_long_mmps2;
}
