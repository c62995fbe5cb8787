/* SPDX-License-Identifier: MIT */
/*
 * Recovery bound: for one instant of braking (speed, total braking force the
 * wheels apply), the most power any allocation between the two motors and
 * friction could put into the battery terminals, from the plant's own truth
 * models (motor losses, gear and CVT, inverters), within the motor envelopes,
 * the inverters' generating current, the regen cut-off speed (the paper's
 * motor protection), the battery's acceptance and curve I (rear force at most
 * the ideal rear share of the total, or a larger rear allowance the caller
 * passes: the R13-H one of --rear-limit r13h). The SIL integrates it over the run
 * (sil_summary_t.bound_energy_J). Host only, double precision.
 *
 * bound_power_W is the exact per-instant optimisation (the reference). A run
 * integrates the bound_table_* form instead: the same optimum on a grid of
 * speed, braking strength and bus voltage, each node computed once by
 * bound_power_W when a run first needs it (memoised in the table, so the
 * values never depend on the order of the queries) and interpolated
 * trilinearly. Cells where the optimum jumps (the regen cut-off and the end
 * of an envelope in speed, the rear allowance's step in z) are answered by
 * bound_power_W itself or from nodes on the query's side of the step.
 * tests/sim/test_bound_table.py checks a run's bound energy against the
 * exact one on every cycle and both vehicles (within 0.1 %).
 */
#ifndef BOUND_H
#define BOUND_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"
#include "plant_params.h"

/* Grid of the rear force search (plus a golden-section refine). */
#define BOUND_REAR_STEPS 24

/* Best battery terminal power (W; may be < 0 when idle motor losses exceed
 * what regen can give) for total braking force force_N (> 0) at vehicle
 * speed v_mps (> 0), bus voltage v_bus_V and battery acceptance
 * accept_W (>= 0). regen_cutoff_rpm: no regen at or below this motor speed.
 * The rear force is at most max(curve-I rear share, rear_allow_N). */
double bound_power_W(const plant_params_t *p, double regen_cutoff_rpm, double v_mps, double force_N,
                     double v_bus_V, double accept_W, double rear_allow_N);

/* Grid of the table: speed step, braking strength step (nominal; aligned
 * so the allowance's step falls on a node) and bus voltage step as a
 * fraction of the pack's nominal voltage (cells_series x mid-SOC OCV). */
#define BOUND_TABLE_DV_MPS 0.5
#define BOUND_TABLE_NV 128           /* speed nodes: 0 .. 63.5 m/s; faster: exact */
#define BOUND_TABLE_DZ 0.005
#define BOUND_TABLE_NZ 400           /* z nodes: 0 .. ~2; stronger: exact */
#define BOUND_TABLE_DVBUS_REL 0.02
#define BOUND_TABLE_NVBUS 128        /* bus voltage nodes: 0 .. 2.54 x nominal; above: exact */
#define BOUND_TABLE_SLOTS 65536u     /* memo slots (power of two); past 3/4 full, nodes are not kept */
#define BOUND_TABLE_F_MIN_N 1e-3     /* force of the z = 0 nodes: the limit of a vanishing brake force */

_Static_assert((BOUND_TABLE_SLOTS & (BOUND_TABLE_SLOTS - 1u)) == 0u, "slots: a power of two");
_Static_assert(BOUND_TABLE_NV <= 1024 && BOUND_TABLE_NZ <= 1024 && BOUND_TABLE_NVBUS <= 256, "node key: 10+10+8+1 bits");

/* The rear allowance (N) at braking strength z, as the caller passes it to bound_power_W. */
typedef double (*bound_rear_allow_fn)(const plant_params_t *p, double z);

typedef struct {
    uint32_t key;                    /* node key + 1; 0: empty */
    uint32_t gen;                    /* table generation the slot belongs to */
    double power_W;                  /* bound_power_W at the node, no acceptance cap */
} bound_node_t;

typedef struct {
    const plant_params_t *p;
    double cutoff_rpm;
    bound_rear_allow_fn rear_allow;  /* NULL: no allowance */
    double z_step;                   /* the allowance jumps here (< 0: nowhere) */
    int z_step_node;                 /* node index of z_step, or -1 */
    double dz;                       /* z step of the grid */
    double weight_N;                 /* m g */
    double dvbus_V;
    double v_jump_mps[2 * 2];        /* per axle: regen cut-off speed, end of the envelope */
    uint32_t gen;
    uint32_t used;                   /* slots of this generation */
    uint64_t queries;                /* bound_table_power_W calls with a force and a speed */
    uint64_t exact_queries;          /* of which answered by bound_power_W directly */
    uint64_t nodes_computed;         /* bound_power_W calls for nodes */
    bound_node_t slot[BOUND_TABLE_SLOTS];
} bound_table_t;

/* Set the table up for plant p, cut-off cutoff_rpm and rear allowance
 * rear_allow (NULL: none) that is continuous in z except at z_step (< 0:
 * nowhere); forgets every node of a previous set-up. Returns 0. */
int bound_table_init(bound_table_t *t, const plant_params_t *p, double regen_cutoff_rpm,
                     bound_rear_allow_fn rear_allow, double z_step);

/* bound_power_W(p, cutoff, v_mps, force_N, v_bus_V, accept_W,
 * rear_allow(force_N / (m g))) from the table (see the top of this file). */
double bound_table_power_W(bound_table_t *t, double v_mps, double force_N, double v_bus_V, double accept_W);

#endif /* BOUND_H */
