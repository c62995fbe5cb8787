/* SPDX-License-Identifier: MIT */
/*
 * Two-out-of-three vote on the driver's braking demand: the master-cylinder
 * pressure (through the MCP map) and two independent pedal-travel sensors
 * A and B (through the pedal map) each give a braking strength z, and two
 * sources agree when their z differ by at most VOTE_AGREE_q15. All three
 * agree: the calibrated source (calib->demand_source) decides. One source
 * disagrees with both others while those two agree: it is outvoted at once
 * (the demand comes from the agreeing two), and after VOTE_DEBOUNCE_TICKS
 * in a row it is excluded for the ignition cycle (a stuck sensor can agree
 * again by chance when the true travel passes its value). No two agree
 * (or the two left after an exclusion disagree): the tick is implausible
 * (diag.c debounces and latches it) and the demand is bounded by the
 * sources that are left, so no single sensor decides. A sensor that reads
 * BRAKE_SENSOR_INVALID (it reports itself broken) is excluded at once; with
 * two sources out the one left gives the demand and every tick is
 * implausible (a second fault). While the demand frame is lost the readings are
 * the ECU's held ones: the vote still forms the demand but counts nothing.
 * Called once per tick by brake_ctrl_step() as its demand stage, before the
 * monitors (monitor.c turns its verdict into DIAG_ID_DEMAND_SENSOR and
 * DIAG_ID_DEMAND_IMPLAUSIBLE).
 */
#ifndef VOTE_H
#define VOTE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_io.h"
#include "brake_tick.h"
#include "demand.h"

/* Demand sources: index of the vote's arrays, bit of the exclusion mask. */
#define VOTE_SRC_MCP 0u     /* master-cylinder (pedal simulator) pressure */
#define VOTE_SRC_PEDAL_A 1u /* pedal-travel sensor A (brake_pedal_permille) */
#define VOTE_SRC_PEDAL_B 2u /* pedal-travel sensor B (brake_pedal_b_permille) */
#define VOTE_SOURCES 3u

/* Two sources agree within 0.05 in z. What a healthy pair can differ by:
 * a pedal-travel sensor of +-2 % of full travel is 20 permille, 0.021 z on
 * the steepest segment of the pedal maps (6554 q15 over 190 permille); an
 * MCP sensor of +-1 % of the 16 MPa range is 160 kPa, 0.016 z on the MCP
 * map (8192 q15 over 2500 kPa); together 0.037 z. The rest covers the
 * pedal simulator's pressure lagging the travel during an apply: the SIL's
 * driver moves pressure and travel each linearly, which the two maps'
 * different dead bands and breakpoints turn into up to 0.041 z apart at
 * the start of a ramp. A sensor stuck at full travel, or an MCP reading
 * 25 % high at z 0.35 (0.09 z), is well outside it. */
#define VOTE_AGREE_q15 1638
/* Outvoted for 4 ticks (20 ms) in a row before it is excluded (and
 * DEMAND_IMPLAUSIBLE's debounce in diag.c, the same): four samples, so one
 * disturbed sample does not exclude a sensor for the rest of the drive,
 * and with the 5 ms frame period the whole detection stays within 30 ms,
 * well inside 100 ms. The demand itself does not wait: an outvoted source
 * is left out from the first tick. */
#define VOTE_DEBOUNCE_TICKS 4u

/* State slice of brake_ctrl_t. */
typedef struct {
    uint8_t excluded_mask;             /* bit VOTE_SRC_*: outvoted and debounced, until init */
    uint8_t odd_ticks[VOTE_SOURCES];   /* ticks in a row this source alone disagreed */
} vote_state_t;

/* VOTE_SRC_* bits of in's sensors that read BRAKE_SENSOR_INVALID. */
uint8_t vote_invalid_sources(const brake_inputs_t *in);

/* How many VOTE_SRC_* bits mask has (0..VOTE_SOURCES). */
size_t vote_source_count(uint8_t mask);

/* Reset v: every source trusted. */
void vote_init(vote_state_t *v);

/* Demand stage of one tick: t->dem from the three readings of in (z and
 * force, DEMAND_SATURATED from the sources used), v's counters advanced
 * unless in->inputs_lost_mask has BRAKE_LOST_DEMAND, the excluded sources
 * in t->demand_excluded_mask and t->demand_implausible set when no pair of
 * the trusted sources agrees on fresh readings. Returns BRAKE_OK or
 * BRAKE_ERR_NULL (then t, if given, has zero demand). */
int vote_step(const brake_calib_t *calib, vote_state_t *v, const brake_inputs_t *in, brake_tick_t *t);

#endif /* VOTE_H */
