"""Field values of a calibration source: derive() turns a loaded Source
(brakecal.source) into the value of every brake_calib_t and plant_params_t
field (physical units for the plant, integer engineering units / Q15 for the
controller), with the source key each value is blamed on.

It sits above brakecal.source and brakecal.motors (the optimal-split table
needs the motor models), so neither of them imports it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .motors import cvt_of, q_map
from .source import (Source, curve_i_front_share, demand_z, envelope_torque_Nm, hyd_gain_rear_N_per_kPa,
                     motor_loss_params, optimal_slip, q15, slip_at_adhesion_share, to_fixed)

@dataclass
class Value:
    value: Any          # int / float / str / list, or an Enum
    key: str            # source key to blame when the value does not fit


@dataclass(frozen=True)
class Enum:
    macro: str          # printed in C files
    number: int         # printed in images


CALIB_ENUMS = {
    ("demand_source", "mcp"): Enum("CALIB_DEMAND_SRC_MCP", 0),
    ("demand_source", "pedal"): Enum("CALIB_DEMAND_SRC_PEDAL", 1),
    ("strategy", "curve_i"): Enum("CALIB_STRATEGY_CURVE_I", 0),
    ("strategy", "efficiency"): Enum("CALIB_STRATEGY_EFFICIENCY", 1),
    ("strategy", "ideal_motor_first"): Enum("CALIB_STRATEGY_IDEAL_MOTOR_FIRST", 2),
    ("hyd_mode", "fixed"): Enum("CALIB_HYD_FIXED", 0),
    ("hyd_mode", "independent"): Enum("CALIB_HYD_INDEPENDENT", 1),
    ("hyd_feedback", "none"): Enum("CALIB_HYD_FEEDBACK_NONE", 0),
    ("hyd_feedback", "circuit"): Enum("CALIB_HYD_FEEDBACK_CIRCUIT", 1),
    ("rear_limit", "curve_i"): Enum("CALIB_REAR_LIMIT_CURVE_I", 0),
    ("rear_limit", "r13h"): Enum("CALIB_REAR_LIMIT_R13H", 1),
}
PLANT_ENUMS = {
    ("hyd_mode", "fixed"): Enum("PLANT_HYD_FIXED", 0),
    ("hyd_mode", "independent"): Enum("PLANT_HYD_INDEPENDENT", 1),
    ("hyd_feedback", "none"): Enum("PLANT_HYD_FEEDBACK_NONE", 0),
    ("hyd_feedback", "circuit"): Enum("PLANT_HYD_FEEDBACK_CIRCUIT", 1),
    ("loss", "empirical"): Enum("PLANT_LOSS_EMPIRICAL", 0),
    ("loss", "pmsm"): Enum("PLANT_LOSS_PMSM", 1),
}


def regen_eff_front(s: Source) -> float:
    """The front path's efficiency in regen as the controller models it: the gear's, times a CVT's at the
    ratio it brakes at (eff_peak - drop ln(i)^2, as the plant has it; its load-independent drag is left
    out: a force the controller does not command)."""
    eff = s["drivetrain.gear_eff"]
    return eff * cvt_of(s).ratio_eff(s["cvt.ratio_braking"]) if s.has("cvt") else eff


def derive(s: Source) -> tuple[dict[str, Value], dict[str, Value]]:
    """Values of every brake_calib_t and plant_params_t field."""
    g = s["environment.gravity_mps2"]
    env_rpm = s["motor.env_speed_rpm"]
    env_Nm = [envelope_torque_Nm(s, n) for n in env_rpm]
    rear_sec = "motor_rear" if s.has("motor_rear") else "motor"
    env_rear_Nm = [envelope_torque_Nm(s, n, rear_sec) for n in env_rpm]
    k_cu, k_fe, k_mech = motor_loss_params(s)
    zs = s["controller.curve_i_z"]
    V = Value

    def zmap(kind: str, unit: str) -> list[int]:
        zero, full = s[f"driver.{kind}_zero_{unit}"], s[f"driver.{kind}_full_{unit}"]
        return [q15(demand_z(zero, full, x)) for x in s[f"driver.{kind}_breakpoints_{unit}"]]

    calib = {
        # The header: magic, layout version and length are set by
        # brakecal.crc.seal from firmware/brake_calib.h.
        "magic": V(0, "vehicle.name"),
        "layout_version": V(0, "vehicle.name"),
        "length_bytes": V(0, "vehicle.name"),
        "name": V(s.name, "vehicle.name"),
        "source_hash": V(int(s.sha256[:8], 16), "vehicle.name"),
        "tick_us": V(s["controller.tick_us"], "controller.tick_us"),
        "weight_N": V(to_fixed(s["vehicle.mass_test_kg"] * g, 1), "vehicle.mass_test_kg"),
        "wheel_radius_um": V(to_fixed(s["tyre.radius_dynamic_m"], 1e6), "tyre.radius_dynamic_m"),
        "gear_ratio_front_milli": V(to_fixed(s["drivetrain.gear_ratio_front"], 1000), "drivetrain.gear_ratio_front"),
        "gear_ratio_rear_milli": V(to_fixed(s["drivetrain.gear_ratio_rear"], 1000), "drivetrain.gear_ratio_rear"),
        "gear_eff_q15": V(q15(s["drivetrain.gear_eff"]), "drivetrain.gear_eff"),
        "regen_eff_front_q15": V(q15(regen_eff_front(s)), "cvt.ratio_braking" if s.has("cvt") else "drivetrain.gear_eff"),
        "curve_i_z_q15": V([q15(z) for z in zs], "controller.curve_i_z"),
        "curve_i_front_share_q15": V([q15(curve_i_front_share(s, z)) for z in zs], "controller.curve_i_z"),
        "demand_source": V(CALIB_ENUMS[("demand_source", s["driver.demand_source"])], "driver.demand_source"),
        "demand_mcp_kPa": V(list(s["driver.mcp_breakpoints_kPa"]), "driver.mcp_breakpoints_kPa"),
        "demand_mcp_z_q15": V(zmap("mcp", "kPa"), "driver.mcp_breakpoints_kPa"),
        "demand_pedal_permille": V(list(s["driver.pedal_breakpoints_permille"]), "driver.pedal_breakpoints_permille"),
        "demand_pedal_z_q15": V(zmap("pedal", "permille"), "driver.pedal_breakpoints_permille"),
        "z_emergency_on_q15": V(q15(s["controller.z_emergency_on"]), "controller.z_emergency_on"),
        "z_emergency_off_q15": V(q15(s["controller.z_emergency_off"]), "controller.z_emergency_off"),
        "env_speed_rpm": V(list(env_rpm), "motor.env_speed_rpm"),
        "env_torque_front_mNm": V([to_fixed(t, 1000) for t in env_Nm], "motor.torque_peak_Nm"),
        "env_torque_rear_mNm": V([to_fixed(t, 1000) for t in env_rear_Nm], f"{rear_sec}.torque_peak_Nm"),
        "regen_cutoff_rpm": V(s["controller.regen_cutoff_rpm"], "controller.regen_cutoff_rpm"),
        "regen_fade_start_rpm": V(s["controller.regen_fade_start_rpm"], "controller.regen_fade_start_rpm"),
        "regen_torque_rate_mNm_per_s": V(to_fixed(s["controller.regen_torque_rate_Nm_per_s"], 1000), "controller.regen_torque_rate_Nm_per_s"),
        "regen_chain_eff_q15": V(q15(s["controller.regen_chain_eff"]), "controller.regen_chain_eff"),
        "hyd_mode": V(CALIB_ENUMS[("hyd_mode", s["hydraulic.mode"])], "hydraulic.mode"),
        "hyd_feedback": V(CALIB_ENUMS[("hyd_feedback", s["hydraulic.pressure_feedback"])], "hydraulic.pressure_feedback"),
        "beta_b_q15": V(q15(s["hydraulic.beta_b"]), "hydraulic.beta_b"),
        "hyd_gain_front_mN_per_kPa": V(to_fixed(s["hydraulic.gain_front_N_per_kPa"], 1000), "hydraulic.gain_front_N_per_kPa"),
        "hyd_gain_rear_mN_per_kPa": V(to_fixed(hyd_gain_rear_N_per_kPa(s), 1000), "hydraulic.gain_front_N_per_kPa"),
        "hyd_pressure_max_kPa": V(to_fixed(s["hydraulic.pressure_max_kPa"], 1), "hydraulic.pressure_max_kPa"),
        "hyd_pressure_rate_kPa_per_s": V(to_fixed(s["hydraulic.rate_kPa_per_s"], 1), "hydraulic.rate_kPa_per_s"),
        "strategy": V(CALIB_ENUMS[("strategy", s["controller.strategy"])], "controller.strategy"),
        "eff_q_speed_mmps": V([to_fixed(x, 1000) for x in s["controller.eff_q_speed_mps"]], "controller.eff_q_speed_mps"),
        "eff_q_force_N": V([to_fixed(x, 1) for x in s["controller.eff_q_force_N"]], "controller.eff_q_force_N"),
        "eff_q_rear_q15": V([q15(q) for row in q_map(s) for q in row], "controller.eff_q_force_N"),
        "eff_z_split_q15": V(q15(s["controller.eff_z_split"]), "controller.eff_z_split"),
        "eff_z_fade_q15": V(q15(s["controller.eff_z_fade"]), "controller.eff_z_fade"),
        "r13h_k_coeff_q15": V(q15(s["controller.r13h_k_coeff"]), "controller.r13h_k_coeff"),
        "rear_limit": V(CALIB_ENUMS[("rear_limit", s["controller.rear_limit"])], "controller.rear_limit"),
        "r13h_z_end_q15": V(q15(s["controller.r13h_z_end"]), "controller.r13h_z_end"),
        "stab_slip_margin_q15": V(q15(s["controller.stab_slip_margin"]), "controller.stab_slip_margin"),
        "stab_slip_low_mu_q15": V(q15(slip_at_adhesion_share(s, s["controller.stab_adhesion_share"])),
                                  "controller.stab_adhesion_share"),
        "abs_slip_target_q15": V(q15(optimal_slip(s)), "tyre.mf_B"),
        "abs_slip_on_q15": V(q15(s["abs.slip_on"]), "abs.slip_on"),
        "abs_slip_band_q15": V(q15(s["abs.slip_band"]), "abs.slip_band"),
        "abs_dump_rate_kPa_per_s": V(to_fixed(s["abs.dump_rate_kPa_per_s"], 1), "abs.dump_rate_kPa_per_s"),
        "abs_build_rate_kPa_per_s": V(to_fixed(s["abs.build_rate_kPa_per_s"], 1), "abs.build_rate_kPa_per_s"),
        "abs_speed_min_mmps": V(to_fixed(s["abs.speed_min_mps"], 1000), "abs.speed_min_mps"),
        "abs_decel_max_mmps2": V(to_fixed(s["abs.decel_max_mps2"], 1000), "abs.decel_max_mps2"),
        "abs_predict_us": V(to_fixed(s["abs.predict_s"], 1e6), "abs.predict_s"),
        "hyd_tau_us": V(to_fixed(s["hydraulic.tau_s"], 1e6), "hydraulic.tau_s"),
        "motor_tau_us": V(to_fixed(s["motor.tau_s"], 1e6), "motor.tau_s"),
        "lamp_on_decel_mmps2": V(to_fixed(s["controller.lamp_on_decel_mps2"], 1000), "controller.lamp_on_decel_mps2"),
        "lamp_off_decel_mmps2": V(to_fixed(s["controller.lamp_off_decel_mps2"], 1000), "controller.lamp_off_decel_mps2"),
        "hyd_lag_comp_us": V(to_fixed(s["controller.hyd_lag_comp_s"], 1000000), "controller.hyd_lag_comp_s"),
        "demand_hold_us": V(to_fixed(s["controller.demand_hold_s"], 1000000), "controller.demand_hold_s"),
    }
    plant = {
        "name": V(s.name, "vehicle.name"),
        "mass_kg": V(s["vehicle.mass_test_kg"], "vehicle.mass_test_kg"),
        "wheelbase_m": V(s["vehicle.wheelbase_m"], "vehicle.wheelbase_m"),
        "cg_to_front_m": V(s["vehicle.cg_to_front_m"], "vehicle.cg_to_front_m"),
        "cg_to_rear_m": V(s["vehicle.cg_to_rear_m"], "vehicle.cg_to_rear_m"),
        "cg_height_m": V(s["vehicle.cg_height_m"], "vehicle.cg_height_m"),
        "track_front_m": V(s["vehicle.track_front_m"], "vehicle.track_front_m"),
        "track_rear_m": V(s["vehicle.track_rear_m"], "vehicle.track_rear_m"),
        "frontal_area_m2": V(s["vehicle.frontal_area_m2"], "vehicle.frontal_area_m2"),
        "drag_coeff": V(s["vehicle.drag_coeff"], "vehicle.drag_coeff"),
        "air_density_kgpm3": V(s["environment.air_density_kgpm3"], "environment.air_density_kgpm3"),
        "rolling_coeff": V(s["vehicle.rolling_coeff"], "vehicle.rolling_coeff"),
        "gravity_mps2": V(g, "environment.gravity_mps2"),
        "wheel_radius_m": V(s["tyre.radius_dynamic_m"], "tyre.radius_dynamic_m"),
        "wheel_inertia_kgm2": V(s["tyre.wheel_inertia_kgm2"], "tyre.wheel_inertia_kgm2"),
        "tyre_B": V(s["tyre.mf_B"], "tyre.mf_B"),
        "tyre_C": V(s["tyre.mf_C"], "tyre.mf_C"),
        "tyre_E": V(s["tyre.mf_E"], "tyre.mf_E"),
        "tyre_fz_nominal_N": V(s["tyre.fz_nominal_N"], "tyre.fz_nominal_N"),
        "tyre_mu_load_slope": V(s["tyre.mf_pDx2"] / s["tyre.mf_pDx1"], "tyre.mf_pDx2"),
        "tyre_k_load_slope": V(s["tyre.mf_pKx2"] / s["tyre.mf_pKx1"], "tyre.mf_pKx2"),
        "tyre_k_load_exp": V(s["tyre.mf_pKx3"], "tyre.mf_pKx3"),
        "tyre_relax_length_m": V(s["tyre.mf_pTx1"] * s["tyre.radius_unloaded_m"], "tyre.mf_pTx1"),
        "tyre_relax_load_slope": V(s["tyre.mf_pTx2"] / s["tyre.mf_pTx1"], "tyre.mf_pTx2"),
        "tyre_relax_load_exp": V(s["tyre.mf_pTx3"], "tyre.mf_pTx3"),
        "tyre_wet_B": V(s["tyre.wet_mf_B"], "tyre.wet_mf_B"),
        "tyre_wet_C": V(s["tyre.wet_mf_C"], "tyre.wet_mf_C"),
        "tyre_wet_E": V(s["tyre.wet_mf_E"], "tyre.wet_mf_E"),
        "tyre_wet_mu": V(s["tyre.wet_mu"], "tyre.wet_mu"),
        "tyre_snow_B": V(s["tyre.snow_mf_B"], "tyre.snow_mf_B"),
        "tyre_snow_C": V(s["tyre.snow_mf_C"], "tyre.snow_mf_C"),
        "tyre_snow_E": V(s["tyre.snow_mf_E"], "tyre.snow_mf_E"),
        "tyre_snow_mu": V(s["tyre.snow_mu"], "tyre.snow_mu"),
        "gear_ratio_front": V(s["drivetrain.gear_ratio_front"], "drivetrain.gear_ratio_front"),
        "gear_ratio_rear": V(s["drivetrain.gear_ratio_rear"], "drivetrain.gear_ratio_rear"),
        "gear_eff": V(s["drivetrain.gear_eff"], "drivetrain.gear_eff"),
        "motor_inertia_kgm2": V(s["motor.inertia_kgm2"], "motor.inertia_kgm2"),
        "motor_tau_s": V(s["motor.tau_s"], "motor.tau_s"),
        "env_speed_rpm": V([float(n) for n in env_rpm], "motor.env_speed_rpm"),
        "env_torque_front_Nm": V(env_Nm, "motor.torque_peak_Nm"),
        "env_torque_rear_Nm": V(env_rear_Nm, f"{rear_sec}.torque_peak_Nm"),
        "motor_k_cu_W_per_Nm2": V(k_cu, "motor.eff_rated"),
        "motor_k_fe_W_per_radps15": V(k_fe, "motor.eff_rated"),
        "motor_k_mech_W_per_radps": V(k_mech, "motor.eff_rated"),
        "inverter_k_sw_W_per_A": V(s["inverter.k_sw_W_per_A"], "inverter.k_sw_W_per_A"),
        "inverter_k_cond_W_per_A2": V(s["inverter.k_cond_W_per_A2"], "inverter.k_cond_W_per_A2"),
        "inverter_regen_current_max_A": V(s["inverter.regen_current_max_A"], "inverter.regen_current_max_A"),
        "hyd_mode": V(PLANT_ENUMS[("hyd_mode", s["hydraulic.mode"])], "hydraulic.mode"),
        "hyd_feedback": V(PLANT_ENUMS[("hyd_feedback", s["hydraulic.pressure_feedback"])], "hydraulic.pressure_feedback"),
        "hyd_gain_front_N_per_kPa": V(s["hydraulic.gain_front_N_per_kPa"], "hydraulic.gain_front_N_per_kPa"),
        "hyd_gain_rear_N_per_kPa": V(hyd_gain_rear_N_per_kPa(s), "hydraulic.gain_front_N_per_kPa"),
        "hyd_tau_s": V(s["hydraulic.tau_s"], "hydraulic.tau_s"),
        "hyd_rate_kPa_per_s": V(s["hydraulic.rate_kPa_per_s"], "hydraulic.rate_kPa_per_s"),
        "hyd_pressure_max_kPa": V(s["hydraulic.pressure_max_kPa"], "hydraulic.pressure_max_kPa"),
        "abs_valve_tau_s": V(s["abs.valve_tau_s"], "abs.valve_tau_s"),
        "abs_valve_apply_rate_kPa_per_s": V(s["hydraulic.abs_valve_apply_rate_kPa_per_s"],
                                            "hydraulic.abs_valve_apply_rate_kPa_per_s"),
        "abs_valve_release_rate_kPa_per_s": V(s["hydraulic.abs_valve_release_rate_kPa_per_s"],
                                              "hydraulic.abs_valve_release_rate_kPa_per_s"),
        "cells_series": V(s["battery.cells_series"], "battery.cells_series"),
        "cells_parallel": V(s["battery.cells_parallel"], "battery.cells_parallel"),
        "cell_capacity_Ah": V(s["battery.cell_capacity_Ah"], "battery.cell_capacity_Ah"),
        "cell_r_charge_ohm": V(s["battery.cell_r_charge_ohm"], "battery.cell_r_charge_ohm"),
        "cell_r_discharge_ohm": V(s["battery.cell_r_discharge_ohm"], "battery.cell_r_discharge_ohm"),
        "cell_v_max": V(s["battery.cell_v_max_V"], "battery.cell_v_max_V"),
        "cell_v_min": V(s["battery.cell_v_min_V"], "battery.cell_v_min_V"),
        "cell_charge_current_max_A": V(s["battery.cell_charge_current_max_A"], "battery.cell_charge_current_max_A"),
        "cell_ocv_V": V(list(s["battery.cell_ocv_V"]), "battery.cell_ocv_V"),
        "cell_v_charge_max": V(s["battery.cell_v_charge_max_V"], "battery.cell_v_charge_max_V"),
        "charge_taper_soc": V(s["battery.charge_taper_soc"], "battery.charge_taper_soc"),
        "charge_full_soc": V(s["battery.charge_full_soc"], "battery.charge_full_soc"),
        "charge_temp_min_C": V(s["battery.charge_temp_min_C"], "battery.charge_temp_min_C"),
        "charge_temp_full_C": V(s["battery.charge_temp_full_C"], "battery.charge_temp_full_C"),
        "cell_r_ref_temp_C": V(s["battery.cell_r_ref_temp_C"], "battery.cell_r_ref_temp_C"),
        "cell_r_activation_K": V(s["battery.cell_r_activation_K"], "battery.cell_r_activation_K"),
        "cell_heat_capacity_J_per_K": V(s["battery.cell_heat_capacity_J_per_K"], "battery.cell_heat_capacity_J_per_K"),
        "cell_conductance_W_per_K": V(s["battery.cell_conductance_W_per_K"], "battery.cell_conductance_W_per_K"),
        "coolant_temp_C": V(s["thermal.coolant_temp_C"], "thermal.coolant_temp_C"),
        "motor_heat_capacity_J_per_K": V([s["thermal.motor_front_heat_capacity_J_per_K"],
                                          s["thermal.motor_rear_heat_capacity_J_per_K"]],
                                         "thermal.motor_front_heat_capacity_J_per_K"),
        "motor_thermal_resistance_K_per_W": V([s["thermal.motor_front_thermal_resistance_K_per_W"],
                                               s["thermal.motor_rear_thermal_resistance_K_per_W"]],
                                              "thermal.motor_front_thermal_resistance_K_per_W"),
        "motor_derate_start_C": V(s["thermal.motor_derate_start_C"], "thermal.motor_derate_start_C"),
        "motor_derate_limit_C": V(s["thermal.motor_derate_limit_C"], "thermal.motor_derate_limit_C"),
        "inverter_heat_capacity_J_per_K": V(s["thermal.inverter_heat_capacity_J_per_K"],
                                            "thermal.inverter_heat_capacity_J_per_K"),
        "inverter_thermal_resistance_K_per_W": V(s["thermal.inverter_thermal_resistance_K_per_W"],
                                                 "thermal.inverter_thermal_resistance_K_per_W"),
        "inverter_derate_start_C": V(s["thermal.inverter_derate_start_C"], "thermal.inverter_derate_start_C"),
        "inverter_derate_limit_C": V(s["thermal.inverter_derate_limit_C"], "thermal.inverter_derate_limit_C"),
    }
    plant.update(_plant_pmsm_cvt(s))
    return calib, plant


def _plant_pmsm_cvt(s: Source) -> dict[str, Value]:
    """Plant fields of the optional PMSM loss model and front CVT (zeros and
    the empirical model when the source has no such sections)."""
    V = Value
    out: dict[str, Value] = {}
    pm = s.has("pmsm_front")
    out["motor_loss_model"] = V(PLANT_ENUMS[("loss", "pmsm" if pm else "empirical")],
                                "pmsm_front" if pm else "motor.eff_rated")
    fields = (("pmsm_pole_pairs", "pole_pairs"), ("pmsm_r_c_ohm", "resistance_ohm"),
              ("pmsm_l_H", "inductance_H"), ("pmsm_psi_Wb", "flux_linkage_Wb"),
              ("pmsm_r_f0_ohm", "iron_resistance_base_ohm"),
              ("pmsm_r_f_slope_ohm_per_radps", "iron_resistance_slope_ohm_per_radps"),
              ("pmsm_k_mech_W_per_rpm", "mech_loss_W_per_rpm"))
    for field, key in fields:
        vals = [float(s[f"{sec}.{key}"]) if pm else 0.0 for sec in ("pmsm_front", "pmsm_rear")]
        out[field] = V(vals, f"pmsm_front.{key}" if pm else "motor.eff_rated")
    cv = s.has("cvt")
    for field, key in (("cvt_ratio", "ratio_braking"), ("cvt_eff_peak", "eff_peak"),
                       ("cvt_drop_underdrive", "drop_underdrive"), ("cvt_drop_overdrive", "drop_overdrive"),
                       ("cvt_drag_torque_Nm", "drag_torque_Nm")):
        out[field] = V(s[f"cvt.{key}"] if cv else 0.0, f"cvt.{key}" if cv else "drivetrain.gear_ratio_front")
    return out
