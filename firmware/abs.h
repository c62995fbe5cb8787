/* SPDX-License-Identifier: MIT */
/*
 * ABS slip control per wheel (Ma & Sun 2020 section III: braking
 * at z >= 0.7 is handed to slip control toward the optimal slip). Once per
 * tick brake_ctrl_step() first updates the vehicle speed reference from the
 * wheel speeds and the longitudinal accelerometer (abs_speed_ref_update),
 * then, with each wheel's pressure request,
 * abs_step() returns each wheel's slip and, for the wheels under slip
 * control, a pressure cap the ABS valves hold the wheel to (the wheel gets
 * min(axle request, cap)).
 *
 * Speed reference: the fastest wheel (braking slip only makes wheels
 * slower), but falling at most as fast as the longitudinal accelerometer
 * says the car decelerates (x ABS_DECEL_MARGIN_PCT plus ABS_DECEL_FLOOR for
 * sensor offset), and never faster than calib->abs_decel_max_mmps2: with
 * both axles driven and braked all four wheels can slip together, and then
 * no wheel speed tells the car's speed (why all-wheel-drive ABS carries a
 * longitudinal acceleration sensor). The margin is small on purpose: a
 * reference that falls faster than the car drifts below it for the whole
 * stop, since wheels under slip control never come back to its speed.
 * Slip control is enabled while a braking demand is present and either the
 * reference and the fastest wheel are above abs_speed_min, or the
 * accelerometer reads more than ABS_MOVING_DECEL: four locked wheels on a
 * sliding car still decelerate it, however low the reference has drifted; a
 * car at rest on its brakes does not, so a reference left high (an uphill
 * grade, which the accelerometer does not see) cannot release the brakes of
 * a stopped car.
 * Anchoring: while wheels are under slip control none of them turns near the
 * reference, which is then dead reckoning; after ABS_ANCHOR_AFTER_us of that,
 * or ABS_ANCHOR_PERIOD_us of slip control on every wheel since the last anchor (the
 * reference falls a margin faster than the accelerometer says, so it drifts
 * low over a long stop and the wheels then seem nearer it than they are),
 * both rear wheels are released fully until the faster of them has spun up
 * (at least ABS_ANCHOR_MIN_us, and it no longer gains on the car: its speed
 * falls by at least half what the accelerometer says the car's does, or,
 * without the accelerometer, no longer rises) or for at most
 * ABS_ANCHOR_MAX_us; a spun-up wheel's speed becomes the reference, whichever
 * way it had drifted. Both, so that the release brakes the car's two sides alike:
 * one rear wheel released alone on a uniform road turns the car (its lost
 * braking force times half the track); but with both front speeds lost the
 * front caps follow the rear wheels under control, so one rear wheel
 * (alternately RL and RR) is released and the other keeps braking. The
 * period counts only while every trusted wheel is under slip control: a
 * wheel outside it rolls at a small slip and holds the reference up. A wheel
 * that has not spun up by ABS_ANCHOR_MAX_us is still slower than the car: it
 * may raise the reference, never lower it. The wheels resume at the caps
 * they had.
 *
 * Slip control (rule based, per wheel, in every braking mode): a wheel
 * enters when its slip passes abs_slip_on while the reference is above
 * abs_speed_min; its cap starts at the estimated wheel pressure (a first-
 * order model of the hydraulics, hyd_tau_us and the pressure slew) and is
 * dumped while the slip depth predicted abs_predict_us ahead (from its rate
 * over the last tick, so the valves' and the tick's delay are anticipated) is
 * deeper than the target plus the band, held inside the band, and rebuilt
 * when it is shallower; dump and build rates grow linearly with the
 * distance outside the band, up to abs_dump_rate / abs_build_rate at one
 * band width; the wheel leaves slip control when its request falls to the cap
 * with the slip inside or below the band, when the braking demand ends, or
 * below abs_speed_min. Caps are multiples of ABS_CAP_STEP_kPa (the CAN
 * signal's resolution). Pure but for the state it is given.
 */
#ifndef ABS_H
#define ABS_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_err.h"
#include "brake_calib.h"
#include "brake_io.h"
#include "brake_tick.h"


#define ABS_CAP_STEP_kPa 4           /* cap resolution (VCU_ABS_REQ signal) */
#define ABS_CAP_RAW_MAX 4095         /* the 12-bit cap signals' largest raw value */
#define ABS_CAP_MAX_kPa (ABS_CAP_RAW_MAX * ABS_CAP_STEP_kPa)
#define ABS_DECEL_MARGIN_PCT 102     /* reference may fall 2 % faster than the accelerometer says */
#define ABS_DECEL_FLOOR_mmps2 100    /* plus 0.1 m/s^2: accelerometer offset after zero-point calibration */
#define ABS_MOVING_DECEL_mmps2 1000  /* deceleration that proves the car is still moving */
#define ABS_ANCHOR_AFTER_us 300000u  /* reference unsupported by any wheel this long: release a rear wheel */
#define ABS_ANCHOR_MIN_us 20000u     /* shortest release: the valves' lag and a tick */
#define ABS_ANCHOR_MAX_us 150000u    /* longest release; then the faster rear wheel's speed is the car's */
/* Slip control this long since the last anchor anchors again: with the
 * reference's margin (ABS_DECEL_MARGIN_PCT, ABS_DECEL_FLOOR_mmps2) it drifts
 * at most 0.1 m/s^2 + 2 % of the deceleration low, 0.3 m/s at 10 m/s^2 in
 * this time, while a release costs the rear brakes 20-150 ms of it. */
#define ABS_ANCHOR_PERIOD_us 1000000u
/* Without the accelerometer the reference may fall at abs_decel_max (about
 * 1.2 g) while the car on ice falls at 0.1-0.3 g: in 100 ms that drifts
 * 1 m/s, a slip error the slip band still catches at motorway speeds;
 * 300 ms (ABS_ANCHOR_AFTER_us) lets all four wheels slide together. */
#define ABS_ANCHOR_BLIND_us 100000u
/* With the acceleration unknown (BRAKE_ACCEL_UNKNOWN_mmps2: ESC_ACCEL lost,
 * or the accelerometer found implausible) the reference falls as fast as
 * abs_decel_max allows and is anchored every ABS_ANCHOR_BLIND_us while
 * slip control is on, wheels near it or not. */
#define ABS_NMPS_PER_MMPS 1000000   /* a wheel's speed: mrad/s x um radius = nm/s */
#define ABS_V_FLOOR_mmps 500         /* slip denominator floor (as the plant's 0.5 m/s) */

/* Inputs of one tick. */
typedef struct {
    int32_t wheel_speed_mradps[BRAKE_WHEELS];
    int32_t p_req_kPa[BRAKE_WHEELS];   /* pressure each wheel is asked for before the ABS */
    int32_t accel_long_mmps2;          /* longitudinal accelerometer, + forward */
    uint8_t ignore_mask;               /* bit i: wheel i's speed is not trusted: never under control;
                                        * its cap is its axle partner's (select-low), none if both */
    bool braking;                      /* a braking demand is present */
} abs_in_t;

/* Outputs of one tick. */
typedef struct {
    int32_t slip_q15[BRAKE_WHEELS];    /* (v_wheel - v_ref) / max(v_ref, floor), Q15, < 0 braking */
    int32_t cap_kPa[BRAKE_WHEELS];     /* cap of the wheels under slip control, else hyd_pressure_max */
    uint8_t active_mask;               /* bit i: wheel i under slip control */
} abs_out_t;

/* State of the speed reference, the caps and the pressure model. */
typedef struct {
    int32_t v_ref_umps;                /* vehicle speed reference in um/s: small decelerations move it
                                        * every tick (abs_v_ref_mmps gives it in mm/s) */
    int32_t cap_kPa[BRAKE_WHEELS];
    int32_t p_est_kPa[BRAKE_WHEELS];   /* modelled wheel pressure */
    int32_t depth_prev_q15[BRAKE_WHEELS]; /* last tick's slip depth (-slip), for its rate */
    uint8_t active_mask;
    uint8_t anchor_mask;               /* the rear wheels released to anchor the reference (bit i:
                                        * wheel i), 0 while not anchoring */
    uint8_t anchor_next;               /* with both front speeds lost, the rear wheel to release next */
    uint32_t unsupported_us;           /* time no wheel has turned near the reference under control */
    uint32_t since_anchor_us;          /* time under slip control since the last anchor */
    uint32_t anchor_us;                /* time the anchor wheels have been released */
    int32_t anchor_prev_mmps;          /* the faster anchor wheel's speed last tick */
    bool started;                      /* speed reference initialised */
    bool started_wheels;               /* depth_prev_q15 valid */
} abs_state_t;

/* The speed reference of st in mm/s (rounded down). */
int32_t abs_v_ref_mmps(const abs_state_t *st);

/* Reset st (no wheel under control, reference taken from the first tick). */
void abs_init(abs_state_t *st);

/* The speed reference of this tick from wheel_mradps (but the wheels of
 * ignore_mask, whose speed sensor dropped out) and the longitudinal
 * specific force accel_long_mmps2 (+ forward, as an accelerometer fixed to
 * the body reads it), dt_us after the last; kept in st. Returns it (mm/s),
 * or 0 for NULL arguments. */
int32_t abs_speed_ref_update(const brake_calib_t *calib, abs_state_t *st, const int32_t wheel_mradps[BRAKE_WHEELS],
                             uint8_t ignore_mask, int32_t accel_long_mmps2, uint32_t dt_us);

/* Slip control for this tick (after abs_speed_ref_update), dt_us long.
 * Returns BRAKE_OK or BRAKE_ERR_NULL (out is then all inactive if it is not
 * NULL). */
int abs_step(const brake_calib_t *calib, abs_state_t *st, const abs_in_t *in, uint32_t dt_us, abs_out_t *out);

/* Largest fall of the speed reference per second (mm/s^2) at the measured
 * accel_long_mmps2: max(0, -accel) x ABS_DECEL_MARGIN_PCT % +
 * ABS_DECEL_FLOOR, at most calib->abs_decel_max_mmps2. */
int32_t abs_decel_bound_mmps2(const brake_calib_t *calib, int32_t accel_long_mmps2);

/* Slip of a wheel at wheel_mradps against v_ref_mmps (Q15, clamped to
 * -1.0 .. +1.0 - 1 LSB). */
int32_t abs_slip_q15(const brake_calib_t *calib, int32_t wheel_mradps, int32_t v_ref_mmps);

/* Slip-control stage of brake_ctrl_step(): abs_step() with each wheel's
 * request its axle's pressure of the tick (t->p_*), braking while there is
 * a demand, the wheels of t->wheel_ignore_mask never under control of their
 * own (they follow their partner's, or the other axle's, select-low); writes
 * t->abs_active_mask and t->abs_cap_kPa. */
void abs_tick(const brake_calib_t *calib, abs_state_t *st, const brake_inputs_t *in, brake_tick_t *t);

#endif /* ABS_H */
