# SPDX-License-Identifier: MIT
"""Authenticated frames over the SIL's links (sil --key-file, firmware/secoc.h, docs/SECURITY.md).

Keys come from a key file each test generates (tools/secoc_keys.py generate), never one in
the repository. With authentication on, the in-process and LCM runs are byte-identical to the
direct call (traces and summary). Forged frames of every received message (sil --link-fault
forge-nokey, forge-wrongkey, forge-unsecured: an emergency brake demand, full accelerator,
stopped wheels, each with a right E2E CRC and counter; replay: the genuine frames of
LINK_REPLAY_TICK again), sent before every genuine frame for 2 s, are all dropped and counted
by the ECU, change no output but the report of the attack (the trace is byte-identical to the
run without them in every column but diag_active, which has DIAG_ID_AUTH from the fourth tick of
the attack, within 100 ms, to 1 s after it) and desynchronise nothing (no message times out, no
E2E error)."""
import csv
import io
import os
import re
import subprocess

import pytest

from brakeutil import secoc_keys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
ECU = os.path.join(ROOT, "build", "host", "brake_ecu")
STOP = ["--brake-z", "0.35", "--v0-kmh", "80"]
RX_MESSAGES = 9              # the messages the VCU receives (firmware/can_msgs.h CAN_MSGS_RX_COUNT)
TICK_S = 0.005
AUTH_BIT = 1 << 16           # DIAG_ID_AUTH (firmware/diag.h)
AUTH_DEBOUNCE_TICKS = 4      # its debounce (firmware/diag.c)
AUTH_HEAL_S = 1.0            # its heal: 200 ticks (firmware/diag.c)
DETECT_MAX_S = 0.100         # the requirement: a diagnostic within 100 ms
COUNTS = re.compile(r"ECU rx errors crc (\d+), counter (\d+), dlc (\d+), timeouts (\d+), unknown ids (\d+)")


@pytest.fixture(scope="module")
def key_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("keys") / "test.keys.toml"
    secoc_keys.generate(path)
    return str(path)


def run(tmp_path, name, args):
    trace, summ = tmp_path / f"{name}.csv", tmp_path / f"{name}.json"
    r = subprocess.run([SIL, *STOP, *args, "--trace-csv", str(trace), "--summary-json", str(summ)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return trace.read_bytes(), summ.read_bytes(), r.stdout + r.stderr


@pytest.fixture(scope="module")
def direct(tmp_path_factory):
    return run(tmp_path_factory.mktemp("direct"), "direct", [])


@pytest.mark.parametrize("link", ["inproc", "lcm"])
def test_link_key_file_authenticated_run_byte_identical_to_direct(tmp_path, key_file, direct, link):
    trace, summ, out = run(tmp_path, link, ["--link", link, "--key-file", key_file])
    assert trace == direct[0]
    assert summ == direct[1]
    assert f"sil: link {link}: authenticated" in out
    if link == "lcm":
        assert "brake_ecu: authenticated; frames dropped unauthenticated 0" in out


@pytest.mark.parametrize("kind", ["forge-nokey", "forge-wrongkey", "forge-unsecured", "replay"])
@pytest.mark.parametrize("link", ["inproc", "lcm"])
def test_link_fault_forgeries_every_message_dropped_counted_no_effect(tmp_path, key_file, direct, link, kind):
    t0, dur = 1.0, 2.0
    trace, _, out = run(tmp_path, kind, ["--link", link, "--key-file", key_file, "--link-fault", f"{kind}@{t0}:{dur}"])
    rows = list(csv.DictReader(io.StringIO(trace.decode())))
    base = list(csv.DictReader(io.StringIO(direct[0].decode())))
    assert len(rows) == len(base)
    # No output moved but the report: the plant saw the same controller, tick by tick.
    cols = [c for c in base[0] if c != "diag_active"]
    assert all([r[c] for c in cols] == [b[c] for c in cols] for r, b in zip(rows, base))
    assert all(int(b["diag_active"]) & AUTH_BIT == 0 for b in base)
    on = [float(r["time_s"]) for r in rows if int(r["diag_active"]) & AUTH_BIT]
    assert on, "DIAG_ID_AUTH never raised"
    # Raised from the debounce's last tick of the attack (the trace's time_s ends its tick), within
    # 100 ms, held through it and healed 1 s after its last forged frame.
    assert on[0] == pytest.approx(t0 + AUTH_DEBOUNCE_TICKS * TICK_S, abs=1e-9) and on[0] - t0 <= DETECT_MAX_S
    assert on[-1] == pytest.approx(t0 + dur + AUTH_HEAL_S - TICK_S, abs=TICK_S + 1e-9)
    assert len(on) == round((on[-1] - on[0]) / TICK_S) + 1
    forged = RX_MESSAGES * round(dur / TICK_S)
    dropped = re.search(r"dropped by the ECU (\d+)|frames dropped unauthenticated (\d+)", out)
    assert dropped and int(next(g for g in dropped.groups() if g is not None)) == forged, out
    if link == "inproc":
        assert f"forged or replayed frames sent {forged}, dropped by the ECU {forged}" in out
    # Freshness and E2E never desynchronised: no timeout, no CRC, counter or DLC error.
    m = COUNTS.search(out)
    assert m and [int(x) for x in m.groups()] == [0, 0, 0, 0, 0], out


@pytest.mark.parametrize("content,field", [
    (None, "cannot read"),
    ("format = \"brake-secoc-keys\"\nversion = 1\n[keys]\n", "keys.DRIVER_DEMAND: missing"),
    ("format = \"other\"\n", "format: expected"),
    ("format = \"brake-secoc-keys\"\nversion = 2\n", "version: expected 1"),
])
@pytest.mark.parametrize("prog", ["sil", "brake_ecu"])
def test_key_file_missing_or_malformed_one_line_exit_2_nothing_written(tmp_path, content, field, prog):
    path = tmp_path / "bad.keys.toml"
    if content is not None:
        path.write_text(content, encoding="utf-8")
    summ = tmp_path / "s.json"
    if prog == "sil":
        cmd = [SIL, *STOP, "--link", "inproc", "--key-file", str(path), "--summary-json", str(summ)]
    else:
        cmd = [ECU, "--session", "1", "--lcm-url", "udpm://239.255.76.67:7667?ttl=0", "--key-file", str(path)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and field in lines[0], r.stderr
    assert not summ.exists()


def test_key_file_bad_key_names_field(tmp_path, key_file):
    text = open(key_file, encoding="utf-8").read()
    bad = tmp_path / "short.keys.toml"
    bad.write_text(re.sub(r'(ESC_ACCEL = ")[0-9a-f]', r"\1", text), encoding="utf-8")
    r = subprocess.run([SIL, *STOP, "--link", "inproc", "--key-file", str(bad)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip() == f"sil: --key-file: {bad}: keys.ESC_ACCEL: expected 32 hex digits in quotes"


@pytest.mark.parametrize("args,needle", [
    (["--link", "inproc", "--link-fault", "forge-nokey@1:1"], "--link-fault: forge-nokey forges authenticated frames: it needs --key-file"),
    (["--key-file", "k.toml"], "--key-file: needs --link inproc, lcm or vcan"),
])
def test_key_file_options_misused_one_line_exit_2(args, needle):
    r = subprocess.run([SIL, *STOP, *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
