/* SPDX-License-Identifier: MIT */
#include "calib_fixture.h"

#include "calib_check.h"

/* Ma & Sun 2020: G = 13633 N (1391 kg), r = 0.280 m, i = 5.46, beta_b 0.75;
 * motor 95.5 Nm to 2000 rpm, then 20 kW to 3750 rpm, then P = 20 kW * 3750 /
 * n to 5000 rpm (T = P / w, w = n 2 pi / 60); curve I share (1.2 + 0.54 z) /
 * 2.4 = 0.5 + 0.225 z; MCP map z = (p - 100 kPa) / 10000 kPa. */
static const brake_calib_t fixture = {
    .magic = CALIB_MAGIC,
    .layout_version = CALIB_LAYOUT_VERSION,
    .length_bytes = (uint16_t)sizeof(brake_calib_t),
    .name = "ma2020-fixture",
    .source_hash = 0u,
    .tick_us = 5000u,
    .weight_N = CALIB_FIXTURE_WEIGHT_N,
    .wheel_radius_um = CALIB_FIXTURE_RADIUS_um,
    .gear_ratio_front_milli = CALIB_FIXTURE_RATIO_milli,
    .gear_ratio_rear_milli = CALIB_FIXTURE_RATIO_milli,
    .gear_eff_q15 = CALIB_FIXTURE_GEAR_EFF_q15,
    .regen_eff_front_q15 = CALIB_FIXTURE_GEAR_EFF_q15, /* no CVT (tables/ma2020.toml) */
    .curve_i_z_q15 = {0, 1638, 3277, 4915, 6554, 8192, 9830, 11469, 13107, 14746, 16384,
                      18022, 19661, 21299, 22938, 24576, 26214, 27853, 29491, 31130, 32768},
    .curve_i_front_share_q15 = {16384, 16753, 17121, 17490, 17859, 18227, 18596,
                                18964, 19333, 19702, 20070, 20439, 20808, 21176,
                                21545, 21914, 22282, 22651, 23020, 23388, 23757},
    .demand_source = CALIB_DEMAND_SRC_MCP,
    .demand_mcp_kPa = {0, 100, 1100, 2600, 4100, 6100, 8100, 10100},
    .demand_mcp_z_q15 = {0, 0, 3277, 8192, 13107, 19661, 26214, 32768},
    .demand_pedal_permille = {0, 50, 200, 400, 600, 800, 900, 1000},
    .demand_pedal_z_q15 = {0, 0, 3277, 9830, 16384, 22938, 27853, 32768},
    .z_emergency_on_q15 = 22938,  /* 0.70 */
    .z_emergency_off_q15 = 21299, /* 0.65 */
    .env_speed_rpm = {0, 500, 1000, 1500, 2000, 2250, 2500, 2750, 3000, 3250, 3500, 3750,
                      4000, 4250, 4500, 5000},
    .env_torque_front_mNm = {95500, 95500, 95500, 95500, 95500, 84883, 76394, 69449, 63662,
                             58765, 54567, 50930, 44762, 39651, 35368, 28648},
    .env_torque_rear_mNm = {95500, 95500, 95500, 95500, 95500, 84883, 76394, 69449, 63662,
                            58765, 54567, 50930, 44762, 39651, 35368, 28648},
    .regen_cutoff_rpm = 500,
    .regen_fade_start_rpm = 800,
    .regen_torque_rate_mNm_per_s = 300000,
    .regen_chain_eff_q15 = CALIB_FIXTURE_CHAIN_EFF_q15,
    .hyd_mode = CALIB_HYD_FIXED,
    /* No circuit pressures: the monitor's tests and the ECU's feedback test
     * set CALIB_HYD_FEEDBACK_CIRCUIT where they feed pressures. */
    .hyd_feedback = CALIB_HYD_FEEDBACK_NONE,
    .beta_b_q15 = CALIB_FIXTURE_BETA_B_q15,
    .hyd_gain_front_mN_per_kPa = 1270,
    .hyd_gain_rear_mN_per_kPa = 423,
    .hyd_pressure_max_kPa = 16000,
    .hyd_pressure_rate_kPa_per_s = 40000,
    .strategy = CALIB_STRATEGY_CURVE_I,
    .lamp_on_decel_mmps2 = 1000,
    .lamp_off_decel_mmps2 = 700,
    .hyd_lag_comp_us = 30000u,
    .demand_hold_us = 100000u,
    .abs_slip_target_q15 = 5905u,  /* 0.180: optimum of mf_B 10, mf_C 1.9, mf_E 0.97 */
    .r13h_z_end_q15 = 4751u,       /* 0.145 (tables/ma2020.toml) */
    .stab_slip_margin_q15 = 492u,  /* 0.015 (tables/ma2020.toml) */
    .stab_slip_low_mu_q15 = 951u,  /* 0.029: mf_B 10, mf_C 1.9, mf_E 0.97 at half its peak */
    .abs_slip_on_q15 = 6554u,      /* 0.20 */
    .abs_slip_band_q15 = 1311u,    /* 0.04 */
    .abs_dump_rate_kPa_per_s = 100000,
    .abs_build_rate_kPa_per_s = 20000,
    .abs_speed_min_mmps = 1000,
    .abs_decel_max_mmps2 = 12000,
    .abs_predict_us = 20000u,
    .hyd_tau_us = 40000u,
    .motor_tau_us = 10000u,
};

brake_calib_t calib_fixture_ma2020(void)
{
    brake_calib_t c = fixture;
    c.crc32 = calib_check_crc32(&c); /* valid over the copy's bytes (a copy of it may need a reseal) */
    return c;
}
