/* SPDX-License-Identifier: MIT */
/*
 * The recovery bound's table (host_sim/bound.h): nodes equal the exact
 * optimisation, the cells where the optimum jumps (the R13-H allowance's
 * step in z, the regen cut-off in speed) and the queries off the grid are
 * answered from the right branch or exactly, the memo never changes an
 * answer, and a new set-up forgets the old vehicle.
 */
#include <math.h>
#include <string.h>

#include "bound.h"
#include "plant.h"
#include "sil.h"
#include "unity.h"
#include "vehicles.h"

#define RPM_PER_RADPS (60.0 / 6.283185307179586)
#define CUTOFF_RPM 500.0

static bound_table_t tab;


void setUp(void)
{
}

void tearDown(void)
{
}

static const plant_params_t *vehicle(const char *name)
{
    for (unsigned i = 0; i < vehicle_table_count; i++) {
        if (strcmp(vehicle_table[i].name, name) == 0) {
            return vehicle_table[i].plant;
        }
    }
    TEST_FAIL_MESSAGE("vehicle not in vehicle_table");
    return NULL;
}

static double weight_N(const plant_params_t *p)
{
    return p->mass_kg * p->gravity_mps2;
}

static double exact_W(const plant_params_t *p, double v, double f, double v_bus, double accept_W)
{
    return bound_power_W(p, CUTOFF_RPM, v, f, v_bus, accept_W, sil_r13h_rear_max_N(p, f / weight_N(p)));
}

static void init_r13h(bound_table_t *t, const plant_params_t *p)
{
    TEST_ASSERT_EQUAL_INT(0, bound_table_init(t, p, CUTOFF_RPM, sil_r13h_rear_max_N, SIL_R13H_Z_ORDER));
}

/* The SIL's resolution (tests/sim/test_bound_table.py says why): 0.1 %. */
#define TOL_REL 1e-3

static void test_bound_table_power_W_on_a_node_equals_exact(void)
{
    const plant_params_t *p = vehicle("ma2020");
    init_r13h(&tab, p);
    const double v = 12.0;                  /* 24 x 0.5 m/s */
    const double vb = 72.0 * tab.dvbus_V;
    const double f = 17.0 * tab.dz * weight_N(p); /* node 17, below the step */
    const double e = exact_W(p, v, f, vb, INFINITY);
    TEST_ASSERT_TRUE(e > 1000.0);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9 * e, e, bound_table_power_W(&tab, v, f, vb, INFINITY));
}

static void test_bound_table_power_W_either_side_of_allowance_step_follows_its_branch(void)
{
    /* yang2020 at 10 m/s: the R13-H allowance ends at z = 0.15 and the
     * optimum drops by ~6 %; one cell either side interpolates its own branch. */
    const plant_params_t *p = vehicle("yang2020");
    init_r13h(&tab, p);
    const double v = 10.0;
    const double vb = 99.0 * tab.dvbus_V;
    const double f_below = (SIL_R13H_Z_ORDER - 2e-3) * weight_N(p);
    const double f_above = (SIL_R13H_Z_ORDER + 2e-3) * weight_N(p);
    const double e_below = exact_W(p, v, f_below, vb, INFINITY);
    const double e_above = exact_W(p, v, f_above, vb, INFINITY);
    TEST_ASSERT_TRUE(e_below - e_above > 0.03 * e_below);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_REL * e_below, e_below, bound_table_power_W(&tab, v, f_below, vb, INFINITY));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_REL * e_above, e_above, bound_table_power_W(&tab, v, f_above, vb, INFINITY));
}

static void test_bound_table_power_W_in_cutoff_cell_is_exact(void)
{
    const plant_params_t *p = vehicle("ma2020");
    init_r13h(&tab, p);
    const double v_cut = CUTOFF_RPM / RPM_PER_RADPS * p->wheel_radius_m / p->gear_ratio_rear;
    const double f = 0.1 * weight_N(p);
    const double vb = 140.0;
    for (int k = -4; k <= 4; k++) {
        const double v = v_cut + 0.01 * (double)k;
        TEST_ASSERT_EQUAL_DOUBLE(exact_W(p, v, f, vb, INFINITY), bound_table_power_W(&tab, v, f, vb, INFINITY));
    }
    TEST_ASSERT_TRUE(tab.exact_queries == 9u);
}

static void test_bound_table_power_W_off_the_grid_is_exact(void)
{
    const plant_params_t *p = vehicle("ma2020");
    init_r13h(&tab, p);
    const double f = 0.2 * weight_N(p);
    /* faster than the speed grid, stronger than the z grid, above the voltage grid */
    const double v_max = (double)(BOUND_TABLE_NV - 1) * BOUND_TABLE_DV_MPS;
    const double f_max = (double)(BOUND_TABLE_NZ - 1) * tab.dz * weight_N(p);
    const double vb_max = (double)(BOUND_TABLE_NVBUS - 1) * tab.dvbus_V;
    TEST_ASSERT_EQUAL_DOUBLE(exact_W(p, v_max + 1.0, f, 140.0, INFINITY),
                             bound_table_power_W(&tab, v_max + 1.0, f, 140.0, INFINITY));
    TEST_ASSERT_EQUAL_DOUBLE(exact_W(p, 10.0, f_max + 1.0, 140.0, INFINITY),
                             bound_table_power_W(&tab, 10.0, f_max + 1.0, 140.0, INFINITY));
    TEST_ASSERT_EQUAL_DOUBLE(exact_W(p, 10.0, f, vb_max + 1.0, INFINITY),
                             bound_table_power_W(&tab, 10.0, f, vb_max + 1.0, INFINITY));
    TEST_ASSERT_TRUE(tab.exact_queries == 3u);
    TEST_ASSERT_TRUE(tab.nodes_computed == 0u);
}

static void test_bound_table_power_W_acceptance_caps_it(void)
{
    const plant_params_t *p = vehicle("ma2020");
    init_r13h(&tab, p);
    TEST_ASSERT_EQUAL_DOUBLE(5000.0, bound_table_power_W(&tab, 15.0, 0.2 * weight_N(p), 140.0, 5000.0));
}

static void test_bound_table_power_W_no_force_or_speed_zero(void)
{
    const plant_params_t *p = vehicle("ma2020");
    init_r13h(&tab, p);
    TEST_ASSERT_EQUAL_DOUBLE(0.0, bound_table_power_W(&tab, 10.0, 0.0, 140.0, INFINITY));
    TEST_ASSERT_EQUAL_DOUBLE(0.0, bound_table_power_W(&tab, 0.0, 1000.0, 140.0, INFINITY));
    TEST_ASSERT_TRUE(tab.queries == 0u);
}

/* Queries of a braking run's kind: speed, force and voltage drifting. */
#define ORDER_QUERIES 200

static double query_at(bound_table_t *t, const plant_params_t *p, int k)
{
    const double v = 1.0 + 0.137 * (double)k;
    const double f = (0.01 + 0.0011 * (double)k) * weight_N(p);
    return bound_table_power_W(t, v, f, 360.0 - 0.05 * (double)k, INFINITY);
}

static void test_bound_table_power_W_order_of_queries_does_not_matter(void)
{
    const plant_params_t *p = vehicle("yang2020");
    static double forward[ORDER_QUERIES];
    init_r13h(&tab, p);
    for (int k = 0; k < ORDER_QUERIES; k++) {
        forward[k] = query_at(&tab, p, k);
    }
    init_r13h(&tab, p);
    for (int k = ORDER_QUERIES - 1; k >= 0; k--) {
        TEST_ASSERT_EQUAL_DOUBLE(forward[k], query_at(&tab, p, k));
    }
    TEST_ASSERT_TRUE(tab.nodes_computed > 0u && tab.nodes_computed < 8u * ORDER_QUERIES);
}

static void test_bound_table_init_forgets_previous_vehicle(void)
{
    const plant_params_t *ma = vehicle("ma2020");
    const plant_params_t *yang = vehicle("yang2020");
    const double f = 0.1 * weight_N(yang);
    init_r13h(&tab, yang);
    const double fresh = bound_table_power_W(&tab, 15.0, f, 350.0, INFINITY);
    init_r13h(&tab, ma);
    (void)bound_table_power_W(&tab, 15.0, f, 350.0, INFINITY);
    init_r13h(&tab, yang);
    TEST_ASSERT_EQUAL_DOUBLE(fresh, bound_table_power_W(&tab, 15.0, f, 350.0, INFINITY));
    TEST_ASSERT_TRUE(tab.nodes_computed == 8u);
}

static void test_bound_table_power_W_no_allowance_matches_curve_i_bound(void)
{
    /* --rear-limit curve-i: no allowance, no step; the table against bound_power_W with 0. */
    const plant_params_t *p = vehicle("yang2020");
    TEST_ASSERT_EQUAL_INT(0, bound_table_init(&tab, p, CUTOFF_RPM, NULL, SIL_R13H_Z_ORDER));
    TEST_ASSERT_EQUAL_INT(-1, tab.z_step_node);
    const double f = (SIL_R13H_Z_ORDER - 2e-3) * weight_N(p);
    const double e = bound_power_W(p, CUTOFF_RPM, 10.0, f, 350.0, INFINITY, 0.0);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_REL * e, e, bound_table_power_W(&tab, 10.0, f, 350.0, INFINITY));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_bound_table_power_W_on_a_node_equals_exact);
    RUN_TEST(test_bound_table_power_W_either_side_of_allowance_step_follows_its_branch);
    RUN_TEST(test_bound_table_power_W_in_cutoff_cell_is_exact);
    RUN_TEST(test_bound_table_power_W_off_the_grid_is_exact);
    RUN_TEST(test_bound_table_power_W_acceptance_caps_it);
    RUN_TEST(test_bound_table_power_W_no_force_or_speed_zero);
    RUN_TEST(test_bound_table_power_W_order_of_queries_does_not_matter);
    RUN_TEST(test_bound_table_init_forgets_previous_vehicle);
    RUN_TEST(test_bound_table_power_W_no_allowance_matches_curve_i_bound);
    return UNITY_END();
}
