# SPDX-License-Identifier: MIT
"""A real lcm-logger log of `sil --link lcm` converted by tools/lcm_log_csv.py.

lcm-logger records a private ttl=0 LCM URL while the SIL runs ma2020 at z = 0.2 from 80 km/h
over LCM. The converted log must hold every tick of the run on both channels, the ECU's decoded
frames of tick k must equal what the SIL's trace CSV has for tick k (mode, z, force demand,
commanded regen and hydraulic forces, speed estimate) and, for the actuator requests the trace
does not carry (motor torques, pressures, lamp, curve-I share, flags), what build/host/pil_record
records from the direct brake_ctrl_step run of the same scenario (tests/sim/test_links.py shows
the LCM link equals the direct call). Every signal is an integer unit of scale 1 or a Q15 ratio,
so "within the DBC resolution" is equality of the raw values. Every protected frame must have a
good CRC-8 (recomputed here independently) and a counter that steps by one per tick. With an
injected BMS CRC fault, exactly the corrupted frames are flagged."""
import csv
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
PIL_RECORD = os.path.join(ROOT, "build", "host", "pil_record")
CONVERT = os.path.join(ROOT, "tools", "lcm_log_csv.py")
PIL_FORMAT_H = os.path.join(ROOT, "hal", "cortexm", "pil_format.h")
SCENARIO = ["--brake-z", "0.2", "--v0-kmh", "80", "--ramp-s", "0"]
GROUP = "239.255.76.67"
LCM_MAGIC_SHORT = 0x4C433032          # "LC02": LCM's one-datagram message header
WAIT_S = 20.0                          # only bounds a broken run; nothing is timed
DBC = os.path.join(ROOT, "dbc", "brake.dbc")


def dbc_messages():
    """(ECU messages, plant messages, {protected message: frame id}) of dbc/brake.dbc's data
    messages (the secured ones, not the freshness synchronisation messages): the ECU (node VCU)
    sends on BRAKE_ECU_TX, the plant sends every other message on BRAKE_PLANT_TX."""
    import cantools
    db = cantools.database.load_file(DBC)
    data = [m for m in db.messages if "secoc_mac" in {s.name for s in m.signals}]   # not the SECOC_SYNC_* ones
    ecu = tuple(m.name for m in data if "VCU" in m.senders)
    plant = tuple(m.name for m in data if "VCU" not in m.senders)
    prot = {m.name: m.frame_id for m in db.messages
            if {"crc8", "alive_counter"} <= {s.name for s in m.signals}}
    # Ticks between frames: GenMsgCycleTime over the 5 ms tick (VCU_CALIB_ID: once a second).
    every = {m.name: m.cycle_time // 5 for m in data}
    return ecu, plant, prot, every


ECU_MSGS, PLANT_MSGS, PROTECTED_IDS, EVERY_TICKS = dbc_messages()


def crc8_j1850(data: bytes) -> int:
    """Bitwise reference, written apart from tools/canlink: poly 0x1D, init 0xFF, xor-out 0xFF."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def lcm_probe(port: int, channel: str, seq: int) -> None:
    """Publish one small LCM message (header magic, sequence number, channel, NUL, payload) on the
    multicast group with ttl 0, so it never leaves this host."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP) as s:
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        s.sendto(struct.pack(">II", LCM_MAGIC_SHORT, seq) + channel.encode() + b"\0" + b"probe", (GROUP, port))


def wait_logged(log, port: int, channel: str) -> None:
    """Probe until lcm-logger has written channel into log: it is subscribed (or has caught up)."""
    deadline = time.monotonic() + WAIT_S
    seq = 0
    while time.monotonic() < deadline:
        lcm_probe(port, channel, seq)
        seq += 1
        time.sleep(0.05)
        if os.path.exists(log) and channel.encode() in open(log, "rb").read():
            return
    pytest.fail(f"lcm-logger did not log the probe on {channel} within {WAIT_S} s")


def record(tmp_path, extra=()):
    """Run the scenario over LCM under lcm-logger; (log, trace rows, sil stderr)."""
    port = free_udp_port()
    url = f"udpm://{GROUP}:{port}?ttl=0"
    log = str(tmp_path / "run.lcmlog")
    # Lockstep over LCM runs at ~5 000 ticks/s, faster than lcm-logger dispatches on another core:
    # its LCM subscription queue overflows and drops messages (the kernel reports no UDP receive
    # errors). On one CPU with the SIL and its ECU at nice 19, the producers only run while the
    # logger is idle, so it cannot fall behind.
    cpu = min(os.sched_getaffinity(0))
    logger = subprocess.Popen(["lcm-logger", "-q", "-f", f"--lcm-url={url}", "--flush-interval=20", log],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              preexec_fn=lambda: os.sched_setaffinity(0, {cpu}))
    try:
        wait_logged(log, port, "A_TEST_PROBE_START")
        trace = tmp_path / "trace.csv"
        r = subprocess.run([SIL, "--link", "lcm", "--lcm-url", url, *SCENARIO, *extra, "--trace-csv", str(trace)],
                           capture_output=True, text=True, timeout=300,
                           preexec_fn=lambda: (os.sched_setaffinity(0, {cpu}), os.nice(19)))
        assert r.returncode == 0, r.stderr
        wait_logged(log, port, "A_TEST_PROBE_END")
    finally:
        logger.send_signal(signal.SIGINT)
        try:
            logger.wait(timeout=WAIT_S)
        except subprocess.TimeoutExpired:
            logger.kill()
            logger.wait()
    with open(trace, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return log, rows, r.stderr


def convert(log, out_dir):
    r = subprocess.run([sys.executable, CONVERT, log, "--out-dir", str(out_dir)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    tables = {}
    for name in os.listdir(out_dir):
        if name.endswith(".csv"):
            with open(out_dir / name, newline="", encoding="utf-8") as f:
                tables[name[:-4]] = list(csv.DictReader(f))
    return tables, r.stderr


def by_tick(rows):
    out = {}
    for x in rows:
        k = int(x["tick"])
        assert k not in out, f"tick {k} twice"
        out[k] = x
    return out


def pil_outputs(tmp_path):
    """Every tick's outputs of the direct run, fields in PIL_OUT_FIELDS order (hal/cortexm/pil_format.h)."""
    text = open(PIL_FORMAT_H, encoding="utf-8").read()
    block = re.search(r"#define PIL_OUT_FIELDS\(X\)(.*?)\n\n", text, re.S).group(1)
    fields = re.findall(r"X\(([\w\[\]]+)\)", block)
    assert os.access(PIL_RECORD, os.X_OK), f"{PIL_RECORD} not built (make test builds it)"
    out = tmp_path / "pil.out"
    r = subprocess.run([PIL_RECORD, "--inputs", str(tmp_path / "pil.in"), "--outputs", str(out), *SCENARIO],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    blob = out.read_bytes()
    magic, _version, words, ticks = struct.unpack_from("<4I", blob, 0)
    assert magic == 0x554F5042 and words == len(fields)
    vals = struct.unpack_from(f"<{ticks * words}i", blob, 16)
    return [dict(zip(fields, vals[k * words:(k + 1) * words])) for k in range(ticks)]


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory):
    if shutil.which("lcm-logger") is None:
        pytest.skip("lcm-logger not installed (Debian liblcm-bin; make installs it)")
    tmp = tmp_path_factory.mktemp("lcmlog")
    log, trace, _ = record(tmp)
    tables, summary = convert(log, tmp / "csv")
    assert_nothing_lost(tables, trace, summary)
    return tmp, trace, tables, summary


def assert_nothing_lost(tables, trace, summary):
    """A clear failure when lcm-logger dropped datagrams, before the per-tick comparisons."""
    got = len(tables.get("VCU_STATUS", ())), len(tables.get("DRIVER_DEMAND", ()))
    if got != (len(trace), len(trace)):
        pytest.fail(f"the log holds {got[0]} ECU and {got[1]} plant ticks of the run's {len(trace)}: lcm-logger "
                    f"dropped messages; converter: {summary.strip()}")


def raw(value: str, scale: float) -> int:
    return round(float(value) / scale)


def test_lcm_log_ecu_commands_equal_trace_every_tick(clean_run):
    _, trace, tables, _ = clean_run
    n = len(trace)
    assert n > 1000
    ecu = {m: by_tick(tables[m]) for m in ECU_MSGS}
    for m in ECU_MSGS:
        assert sorted(ecu[m]) == list(range(0, n, EVERY_TICKS[m])), f"{m}: ticks in the log are not the trace's 0..{n - 1}"
    q15 = 2.0 ** -15
    for k, row in enumerate(trace):
        st, fo, sp = ecu["VCU_STATUS"][k], ecu["VCU_DIAG_FORCES"][k], ecu["VCU_DIAG_SPEED"][k]
        got = (int(st["mode"]), raw(st["z_q15"], q15), int(st["force_demand_N"]), int(fo["force_regen_front_N"]),
               int(fo["force_regen_rear_N"]), int(fo["force_hyd_front_N"]), int(fo["force_hyd_rear_N"]),
               int(sp["speed_est_mmps"]))
        # the trace prints z with 5 decimals and speed in m/s with 4: both identify the raw value
        want = (int(row["mode"]), raw(row["z_demand"], q15), int(row["force_demand_N"]),
                int(row["force_regen_front_N"]), int(row["force_regen_rear_N"]), int(row["force_hyd_front_N"]),
                int(row["force_hyd_rear_N"]), round(float(row["speed_est_mps"]) * 1000))
        assert got == want, f"tick {k}: log {got} != trace {want}"


def test_lcm_log_ecu_actuator_requests_equal_direct_run_every_tick(clean_run):
    tmp, trace, tables, _ = clean_run
    n = len(trace)
    q15 = 2.0 ** -15
    ecu = {m: by_tick(tables[m]) for m in ECU_MSGS}
    direct = pil_outputs(tmp)
    assert len(direct) == n, (f"direct run {len(direct)} ticks, LCM run {n}: the LCM link no longer equals the "
                              f"direct call (tests/sim/test_links.py checks that too)")
    for k, d in enumerate(direct):
        req, hyd = ecu["VCU_MOTOR_REQ"][k], ecu["VCU_HYD_REQ"][k]
        got = (int(req["motor_torque_front_mNm"]), int(req["motor_torque_rear_mNm"]),
               int(hyd["hyd_pressure_front_kPa"]), int(hyd["hyd_pressure_rear_kPa"]),
               int(ecu["VCU_BRAKE_LAMP"][k]["brake_lamp_on"]),
               raw(ecu["VCU_DIAG_SPEED"][k]["curve_i_front_share_q15"], q15), int(ecu["VCU_STATUS"][k]["diag_flags"]))
        want = (d["motor_torque_front_mNm"], d["motor_torque_rear_mNm"], d["hyd_pressure_front_kPa"],
                d["hyd_pressure_rear_kPa"], d["brake_lamp_on"], d["curve_i_front_share_q15"], d["diag_flags"])
        assert got == want, f"tick {k}: log {got} != direct run {want} (motor, pressure, lamp, curve-I share, flags)"
    # braking actually happened: regen and hydraulic requests are both non-zero somewhere
    assert min(int(r["motor_torque_front_mNm"]) for r in tables["VCU_MOTOR_REQ"]) < 0
    assert max(int(r["hyd_pressure_front_kPa"]) for r in tables["VCU_HYD_REQ"]) > 0


def test_lcm_log_every_protected_frame_good_crc_and_counter_step(clean_run):
    _, trace, tables, _ = clean_run
    n = len(trace)
    for m in PLANT_MSGS + ECU_MSGS:
        rows = tables[m]
        ticks = by_tick(rows)
        assert sorted(ticks) == list(range(0, n, EVERY_TICKS[m])), m
        assert {r["e2e"] for r in rows} == {"ok"}, f"{m}: {sorted({r['e2e'] for r in rows})}"
        assert {r["channel"] for r in rows} == {"BRAKE_ECU_TX" if m in ECU_MSGS else "BRAKE_PLANT_TX"}
        if m not in PROTECTED_IDS:
            continue
        frame_id = PROTECTED_IDS[m]
        for k in range(n):
            data = bytes.fromhex(ticks[k]["data_hex"])
            assert len(data) == 8
            assert data[0] == crc8_j1850(bytes([frame_id & 0xFF, frame_id >> 8]) + data[1:]), f"{m} tick {k}: CRC"
            assert data[1] & 0x0F == k % 16, f"{m} tick {k}: alive counter {data[1] & 0x0F}"
    assert set(tables) == set(PLANT_MSGS + ECU_MSGS), "no unknown IDs, no other messages"
    counters = tables["VCU_E2E_COUNTERS"][-1]
    assert [counters[c] for c in ("rx_crc_errors", "rx_counter_errors", "rx_dlc_errors", "rx_timeouts")] == ["0"] * 4


def test_lcm_log_default_plots_written(clean_run):
    tmp = clean_run[0]
    for name in ("demand", "motor_torque_requests", "hyd_pressure_requests"):
        png = tmp / "csv" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


def test_lcm_log_injected_bms_crc_fault_flags_exactly_those_frames(tmp_path):
    if shutil.which("lcm-logger") is None:
        pytest.skip("lcm-logger not installed (Debian liblcm-bin; make installs it)")
    # 15 ms from 3 s: ticks 600, 601, 602 (the SIL's --link-fault window, sil --help)
    log, trace, err = record(tmp_path, ["--link-fault", "bms-crc@3:0.015"])
    assert "crc 3" in err, err
    tables, summary = convert(log, tmp_path / "csv")
    assert_nothing_lost(tables, trace, summary)
    bad = [(int(r["tick"]), r["e2e"]) for r in tables["BMS_LIMITS"] if r["e2e"] != "ok"]
    assert bad == [(600, "crc"), (601, "crc"), (602, "crc")]
    for m in PLANT_MSGS + ECU_MSGS:
        if m != "BMS_LIMITS":
            assert {r["e2e"] for r in tables[m]} == {"ok"}, m
    final = tables["VCU_E2E_COUNTERS"][-1]
    assert (final["rx_crc_errors"], final["rx_counter_errors"]) == ("3", "0")
