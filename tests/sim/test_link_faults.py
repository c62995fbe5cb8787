# SPDX-License-Identifier: MIT
"""Faults over the LCM link (issue 4): the plant side injects bad frames into
what it sends to the separate build/host/brake_ecu process (sil
--link-fault). The ECU keeps running, counts each error in VCU_E2E_COUNTERS,
and reacts as documented (firmware/ecu.h): frames below the 4-period timeout
are dropped and the last values held; a timeout turns regen off and the
hydraulic make-up takes over. Braking never falls below what the no-fault run
applies by more than the regen lost, that deficit decays with the hydraulic
lag (impulse <= lost force x 60 ms, 1.5 x the plant's 40 ms hydraulic lag),
and 5 hydraulic lags (200 ms) after the timeout the applied braking is within 1 % of the
demand."""
import csv
import os
import re
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
BASE = ["--brake-z", "0.2", "--v0-kmh", "80", "--ramp-s", "0", "--link", "lcm"]
T_FAULT_S = 3.0
DT_S = 0.005
TIMEOUT_S = 4 * DT_S
HYD_LAG_S = 0.040
COUNTS = re.compile(r"ECU rx errors crc (\d+), counter (\d+), dlc (\d+), timeouts (\d+), unknown ids (\d+)")


def run(tmp_path, fault):
    trace = tmp_path / f"{fault or 'none'}.csv".replace("@", "_").replace(":", "_")
    cmd = [SIL, *BASE, "--trace-csv", str(trace)] + (["--link-fault", fault] if fault else [])
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    m = COUNTS.search(r.stdout)
    assert m, r.stdout
    with open(trace, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return tuple(int(x) for x in m.groups()), rows


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    return run(tmp_path_factory.mktemp("none"), None)


@pytest.mark.parametrize("fault,want", [
    ("bms-crc@3:0.015", (3, 0, 0, 0, 0)),
    ("bms-stale@3:0.015", (0, 3, 0, 0, 0)),
    ("bms-dlc@3:0.015", (0, 0, 3, 0, 0)),
    ("unknown-ids@3:0.05", (0, 0, 0, 0, 80)),
    ("inv-front-stop@3:0.5", (0, 0, 0, 1, 0)),
    ("bms-crc@3:0.5", (100, 0, 0, 1, 0)),
])
def test_link_fault_counted_by_ecu(tmp_path, baseline, fault, want):
    counts, rows = run(tmp_path, fault)
    assert counts == want
    assert len(rows) == len(baseline[1]), "the run reaches standstill like the no-fault run"


def applied(r):
    return float(r["brake_force_front_N"]) + float(r["brake_force_rear_N"])


@pytest.mark.parametrize("fault,lost_cols", [
    ("inv-front-stop@3:0.5", ("force_regen_front_N",)),
    ("bms-crc@3:0.5", ("force_regen_front_N", "force_regen_rear_N")),
])
def test_link_fault_timeout_hydraulic_takes_over_within_transient(tmp_path, baseline, fault, lost_cols):
    _, rows = run(tmp_path, fault)
    base = baseline[1]
    k0 = next(i for i, r in enumerate(base) if float(r["time_s"]) >= T_FAULT_S)
    lost = sum(float(base[k0][c]) for c in lost_cols)
    assert lost > 500.0, "the fault must hit while regen is braking"
    deficit = [applied(a) - applied(b) for a, b in zip(base, rows)]
    assert max(deficit) <= lost + 1.0
    impulse = sum(max(d, 0.0) for d in deficit) * DT_S
    assert impulse <= lost * 1.5 * HYD_LAG_S, f"impulse {impulse:.1f} N s for {lost:.0f} N lost"
    t_back = T_FAULT_S + TIMEOUT_S + 5 * HYD_LAG_S
    for r in rows:
        t = float(r["time_s"])
        if t_back <= t < T_FAULT_S + 0.5:
            dem = float(r["force_demand_N"])
            assert applied(r) >= 0.99 * dem, f"t {t}: applied {applied(r):.0f} N, demand {dem:.0f} N"
            assert int(r["force_regen_front_N"]) == 0
