# SPDX-License-Identifier: MIT
"""Emergency braking with ABS slip control on the SIL: the required stopping behaviour.

Full-pedal stops (brake-z 1.0 as a step) from 80 and 120 km/h on mu 0.85,
0.5 and 0.3, both vehicles with their default hydraulics and road load:
the stopping distance is within 110 % of v0^2 / (2 mu g) and no wheel is
locked (turning below 10 % of the car's speed above 1 m/s) for more than
100 ms. Split mu 0.8 / 0.2: the mean deceleration is at least 55 % of the
same stop on uniform mu 0.8, and the peak yaw moment of the left/right
tyre force difference stays within what the two sides' adhesion allows,
(mu_high - mu_low) m g / 2 x track / 2 (docs/RESULTS.md, the ABS sections). Every
uniform road also brakes both sides alike (no yaw moment), and full pedal on
6 % up and down locks no wheel."""
import json
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
G = 9.8                      # the calibrations' gravity (tables/*.toml)
DIST_LIMIT = 1.10            # required: within 110 % of v0^2 / (2 mu g)
LOCK_LIMIT_S = 0.100         # required: no wheel locked for more than 100 ms
SPLIT_RATIO_MIN = 0.55       # required: split-mu mean deceleration >= 55 % of high mu
# Vehicle mass and largest track (tables/*.toml: mass_test_kg, track_*_m).
VEHICLES = {"ma2020": (1391.1, 1.49), "yang2020": (1800.0, 1.58)}
# A uniform road brakes both sides alike: its peak yaw moment stays under this share of the
# split-mu bound (what is left is the wheels' small differences in slip).
UNIFORM_YAW_SHARE = 0.02


def yaw_bound_Nm(vehicle):
    """The most yaw moment split mu 0.8 / 0.2 can make: (mu_high - mu_low) m g / 2 x track / 2."""
    mass_kg, track_m = VEHICLES[vehicle]
    return (0.8 - 0.2) * mass_kg * G / 2.0 * track_m / 2.0


def sil(tmp_path, *args):
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    out = tmp_path / "s.json"
    r = subprocess.run([SIL, *args, "--summary-json", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


def full_pedal(tmp_path, vehicle, v0_kmh, *mu_args):
    return sil(tmp_path, "--vehicle", vehicle, "--brake-z", "1.0", "--v0-kmh", str(v0_kmh), "--ramp-s", "0",
               *mu_args)


@pytest.mark.parametrize("vehicle", sorted(VEHICLES))
@pytest.mark.parametrize("v0_kmh", [80, 120])
@pytest.mark.parametrize("mu", [0.85, 0.5, 0.3])
def test_sil_full_pedal_stop_within_110pct_no_wheel_locked(tmp_path, vehicle, v0_kmh, mu):
    s = full_pedal(tmp_path, vehicle, v0_kmh, "--mu", str(mu))
    v0 = v0_kmh / 3.6
    ideal_m = v0 * v0 / (2.0 * mu * G)
    assert s["stopped"] is True
    assert s["stop_distance_m"] <= DIST_LIMIT * ideal_m, (s["stop_distance_m"], ideal_m)
    assert s["wheel_lock_max_s"] <= LOCK_LIMIT_S
    assert s["emergency_s"] > 0
    # On every one of these surfaces full pedal asks more than the road
    # gives, so the ABS must have acted.
    assert s["abs_active_s"] > 0
    # A uniform road brakes both sides alike: (almost) no yaw moment, the
    # re-anchoring of the speed reference included (it releases both rear wheels).
    assert s["yaw_moment_max_Nm"] < UNIFORM_YAW_SHARE * yaw_bound_Nm(vehicle)


@pytest.mark.parametrize("vehicle", sorted(VEHICLES))
@pytest.mark.parametrize("v0_kmh", [80, 120])
@pytest.mark.parametrize("grade_pct", [6, -6])
@pytest.mark.parametrize("mu", [0.5, 0.2])
def test_sil_full_pedal_on_grade_no_wheel_locked(tmp_path, vehicle, v0_kmh, grade_pct, mu):
    # On a grade the accelerometer reads g sin(theta) besides the car's
    # deceleration, so the speed reference drifts (low downhill, high
    # uphill) and only its re-anchoring holds it to the car: downhill on mu
    # 0.2 from 80 km/h ma2020's wheels locked for 1.9 s while the reference
    # was re-anchored only when no wheel turned near it.
    s = full_pedal(tmp_path, vehicle, v0_kmh, "--mu", str(mu), "--grade-pct", str(grade_pct))
    assert s["stopped"] is True
    assert s["wheel_lock_max_s"] <= LOCK_LIMIT_S
    assert s["abs_active_s"] > 0


@pytest.mark.parametrize("vehicle", sorted(VEHICLES))
@pytest.mark.parametrize("v0_kmh", [80, 120])
def test_sil_split_mu_decel_at_least_55pct_of_high_mu_yaw_bounded(tmp_path, vehicle, v0_kmh):
    high = full_pedal(tmp_path, vehicle, v0_kmh, "--mu", "0.8")
    split = full_pedal(tmp_path, vehicle, v0_kmh, "--mu-left", "0.8", "--mu-right", "0.2")
    assert split["mu_left"] == 0.8 and split["mu_right"] == 0.2
    assert split["decel_mean_mps2"] >= SPLIT_RATIO_MIN * high["decel_mean_mps2"]
    assert split["wheel_lock_max_s"] <= LOCK_LIMIT_S
    bound_Nm = yaw_bound_Nm(vehicle)
    assert 0.0 < split["yaw_moment_max_Nm"] <= bound_Nm
    # Uniform mu brakes both sides alike: (almost) no yaw moment.
    assert high["yaw_moment_max_Nm"] < UNIFORM_YAW_SHARE * bound_Nm


def test_sil_mu_left_out_of_range_exit2_names_option(tmp_path):
    r = subprocess.run([SIL, "--brake-z", "1.0", "--mu-left", "0", "--summary-json", str(tmp_path / "x.json")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "--mu-left" in r.stderr
    assert not (tmp_path / "x.json").exists()
