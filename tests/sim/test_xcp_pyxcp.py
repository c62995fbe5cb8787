# SPDX-License-Identifier: MIT
"""A calibration engineer's session against the running ECU: pyxcp (the
master, XCP on UDP at 127.0.0.1) and the A2L tools/gen_a2l.py makes for
build/host/brake_ecu (parsed with pya2l for every address used here), while
`sil --link lcm --timing realtime --xcp-udp 127.0.0.1:PORT` brakes at z = 0.35
from 80 km/h after a launch (about 20 s of real time; hydraulic mode
independent, so the make-up is split at beta_b and the trace shows it):

- GET_ID answers the A2L's name; SHORT_UPLOAD of beta_b is the calibration's
  value (tables/ma2020.toml's 0.75);
- DAQ on the control tick, set up and decoded by pyxcp's own DAQ processor
  (DaqOnlinePolicy, as its recorders use it): 2 000 consecutive samples at
  200 Hz, none lost (the tick counter app.ticks goes up by one from sample
  to sample, the slave's packet counter has no gap), time stamps rising and
  5 ms apart on average (within 1 %: the real-time loop runs on an absolute
  period grid);
- during the braking, a DOWNLOAD of beta_b = 0.80 (valid: above curve I's
  front share over normal braking, 0.66 for this geometry, calib_check.c) is
  accepted, and the ECU's own trace splits the hydraulic force at 0.80 from
  the next step on and at 0.75 before;
- a DOWNLOAD of beta_b = 0.60 (below curve I: calib_check refuses it) is
  refused with ERR_OUT_OF_RANGE and nothing changes (beta_b reads 0.80, the
  split stays 0.80 to the end);
- an UPLOAD outside the A2L's ranges (the application's RAM just past the
  calibration page and just past app.now_us, and address 0) is refused with
  ERR_ACCESS_DENIED.

The hydraulic rear force is rounded up to a whole newton by the controller
(hyd.c), so a row's split is within 1 N / (front + rear) of beta_b; rows with
less than 200 N of hydraulic force are not judged."""

from __future__ import annotations

import csv
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from pya2l.parser import A2lParser
from pyxcp import Master
from pyxcp.config import create_application_from_config, reset_application, set_application
from pyxcp.daq_stim import DaqList, DaqOnlinePolicy
from pyxcp.transport.transport_ext import FrameCategory
from pyxcp.types import XcpResponseError

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "sil"
ECU = ROOT / "build" / "host" / "brake_ecu"
TICK_US = 5000
SAMPLES = 2000
BETA_OLD = 24576   # 0.75 in Q15 (tables/ma2020.toml hydraulic.beta_b)
BETA_NEW = 26214   # 0.80
BETA_BAD = 19661   # 0.60, below curve I
HYD_MIN_N = 200
ERR_OUT_OF_RANGE = 0x22
ERR_ACCESS_DENIED = 0x24
# (A2L name, pyxcp type) of each measured signal of the one DAQ list.
DAQ_SIGNALS = [("app.ticks", "U32"), ("out.mode", "U8"), ("out.force_hyd_front_N", "I32"),
               ("out.force_hyd_rear_N", "I32"), ("out.z_q15", "I32"), ("ctrl.regen.front_mNm", "I32")]


class TickRecorder(DaqOnlinePolicy):
    """pyxcp's own DAQ processor (the one its recorders use): it lays the list out in ODTs,
    programs the slave (FREE_DAQ .. START_STOP_SYNCH) and decodes every sample."""

    def __init__(self, daq_lists) -> None:
        super().__init__(daq_lists)
        self.lock = threading.Lock()
        self.rows: list[tuple[int, dict[str, int]]] = []

    def on_daq_list(self, daq_list, timestamp0, timestamp1, payload) -> None:
        names = [h[0] for h in self.daq_lists[daq_list].headers]
        with self.lock:
            self.rows.append((int(timestamp1), dict(zip(names, payload))))

    def count(self) -> int:
        with self.lock:
            return len(self.rows)


class CounterTap:
    """The transport's frame policy: records each DAQ packet's XCP on Ethernet counter (a gap
    is a lost packet) and hands every frame on to pyxcp's DAQ processor."""

    def __init__(self, delegate) -> None:
        self.delegate = delegate
        self.lock = threading.Lock()
        self.daq_counters: list[int] = []
        self._master = None

    @property
    def xcp_master(self):
        return self._master

    @xcp_master.setter
    def xcp_master(self, value) -> None:
        self._master = value
        self.delegate.xcp_master = value

    def feed(self, category, counter, timestamp, payload) -> None:
        if category == FrameCategory.DAQ:
            with self.lock:
                self.daq_counters.append(int(counter))
        self.delegate.feed(category, counter, timestamp, payload)

    def finalize(self) -> None:
        self.delegate.finalize()


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def a2l_for_ecu(tmp: Path) -> tuple[str, dict[str, int], object]:
    out = tmp / "brake_ecu.a2l"
    r = subprocess.run([sys.executable, str(ROOT / "tools/gen_a2l.py"), "--elf", str(ECU), "--symbol", "ecu_run",
                        "--name", "brake_ecu", "--cc", "gcc", "--out", str(out)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    with A2lParser() as p:
        mod = p.tree_from_a2l(out.read_bytes(), enforce_version_check=True).PROJECT.MODULE[0]
    addr = {c.Name.Value: c.Address.Value for c in mod.CHARACTERISTIC}
    addr |= {m.Name.Value: m.ECU_ADDRESS.Address.Value for m in mod.MEASUREMENT}
    return mod.Name.Value, addr, mod


def u16(b: bytes) -> int:
    return struct.unpack("<H", b)[0]


def connect(app, policy, deadline_s: float) -> Master:
    end = time.monotonic() + deadline_s
    while True:
        x = Master("eth", config=app, policy=policy)
        x.__enter__()
        try:
            x.connect()
            return x
        except Exception:  # the ECU is not up yet (its socket opens after start-up)
            x.__exit__(None, None, None)
            if time.monotonic() > end:
                raise
            time.sleep(0.2)


def refused(fn, *args) -> int:
    with pytest.raises(XcpResponseError) as e:
        fn(*args)
    code = e.value.get_error_code()
    return int(getattr(code, "value", code))


def split(row) -> float | None:
    f, r = int(row["force_hyd_front_N"]), int(row["force_hyd_rear_N"])
    return f / (f + r) if f + r >= HYD_MIN_N else None


def test_xcp_pyxcp_session_during_realtime_stop(tmp_path):
    assert SIL.is_file() and ECU.is_file(), "build/host/sil and brake_ecu not built (make test builds them)"
    name, addr, _ = a2l_for_ecu(tmp_path)
    port = free_udp_port()
    ecu_trace = tmp_path / "ecu.csv"
    sil = subprocess.Popen([str(SIL), "--link", "lcm", "--timing", "realtime", "--rt-priority", "0", "--xcp-udp",
                            f"127.0.0.1:{port}", "--hydraulic", "independent", "--brake-z", "0.35", "--v0-kmh", "80",
                            "--launch", "--ramp-s", "0", "--ecu-trace-csv", str(ecu_trace),
                            "--summary-json", str(tmp_path / "summary.json")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # pyxcp's error handler off: a negative response is an XcpResponseError to check, not a retry
    app = create_application_from_config({"General": {"disable_error_handling": True, "connect_retries": 0},
                                           "Transport": {"Eth": {"host": "127.0.0.1", "port": port,
                                                                 "protocol": "UDP"}}})
    set_application(app)  # pyxcp's DAQ processor takes its settings from the application
    recorder = TickRecorder([DaqList(name="tick", event_num=0, stim=False, enable_timestamps=True,
                                     measurements=[(n, addr[n], 0, t) for n, t in DAQ_SIGNALS],
                                     priority=0, prescaler=1)])
    tap = CounterTap(recorder)
    x = None
    try:
        x = connect(app, tap, 10.0)
        # GET_ID: the A2L's name, uploaded from the MTA the slave sets
        gid = x.getId(1)
        assert x.upload(gid.length).decode() == name == "brake_ecu"
        beta = addr["calib.beta_b_q15"]
        assert u16(x.shortUpload(2, beta)) == BETA_OLD
        # outside the A2L's ranges: the ECU's RAM just past the calibration page, address 0,
        # and (below) just past a measured word
        assert refused(x.shortUpload, 4, addr["calib.crc32"] + 4) == ERR_ACCESS_DENIED
        assert refused(x.shortUpload, 4, 0) == ERR_ACCESS_DENIED
        x.setMta(addr["app.now_us"] + 4)
        assert refused(x.upload, 4) == ERR_ACCESS_DENIED

        # DAQ with pyxcp's own processor: one time-stamped list on the tick (event 0)
        recorder.setup(write_multiple=False)
        recorder.start()
        end = time.monotonic() + 30.0
        while recorder.count() < SAMPLES + 10 and time.monotonic() < end:
            time.sleep(0.05)
        recorder.stop()
        time.sleep(0.05)
        rows = list(recorder.rows)
        assert len(rows) >= SAMPLES, f"{len(rows)} DAQ samples in 30 s"
        rows = rows[:SAMPLES]
        ticks = [r[1]["app.ticks"] for r in rows]
        assert ticks == list(range(ticks[0], ticks[0] + SAMPLES)), "a control tick without its sample"
        ctrs = tap.daq_counters[:SAMPLES]
        assert len(ctrs) == SAMPLES and all((b - a) % 65536 == 1 for a, b in zip(ctrs, ctrs[1:])), \
            "a DAQ packet lost"
        # The slave's time stamps (pyxcp gives them in ns): each its tick's clock. One period's
        # length is the host's scheduling (a loaded machine wakes the ECU late, and it catches up
        # on the absolute period grid); the mean over 2 000 is the 200 Hz: the grid does not drift.
        ts = [r[0] for r in rows]
        diffs = [b - a for a, b in zip(ts, ts[1:])]
        assert all(d > 0 for d in diffs), min(diffs)
        mean_us = sum(diffs) / len(diffs) / 1000.0
        assert abs(mean_us - TICK_US) <= 0.01 * TICK_US, f"mean period {mean_us:.1f} us"

        # wait for the hydraulic make-up of the stop, then calibrate beta_b
        end = time.monotonic() + 30.0
        while time.monotonic() < end:
            f = struct.unpack("<i", x.shortUpload(4, addr["out.force_hyd_front_N"]))[0]
            r = struct.unpack("<i", x.shortUpload(4, addr["out.force_hyd_rear_N"]))[0]
            if f + r >= 4 * HYD_MIN_N:
                break
            time.sleep(0.02)
        else:
            pytest.fail("no hydraulic braking within 30 s")
        time.sleep(0.5)  # about 100 steps split at the old beta_b first
        ticks_before = struct.unpack("<I", x.shortUpload(4, addr["app.ticks"]))[0]
        x.setMta(beta)
        x.download(struct.pack("<H", BETA_NEW))
        ticks_after = struct.unpack("<I", x.shortUpload(4, addr["app.ticks"]))[0]
        assert u16(x.shortUpload(2, beta)) == BETA_NEW
        time.sleep(0.3)
        x.setMta(beta)
        assert refused(x.download, struct.pack("<H", BETA_BAD)) == ERR_OUT_OF_RANGE
        assert u16(x.shortUpload(2, beta)) == BETA_NEW
        x.disconnect()
        recorder.finalize()
    finally:
        if x is not None:
            x.__exit__(None, None, None)
        reset_application()
        try:
            out, err = sil.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            sil.kill()
            out, err = sil.communicate()
    assert sil.returncode == 0, err[-2000:]
    rows = list(csv.DictReader(ecu_trace.open()))
    # row n is the step of tick n + 1 (app.ticks counts the ticks, one trace row each)
    before = [split(r) for r in rows[:ticks_before]]
    after = [split(r) for r in rows[ticks_after:]]
    before = [s for s in before if s is not None]
    after = [s for s in after if s is not None]
    assert len(before) > 20 and len(after) > 200
    tol = 1.0 / HYD_MIN_N  # the rear's 1 N rounding over at least 200 N
    assert all(abs(s - BETA_OLD / 32768) <= tol for s in before), (min(before), max(before))
    assert all(abs(s - BETA_NEW / 32768) <= tol for s in after), (min(after), max(after))


@pytest.mark.parametrize("value,line", [
    ("127.0.0.1", "brake_ecu: --xcp-udp: not HOST:PORT (an IPv4 address and a port 1..65535)"),
    ("127.0.0.1:0", "brake_ecu: --xcp-udp: not HOST:PORT (an IPv4 address and a port 1..65535)"),
    ("localhost:5555", "brake_ecu: --xcp-udp: 'localhost' is not an IPv4 address"),
])
def test_brake_ecu_bad_xcp_udp_one_line_exit_2(value, line):
    r = subprocess.run([str(ECU), "--session", "1", "--lcm-url", "udpm://239.255.76.67:7667?ttl=0", "--xcp-udp", value],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [line]


def test_brake_ecu_xcp_udp_port_in_use_one_line_exit_2():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        r = subprocess.run([str(ECU), "--session", "1", "--lcm-url", "udpm://239.255.76.67:7667?ttl=0", "--xcp-udp",
                            f"127.0.0.1:{port}"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"brake_ecu: --xcp-udp: bind 127.0.0.1:{port}: "), lines


def test_sil_xcp_udp_without_ecu_link_one_line_exit_2():
    r = subprocess.run([str(SIL), "--xcp-udp", "127.0.0.1:5555"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == ["sil: --xcp-udp: needs --link lcm or --link vcan (the ECU process serves it)"]
