/* SPDX-License-Identifier: MIT */
/*
 * Deceleration monitor and accelerometer plausibility: the car's
 * deceleration measured two ways is compared with the braking force the
 * controller believes the wheels apply (the applied-force observer,
 * applied.h: the motors' regen and the modelled circuit pressures through
 * their lags).
 * - The longitudinal accelerometer reads the specific force a + g sin(grade)
 *   = -(F_brake + F_road) / m: the grade cancels, so it compares with the
 *   modelled force directly, within the band decel_mon_band() draws from
 *   the payload, the brakes' and motors' tolerances, the road load the
 *   controller does not know and the sensor's accuracy.
 * - The wheel speeds' derivative over DECEL_MON_WINDOW_TICKS ticks is the
 *   kinematic deceleration; it differs from the accelerometer's by
 *   g sin(grade) (at most DECEL_MON_GRADE_mmps2) and, while the tyre slip
 *   changes, by the speed times the slip's rate.
 * The two are judged only in quiet ticks: the modelled force steady (within
 * DECEL_MON_STEADY_q15 of the weight, so the slip is steady and the lags
 * have settled) for DECEL_MON_QUIET_TICKS, no drive torque, no wheel under
 * ABS (slip control limits the force by the road, not the command), every
 * wheel speed and the acceleration known, faster than DECEL_MON_V_MIN_mmps
 * (a stopped car's brakes hold, they do not decelerate it), and no
 * push-through (the driver's pressure brakes, not the model's).
 * The accelerometer is also implausible in any tick, quiet or not, in
 * which it reads a forward specific force beyond DECEL_MON_FORWARD_mmps2
 * while the car rolls forward faster than DECEL_MON_V_MIN_mmps with no
 * drive torque for DECEL_MON_DRIVE_SETTLE_TICKS: brakes and road load only
 * push a moving car rearward, whatever the grade, the mass and the
 * adhesion (ABS or not); this catches a reading stuck during acceleration
 * as soon as the driver brakes.
 * Verdicts of a quiet tick, the accelerometer being the one measurement
 * that two others can confirm or outvote:
 * - the accelerometer is outvoted when it is off the wheels by more than
 *   decel_mon_accel_band() and outside the model's band, while the wheels
 *   are within the model's band widened by the grade bound and nearer to it
 *   than to the accelerometer (two against one; a brake that lets go
 *   reduces the slip, so the wheels then read even less deceleration than
 *   the car and side with the accelerometer);
 * - wheels slowing faster than the accelerometer reads by more than that
 *   band are sliding (the slip grows at the adhesion's limit before slip
 *   control takes over): no deceleration verdict, the road limits the force;
 * - an accelerometer outvoted for DECEL_MON_ACCEL_TICKS in a
 *   row is implausible for the rest of the ignition cycle (a stuck sensor
 *   agrees again whenever the true value passes its reading): the tick's
 *   acceleration is then BRAKE_ACCEL_UNKNOWN_mmps2, as for a lost ESC_ACCEL
 *   (ecu.h, abs.h), and DIAG_ID_ACCEL_LOST's condition is raised;
 * - an accelerometer that is not outvoted, with wheels not sliding, outside
 *   the model's band raises DIAG_ID_DECEL's condition (debounced and
 *   latched by the table).
 * A stuck accelerometer whose value equals the true one is harmless and
 * unseen until they differ by the accelerometer band; none is seen outside
 * quiet ticks (under ABS, while driving, during a change of braking).
 * Called by brake_ctrl_step() before the monitor stage (decel_mon_step),
 * with the observer's, the torque monitor's and the ABS's state of the last
 * tick.
 */
#ifndef DECEL_MON_H
#define DECEL_MON_H

#include <stdbool.h>
#include <stdint.h>

#include "applied.h"
#include "brake_calib.h"
#include "brake_io.h"
#include "brake_tick.h"

/* Window of the wheel-speed derivative and of the mean acceleration
 * compared with it (20 ticks, 100 ms): the wheel speeds' 1 mrad/s step
 * then adds at most 0.335 m x 1 mrad/s / 0.1 s = 3.4 mm/s^2. */
#define DECEL_MON_WINDOW_TICKS 20u
/* Quiet ticks before the first verdict: the window, plus 10 ticks (50 ms)
 * for the hydraulics to settle on a model that has (the model's own lag
 * is 40 ms; a real unit's may be slower). */
#define DECEL_MON_QUIET_TICKS 30u
_Static_assert(DECEL_MON_QUIET_TICKS > DECEL_MON_WINDOW_TICKS, "the whole window lies in quiet ticks");
/* Steady modelled force: within 0.02 G of the force the quiet phase began
 * at. */
#define DECEL_MON_STEADY_q15 655
/* Slowest judged speed (2 m/s): below it the car may stop within the
 * window. */
#define DECEL_MON_V_MIN_mmps 2000

/* Band of the accelerometer's deceleration around the modelled force's
 * (decel_mon_band):
 * - mass: the calibration's weight is the design full load; a car may be
 *   10 % overloaded, and as light as its curb mass plus a driver, taken as
 *   70 % of the full load (passenger cars and light vans carry up to 30 %
 *   of their gross mass as payload);
 * - hydraulic force +-20 %: the pad friction coefficient's tolerance band
 *   (SAE J866 edge codes span +-0.05 around 0.25..0.45, i.e. +-12..20 %)
 *   plus bedding and temperature; regen force +-10 %, the torque monitor's
 *   relative band (torque_mon.h: inverter accuracy and model error);
 * - road load, which only adds deceleration: rolling resistance up to
 *   0.015 g (147 mm/s^2; passenger tyres are 0.007..0.015), and drag
 *   0.5 rho Cd A v^2 with rho 1.3 kg/m^3 (cold air) and Cd A up to 1.0 m^2
 *   (a large SUV's), 0.65 N per (m/s)^2, at the lightest mass;
 * - accelerometer: 0.1 m/s^2 offset after zero-point calibration (as
 *   ABS_DECEL_FLOOR_mmps2), 2 % scale, and 5 % for the body's pitch under
 *   braking (3 degrees per g tilts the sensor by g sin 3 deg = 0.05 g per g). */
#define DECEL_MON_FORCE_MAX_N 1000000 /* modelled forces are taken up to 1 MN (int32 headroom) */
#define DECEL_MON_MASS_MAX_PCT 110
#define DECEL_MON_MASS_MIN_PCT 70
#define DECEL_MON_HYD_TOL_PCT 20
#define DECEL_MON_MOTOR_TOL_PCT 10
#define DECEL_MON_ROLL_mmps2 147
#define DECEL_MON_DRAG_mN_per_m2ps2 650
#define DECEL_MON_ACCEL_OFFSET_mmps2 100
#define DECEL_MON_ACCEL_REL_PCT 7

/* Band of the accelerometer's deceleration around the wheels'
 * (decel_mon_accel_band):
 * - grade: g sin(atan 0.30) = 2.818 m/s^2, a 30 % grade (short urban
 *   streets reach it; UN R13-H's parking brake must hold 20 %);
 * - the accelerometer's offset, scale and pitch as above;
 * - the wheels' rolling radius +-3 % (tread wear, pressure, load);
 * - the slip's change within a quiet phase: at most DECEL_MON_STEADY_q15 of
 *   the weight, over a normalised longitudinal tyre stiffness of at least
 *   10 per unit slip (passenger tyres: 15..30), i.e. 0.002 slip within the
 *   window: speed x 0.002 / 0.1 s;
 * - the wheel speeds' quantisation, 10 mm/s^2 (3.4 at most, see the window). */
#define DECEL_MON_GRADE_mmps2 2818
#define DECEL_MON_RADIUS_PCT 3
#define DECEL_MON_TYRE_STIFFNESS_per_slip 10
#define DECEL_MON_QUANT_mmps2 10
/* Forward specific force a healthy accelerometer may show on a car without
 * drive torque: its 0.1 m/s^2 offset, 2 degrees of mounting misalignment
 * under 0.8 g of lateral acceleration (0.27 m/s^2) and a tailwind faster
 * than the car (20 m/s of wind on a car at 2 m/s: 0.65 N/(m/s)^2 x 18^2 /
 * 1000 kg = 0.21 m/s^2, rounded down with the rest to 0.5). */
#define DECEL_MON_FORWARD_mmps2 500
/* Drive torque gone for 10 ticks (50 ms, five times the inverters' 10 ms
 * torque lag, torque_mon.h) before a forward reading is judged. */
#define DECEL_MON_DRIVE_SETTLE_TICKS 10u
/* An accelerometer not confirmed (or reading forward) for 4 ticks in a row (20 ms, four
 * ESC_ACCEL frames: one late frame is not a fault) is implausible. */
#define DECEL_MON_ACCEL_TICKS 4u

/* What the stage needs besides the inputs, all of the last tick. */
typedef struct {
    applied_total_t force;     /* the observer's modelled force (applied_total) */
    bool drive;                /* a motor is asked for, or still gives, drive torque */
    uint8_t abs_active_mask;   /* wheels under slip control */
    bool wheels_trusted;       /* no wheel speed lost or implausible */
    bool push_through;         /* a push-through reaction is active (the driver's pressure brakes) */
} decel_mon_ctx_t;

/* Deceleration band (mm/s^2, > 0 braking) in which the accelerometer may
 * read the car while force is applied, at speed v_mmps. */
typedef struct {
    int32_t lo_mmps2;
    int32_t hi_mmps2;
} decel_mon_band_t;

/* The same band times the calibration's weight_N (mm/s^2 x N, the unit of
 * a force times g): the stage compares in it, with no division per tick. */
typedef struct {
    int64_t lo;
    int64_t hi;
} decel_mon_band_x_t;

/* Acceleration samples are kept within +-DECEL_MON_ACCEL_CLAMP_mmps2 (20 g,
 * beyond any car; the unknown value too), so the window's sum fits an int32. */
#define DECEL_MON_ACCEL_CLAMP_mmps2 200000

/* State slice of brake_ctrl_t: the last DECEL_MON_WINDOW_TICKS + 1 ticks' wheel
 * speed sum, acceleration and tick time with their running sums, and the
 * quiet phase. */
typedef struct {
    int32_t w_sum_mradps[DECEL_MON_WINDOW_TICKS + 1u]; /* the four wheel speeds added */
    int32_t accel_mmps2[DECEL_MON_WINDOW_TICKS + 1u];  /* clamped */
    uint32_t dt_us[DECEL_MON_WINDOW_TICKS + 1u];       /* at most BRAKE_DT_MAX_us each */
    int32_t accel_sum_mmps2;   /* of all DECEL_MON_WINDOW_TICKS + 1 samples */
    uint32_t dt_sum_us;        /* of all DECEL_MON_WINDOW_TICKS + 1 samples */
    uint8_t head;              /* index of the newest sample */
    uint16_t quiet_ticks;      /* quiet ticks in a row (saturating) */
    int32_t force_ref_N;       /* modelled force the quiet phase began at */
    uint16_t drive_free_ticks; /* ticks in a row without drive torque (saturating) */
    uint8_t accel_bad_ticks;   /* ticks in a row with the accelerometer not confirmed or reading forward */
    bool accel_implausible;    /* until init */
} decel_mon_t;

/* Reset s: no history, accelerometer trusted. */
void decel_mon_init(decel_mon_t *s);

/* The accelerometer's band for force f (N, both parts >= 0 while braking,
 * each taken within 0..DECEL_MON_FORCE_MAX_N) at v_mmps (>= 0) with calib's
 * weight, times the weight (decel_mon_band_x_t); see the constants.
 * Integer steps: forces and drag in whole N (rounded toward the outside of
 * the band), the speed rounded up to 0.1 m/s. */
decel_mon_band_x_t decel_mon_band_x(const brake_calib_t *calib, applied_total_t f, int32_t v_mmps);

/* decel_mon_band_x() divided by the weight (mm/s^2, rounded toward zero). */
decel_mon_band_t decel_mon_band(const brake_calib_t *calib, applied_total_t f, int32_t v_mmps);

/* Largest |accelerometer - wheels| deceleration difference (mm/s^2) a
 * healthy accelerometer shows at decelerations accel_mmps2 and wheel_mmps2
 * (each taken within +-DECEL_MON_ACCEL_CLAMP_mmps2), speed v_mmps, over a
 * window of window_us (> 0); see the constants. */
int32_t decel_mon_accel_band(int32_t accel_mmps2, int32_t wheel_mmps2, int32_t v_mmps, uint32_t window_us);

/* One tick: sets t->accel_mmps2 (in's, or BRAKE_ACCEL_UNKNOWN_mmps2 once
 * implausible), t->accel_implausible and t->decel_implausible (this tick's
 * DIAG_ID_DECEL condition). */
void decel_mon_step(const brake_calib_t *calib, decel_mon_t *s, const brake_inputs_t *in,
                    const decel_mon_ctx_t *ctx, brake_tick_t *t);

#endif /* DECEL_MON_H */
