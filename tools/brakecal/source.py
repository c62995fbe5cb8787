"""Load and validate a calibration source (tables/<name>.toml).

A source is TOML with sections of keys, each an inline table
`{ value = ..., why = "..." }`. load() checks the shape, types and physics
of every value and returns a Source. The physics helpers at the end are the
ones brakecal.fields (which turns a Source into field values) and
tools/quasi_static.py share. This module imports nothing else of brakecal
but errors, so every other module can build on it.
"""

from __future__ import annotations

import hashlib
import math
import re
import tomllib
from dataclasses import dataclass
from decimal import ROUND_HALF_UP, Decimal, localcontext
from pathlib import Path
from typing import Any, Callable

from .errors import CalibError

Q15_ONE = 32768

# --------------------------------------------------------------------------
# Schema: section -> key -> (kind, check, list length or None)
# kinds: "str", "int", "float" (int accepted), "int_list", "float_list".
# List lengths name a header field whose count they must match.
# --------------------------------------------------------------------------

Check = Callable[[Any], "str | None"]


def gt(lo: float) -> Check:
    return lambda v: None if v > lo else f"must be > {lo:g} (got {v!r})"


def ge(lo: float) -> Check:
    return lambda v: None if v >= lo else f"must be >= {lo:g} (got {v!r})"


def between(lo: float, hi: float, unit: str, basis: str) -> Check:
    """A physical range: lo <= v <= hi, the message naming the range and its basis."""
    return lambda v: None if lo <= v <= hi else f"{v!r} outside [{lo:g}, {hi:g}] {unit} ({basis})"


# Physical plausibility of the vehicle (UN ECE R13-H covers M1 and N1:
# N1 ends at 3.5 t maximum mass; no series M1 car is below 400 kg; wheelbases
# run from 1.5 m (city cars) to 4.5 m (long-wheelbase N1 vans)).
MASS_RANGE_kg = between(400.0, 3500.0, "kg", "UN R13-H M1/N1 vehicles")
WHEELBASE_RANGE_m = between(1.5, 4.5, "m", "M1/N1 vehicles")


def open_unit(v: float) -> str | None:
    return None if 0.0 < v < 1.0 else f"must be inside (0, 1) (got {v!r})"


def half_open_unit(v: float) -> str | None:
    return None if 0.0 < v <= 1.0 else f"must be inside (0, 1] (got {v!r})"


def closed_unit(v: float) -> str | None:
    return None if 0.0 <= v <= 1.0 else f"must be inside [0, 1] (got {v!r})"


def ident(v: str) -> str | None:
    if not re.fullmatch(r"[a-z][a-z0-9_]*", v):
        return f"must be a lower-case C identifier (got {v!r})"
    if len(v) > 15:
        return f"must be at most 15 characters (got {len(v)})"
    return None


def one_of(*choices: str) -> Check:
    return lambda v: None if v in choices else f"must be one of {', '.join(choices)} (got {v!r})"


def strictly_increasing(v: list) -> str | None:
    for i in range(1, len(v)):
        if not v[i] > v[i - 1]:
            return f"must be strictly increasing (element {i}: {v[i]!r} after {v[i - 1]!r})"
    return None


def each(check: Check) -> Check:
    def run(v: list) -> str | None:
        for i, x in enumerate(v):
            msg = check(x)
            if msg:
                return f"element {i} {msg}"
        return None
    return run


def all_of(*checks: Check) -> Check:
    def run(v: Any) -> str | None:
        for c in checks:
            msg = c(v)
            if msg:
                return msg
        return None
    return run


POS = gt(0)
MF_LOAD_COEFF = between(-2.0, 2.0, "", "a plausibility bound on an MF 5.2 load-variation coefficient")
NONNEG = ge(0)

SCHEMA: dict[str, dict[str, tuple]] = {
    "vehicle": {
        "name": ("str", ident, None),
        "mass_curb_kg": ("float", MASS_RANGE_kg, None),
        "mass_test_kg": ("float", MASS_RANGE_kg, None),
        "wheelbase_m": ("float", WHEELBASE_RANGE_m, None),
        "cg_to_front_m": ("float", POS, None),
        "cg_to_rear_m": ("float", POS, None),
        "cg_height_m": ("float", POS, None),
        "track_front_m": ("float", POS, None),
        "track_rear_m": ("float", POS, None),
        "frontal_area_m2": ("float", POS, None),
        "drag_coeff": ("float", NONNEG, None),
        "rolling_coeff": ("float", all_of(NONNEG, lambda v: None if v < 0.1 else f"must be < 0.1 (got {v!r})"), None),
    },
    "environment": {
        "gravity_mps2": ("float", between(9.78, 9.84, "m/s^2", "normal gravity on Earth: 9.780 at the equator, 9.832 at the poles"), None),
        "air_density_kgpm3": ("float", NONNEG, None),
    },
    "tyre": {
        "radius_unloaded_m": ("float", POS, None),
        "radius_dynamic_m": ("float", POS, None),
        "wheel_inertia_kgm2": ("float", POS, None),
        "mf_B": ("float", POS, None),
        "mf_C": ("float", POS, None),
        "mf_E": ("float", lambda v: None if v <= 1.0 else f"must be <= 1 (got {v!r})", None),
        "fz_nominal_N": ("float", POS, None),
        "mf_pDx1": ("float", POS, None),
        "mf_pDx2": ("float", MF_LOAD_COEFF, None),
        "mf_pKx1": ("float", POS, None),
        "mf_pKx2": ("float", MF_LOAD_COEFF, None),
        "mf_pKx3": ("float", MF_LOAD_COEFF, None),
        "mf_pTx1": ("float", POS, None),
        "mf_pTx2": ("float", MF_LOAD_COEFF, None),
        "mf_pTx3": ("float", MF_LOAD_COEFF, None),
        "wet_mf_B": ("float", POS, None),
        "wet_mf_C": ("float", gt(1.0), None),
        "wet_mf_E": ("float", lambda v: None if v <= 1.0 else f"must be <= 1 (got {v!r})", None),
        "wet_mu": ("float", between(0.05, 1.5, "", "tyre-road adhesion"), None),
        "snow_mf_B": ("float", POS, None),
        "snow_mf_C": ("float", gt(1.0), None),
        "snow_mf_E": ("float", lambda v: None if v <= 1.0 else f"must be <= 1 (got {v!r})", None),
        "snow_mu": ("float", between(0.05, 1.5, "", "tyre-road adhesion"), None),
    },
    "drivetrain": {
        "gear_ratio_front": ("float", POS, None),
        "gear_ratio_rear": ("float", POS, None),
        "gear_eff": ("float", half_open_unit, None),
    },
    "motor": {
        "voltage_nominal_V": ("float", POS, None),
        "power_rated_W": ("float", POS, None),
        "power_peak_W": ("float", POS, None),
        "speed_rated_rpm": ("float", POS, None),
        "speed_const_power_end_rpm": ("float", POS, None),
        "speed_overspeed_rpm": ("float", POS, None),
        "torque_peak_Nm": ("float", POS, None),
        "torque_rated_Nm": ("float", POS, None),
        "eff_rated": ("float", open_unit, None),
        "loss_share_copper": ("float", closed_unit, None),
        "loss_share_iron": ("float", closed_unit, None),
        "loss_share_mech": ("float", closed_unit, None),
        "inertia_kgm2": ("float", POS, None),
        "tau_s": ("float", POS, None),
        "env_speed_rpm": ("int_list", all_of(each(NONNEG), strictly_increasing), ("calib", "env_speed_rpm")),
    },
    "inverter": {
        "regen_current_max_A": ("float", POS, None),
        "k_sw_W_per_A": ("float", NONNEG, None),
        "k_cond_W_per_A2": ("float", NONNEG, None),
    },
    "hydraulic": {
        "mode": ("str", one_of("fixed", "independent"), None),
        "pressure_feedback": ("str", one_of("none", "circuit"), None),
        "beta_b": ("float", open_unit, None),
        "gain_front_N_per_kPa": ("float", POS, None),
        "tau_s": ("float", POS, None),
        "rate_kPa_per_s": ("float", POS, None),
        "pressure_max_kPa": ("float", POS, None),
        "abs_valve_apply_rate_kPa_per_s": ("float", POS, None),
        "abs_valve_release_rate_kPa_per_s": ("float", POS, None),
    },
    "abs": {
        "slip_on": ("float", lambda v: None if 0.0 < v <= 0.5 else f"must be in (0, 0.5] (got {v!r})", None),
        "slip_band": ("float", lambda v: None if 0.0 <= v < 0.5 else f"must be in [0, 0.5) (got {v!r})", None),
        "dump_rate_kPa_per_s": ("float", POS, None),
        "build_rate_kPa_per_s": ("float", POS, None),
        "speed_min_mps": ("float", NONNEG, None),
        "decel_max_mps2": ("float", POS, None),
        "predict_s": ("float", lambda v: None if 0.0 <= v <= 0.1 else f"must be in [0, 0.1] s (got {v!r})", None),
        "valve_tau_s": ("float", POS, None),
    },
    "battery": {
        "cells_series": ("int", gt(0), None),
        "cells_parallel": ("int", gt(0), None),
        "cell_capacity_Ah": ("float", POS, None),
        "cell_v_nominal_V": ("float", POS, None),
        "cell_v_max_V": ("float", POS, None),
        "cell_v_min_V": ("float", POS, None),
        "cell_r_charge_ohm": ("float", POS, None),
        "cell_r_discharge_ohm": ("float", POS, None),
        "cell_charge_current_max_A": ("float", POS, None),
        "cell_ocv_V": ("float_list", all_of(each(POS), strictly_increasing), ("plant", "cell_ocv_V")),
        "cell_v_charge_max_V": ("float", POS, None),
        "charge_taper_soc": ("float", open_unit, None),
        "charge_full_soc": ("float", half_open_unit, None),
        "charge_temp_min_C": ("float", ge(-40.0), None),
        "charge_temp_full_C": ("float", ge(-40.0), None),
        "cell_r_ref_temp_C": ("float", ge(-40.0), None),
        "cell_r_activation_K": ("float", NONNEG, None),
        "cell_heat_capacity_J_per_K": ("float", POS, None),
        "cell_conductance_W_per_K": ("float", NONNEG, None),
    },
    "thermal": {
        "coolant_temp_C": ("float", ge(-40.0), None),
        "motor_front_heat_capacity_J_per_K": ("float", POS, None),
        "motor_front_thermal_resistance_K_per_W": ("float", POS, None),
        "motor_rear_heat_capacity_J_per_K": ("float", POS, None),
        "motor_rear_thermal_resistance_K_per_W": ("float", POS, None),
        "motor_derate_start_C": ("float", ge(-40.0), None),
        "motor_derate_limit_C": ("float", ge(-40.0), None),
        "inverter_heat_capacity_J_per_K": ("float", POS, None),
        "inverter_thermal_resistance_K_per_W": ("float", POS, None),
        "inverter_derate_start_C": ("float", ge(-40.0), None),
        "inverter_derate_limit_C": ("float", ge(-40.0), None),
    },
    "controller": {
        "tick_us": ("int", gt(0), None),
        "strategy": ("str", one_of("curve_i", "efficiency", "ideal_motor_first"), None),
        "eff_z_split": ("float", open_unit, None),
        "eff_z_fade": ("float", open_unit, None),
        "r13h_k_coeff": ("float", half_open_unit, None),
        "rear_limit": ("str", one_of("curve_i", "r13h"), None),
        "r13h_z_end": ("float", open_unit, None),
        "stab_slip_margin": ("float", open_unit, None),
        "stab_adhesion_share": ("float", open_unit, None),
        "eff_q_speed_mps": ("float_list", all_of(each(NONNEG), strictly_increasing), ("calib", "eff_q_speed_mmps")),
        "eff_q_force_N": ("float_list", all_of(each(NONNEG), strictly_increasing), ("calib", "eff_q_force_N")),
        "curve_i_z": ("float_list", all_of(each(closed_unit), strictly_increasing), ("calib", "curve_i_z_q15")),
        "regen_cutoff_rpm": ("int", NONNEG, None),
        "regen_fade_start_rpm": ("int", NONNEG, None),
        "regen_torque_rate_Nm_per_s": ("float", POS, None),
        "regen_chain_eff": ("float", half_open_unit, None),
        "z_emergency_on": ("float", open_unit, None),
        "z_emergency_off": ("float", open_unit, None),
        "lamp_on_decel_mps2": ("float", POS, None),
        "lamp_off_decel_mps2": ("float", POS, None),
        "hyd_lag_comp_s": ("float", NONNEG, None),
        "demand_hold_s": ("float", NONNEG, None),
    },
    "driver": {
        "demand_source": ("str", one_of("mcp", "pedal"), None),
        "mcp_zero_kPa": ("int", NONNEG, None),
        "mcp_full_kPa": ("int", POS, None),
        "mcp_breakpoints_kPa": ("int_list", all_of(each(NONNEG), strictly_increasing), ("calib", "demand_mcp_kPa")),
        "pedal_zero_permille": ("int", NONNEG, None),
        "pedal_full_permille": ("int", POS, None),
        "pedal_breakpoints_permille": ("int_list", all_of(each(NONNEG), strictly_increasing), ("calib", "demand_pedal_permille")),
    },
}


# Optional sections: absent = the vehicle does not have the part. When a
# section is present every one of its keys is required.
_MOTOR_KEYS = ("voltage_nominal_V", "power_rated_W", "power_peak_W", "speed_rated_rpm",
               "speed_const_power_end_rpm", "speed_overspeed_rpm", "torque_peak_Nm", "torque_rated_Nm",
               "eff_rated", "loss_share_copper", "loss_share_iron", "loss_share_mech", "inertia_kgm2", "tau_s")
_PMSM_KEYS = {
    "pole_pairs": ("int", gt(0), None),
    "resistance_ohm": ("float", POS, None),
    "inductance_H": ("float", POS, None),
    "flux_linkage_Wb": ("float", POS, None),
    "iron_resistance_base_ohm": ("float", POS, None),
    "iron_resistance_slope_ohm_per_radps": ("float", NONNEG, None),
    "mech_loss_W_per_rpm": ("float", NONNEG, None),
}
OPTIONAL_SCHEMA: dict[str, dict[str, tuple]] = {
    # A rear motor different from [motor] (which is then the front one).
    "motor_rear": {k: SCHEMA["motor"][k] for k in _MOTOR_KEYS},
    # Physical PMSM loss model (Yang et al. 2020 eqs. 5-9) of each motor:
    # the plant's truth for motor losses when present (both or neither).
    "pmsm_front": dict(_PMSM_KEYS),
    "pmsm_rear": dict(_PMSM_KEYS),
    # CVT between the front final drive and the front motor (held at
    # ratio_braking in the plant; see docs/CALIBRATION.md).
    "cvt": {
        "final_drive": ("float", POS, None),
        "ratio_min": ("float", POS, None),
        "ratio_max": ("float", POS, None),
        "ratio_braking": ("float", POS, None),
        "eff_peak": ("float", open_unit, None),
        "drop_underdrive": ("float", NONNEG, None),
        "drop_overdrive": ("float", NONNEG, None),
        "drag_torque_Nm": ("float", NONNEG, None),
    },
}


@dataclass
class Source:
    path: Path
    display: str                    # path as shown in messages and banners
    sha256: str
    values: dict[str, dict[str, Any]]

    def err(self, key: str, message: str) -> CalibError:
        return CalibError(self.display, key, message)

    def has(self, section: str) -> bool:
        return section in self.values

    def __getitem__(self, dotted: str) -> Any:
        sec, key = dotted.split(".")
        return self.values[sec][key]

    @property
    def name(self) -> str:
        return self.values["vehicle"]["name"]


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, int):
        return "integer"
    if isinstance(v, float):
        return "float"
    if isinstance(v, str):
        return "string"
    if isinstance(v, list):
        return "array"
    if isinstance(v, dict):
        return "table"
    return type(v).__name__


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return (_is_int(v) or isinstance(v, float))


def _coerce(kind: str, v: Any) -> tuple[Any, str | None]:
    """Return (value, error message) for a raw TOML value of the given kind."""
    if kind == "str":
        return (v, None) if isinstance(v, str) else (None, f"must be a string (got {_type_name(v)})")
    if kind == "int":
        return (v, None) if _is_int(v) else (None, f"must be an integer (got {_type_name(v)} {v!r})")
    if kind == "float":
        if not _is_num(v):
            return None, f"must be a number (got {_type_name(v)})"
        if not math.isfinite(float(v)):
            return None, f"must be finite (got {v!r})"
        return float(v), None
    if kind in ("int_list", "float_list"):
        if not isinstance(v, list):
            return None, f"must be an array (got {_type_name(v)})"
        out = []
        for i, x in enumerate(v):
            if kind == "int_list" and not _is_int(x):
                return None, f"element {i} must be an integer (got {_type_name(x)} {x!r})"
            if kind == "float_list":
                if not _is_num(x):
                    return None, f"element {i} must be a number (got {_type_name(x)})"
                if not math.isfinite(float(x)):
                    return None, f"element {i} must be finite (got {x!r})"
                x = float(x)
            out.append(x)
        return out, None
    raise AssertionError(kind)


def parse_override(text: str) -> tuple[str, Any]:
    """`section.key=VALUE` of --set: VALUE as a TOML value (0.78, 5000,
    [1, 2], "curve_i"), a bare word as a string. CalibError if malformed."""
    key, eq, val = text.partition("=")
    key = key.strip()
    if not eq or not re.fullmatch(r"[a-z_][A-Za-z0-9_]*\.[a-z_][A-Za-z0-9_]*", key):
        raise CalibError("--set", text[:60], "expected SECTION.KEY=VALUE, keys as in the TOML (e.g. hydraulic.beta_b=0.78)")
    val = val.strip()
    try:
        return key, tomllib.loads(f"v = {val}")["v"]
    except tomllib.TOMLDecodeError:
        if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", val):
            return key, val
        raise CalibError("--set", key, f"not a TOML value: {val[:40]!r}") from None


def override_text(overrides: list[tuple[str, Any]] | None) -> str:
    """The overrides as the lines hashed after the file's bytes ('' for none)."""
    return "".join(f"--set {k}={v!r}\n" for k, v in overrides or [])


def load(path: Path, display: str, counts: dict[tuple[str, str], tuple[int, str]],
         overrides: list[tuple[str, Any]] | None = None) -> Source:
    """Read and validate one source. counts maps (which, field) -> (count,
    'brake_calib_t.x in firmware/brake_calib.h') for the list lengths.
    overrides (--set, parse_override) replace values before any check, and
    enter the source hash: SHA-256 of the file's bytes, then one line
    `--set key=value` each (so an overridden calibration has its own ID).
    Raises CalibError naming the file and the first bad key."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CalibError(display, "(file)", f"cannot read ({exc.strerror})") from None
    sha = hashlib.sha256(raw + override_text(overrides).encode("utf-8")).hexdigest()
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise CalibError(display, "(file)", "not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise CalibError(display, "(toml)", f"syntax error: {exc}") from None
    for key, value in overrides or []:
        sec, name = key.split(".")
        if not isinstance(doc.get(sec), dict) or not isinstance(doc[sec].get(name), dict):
            raise CalibError(display, key, "--set: no such key in the source")
        doc[sec][name] = {**doc[sec][name], "value": value}

    schema = {**SCHEMA, **{k: v for k, v in OPTIONAL_SCHEMA.items() if k in doc}}
    for sec in sorted(doc):
        if sec not in schema:
            raise CalibError(display, sec, f"unknown section (known: {', '.join([*SCHEMA, *OPTIONAL_SCHEMA])})")
        if not isinstance(doc[sec], dict):
            raise CalibError(display, sec, "must be a [section] table")
        for key in sorted(doc[sec]):
            if key not in schema[sec]:
                raise CalibError(display, f"{sec}.{key}", "unknown key")
    values: dict[str, dict[str, Any]] = {}
    for sec, keys in schema.items():
        values[sec] = {}
        for key, (kind, check, length) in keys.items():
            dotted = f"{sec}.{key}"
            if sec not in doc or key not in doc[sec]:
                raise CalibError(display, dotted, "missing key")
            entry = doc[sec][key]
            if not isinstance(entry, dict) or "value" not in entry:
                raise CalibError(display, dotted, 'must be { value = ..., why = "..." }')
            extra = sorted(set(entry) - {"value", "why"})
            if extra:
                raise CalibError(display, dotted, f"unknown field {extra[0]!r} (only value and why)")
            why = entry.get("why")
            if not isinstance(why, str) or not why.strip():
                raise CalibError(display, dotted, "missing 'why' (every value needs its justification)")
            v, msg = _coerce(kind, entry["value"])
            if msg:
                raise CalibError(display, dotted, msg)
            if length is not None:
                n, where = counts[length]
                if len(v) != n:
                    raise CalibError(display, dotted, f"must have {n} values ({where}), got {len(v)}")
            # Checked on the value as typed so messages quote it unchanged.
            msg = check(entry["value"])
            if msg:
                raise CalibError(display, dotted, msg)
            values[sec][key] = v
    src = Source(path, display, sha, values)
    _cross_checks(src)
    return src


def _cross_checks(s: Source) -> None:
    """Relations between keys; each failure names the key that should change."""
    def req(cond: bool, key: str, msg: str) -> None:
        if not cond:
            raise s.err(key, msg)

    L, a, b, h = s["vehicle.wheelbase_m"], s["vehicle.cg_to_front_m"], s["vehicle.cg_to_rear_m"], s["vehicle.cg_height_m"]
    req(abs(a + b - L) <= 1e-9 * L, "vehicle.cg_to_rear_m", f"cg_to_front_m + cg_to_rear_m must equal wheelbase_m ({a!r} + {b!r} != {L!r})")
    req(s["vehicle.mass_test_kg"] >= s["vehicle.mass_curb_kg"], "vehicle.mass_test_kg",
        f"must be >= mass_curb_kg {s['vehicle.mass_curb_kg']!r} (got {s['vehicle.mass_test_kg']!r})")
    zs = s["controller.curve_i_z"]
    req(zs[0] == 0.0 and zs[-1] == 1.0, "controller.curve_i_z", f"must run from 0 to 1 (got {zs[0]!r} .. {zs[-1]!r})")
    req(h * zs[-1] < a, "vehicle.cg_height_m", f"rear axle would lift at z = {zs[-1]!r} (h_g z >= a: {h!r} x {zs[-1]!r} >= {a!r})")
    req(s["tyre.radius_dynamic_m"] <= s["tyre.radius_unloaded_m"], "tyre.radius_dynamic_m",
        f"must be <= radius_unloaded_m {s['tyre.radius_unloaded_m']!r} (got {s['tyre.radius_dynamic_m']!r})")
    nr, ncp, nos = s["motor.speed_rated_rpm"], s["motor.speed_const_power_end_rpm"], s["motor.speed_overspeed_rpm"]
    req(ncp >= nr, "motor.speed_const_power_end_rpm", f"must be >= speed_rated_rpm {nr!r} (got {ncp!r})")
    req(nos >= ncp, "motor.speed_overspeed_rpm", f"must be >= speed_const_power_end_rpm {ncp!r} (got {nos!r})")
    req(s["motor.power_peak_W"] >= s["motor.power_rated_W"], "motor.power_peak_W",
        f"must be >= power_rated_W {s['motor.power_rated_W']!r} (got {s['motor.power_peak_W']!r})")
    req(s["motor.torque_peak_Nm"] >= s["motor.torque_rated_Nm"], "motor.torque_peak_Nm",
        f"must be >= torque_rated_Nm {s['motor.torque_rated_Nm']!r} (got {s['motor.torque_peak_Nm']!r})")
    shares = s["motor.loss_share_copper"] + s["motor.loss_share_iron"] + s["motor.loss_share_mech"]
    req(abs(shares - 1.0) <= 1e-9, "motor.loss_share_mech", f"loss shares must sum to 1 (got {shares!r})")
    env = s["motor.env_speed_rpm"]
    req(env[0] == 0, "motor.env_speed_rpm", f"must start at 0 rpm (got {env[0]!r})")
    req(env[-1] == nos, "motor.env_speed_rpm", f"must end at speed_overspeed_rpm {nos!r} (got {env[-1]!r})")
    if s.has("motor_rear"):
        nr, ncp, nos = (s[f"motor_rear.{k}"] for k in ("speed_rated_rpm", "speed_const_power_end_rpm", "speed_overspeed_rpm"))
        req(ncp >= nr, "motor_rear.speed_const_power_end_rpm", f"must be >= speed_rated_rpm {nr!r} (got {ncp!r})")
        req(nos >= ncp, "motor_rear.speed_overspeed_rpm", f"must be >= speed_const_power_end_rpm {ncp!r} (got {nos!r})")
        req(nos <= env[-1], "motor_rear.speed_overspeed_rpm",
            f"must be <= the last motor.env_speed_rpm {env[-1]!r} (got {nos!r})")
        sh = s["motor_rear.loss_share_copper"] + s["motor_rear.loss_share_iron"] + s["motor_rear.loss_share_mech"]
        req(abs(sh - 1.0) <= 1e-9, "motor_rear.loss_share_mech", f"loss shares must sum to 1 (got {sh!r})")
    req(s.has("pmsm_front") == s.has("pmsm_rear"), "pmsm_rear" if s.has("pmsm_front") else "pmsm_front",
        "missing section: pmsm_front and pmsm_rear go together")
    if s.has("cvt"):
        lo, hi, ib = s["cvt.ratio_min"], s["cvt.ratio_max"], s["cvt.ratio_braking"]
        req(hi > lo, "cvt.ratio_max", f"must be > ratio_min {lo!r} (got {hi!r})")
        req(lo <= ib <= hi, "cvt.ratio_braking", f"must be inside [ratio_min, ratio_max] (got {ib!r})")
        g = s["cvt.final_drive"] * ib
        req(abs(s["drivetrain.gear_ratio_front"] - g) <= 1e-9 * g, "drivetrain.gear_ratio_front",
            f"must equal cvt.final_drive x cvt.ratio_braking = {g!r} (got {s['drivetrain.gear_ratio_front']!r})")
    vmin, vmax = s["battery.cell_v_min_V"], s["battery.cell_v_max_V"]
    req(vmax > vmin, "battery.cell_v_max_V", f"must be > cell_v_min_V {vmin!r} (got {vmax!r})")
    # The inverters run on the pack: each motor's nominal voltage must lie
    # inside the pack's range, cells_series x [cell_v_min_V, cell_v_max_V].
    ns = s["battery.cells_series"]
    for sec in ("motor", "motor_rear") if s.has("motor_rear") else ("motor",):
        vnom = s[f"{sec}.voltage_nominal_V"]
        req(ns * vmin <= vnom <= ns * vmax, "battery.cells_series",
            f"{ns} cells give {ns * vmin:g} .. {ns * vmax:g} V, outside which {sec}.voltage_nominal_V {vnom:g} V lies "
            f"(need {math.ceil(vnom / vmax)} .. {math.floor(vnom / vmin)} cells)")
    req(vmin <= s["battery.cell_v_nominal_V"] <= vmax, "battery.cell_v_nominal_V",
        f"must be inside [cell_v_min_V, cell_v_max_V] (got {s['battery.cell_v_nominal_V']!r})")
    ocv = s["battery.cell_ocv_V"]
    req(vmin <= ocv[0] and ocv[-1] <= vmax, "battery.cell_ocv_V",
        f"must stay inside [cell_v_min_V {vmin!r}, cell_v_max_V {vmax!r}] (got {ocv[0]!r} .. {ocv[-1]!r})")
    vchg = s["battery.cell_v_charge_max_V"]
    req(ocv[-1] < vchg <= vmax, "battery.cell_v_charge_max_V",
        f"must be above the OCV at full {ocv[-1]!r} and at most cell_v_max_V {vmax!r} (got {vchg!r})")
    req(s["battery.charge_temp_full_C"] > s["battery.charge_temp_min_C"], "battery.charge_temp_full_C",
        f"must be > charge_temp_min_C {s['battery.charge_temp_min_C']!r} (got {s['battery.charge_temp_full_C']!r})")
    for part in ("motor", "inverter"):
        start, limit = s[f"thermal.{part}_derate_start_C"], s[f"thermal.{part}_derate_limit_C"]
        req(start > s["thermal.coolant_temp_C"], f"thermal.{part}_derate_start_C",
            f"must be > coolant_temp_C {s['thermal.coolant_temp_C']!r} (got {start!r})")
        req(limit > start, f"thermal.{part}_derate_limit_C",
            f"must be > {part}_derate_start_C {start!r} (got {limit!r})")
    req(s["controller.regen_fade_start_rpm"] > s["controller.regen_cutoff_rpm"], "controller.regen_fade_start_rpm",
        f"must be > regen_cutoff_rpm {s['controller.regen_cutoff_rpm']!r} (got {s['controller.regen_fade_start_rpm']!r})")
    req(s["controller.eff_z_split"] < s["controller.eff_z_fade"] < s["controller.z_emergency_on"], "controller.eff_z_fade",
        f"must lie between eff_z_split {s['controller.eff_z_split']!r} and z_emergency_on {s['controller.z_emergency_on']!r} "
        f"(got {s['controller.eff_z_fade']!r})")
    req(s["controller.z_emergency_off"] < s["controller.z_emergency_on"], "controller.z_emergency_off",
        f"must be < z_emergency_on {s['controller.z_emergency_on']!r} (got {s['controller.z_emergency_off']!r})")
    req(s["controller.lamp_off_decel_mps2"] < s["controller.lamp_on_decel_mps2"], "controller.lamp_off_decel_mps2",
        f"must be < lamp_on_decel_mps2 {s['controller.lamp_on_decel_mps2']!r} (got {s['controller.lamp_off_decel_mps2']!r})")
    req(s["tyre.mf_C"] > 1.0, "tyre.mf_C",
        f"must be > 1 so that the mu-slip curve has the peak the ABS tracks (got {s['tyre.mf_C']!r})")
    if s["tyre.mf_C"] > 1.0:
        target = optimal_slip(s)
        req(s["abs.slip_band"] < target, "abs.slip_band",
            f"must be < the optimal slip {target:.4f} of the tyre curve (got {s['abs.slip_band']!r})")
        req(target <= 0.5, "tyre.mf_B", f"puts the optimal slip at {target:.4f}, above the ABS's 0.5 limit")
    pmax = s["hydraulic.pressure_max_kPa"]
    for kind, unit, top in (("mcp", "kPa", pmax), ("pedal", "permille", 1000)):
        zero, full = s[f"driver.{kind}_zero_{unit}"], s[f"driver.{kind}_full_{unit}"]
        bp = s[f"driver.{kind}_breakpoints_{unit}"]
        req(full > zero, f"driver.{kind}_full_{unit}", f"must be > {kind}_zero_{unit} {zero!r} (got {full!r})")
        req(bp[0] == 0, f"driver.{kind}_breakpoints_{unit}", f"must start at 0 (got {bp[0]!r})")
        req(bp[-1] == top, f"driver.{kind}_breakpoints_{unit}", f"must end at {top:g} (got {bp[-1]!r})")
        for point in (zero, full):
            req(point in bp, f"driver.{kind}_breakpoints_{unit}",
                f"must contain {kind}_zero_{unit} and {kind}_full_{unit} ({point!r} missing)")


# --------------------------------------------------------------------------
# Derived physics (shared with tools/quasi_static.py)
# --------------------------------------------------------------------------

def rpm_to_radps(n_rpm: float) -> float:
    return n_rpm * 2.0 * math.pi / 60.0


def envelope_torque_Nm(s: Source, n_rpm: float, section: str = "motor") -> float:
    """Peak motor torque magnitude (both quadrants) at motor speed n_rpm:
    constant torque to the rated speed, constant power to the end of the
    constant-power range, power ~ 1/n beyond, zero above over-speed.
    section is "motor" (front, and rear unless [motor_rear] exists) or "motor_rear"."""
    n = abs(n_rpm)
    t_pk, p_pk = s[f"{section}.torque_peak_Nm"], s[f"{section}.power_peak_W"]
    n_r, n_cp, n_os = (s[f"{section}.{k}"] for k in ("speed_rated_rpm", "speed_const_power_end_rpm", "speed_overspeed_rpm"))
    if n <= n_r:
        return t_pk
    if n > n_os:
        return 0.0
    p = p_pk if n <= n_cp else p_pk * n_cp / n
    return min(t_pk, p / rpm_to_radps(n))


def motor_loss_params(s: Source) -> tuple[float, float, float]:
    """(k_cu, k_fe, k_mech) of P = k_cu T^2 + k_fe w^1.5 + k_mech w so that the
    motoring efficiency at the rated point equals eff_rated with the given split."""
    t_r = s["motor.torque_rated_Nm"]
    w_r = rpm_to_radps(s["motor.speed_rated_rpm"])
    eta = s["motor.eff_rated"]
    p_mech = t_r * w_r
    p_loss = p_mech * (1.0 - eta) / eta
    return (s["motor.loss_share_copper"] * p_loss / (t_r * t_r),
            s["motor.loss_share_iron"] * p_loss / (w_r ** 1.5),
            s["motor.loss_share_mech"] * p_loss / w_r)


def motor_loss_W(k: tuple[float, float, float], torque_Nm: float, w_radps: float) -> float:
    w = abs(w_radps)
    return k[0] * torque_Nm * torque_Nm + k[1] * w ** 1.5 + k[2] * w


def curve_i_front_share(s: Source, z: float) -> float:
    return (s["vehicle.cg_to_rear_m"] + z * s["vehicle.cg_height_m"]) / s["vehicle.wheelbase_m"]


def _rising_root(f, target: float, lo: float, hi: float) -> float:
    """k in [lo, hi] where the increasing function f reaches target (bisection, 200 halvings)."""
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def optimal_slip(s: Source) -> float:
    """|slip| at the peak of the Magic Formula sin(C atan(B k - E (B k - atan(B k)))):
    where its argument C atan(x) reaches pi/2, x* = tan(pi / (2 C)) (C > 1), and
    x(k) = B k - E (B k - atan(B k)) is increasing for E <= 1; bisection on k."""
    b, c, e = s["tyre.mf_B"], s["tyre.mf_C"], s["tyre.mf_E"]
    x_star = math.tan(math.pi / (2.0 * c))

    def x_of(k: float) -> float:
        return b * k - e * (b * k - math.atan(b * k))

    hi = 1.0
    while x_of(hi) < x_star and hi < 1e6:
        hi *= 2.0
    return _rising_root(x_of, x_star, 0.0, hi)


def slip_at_adhesion_share(s: Source, share: float) -> float:
    """|slip| at which the Magic Formula reaches share (0 < share < 1) of its peak, below the
    peak (where it rises monotonically): bisection on k in [0, optimal_slip]."""
    b, c, e = s["tyre.mf_B"], s["tyre.mf_C"], s["tyre.mf_E"]

    def mf(k: float) -> float:
        bk = b * k
        return math.sin(c * math.atan(bk - e * (bk - math.atan(bk))))

    return _rising_root(mf, share, 0.0, optimal_slip(s))


def hyd_gain_rear_N_per_kPa(s: Source) -> float:
    beta = s["hydraulic.beta_b"]
    return s["hydraulic.gain_front_N_per_kPa"] * (1.0 - beta) / beta


def demand_z(zero: float, full: float, x: float) -> float:
    return min(1.0, max(0.0, (x - zero) / (full - zero)))


# Digits enough for any finite double times any scale: an absurd value
# becomes a huge integer that the struct check then names (it does not fit
# its C type), never a decimal.InvalidOperation.
_DECIMAL_DIGITS = 800


def round_half_away(x: float) -> int:
    """Round to the nearest integer, ties away from zero, on the shortest
    decimal form of x (so 0.5-ties typed in a source are ties)."""
    with localcontext() as ctx:
        ctx.prec = _DECIMAL_DIGITS
        return int(Decimal(repr(float(x))).quantize(Decimal(1), rounding=ROUND_HALF_UP))


def to_fixed(x: float, scale: float) -> int:
    """round_half_away(x * scale), with the product formed in decimal so a
    typed 0.15 x 32768 is the exact 4915.2 and not its binary neighbour."""
    p = float(x) * float(scale)
    if not math.isfinite(p):
        return (1 << 1100) if p > 0 else -(1 << 1100)  # beyond every C type: the struct check names it
    with localcontext() as ctx:
        ctx.prec = _DECIMAL_DIGITS
        d = Decimal(repr(float(x))) * Decimal(repr(float(scale)))
        return int(d.quantize(Decimal(1), rounding=ROUND_HALF_UP))


def q15(x: float) -> int:
    return to_fixed(x, Q15_ONE)
