/* SPDX-License-Identifier: MIT */
/* Unit tests of strategy.c against hand-computed splits on the ma2020
 * fixture (G = 13633 N, curve-I front share 0.5 + 0.225 z). */
#include "strategy.h"

#include "brake_ctrl.h"
#include "calib_fixture.h"
#include "unity.h"

static brake_calib_t cal;

/* q = 1.0 up to 1000 N, 0.5 at 1500 N, q_hi from 2000 N, at every speed. */
static void fill_q_map(int32_t q_hi)
{
    static const int32_t speeds[CALIB_Q_SPEED_POINTS] = {0, 3000, 6000, 10000, 15000, 20000, 28000, 40000};
    static const int32_t forces[CALIB_Q_FORCE_POINTS] = {0, 250, 500, 1000, 1500, 2000, 3000, 4000};
    for (int i = 0; i < CALIB_Q_SPEED_POINTS; i++) {
        cal.eff_q_speed_mmps[i] = speeds[i];
    }
    for (int j = 0; j < CALIB_Q_FORCE_POINTS; j++) {
        cal.eff_q_force_N[j] = forces[j];
        for (int i = 0; i < CALIB_Q_SPEED_POINTS; i++) {
            cal.eff_q_rear_q15[i * CALIB_Q_FORCE_POINTS + j] =
                forces[j] <= 1000 ? 32768 : (forces[j] == 1500 ? 16384 : q_hi);
        }
    }
}

void setUp(void)
{
    cal = calib_fixture_ma2020();
    fill_q_map(16384);
    cal.eff_z_split_q15 = 6554;  /* 0.20 */
    cal.eff_z_fade_q15 = 16384;  /* 0.50 */
    cal.r13h_k_coeff_q15 = 22938; /* 0.70 */
    cal.strategy = CALIB_STRATEGY_EFFICIENCY;
}

void tearDown(void) {}

static void assert_same_split(const distrib_t *want, const distrib_t *got)
{
    TEST_ASSERT_EQUAL_INT32(want->reg_front_N, got->reg_front_N);
    TEST_ASSERT_EQUAL_INT32(want->reg_rear_N, got->reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(want->hyd_front_N, got->hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(want->hyd_rear_N, got->hyd_rear_N);
    TEST_ASSERT_EQUAL_UINT8(want->case_id, got->case_id);
}

static int32_t total(const distrib_t *d)
{
    return d->reg_front_N + d->reg_rear_N + d->hyd_front_N + d->hyd_rear_N;
}

static void test_strategy_fade_q15_band_linear_to_zero(void)
{
    TEST_ASSERT_EQUAL_INT32(32768, strategy_fade_q15(&cal, 16384));
    /* (0.7 - 0.6) / (0.7 - 0.5) of 1.0: 32768 x 3277 / 6554 = 16384 */
    TEST_ASSERT_EQUAL_INT32(16384, strategy_fade_q15(&cal, 19661));
    TEST_ASSERT_EQUAL_INT32(0, strategy_fade_q15(&cal, 22938));
    TEST_ASSERT_EQUAL_INT32(0, strategy_fade_q15(&cal, 32768));
}

static void test_strategy_front_max_N_low_z_uses_k_min(void)
{
    /* z = 0.05: k = 0.20; F_z1 = G s = 13633 x 16753 / 32768; 13633 x 6554 x 16753 >> 30 = 1394 */
    TEST_ASSERT_EQUAL_INT32(1394, strategy_front_max_N(&cal, 1638));
}

static void test_strategy_front_max_N_z020_follows_r13h_line(void)
{
    /* z = 0.2: k = 0.2 + 0.1 / 0.7 -> 6554 + 3277 x 32768 / 22938 = 11235;
     * 13633 x 11235 x 17859 >> 30 = 2547 */
    TEST_ASSERT_EQUAL_INT32(2547, strategy_front_max_N(&cal, 6554));
}

static void test_strategy_q_rear_q15_between_nodes_interpolates(void)
{
    TEST_ASSERT_EQUAL_INT32(32768, strategy_q_rear_q15(&cal, 10000, 1000));
    TEST_ASSERT_EQUAL_INT32(24576, strategy_q_rear_q15(&cal, 12500, 1250));
    TEST_ASSERT_EQUAL_INT32(16384, strategy_q_rear_q15(&cal, 99999, 99999)); /* clamped */
}

static void test_strategy_ideal_motor_first_front_short_hydraulic_on_front(void)
{
    distrib_t d;
    /* F_RI = floor(3000 x 14909 / 32768) = 1364, F_FI = 1636 */
    strategy_ideal_motor_first(3000, 17859, 1000, 2000, &d);
    TEST_ASSERT_EQUAL_INT32(1000, d.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(1364, d.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(636, d.hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(0, d.hyd_rear_N);
}

static void test_strategy_ideal_motor_first_rear_short_hydraulic_on_rear(void)
{
    distrib_t d;
    strategy_ideal_motor_first(3000, 17859, 5000, 400, &d);
    TEST_ASSERT_EQUAL_INT32(1636, d.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(400, d.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(0, d.hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(964, d.hyd_rear_N);
}

static void test_strategy_plan_efficiency_q_above_curve_i_clamped_to_curve_i(void)
{
    strategy_plan_t p;
    /* z = 0.1, F = 1363 N: q = 0.637 (20873) would put 868 N on the rear,
     * curve I allows floor(1363 x 15647 / 32768) = 650 N */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 3277, 1363, 12000, 5000, 5000, &p));
    TEST_ASSERT_EQUAL_INT32(650, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(713, p.split.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(0, p.split.hyd_front_N + p.split.hyd_rear_N);
    TEST_ASSERT_FALSE(p.split.above_curve_i);
}

static void test_strategy_plan_efficiency_q_below_curve_i_applied(void)
{
    strategy_plan_t p;
    fill_q_map(6554); /* q = 0.2 from 2000 N */
    /* z = 0.2, F = 2726 N: rear = floor(2726 x 0.2) = 545 N, front 2181 <= 2547 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 6554, 2726, 12000, 5000, 5000, &p));
    TEST_ASSERT_EQUAL_INT32(545, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(2181, p.split.reg_front_N);
}

static void test_strategy_plan_efficiency_tiny_q_front_guard_r13h(void)
{
    strategy_plan_t p;
    fill_q_map(1638); /* q = 0.05: rear 136 N, front 2590 N > 2547 N allowed */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 6554, 2726, 12000, 5000, 5000, &p));
    TEST_ASSERT_EQUAL_INT32(179, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(2547, p.split.reg_front_N);
}

static void test_strategy_rear_r13h_max_N_curve_i_limit_returns_zero(void)
{
    cal.rear_limit = CALIB_REAR_LIMIT_CURVE_I;
    TEST_ASSERT_EQUAL_INT32(0, strategy_rear_r13h_max_N(&cal, 1638));
}

static void test_strategy_rear_r13h_max_N_low_z_uses_k_min(void)
{
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    /* z = 0.05: k = 0.20; F_z2 = G (1 - s) = 13633 x (32768 - 16753) / 32768;
     * 13633 x 6554 x 16015 >> 30 = 1332 on the line, less the 1 % design
     * margin rounded up (14 N): 1318 */
    TEST_ASSERT_EQUAL_INT32(1332 - 14, strategy_rear_r13h_max_N(&cal, 1638));
    /* z = 0.10: 1 - s = 32768 - 17121 = 15647: 13633 x 6554 x 15647 >> 30 = 1302, less 14 */
    TEST_ASSERT_EQUAL_INT32(1302 - 14, strategy_rear_r13h_max_N(&cal, 3277));
}

static void test_strategy_rear_r13h_max_N_order_band_returns_zero(void)
{
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    /* The allowance ends at the calibration's r13h_z_end (0.145)... */
    TEST_ASSERT_EQUAL_INT32(0, strategy_rear_r13h_max_N(&cal, (int32_t)cal.r13h_z_end_q15));
    TEST_ASSERT_NOT_EQUAL_INT32(0, strategy_rear_r13h_max_N(&cal, (int32_t)cal.r13h_z_end_q15 - 1));
    /* ... and from z = 0.15 R13-H wants the front to lock first: curve I
     * only, whatever the calibration says. */
    cal.r13h_z_end_q15 = 4916u;
    TEST_ASSERT_EQUAL_INT32(0, strategy_rear_r13h_max_N(&cal, 4915));
    TEST_ASSERT_NOT_EQUAL_INT32(0, strategy_rear_r13h_max_N(&cal, 4914));
}

/* Above the line's knee (z 0.10) the part above curve I tapers linearly to
 * nothing at r13h_z_end: continuous there (no cliff for a strength that
 * moves a little), and halfway it is half. */
static void test_strategy_rear_r13h_max_N_above_knee_tapers_to_curve_i(void)
{
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    const int32_t z_end = (int32_t)cal.r13h_z_end_q15;
    const int32_t z_mid = (3277 + z_end) / 2;
    /* curve I's rear force at z: G z (1 - s(z)) */
    const int32_t ci_end = (int32_t)(((int64_t)cal.weight_N * (z_end - 1) *
                                      (FXP_Q15_ONE - distrib_curve_i_front_share_q15(&cal, z_end - 1))) >> 30);
    TEST_ASSERT_INT32_WITHIN(2, ci_end, strategy_rear_r13h_max_N(&cal, z_end - 1));
    const int32_t ci_mid = (int32_t)(((int64_t)cal.weight_N * z_mid *
                                      (FXP_Q15_ONE - distrib_curve_i_front_share_q15(&cal, z_mid))) >> 30);
    /* the planned line at z_mid, as test_strategy_rear_r13h_max_N_low_z_uses_k_min computes it */
    const int64_t k = 6554 + ((int64_t)(z_mid - 3277) * FXP_Q15_ONE) / cal.r13h_k_coeff_q15;
    const int32_t line = (int32_t)(((int64_t)cal.weight_N * k *
                                    (FXP_Q15_ONE - distrib_curve_i_front_share_q15(&cal, z_mid))) >> 30);
    const int32_t planned = line - (line * 10 + 999) / 1000;
    const int32_t got = strategy_rear_r13h_max_N(&cal, z_mid);
    TEST_ASSERT_TRUE(planned > ci_mid);
    TEST_ASSERT_INT32_WITHIN(2, ci_mid + (planned - ci_mid) / 2, got);
    /* no cliff anywhere up to the end: one Q15 step of z moves it by less
     * than 1 % of what the line allows above curve I at z_mid (the cliff
     * this replaces moved it by all of it) */
    const int32_t step_max = (planned - ci_mid) / 100;
    for (int32_t z = 3277; z + 1 < z_end; z++) {
        const int32_t d = strategy_rear_r13h_max_N(&cal, z + 1) - strategy_rear_r13h_max_N(&cal, z);
        TEST_ASSERT_TRUE(d <= step_max && d >= -step_max);
    }
}

static void test_strategy_plan_efficiency_r13h_q_above_curve_i_applied(void)
{
    strategy_plan_t p;
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    /* As the clamped case: z = 0.1, F = 1363 N, q = 0.637 -> 868 N rear,
     * now inside the R13-H rear allowance of 1288 N (above curve I's 650 N). */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 3277, 1363, 12000, 5000, 5000, &p));
    TEST_ASSERT_EQUAL_INT32(868, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(495, p.split.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(0, p.split.hyd_front_N + p.split.hyd_rear_N);
    TEST_ASSERT_TRUE(p.split.above_curve_i);
}

static void test_strategy_plan_efficiency_r13h_q_one_rear_alone(void)
{
    strategy_plan_t p;
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    /* z = 0.05, F = 681 N, q = 1.0 (map up to 1000 N): Yang 2020 eq. 31, rear alone. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 1638, 681, 12000, 5000, 5000, &p));
    TEST_ASSERT_EQUAL_INT32(681, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(0, p.split.reg_front_N);
}

static void test_strategy_plan_efficiency_r13h_rear_beyond_allowance_capped(void)
{
    strategy_plan_t p;
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    /* z = 0.10, F = 1363 N with q = 1.0 everywhere: rear capped at the allowance, 1288 N, front 75 N. */
    fill_q_map(32768);
    for (int i = 0; i < CALIB_Q_POINTS; i++) {
        cal.eff_q_rear_q15[i] = 32768;
    }
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 3277, 1363, 12000, 5000, 5000, &p));
    TEST_ASSERT_EQUAL_INT32(1288, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(75, p.split.reg_front_N);
}

static void test_brake_ctrl_init_unknown_rear_limit_rejected(void)
{
    static brake_ctrl_t ctrl;
    cal.rear_limit = 2u;
    TEST_ASSERT_NOT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&ctrl, &cal));
    cal.rear_limit = CALIB_REAR_LIMIT_R13H;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&ctrl, &cal));
}

static void test_strategy_plan_efficiency_front_short_moves_to_rear_then_hydraulic(void)
{
    strategy_plan_t p;
    /* z = 0.1, F = 1363: planned 713 / 650; front gives 500, the rear takes
     * nothing more (at curve I), 213 N hydraulic at beta_b 0.75:
     * rear floor(213 x 0.25) = 53, front 160 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 3277, 1363, 12000, 500, 5000, &p));
    TEST_ASSERT_EQUAL_INT32(500, p.split.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(650, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(160, p.split.hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(53, p.split.hyd_rear_N);
    TEST_ASSERT_EQUAL_INT32(1363, total(&p.split));
}

static void test_strategy_plan_efficiency_rear_short_moves_to_front(void)
{
    strategy_plan_t p;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 3277, 1363, 12000, 5000, 300, &p));
    TEST_ASSERT_EQUAL_INT32(300, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(1063, p.split.reg_front_N); /* 713 + 350 <= front max 1424 */
    TEST_ASSERT_EQUAL_INT32(0, p.split.hyd_front_N + p.split.hyd_rear_N);
}

static void test_strategy_plan_efficiency_independent_hydraulic_front_only(void)
{
    strategy_plan_t p;
    cal.hyd_mode = CALIB_HYD_INDEPENDENT;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 3277, 1363, 12000, 500, 5000, &p));
    TEST_ASSERT_EQUAL_INT32(213, p.split.hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(0, p.split.hyd_rear_N);
    TEST_ASSERT_EQUAL_INT32(0, p.hyd_rear_share_q15);
}

static void test_strategy_plan_efficiency_fade_band_halves_regen(void)
{
    strategy_plan_t p;
    cal.hyd_mode = CALIB_HYD_INDEPENDENT;
    /* z = 0.6: fade 0.5 -> availability 1000 / 1000 of 2000 / 2000;
     * F = 8180, s(0.6) = 20808: F_RI = floor(8180 x 11960 / 32768) = 2985 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 19661, 8180, 12000, 2000, 2000, &p));
    TEST_ASSERT_EQUAL_INT32(1000, p.split.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(1000, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(8180 - 2985 - 1000, p.split.hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(2985 - 1000, p.split.hyd_rear_N);
    /* 1985 / 6180 of the hydraulics on the rear: 1985 x 32768 / 6180 = 10524.99, floored: 10524 */
    TEST_ASSERT_EQUAL_INT32(10524, p.hyd_rear_share_q15);
}

static void test_strategy_plan_curve_i_equals_distrib_split(void)
{
    strategy_plan_t p;
    distrib_t d;
    cal.strategy = CALIB_STRATEGY_CURVE_I;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 11469, 4771, 12000, 1500, 3000, &p));
    (void)distrib_split(4771, distrib_curve_i_front_share_q15(&cal, 11469), 1500, 3000, cal.beta_b_q15, &d);
    assert_same_split(&d, &p.split);
    TEST_ASSERT_EQUAL_INT32(32768 - 24576, p.hyd_rear_share_q15);
}

static void test_strategy_plan_ideal_fixed_hydraulics_equals_curve_i(void)
{
    strategy_plan_t a;
    strategy_plan_t b;
    cal.strategy = CALIB_STRATEGY_IDEAL_MOTOR_FIRST;
    (void)strategy_plan(&cal, 11469, 4771, 12000, 1500, 3000, &a);
    cal.strategy = CALIB_STRATEGY_CURVE_I;
    (void)strategy_plan(&cal, 11469, 4771, 12000, 1500, 3000, &b);
    assert_same_split(&b.split, &a.split);
}

static void test_strategy_plan_ideal_independent_rear_motor_fills_curve_i(void)
{
    strategy_plan_t p;
    cal.strategy = CALIB_STRATEGY_IDEAL_MOTOR_FIRST;
    cal.hyd_mode = CALIB_HYD_INDEPENDENT;
    /* z = 0.35, F = 4771, s = 18964: F_RI = floor(4771 x 13804 / 32768) = 2009 */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, strategy_plan(&cal, 11469, 4771, 12000, 1500, 3000, &p));
    TEST_ASSERT_EQUAL_INT32(2009, p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(1500, p.split.reg_front_N);
    TEST_ASSERT_EQUAL_INT32(4771 - 2009 - 1500, p.split.hyd_front_N);
    TEST_ASSERT_EQUAL_INT32(0, p.split.hyd_rear_N);
}

static void test_strategy_plan_unknown_strategy_point_c(void)
{
    strategy_plan_t p;
    cal.strategy = 9u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_STRATEGY, strategy_plan(&cal, 3277, 1363, 12000, 5000, 5000, &p));
    TEST_ASSERT_EQUAL_INT32(0, p.split.reg_front_N + p.split.reg_rear_N);
    TEST_ASSERT_EQUAL_INT32(1363, total(&p.split));
}

static void test_strategy_plan_null_returns_err_null(void)
{
    strategy_plan_t p;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, strategy_plan(NULL, 0, 0, 0, 0, 0, &p));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, strategy_plan(&cal, 0, 0, 0, 0, 0, NULL));
}

static void test_brake_ctrl_init_efficiency_bad_map_rejected(void)
{
    brake_ctrl_t st;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &cal));
    cal.eff_q_force_N[3] = cal.eff_q_force_N[2];
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, brake_ctrl_init(&st, &cal));
    setUp();
    cal.eff_q_rear_q15[5] = 40000;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, brake_ctrl_init(&st, &cal));
    setUp();
    cal.eff_z_fade_q15 = cal.eff_z_split_q15;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, brake_ctrl_init(&st, &cal));
}

static void test_brake_ctrl_init_curve_i_ignores_empty_map(void)
{
    brake_ctrl_t st;
    brake_calib_t plain = calib_fixture_ma2020();
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, brake_ctrl_init(&st, &plain));
    plain.strategy = CALIB_STRATEGY_EFFICIENCY;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, brake_ctrl_init(&st, &plain));
}

static brake_tick_t plan_tick(uint8_t mode)
{
    brake_tick_t t = {0};
    t.mode = mode;
    t.dem.z_q15 = 6554;
    t.dem.force_N = 2727;
    t.v_est_mmps = 15000;
    t.lim.torque_front_mNm = 95500;
    t.lim.torque_rear_mNm = 95500;
    t.lim.force_front_N = 1900;
    t.lim.force_rear_N = 1900;
    return t;
}

static void test_strategy_tick_normal_gives_regen_targets(void)
{
    brake_tick_t t = plan_tick(BRAKE_MODE_NORMAL);
    strategy_tick(&cal, &t);
    TEST_ASSERT_TRUE(t.target_front_mNm > 0);
    TEST_ASSERT_TRUE(t.target_rear_mNm > 0);
    TEST_ASSERT_TRUE(t.target_front_mNm <= t.lim.torque_front_mNm);
}

static void test_strategy_tick_safe_state_gives_point_c(void)
{
    brake_tick_t t = plan_tick(BRAKE_MODE_NORMAL);
    t.safe_state = true;
    strategy_tick(&cal, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.target_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, t.target_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(FXP_Q15_ONE - CALIB_FIXTURE_BETA_B_q15, t.hyd_rear_share_q15);
}

static void test_strategy_tick_emergency_independent_gives_curve_i_share(void)
{
    cal.hyd_mode = CALIB_HYD_INDEPENDENT;
    brake_tick_t t = plan_tick(BRAKE_MODE_EMERGENCY);
    strategy_tick(&cal, &t);
    TEST_ASSERT_EQUAL_INT32(0, t.target_front_mNm);
    TEST_ASSERT_EQUAL_INT32(FXP_Q15_ONE - distrib_curve_i_front_share_q15(&cal, 6554), t.hyd_rear_share_q15);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_strategy_fade_q15_band_linear_to_zero);
    RUN_TEST(test_strategy_front_max_N_low_z_uses_k_min);
    RUN_TEST(test_strategy_front_max_N_z020_follows_r13h_line);
    RUN_TEST(test_strategy_q_rear_q15_between_nodes_interpolates);
    RUN_TEST(test_strategy_ideal_motor_first_front_short_hydraulic_on_front);
    RUN_TEST(test_strategy_ideal_motor_first_rear_short_hydraulic_on_rear);
    RUN_TEST(test_strategy_plan_efficiency_q_above_curve_i_clamped_to_curve_i);
    RUN_TEST(test_strategy_plan_efficiency_q_below_curve_i_applied);
    RUN_TEST(test_strategy_plan_efficiency_tiny_q_front_guard_r13h);
    RUN_TEST(test_strategy_rear_r13h_max_N_curve_i_limit_returns_zero);
    RUN_TEST(test_strategy_rear_r13h_max_N_low_z_uses_k_min);
    RUN_TEST(test_strategy_rear_r13h_max_N_order_band_returns_zero);
    RUN_TEST(test_strategy_rear_r13h_max_N_above_knee_tapers_to_curve_i);
    RUN_TEST(test_strategy_plan_efficiency_r13h_q_above_curve_i_applied);
    RUN_TEST(test_strategy_plan_efficiency_r13h_q_one_rear_alone);
    RUN_TEST(test_strategy_plan_efficiency_r13h_rear_beyond_allowance_capped);
    RUN_TEST(test_brake_ctrl_init_unknown_rear_limit_rejected);
    RUN_TEST(test_strategy_plan_efficiency_front_short_moves_to_rear_then_hydraulic);
    RUN_TEST(test_strategy_plan_efficiency_rear_short_moves_to_front);
    RUN_TEST(test_strategy_plan_efficiency_independent_hydraulic_front_only);
    RUN_TEST(test_strategy_plan_efficiency_fade_band_halves_regen);
    RUN_TEST(test_strategy_plan_curve_i_equals_distrib_split);
    RUN_TEST(test_strategy_plan_ideal_fixed_hydraulics_equals_curve_i);
    RUN_TEST(test_strategy_plan_ideal_independent_rear_motor_fills_curve_i);
    RUN_TEST(test_strategy_plan_unknown_strategy_point_c);
    RUN_TEST(test_strategy_plan_null_returns_err_null);
    RUN_TEST(test_brake_ctrl_init_efficiency_bad_map_rejected);
    RUN_TEST(test_brake_ctrl_init_curve_i_ignores_empty_map);
    RUN_TEST(test_strategy_tick_normal_gives_regen_targets);
    RUN_TEST(test_strategy_tick_safe_state_gives_point_c);
    RUN_TEST(test_strategy_tick_emergency_independent_gives_curve_i_share);
    return UNITY_END();
}
