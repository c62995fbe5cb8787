/* SPDX-License-Identifier: MIT */
/*
 * Hand-written calibration of the Ma & Sun 2020 vehicle for unit tests,
 * independent of the table generator so that firmware tests do not depend on
 * tools/. Tests take a copy and may change fields to build bad calibrations.
 */
#ifndef CALIB_FIXTURE_H
#define CALIB_FIXTURE_H

#include "brake_calib.h"

/* Values the fixture is built from, for hand-computed expectations. */
#define CALIB_FIXTURE_WEIGHT_N 13633
#define CALIB_FIXTURE_RADIUS_um 280000
#define CALIB_FIXTURE_RATIO_milli 5460
#define CALIB_FIXTURE_GEAR_EFF_q15 31785    /* 0.97 */
#define CALIB_FIXTURE_BETA_B_q15 24576      /* 0.75 */
#define CALIB_FIXTURE_CHAIN_EFF_q15 31130   /* 0.95 */

/* The fixture calibration (a fresh copy each call). */
brake_calib_t calib_fixture_ma2020(void);

#endif /* CALIB_FIXTURE_H */
