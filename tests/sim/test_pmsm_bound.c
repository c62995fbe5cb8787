/* SPDX-License-Identifier: MIT */
/*
 * The plant's PMSM truth against the Python loss model (tools/brakecal/
 * pmsm.py, the same equations written separately), the front CVT path, and
 * the recovery bound (host_sim/bound.c) against splits it must beat.
 */
#include <math.h>
#include <string.h>

#include "bound.h"
#include "plant.h"
#include "sil.h"
#include "unity.h"
#include "vehicles.h"

#define RADPS_PER_RPM (6.283185307179586 / 60.0)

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

static void test_plant_motor_loss_W_isg_motoring_matches_python_model(void)
{
    /* brakecal.pmsm.operating_point(ISG, 40 N m, 3000 rpm, motoring):
     * P_cu + P_Fe + P_M = 1027.266043945203 W */
    const plant_params_t *p = vehicle("yang2020");
    double loss = plant_motor_loss_W(p, PLANT_AXLE_FRONT, 40.0, 3000.0 * RADPS_PER_RPM);
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, 1027.266043945203, loss);
}

static void test_plant_motor_loss_W_rear_regen_matches_python_model(void)
{
    /* operating_point(rear PMSM, 100 N m, 2000 rpm, regen): 1281.0487734442256 W */
    const plant_params_t *p = vehicle("yang2020");
    double loss = plant_motor_loss_W(p, PLANT_AXLE_REAR, -100.0, 2000.0 * RADPS_PER_RPM);
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, 1281.0487734442256, loss);
}

static void test_plant_motor_loss_W_empirical_unchanged_for_ma2020(void)
{
    const plant_params_t *p = vehicle("ma2020");
    double w = 2000.0 * RADPS_PER_RPM;
    double want = p->motor_k_cu_W_per_Nm2 * 47.7 * 47.7 + p->motor_k_fe_W_per_radps15 * w * sqrt(w) +
                  p->motor_k_mech_W_per_radps * w;
    TEST_ASSERT_EQUAL_INT(PLANT_LOSS_EMPIRICAL, p->motor_loss_model);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, want, plant_motor_loss_W(p, PLANT_AXLE_REAR, 47.7, w));
}

static void test_plant_regen_torque_for_wheel_Nm_cvt_hand_value(void)
{
    /* wheel 600 N m: CVT input 600 x 0.97 / 4.0 = 145.5 N m; e = 0.93 -
     * 0.03 ln(1.5)^2 = 0.925068; motor side 0.925068 x 145.5^2 / 147.5 / 1.5 */
    const plant_params_t *p = vehicle("yang2020");
    double e = 0.93 - 0.03 * log(1.5) * log(1.5);
    double want = e * 145.5 * 145.5 / (145.5 + 2.0) / 1.5;
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, want, plant_regen_torque_for_wheel_Nm(p, PLANT_AXLE_FRONT, 600.0));
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 600.0 * 0.97 / 6.5, plant_regen_torque_for_wheel_Nm(p, PLANT_AXLE_REAR, 600.0));
}

/* Battery power of one explicit split, the way bound.c accounts it. */
static double split_W(const plant_params_t *p, double v, double f_front, double f_rear, double v_bus)
{
    double total = 0.0;
    const double f[2] = {f_front, f_rear};
    for (int a = 0; a < 2; a++) {
        double ratio = a == 0 ? p->gear_ratio_front : p->gear_ratio_rear;
        double wm = ratio * v / p->wheel_radius_m;
        if (a == 0 && f[a] <= 0.0 && p->cvt_ratio > 0.0) {
            continue; /* clutch open */
        }
        double t = plant_regen_torque_for_wheel_Nm(p, a, f[a] * p->wheel_radius_m);
        double pe = -t * wm + plant_motor_loss_W(p, a, -t, wm);
        total += -plant_inverter_current_A(p, pe, v_bus) * v_bus;
    }
    return total;
}

static void test_bound_power_W_beats_curve_i_and_single_axle_splits(void)
{
    const plant_params_t *p = vehicle("yang2020");
    const double v = 15.0;
    const double f = 1500.0; /* within the front envelope (1646 N) alone */
    const double z = f / (p->mass_kg * p->gravity_mps2);
    const double rear_i = f * sil_curve_i_rear_share(p, z);
    const double v_bus = 370.0;
    double b = bound_power_W(p, 500.0, v, f, v_bus, 1e9, 0.0);
    TEST_ASSERT_TRUE(b >= split_W(p, v, f - rear_i, rear_i, v_bus) - 1e-6);
    TEST_ASSERT_TRUE(b >= split_W(p, v, f, 0.0, v_bus) - 1e-6);
    TEST_ASSERT_TRUE(b >= split_W(p, v, 0.0, rear_i, v_bus) - 1e-6);
    TEST_ASSERT_TRUE(b < f * v); /* never more than the braking power */
}

static void test_bound_power_W_acceptance_caps_it(void)
{
    const plant_params_t *p = vehicle("yang2020");
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 5000.0, bound_power_W(p, 500.0, 15.0, 2000.0, 370.0, 5000.0, 0.0));
}

static void test_bound_power_W_below_cutoff_only_idle_losses(void)
{
    /* 1 m/s: rear motor at 185 rpm, front 171 rpm, both below 500 rpm: no
     * regen; the direct rear motor still draws its idle losses. */
    const plant_params_t *p = vehicle("yang2020");
    double b = bound_power_W(p, 500.0, 1.0, 2000.0, 370.0, 1e9, 0.0);
    TEST_ASSERT_TRUE(b <= 0.0);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, split_W(p, 1.0, 0.0, 0.0, 370.0), b);
}

static void test_bound_power_W_no_force_zero(void)
{
    TEST_ASSERT_EQUAL_DOUBLE(0.0, bound_power_W(vehicle("ma2020"), 500.0, 10.0, 0.0, 144.0, 1e9, 0.0));
}

static void test_bound_power_W_rear_allowance_reaches_rear_alone(void)
{
    /* 8 m/s, 600 N (z = 0.034): curve I gives the rear 44 % of it; with an
     * allowance of the whole force the bound may brake the rear alone, so it
     * is at least that split and at least the curve-I bound. */
    const plant_params_t *p = vehicle("yang2020");
    const double v = 8.0;
    const double f = 600.0;
    double b_i = bound_power_W(p, 500.0, v, f, 370.0, 1e9, 0.0);
    double b_r = bound_power_W(p, 500.0, v, f, 370.0, 1e9, f);
    TEST_ASSERT_TRUE(b_r >= b_i - 1e-6);
    TEST_ASSERT_TRUE(b_r >= split_W(p, v, 0.0, f, 370.0) - 1e-6);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_plant_motor_loss_W_isg_motoring_matches_python_model);
    RUN_TEST(test_plant_motor_loss_W_rear_regen_matches_python_model);
    RUN_TEST(test_plant_motor_loss_W_empirical_unchanged_for_ma2020);
    RUN_TEST(test_plant_regen_torque_for_wheel_Nm_cvt_hand_value);
    RUN_TEST(test_bound_power_W_beats_curve_i_and_single_axle_splits);
    RUN_TEST(test_bound_power_W_acceptance_caps_it);
    RUN_TEST(test_bound_power_W_below_cutoff_only_idle_losses);
    RUN_TEST(test_bound_power_W_no_force_zero);
    RUN_TEST(test_bound_power_W_rear_allowance_reaches_rear_alone);
    return UNITY_END();
}
