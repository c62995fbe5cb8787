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


TX_MESSAGES = 10             # the messages the VCU sends (CAN_MSGS_TX_COUNT)
CALIB_ID_EVERY_TICKS = 200   # VCU_CALIB_ID: once a second (CAN_MSGS_CALIB_ID_PERIOD_US), the others every tick
NODES = re.compile(r"the nodes dropped (\d+) of the VCU's frames unauthenticated(?:; they reported the attack "
                   r"from ([0-9.]+) s for (\d+) ticks)?")


@pytest.mark.parametrize("kind", ["forge-vcu-nokey", "forge-vcu-wrongkey", "forge-vcu-unsecured", "replay-vcu"])
@pytest.mark.parametrize("link", ["inproc", "lcm"])
def test_link_fault_forgeries_of_every_vcu_message_dropped_by_the_nodes_no_effect(tmp_path, key_file, direct, link,
                                                                                  kind):
    """The VCU's own frames forged on their way to the nodes (full drive torque on both motors, no
    hydraulic pressure, no ABS, lamp off; or its recorded frames replayed), one before every
    genuine frame of each of its ten messages for 2 s (VCU_CALIB_ID once a second, the others
    every tick): the nodes drop every one, act on the
    genuine frames only (the run is byte-identical to the direct call: the car neither
    accelerates nor brakes differently), report the attack from its fourth tick (within 100 ms)
    to 1 s after it, and the VCU itself sees nothing."""
    t0, dur = 1.0, 2.0
    trace, summ, out = run(tmp_path, kind, ["--link", link, "--key-file", key_file,
                                            "--link-fault", f"{kind}@{t0}:{dur}"])
    assert trace == direct[0] and summ == direct[1]
    m = NODES.search(out)
    # One forgery before each genuine frame: every tick's nine, and VCU_CALIB_ID's at 1 s and 2 s.
    ticks = range(round(t0 / TICK_S), round((t0 + dur) / TICK_S))
    forged = (TX_MESSAGES - 1) * len(ticks) + sum(1 for k in ticks if k % CALIB_ID_EVERY_TICKS == 0)
    assert m and int(m.group(1)) == forged, out
    first = float(m.group(2))
    assert first == pytest.approx(t0 + AUTH_DEBOUNCE_TICKS * TICK_S, abs=1e-9) and first - t0 <= DETECT_MAX_S
    # Reported from the fourth tick of the attack to 1 s (200 ticks) after its last.
    assert int(m.group(3)) == round(dur / TICK_S) - (AUTH_DEBOUNCE_TICKS - 1) + round(AUTH_HEAL_S / TICK_S) - 1
    counts = COUNTS.search(out)
    assert counts and [int(x) for x in counts.groups()] == [0, 0, 0, 0, 0], out
    if link == "lcm":
        assert "brake_ecu: authenticated; frames dropped unauthenticated 0" in out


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


FV_BLOCK = 0x10000           # SECOC_FV_RESERVE_BLOCK (firmware/secoc.h)
FV_HEADER = "brake-secoc-freshness-reservation"


def fv_value(path):
    text = path.read_text(encoding="ascii")
    m = re.fullmatch(FV_HEADER + r" (\d+)\n", text)
    assert m, text
    return int(m.group(1))


@pytest.mark.parametrize("link", ["inproc", "lcm"])
def test_freshness_dir_each_run_starts_above_the_last_still_byte_identical(tmp_path, key_file, direct, link):
    """A new run's senders start at the reservation the last one stored, above every value it used
    (a stop is 1 392 frames per message, within one block): recorded frames of an earlier run are
    older than anything the receivers take. Both runs stay byte-identical to the direct call."""
    fv = tmp_path / "fv"
    for k in (1, 2):
        trace, summ, out = run(tmp_path, f"{link}{k}", ["--link", link, "--key-file", key_file,
                                                        "--freshness-dir", str(fv)])
        assert trace == direct[0] and summ == direct[1]
        assert fv_value(fv / "nodes.fv") == k * FV_BLOCK
        assert fv_value(fv / "vcu.fv") == k * FV_BLOCK
    assert oct((fv / "nodes.fv").stat().st_mode & 0o777) == "0o600"


def test_freshness_dir_default_beside_the_key_file(tmp_path):
    keys = tmp_path / "car.keys.toml"
    secoc_keys.generate(keys)
    run(tmp_path, "default", ["--link", "inproc", "--key-file", str(keys)])
    assert fv_value(tmp_path / "car.keys.toml.freshness" / "nodes.fv") == FV_BLOCK


def test_freshness_reservation_refreshed_on_a_long_run(tmp_path, key_file):
    """UDDS: 273 800 frames per message, so the senders store the next block four times (each when
    within half a block of the stored one) and never run past what is stored."""
    fv = tmp_path / "fv"
    cycle = os.path.join(ROOT, "tables", "cycles", "udds.csv")
    r = subprocess.run([SIL, "--cycle", cycle, "--link", "inproc", "--key-file", key_file, "--freshness-dir",
                        str(fv)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    frames = 273_800 + 1   # ticks of the cycle (1 369 s at 5 ms) and the last
    stored = fv_value(fv / "nodes.fv")
    assert stored >= frames and stored - frames <= FV_BLOCK
    assert fv_value(fv / "vcu.fv") == stored


@pytest.mark.parametrize("text,field", [
    ("nonsense\n", "not a freshness reservation file"),
    (FV_HEADER + " 12x\n", "reservation: not a whole number"),
    (FV_HEADER + " 4294967296\n", "reservation: not a whole number"),
    (FV_HEADER + " 7", "reservation: not a whole number"),
])
def test_freshness_file_malformed_one_line_exit_2_nothing_written(tmp_path, key_file, text, field):
    fv = tmp_path / "fv"
    fv.mkdir()
    (fv / "nodes.fv").write_text(text, encoding="ascii")
    summ = tmp_path / "s.json"
    r = subprocess.run([SIL, *STOP, "--link", "inproc", "--key-file", key_file, "--freshness-dir", str(fv),
                        "--summary-json", str(summ)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(fv / "nodes.fv") in lines[0] and field in lines[0], r.stderr
    assert not summ.exists()
    assert (fv / "nodes.fv").read_text(encoding="ascii") == text


def test_freshness_dir_in_use_by_another_run_refused(tmp_path, key_file):
    import fcntl
    fv = tmp_path / "fv"
    fv.mkdir()
    with open(fv / "nodes.fv.lock", "w", encoding="ascii") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        r = subprocess.run([SIL, *STOP, "--link", "inproc", "--key-file", key_file, "--freshness-dir", str(fv)],
                           capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "in use by another run" in r.stderr, r.stderr
    assert not (fv / "nodes.fv").exists()


@pytest.mark.parametrize("args,needle", [
    (["--key-file", "KEY"], "--freshness-file: needed with --key-file"),
    (["--freshness-file", "F"], "--freshness-file: needs --key-file"),
])
def test_brake_ecu_freshness_file_options_one_line_exit_2(tmp_path, key_file, args, needle):
    args = [key_file if a == "KEY" else str(tmp_path / "f.fv") if a == "F" else a for a in args]
    r = subprocess.run([ECU, "--session", "1", "--lcm-url", "udpm://239.255.76.67:7667?ttl=0", *args],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
    assert not (tmp_path / "f.fv").exists()
