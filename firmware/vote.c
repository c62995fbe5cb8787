/* SPDX-License-Identifier: MIT */
#include "vote.h"

#include <stddef.h>

#include "fxp.h"

void vote_init(vote_state_t *v)
{
    if (v != NULL) {
        *v = (vote_state_t){0};
    }
}

static uint8_t inc_sat_u8(uint8_t x)
{
    return (x < UINT8_MAX) ? (uint8_t)(x + 1u) : x;
}

static bool agree(const demand_t d[VOTE_SOURCES], size_t i, size_t j)
{
    const int32_t dz = d[i].z_q15 - d[j].z_q15;
    return dz <= VOTE_AGREE_q15 && -dz <= VOTE_AGREE_q15;
}

/* The demand of sources i and j: the calibrated source's when it is one of
 * them (its sensor is the one the maps were tuned on), else their mean (the
 * two pedal sensors read the same travel, neither is preferred). */
static demand_t pair_demand(const brake_calib_t *calib, const demand_t d[VOTE_SOURCES], size_t primary, size_t i,
                            size_t j)
{
    demand_t r;
    if (primary == i || primary == j) {
        r = d[primary];
    } else {
        r.z_q15 = (d[i].z_q15 + d[j].z_q15) / 2;
        r.force_N = fxp_max_i32(fxp_q15_mul_sat(calib->weight_N, r.z_q15), 0);
        r.flags = d[i].flags | d[j].flags;
    }
    return r;
}

/* The source whose z lies between the other two (on a tie, either). */
static size_t median_source(const demand_t d[VOTE_SOURCES])
{
    const int32_t a = d[0].z_q15;
    const int32_t b = d[1].z_q15;
    const int32_t c = d[2].z_q15;
    size_t m = 2u;
    if ((a >= b && a <= c) || (a <= b && a >= c)) {
        m = 0u;
    } else if ((b >= a && b <= c) || (b <= a && b >= c)) {
        m = 1u;
    } else {
        /* c is between a and b */
    }
    return m;
}

/* All three trusted: the demand, and the one source outvoted by the other
 * two this tick (VOTE_SOURCES for none) or, through *none_agree, that no
 * pair agreed. */
static demand_t vote_three(const brake_calib_t *calib, const demand_t d[VOTE_SOURCES], size_t primary, size_t *odd,
                           bool *none_agree)
{
    const bool a_ma = agree(d, VOTE_SRC_MCP, VOTE_SRC_PEDAL_A);
    const bool a_mb = agree(d, VOTE_SRC_MCP, VOTE_SRC_PEDAL_B);
    const bool a_ab = agree(d, VOTE_SRC_PEDAL_A, VOTE_SRC_PEDAL_B);
    unsigned pairs = 0u;
    pairs += a_ma ? 1u : 0u;
    pairs += a_mb ? 1u : 0u;
    pairs += a_ab ? 1u : 0u;
    demand_t r;
    *odd = VOTE_SOURCES;
    *none_agree = false;
    if (pairs == 3u) {
        r = d[primary];
    } else if (pairs == 2u) {
        /* A chain: the middle source agrees with both ends, it decides. */
        r = d[median_source(d)];
    } else if (pairs == 1u) {
        if (a_ab) {
            *odd = VOTE_SRC_MCP;
            r = pair_demand(calib, d, primary, VOTE_SRC_PEDAL_A, VOTE_SRC_PEDAL_B);
        } else if (a_mb) {
            *odd = VOTE_SRC_PEDAL_A;
            r = pair_demand(calib, d, primary, VOTE_SRC_MCP, VOTE_SRC_PEDAL_B);
        } else {
            *odd = VOTE_SRC_PEDAL_B;
            r = pair_demand(calib, d, primary, VOTE_SRC_MCP, VOTE_SRC_PEDAL_A);
        }
    } else {
        /* Bounded by the other two: neither the highest nor the lowest
         * single reading decides. */
        *none_agree = true;
        r = d[median_source(d)];
    }
    return r;
}

uint8_t vote_invalid_sources(const brake_inputs_t *in)
{
    uint8_t m = 0u;
    m |= (in->master_cyl_pressure_kPa == BRAKE_SENSOR_INVALID) ? (uint8_t)(1u << VOTE_SRC_MCP) : 0u;
    m |= (in->brake_pedal_permille == BRAKE_SENSOR_INVALID) ? (uint8_t)(1u << VOTE_SRC_PEDAL_A) : 0u;
    m |= (in->brake_pedal_b_permille == BRAKE_SENSOR_INVALID) ? (uint8_t)(1u << VOTE_SRC_PEDAL_B) : 0u;
    return m;
}

size_t vote_source_count(uint8_t mask)
{
    size_t n = 0u;
    for (size_t s = 0u; s < VOTE_SOURCES; s++) {
        n += ((mask & (1u << s)) != 0u) ? 1u : 0u;
    }
    return n;
}

int vote_step(const brake_calib_t *calib, vote_state_t *v, const brake_inputs_t *in, brake_tick_t *t)
{
    if (t == NULL) {
        return BRAKE_ERR_NULL;
    }
    demand_t *dem = &t->dem;
    *dem = (demand_t){0};
    if (calib == NULL || v == NULL || in == NULL) {
        return BRAKE_ERR_NULL;
    }
    demand_t d[VOTE_SOURCES];
    (void)demand_compute_source(calib, CALIB_DEMAND_SRC_MCP, in->master_cyl_pressure_kPa, 0, &d[VOTE_SRC_MCP]);
    (void)demand_compute_source(calib, CALIB_DEMAND_SRC_PEDAL, 0, in->brake_pedal_permille, &d[VOTE_SRC_PEDAL_A]);
    (void)demand_compute_source(calib, CALIB_DEMAND_SRC_PEDAL, 0, in->brake_pedal_b_permille, &d[VOTE_SRC_PEDAL_B]);
    size_t primary = VOTE_SRC_MCP;
    if (calib->demand_source == CALIB_DEMAND_SRC_PEDAL) {
        primary = VOTE_SRC_PEDAL_A;
    }

    /* Held readings of a lost frame are not new samples: count nothing. */
    const bool fresh = (in->inputs_lost_mask & BRAKE_LOST_DEMAND) == 0u;
    if (fresh) {
        /* A sensor that reports itself broken is out at once: that is no
         * disagreement that chance could make. */
        v->excluded_mask = (uint8_t)(v->excluded_mask | vote_invalid_sources(in));
    }
    size_t odd = VOTE_SOURCES;
    bool none_agree = false;
    const size_t out = vote_source_count(v->excluded_mask);
    if (out == 0u) {
        *dem = vote_three(calib, d, primary, &odd, &none_agree);
    } else if (out >= 2u) {
        /* A second sensor fault: nothing is confirmed. The one source left
         * (if any) bounds nothing, but it is the driver's only reading. */
        none_agree = true;
        size_t left = median_source(d);
        for (size_t s = 0u; s < VOTE_SOURCES; s++) {
            if ((v->excluded_mask & (1u << s)) == 0u) {
                left = s;
            }
        }
        *dem = d[left];
    } else {
        /* One source is out: the other two must agree. Disagreeing, their
         * mean (the excluded one has no say, neither survivor alone). */
        size_t i = VOTE_SRC_MCP;
        size_t j = VOTE_SRC_PEDAL_B;
        if ((v->excluded_mask & (1u << VOTE_SRC_MCP)) != 0u) {
            i = VOTE_SRC_PEDAL_A;
        }
        if ((v->excluded_mask & (1u << VOTE_SRC_PEDAL_B)) != 0u) {
            j = VOTE_SRC_PEDAL_A;
        }
        none_agree = !agree(d, i, j);
        *dem = pair_demand(calib, d, none_agree ? VOTE_SOURCES : primary, i, j);
    }

    for (size_t s = 0u; s < VOTE_SOURCES; s++) {
        v->odd_ticks[s] = (fresh && s == odd) ? inc_sat_u8(v->odd_ticks[s]) : 0u;
        if (v->odd_ticks[s] >= VOTE_DEBOUNCE_TICKS) {
            v->excluded_mask = (uint8_t)(v->excluded_mask | (1u << s));
        }
    }
    t->demand_excluded_mask = v->excluded_mask;
    t->demand_implausible = fresh && none_agree;
    return BRAKE_OK;
}
