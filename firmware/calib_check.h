/* SPDX-License-Identifier: MIT */
/*
 * Validation of a calibration before the controller uses it: every table
 * increasing, shares and efficiencies within 0 .. 1.0, magnitudes below the
 * limits under which no product overflows, beta_b at or above curve I over
 * normal braking and agreeing with the caliper gains on one circuit, the
 * selected demand table and strategy filled in, ABS and lamp thresholds
 * consistent, caps a whole number of CAN steps. Called by brake_ctrl_init()
 * (and by the tools that load calibration images); pure.
 * Also the calibration's integrity: the CRC-32 of its bytes against its
 * crc32 field, at once (calib_check_crc, the application's start) or a
 * bounded chunk per call (calib_check_scan_step, the application's ticks).
 */
#ifndef CALIB_CHECK_H
#define CALIB_CHECK_H

#include <stdint.h>

#include "brake_calib.h"
#include "brake_err.h"

/* In CALIB_HYD_FIXED, gain_front / (gain_front + gain_rear) may differ from
 * beta_b by at most this much (0.01 in Q15). */
#define CALIB_CHECK_BETA_GAIN_TOL_q15 328
/* Upper bound of hyd_lag_comp_us, hyd_tau_us, motor_tau_us and abs_predict_us: a lead
 * longer than the slowest hydraulics anyone builds is a typo. */
#define CALIB_CHECK_LAG_MAX_us 200000u
/* Upper bound of demand_hold_us: 0.5 s, five times the 0.1 s the vehicle
 * tables use; beyond it a driver's change of demand is ignored for longer
 * than a reaction time. */
#define CALIB_CHECK_DEMAND_HOLD_MAX_us 500000u
/* ABS slips above 0.5 are past any tyre's optimum: a calibration typo. */
#define CALIB_CHECK_ABS_SLIP_MAX_q15 16384u

/* The controller's period: 1 ms to 50 ms. Faster leaves the step's 20 000
 * Cortex-M4 instructions no room at 168 MHz beside the CAN work; slower
 * than 50 ms is half the 100 ms a change of deceleration may take, and
 * every lag model (hydraulic 40 ms, motor 10 ms) would be under-sampled. */
#define CALIB_CHECK_TICK_MIN_us 1000u
#define CALIB_CHECK_TICK_MAX_us 50000u

/* No member refused (calib_check_field). */
#define CALIB_CHECK_FIELD_NONE 0xFFFFFFFFu

/* BRAKE_OK if calib is usable, BRAKE_ERR_CALIB if not, BRAKE_ERR_NULL for
 * NULL. */
brake_err_t calib_check(const brake_calib_t *calib);

/* As calib_check, and the member refused into *field_offset (may be NULL):
 * its offsetof in brake_calib_t, CALIB_CHECK_FIELD_NONE if none (usable or
 * NULL). The host tools name the field from the offset (calib_fields.h). */
brake_err_t calib_check_field(const brake_calib_t *calib, uint32_t *field_offset);

/* The start-up check of a calibration image (a flash sector on the VCU):
 * what is wrong first, header before CRC. */
#define CALIB_IMAGE_OK 0u
#define CALIB_IMAGE_MAGIC 1u   /* no CALIB_MAGIC: no calibration there (or NULL) */
#define CALIB_IMAGE_LAYOUT 2u  /* layout_version is not this firmware's CALIB_LAYOUT_VERSION */
#define CALIB_IMAGE_LENGTH 3u  /* length_bytes is not sizeof(brake_calib_t) */
#define CALIB_IMAGE_CRC 4u     /* crc32 does not match the bytes */
uint8_t calib_check_image(const brake_calib_t *calib);

/* Bytes of the calibration one calib_check_scan_step covers: 128 bytes cost
 * about 1 500 Cortex-M4 instructions (11 a byte, beside the step's 20 000
 * budget) and cover the 860-byte image in 7 ticks (35 ms at 5 ms ticks). A
 * byte that changes just after the scan passed it is found at the end of the
 * next pass, at most 13 ticks (65 ms) later: with the safe state in the next
 * tick that is within the 100 ms a change of deceleration may take. */
#define CALIB_CHECK_SCAN_CHUNK_BYTES 128u

/* Where a periodic scan is (calib_check_scan_*). */
typedef struct {
    uint32_t offset_bytes; /* next byte to cover */
    uint32_t crc;          /* running CRC register over bytes 0 .. offset_bytes - 1 */
    uint32_t passes;       /* whole images checked good; only goes up */
} calib_check_scan_t;

/* CRC-32 (IEEE 802.3, reflected, initial and final value 0xFFFFFFFF: the
 * zlib.crc32 of the generator) of calib's bytes before its crc32 field; 0
 * for NULL. */
uint32_t calib_check_crc32(const brake_calib_t *calib);

/* BRAKE_OK if calib->crc32 is the CRC of calib, BRAKE_ERR_CALIB if not,
 * BRAKE_ERR_NULL for NULL. */
brake_err_t calib_check_crc(const brake_calib_t *calib);

/* Start a scan at the first byte. */
void calib_check_scan_init(calib_check_scan_t *s);

/* Cover the next CALIB_CHECK_SCAN_CHUNK_BYTES of calib; at the end of the
 * image compare with calib->crc32 and start over. BRAKE_OK (in progress or
 * the image good), BRAKE_ERR_CALIB (the image just finished does not match)
 * or BRAKE_ERR_NULL. */
brake_err_t calib_check_scan_step(calib_check_scan_t *s, const brake_calib_t *calib);

#endif /* CALIB_CHECK_H */
