# SPDX-License-Identifier: MIT
"""Road surfaces and the MF 5.2 tyre option of the SIL (sil --surface, --tyre).

- `--surface wet|snow` puts the surface's Magic Formula shape ([tyre] wet_mf_*, snow_mf_*) in the
  plant's tyre and makes its peak adhesion (wet_mu, snow_mu) the default mu; `--surface dry` is the
  run without the option, bit for bit; unknown names are refused with one line.
- The ABS's stopping requirement (within 110 % of v0^2 / (2 mu g), no wheel locked over 100 ms, as
  tests/sim/test_abs.py has it on the dry shape) on the snow shape at its own mu 0.3 and the wet shape
  at mu 0.5, both vehicles, 80 and 120 km/h.
- On the wet shape at its own peak, mu 0.82, from 80 km/h the ABS misses the 110 %: its slip target is
  the dry curve's optimum (0.18), past the wet curve's peak (0.089), where the wet tyre gives about 93 %
  of its peak. A strict expected failure: the ABS does not yet find the road's peak.
- `--tyre mf52` adds MF 5.2's load sensitivity and relaxation length: the summary names it, the default
  is `magic`, and the energy balance still closes.
"""
import json
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
G = 9.8                      # the calibrations' gravity (tables/*.toml)
DIST_LIMIT = 1.10            # required: within 110 % of v0^2 / (2 mu g) (tests/sim/test_abs.py)
LOCK_LIMIT_S = 0.100         # required: no wheel locked for more than 100 ms
BALANCE_MAX_PCT = 0.5        # the energy balance the SIL reports closes within this (tests/sim/test_sil_table4.c)


def run(tmp_path, tag, *args):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    js = tmp_path / f"{tag}.json"
    trace = tmp_path / f"{tag}.csv"
    r = subprocess.run([SIL, *args, "--quiet", "--summary-json", str(js), "--trace-csv", str(trace)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(js.read_text(encoding="utf-8")), trace.read_bytes()


def full_pedal(tmp_path, vehicle, v0_kmh, surface, mu):
    s, _ = run(tmp_path, f"{vehicle}-{v0_kmh}-{surface}-{mu}", "--vehicle", vehicle, "--brake-z", "1.0",
               "--v0-kmh", str(v0_kmh), "--ramp-s", "0", "--surface", surface, "--mu", str(mu))
    v0 = v0_kmh / 3.6
    return s, v0 * v0 / (2.0 * mu * G)


def test_sil_surface_dry_same_run_as_without_option(tmp_path):
    args = ["--vehicle", "yang2020", "--cycle", os.path.join(ROOT, "tables", "cycles", "nycc.csv")]
    plain, plain_trace = run(tmp_path, "plain", *args)
    dry, dry_trace = run(tmp_path, "dry", *args, "--surface", "dry", "--tyre", "magic")
    assert plain["surface"] == dry["surface"] == "dry"
    assert plain["tyre"] == dry["tyre"] == "magic"
    assert plain_trace == dry_trace
    assert {k: v for k, v in plain.items()} == {k: v for k, v in dry.items()}


@pytest.mark.parametrize("surface,mu", [("wet", 0.82), ("snow", 0.3)])
def test_sil_surface_wet_snow_default_mu_is_the_surfaces(tmp_path, surface, mu):
    s, _ = run(tmp_path, surface, "--vehicle", "ma2020", "--brake-z", "0.2", "--surface", surface)
    assert s["surface"] == surface
    assert s["mu"] == mu


@pytest.mark.parametrize("option,value", [("--surface", "ice"), ("--tyre", "pacejka89")])
def test_sil_surface_tyre_unknown_name_one_line_error(tmp_path, option, value):
    r = subprocess.run([SIL, "--brake-z", "0.2", option, value], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and option in lines[0] and value in lines[0], r.stderr


@pytest.mark.parametrize("vehicle", ["ma2020", "yang2020"])
@pytest.mark.parametrize("v0_kmh", [80, 120])
@pytest.mark.parametrize("surface,mu", [("snow", 0.3), ("wet", 0.5)])
def test_sil_full_pedal_snow_wet_within_110pct_no_wheel_locked(tmp_path, vehicle, v0_kmh, surface, mu):
    s, ideal_m = full_pedal(tmp_path, vehicle, v0_kmh, surface, mu)
    assert s["stopped"] is True
    assert s["abs_active_s"] > 0
    assert s["stop_distance_m"] <= DIST_LIMIT * ideal_m, (s["stop_distance_m"], ideal_m)
    assert s["wheel_lock_max_s"] <= LOCK_LIMIT_S


@pytest.mark.xfail(strict=True, reason="the ABS's slip target is the dry curve's optimum (0.18), past the wet "
                                       "curve's peak (0.089): about 112 % of v0^2 / (2 mu g) from 80 km/h")
@pytest.mark.parametrize("vehicle", ["ma2020", "yang2020"])
def test_sil_full_pedal_wet_own_mu_80kmh_within_110pct(tmp_path, vehicle):
    s, ideal_m = full_pedal(tmp_path, vehicle, 80, "wet", 0.82)
    assert s["wheel_lock_max_s"] <= LOCK_LIMIT_S
    assert s["stop_distance_m"] <= DIST_LIMIT * ideal_m, (s["stop_distance_m"], ideal_m)


@pytest.mark.parametrize("vehicle", ["ma2020", "yang2020"])
def test_sil_tyre_mf52_named_energy_balance_closes_stop_differs(tmp_path, vehicle):
    args = ["--vehicle", vehicle, "--brake-z", "0.5", "--ramp-s", "0"]
    magic, _ = run(tmp_path, "magic", *args)
    mf52, _ = run(tmp_path, "mf52", *args, "--tyre", "mf52")
    assert magic["tyre"] == "magic" and mf52["tyre"] == "mf52"
    assert mf52["stopped"] is True
    assert abs(mf52["energy_balance_error_pct"]) < BALANCE_MAX_PCT
    # The option changes the plant: the same stop is not the same bit for bit.
    assert mf52["stop_distance_m"] != magic["stop_distance_m"]
