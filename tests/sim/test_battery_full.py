# SPDX-License-Identifier: MIT
"""A battery that fills, and one too cold to charge (the plant's BMS,
host_sim/plant.c plant_bms_limits, honoured by the controller through
BMS_LIMITS), on the real SIL: z 0.15 stops from 80 km/h.

- From SOC 0.985 a stop recovers at most 10 % of what it recovers from SOC
  0.40 (the requirement), both vehicles (the BMS accepts nothing above
  charge_full_soc, 0.95);
  the SOC never exceeds 1, from SOC 0.985 or 1.0 (every traced tick).
- Below the calibration's charge_temp_min_C the BMS accepts no charge: the
  stop puts no energy into the battery (the summary's terminal charge energy
  is 0 and the trace's battery energy never rises by more than its
  rounding), through the in-process CAN link too.
- Those stops, braked by the hydraulics instead, stay within 2 % of the SOC
  0.40 stop distance (the requirement), both vehicles (yang2020's since the
  controller takes its front CVT path's efficiency for its regen force,
  calib.regen_eff_front_q15: before, that stop braked about 5 % above the
  demand and the friction stops were 3-5 % longer than it).
"""
import csv
import json
import os
import subprocess
import tomllib

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
VEHICLES = ["ma2020", "yang2020"]
STOP = ["--brake-z", "0.15", "--v0-kmh", "80"]
Z = 0.15
G = 9.8                      # the calibrations' gravity
RECOVERY_MAX = 0.10          # requirement: at most 10 % of the SOC 0.40 recovery from SOC 0.985
DIST_TOL = 0.02              # requirement: stop distance within 2 % of the SOC 0.40 stop
ENERGY_ROUND_J = 0.01        # trace battery_energy_J has 2 decimals: two roundings of 0.005 J
SOC_PRINT_MAX = 1.0          # trace soc has 6 decimals; 1.0000004 would print as 1.000000


def charge_temp_min_C(vehicle: str) -> float:
    with open(os.path.join(ROOT, "tables", vehicle + ".toml"), "rb") as f:
        return tomllib.load(f)["battery"]["charge_temp_min_C"]["value"]


def run(tmp_path, tag: str, *args: str) -> tuple[dict, list[dict]]:
    js, tr = tmp_path / (tag + ".json"), tmp_path / (tag + ".csv")
    subprocess.run([SIL, *args, "--summary-json", str(js), "--trace-csv", str(tr)], check=True,
                   capture_output=True, text=True, timeout=120)
    with open(js, encoding="utf-8") as f:
        summary = json.load(f)
    with open(tr, encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    return summary, rows


DIST_VEHICLES = ["ma2020", "yang2020"]


def check_distance(base: dict, s: dict) -> None:
    assert s["stopped"] and s["diag_faults_seen"] == 0
    assert abs(s["stop_distance_m"] / base["stop_distance_m"] - 1.0) <= DIST_TOL, (s["stop_distance_m"], base["stop_distance_m"])


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_sil_full_battery_soc_taper_recovers_little_soc_at_most_one(tmp_path, vehicle):
    base, _ = run(tmp_path, "base", "--vehicle", vehicle, *STOP, "--soc0", "0.40")
    assert base["recovered_energy_J"] > 0.5 * base["kinetic_energy_J"]  # a regen stop to compare with
    for soc0 in ("0.985", "1.0"):
        s, rows = run(tmp_path, "soc" + soc0, "--vehicle", vehicle, *STOP, "--soc0", soc0)
        assert s["recovered_energy_J"] <= RECOVERY_MAX * base["recovered_energy_J"], (soc0, s["recovered_energy_J"])
        assert max(float(r["soc"]) for r in rows) <= SOC_PRINT_MAX
        assert s["soc_end"] <= 1.0
        assert s["stopped"] and s["diag_faults_seen"] == 0


@pytest.mark.parametrize("vehicle", DIST_VEHICLES)
def test_sil_full_battery_stop_distance_within_2_pct(tmp_path, vehicle):
    base, _ = run(tmp_path, "base", "--vehicle", vehicle, *STOP, "--soc0", "0.40")
    for soc0 in ("0.985", "1.0"):
        s, _ = run(tmp_path, "soc" + soc0, "--vehicle", vehicle, *STOP, "--soc0", soc0)
        check_distance(base, s)


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("link", [None, "inproc"])
def test_sil_cold_battery_below_charge_min_recovers_nothing(tmp_path, vehicle, link):
    base, _ = run(tmp_path, "base", "--vehicle", vehicle, *STOP)
    cold = f"{charge_temp_min_C(vehicle) - 5.0:g}"
    extra = ["--link", link] if link else []
    s, rows = run(tmp_path, "cold", "--vehicle", vehicle, *STOP, "--battery-temp-c", cold, *extra)
    assert s["recovered_charge_J"] == 0.0
    e = [float(r["battery_energy_J"]) for r in rows]
    assert max(b - a for a, b in zip(e, e[1:])) <= ENERGY_ROUND_J
    assert s["recovered_energy_J"] <= 0.0
    assert s["stopped"] and s["diag_faults_seen"] == 0


@pytest.mark.parametrize("vehicle", DIST_VEHICLES)
def test_sil_cold_battery_stop_distance_within_2_pct(tmp_path, vehicle):
    base, _ = run(tmp_path, "base", "--vehicle", vehicle, *STOP)
    cold = f"{charge_temp_min_C(vehicle) - 5.0:g}"
    s, _ = run(tmp_path, "cold", "--vehicle", vehicle, *STOP, "--battery-temp-c", cold)
    check_distance(base, s)


@pytest.mark.parametrize("value", ["-40.5", "60.5", "nan", "warm"])
def test_sil_battery_temp_bad_value_one_line_exit_2(tmp_path, value):
    js = tmp_path / "s.json"
    p = subprocess.run([SIL, *STOP, "--battery-temp-c", value, "--summary-json", str(js)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stdout == "" and len(p.stderr.strip().splitlines()) == 1
    assert "--battery-temp-c" in p.stderr
    assert not js.exists()


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_bms_sweep_cold_battery_regen_limited_as_the_bms_table_says(tmp_path, vehicle):
    """tools/bms_sweep.py's stops: at -10 degC the battery takes nothing; at every temperature the
    stop's peak charge current stays within the BMS table's limit (the pack's cap, derated from 0 at
    charge_temp_min_C to full at charge_temp_full_C, computed here from the TOML), and where that
    limit is below what the stop takes warm, the peak rises with it: it is the table that limits it.
    The figure and the CSV are written."""
    import tomllib as _toml
    out = tmp_path / "bms"
    r = subprocess.run([os.path.join(ROOT, "build", "venv", "bin", "python"), os.path.join(ROOT, "tools", "bms_sweep.py"),
                        "--vehicle", vehicle, "--out", str(out), "--temps=-10,0,3,5,8,10,25", "--sil", SIL],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    with open(os.path.join(ROOT, "tables", vehicle + ".toml"), "rb") as f:
        bat = _toml.load(f)["battery"]
    cap = bat["cells_parallel"]["value"] * bat["cell_charge_current_max_A"]["value"]
    t_min, t_full = bat["charge_temp_min_C"]["value"], bat["charge_temp_full_C"]["value"]
    with open(out / "bms_sweep.csv", encoding="utf-8", newline="") as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    warm = next(r for r in rows if r["battery_temp_C"] == 25.0)["peak_charge_A"]
    limited = []
    for row in rows:
        limit = cap * min(1.0, max(0.0, (row["battery_temp_C"] - t_min) / (t_full - t_min)))
        assert row["bms_charge_limit_A"] == pytest.approx(limit, abs=0.05)
        assert row["peak_charge_A"] <= limit + 0.05          # the CSV's 1-decimal rounding
        if row["battery_temp_C"] == -10.0:
            assert row["peak_charge_A"] == 0.0 and row["charge_in_J"] == 0.0
        if 0.0 < limit < warm:
            limited.append(row["peak_charge_A"])
    assert len(limited) >= 3 and limited == sorted(limited) and limited[0] > 0.0
    assert (out / "bms_temperature.png").stat().st_size > 10_000
