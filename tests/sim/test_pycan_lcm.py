"""python-can on the SIL's bus without vcan: the interface "lcm" (tools/canlink/pycan_lcm.py,
registered through the "can.interface" entry point by `make canlink-plugin`) receives every CAN
frame a `sil --link lcm` run exchanges, once each; can_monitor.py -i lcm and python-can's own
logger write BLF and ASC logs of it that python-can's readers give back frame for frame."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections import Counter

import can
import pytest

from canlink.dbc import Codec, FrameChecker

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
PY = sys.executable
RUN = ["--brake-z", "0.3", "--v0-kmh", "20", "--link", "lcm"]


# As tests/sim/test_lcm_log_sil.py does for lcm-logger: lockstep over LCM runs at thousands of ticks/s;
# with the SIL (and its ECU) at nice 19 on the receiver's CPU the producers run only while the receiver
# is idle, so a loaded machine cannot make it fall behind its socket buffer and drop datagrams.
CPU = min(os.sched_getaffinity(0))



def expected_counts(per_id, ticks):
    """Each message once per tick, or once per its DBC cycle time (VCU_CALIB_ID: 1 s), the first at
    the first tick: ceil(ticks / (cycle / tick))."""
    codec = Codec.open()
    tick_ms = 5
    want = {}
    for fid in per_id:
        msg = codec.by_id.get(fid)
        every = max(1, ((msg.cycle_time if msg is not None else None) or tick_ms) // tick_ms)
        want[fid] = -(-ticks // every)
    return want

def pin():
    os.sched_setaffinity(0, {CPU})


def url_for(k: int) -> str:
    return f"udpm://239.255.76.67:{40000 + (os.getpid() * 7 + k) % 20000}?ttl=0"


def sil_run(url: str, tmp_path) -> dict:
    out = tmp_path / "s.json"
    r = subprocess.run([SIL, *RUN, "--lcm-url", url, "--summary-json", str(out)], capture_output=True, text=True,
                       timeout=120, preexec_fn=lambda: (pin(), os.nice(19)))
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


def receive_during(bus, action) -> list[can.Message]:
    got: list[can.Message] = []
    done = threading.Event()

    def pump():
        while True:
            m = bus.recv(0.3)
            if m is not None:
                got.append(m)
            elif done.is_set():
                return

    t = threading.Thread(target=pump)
    t.start()
    try:
        result = action()
    finally:
        done.set()
        t.join(30)
    return got, result


def test_pycan_lcm_entry_point_bus_gets_every_frame_of_a_sil_run_once(tmp_path):
    url = url_for(1)
    mask = os.sched_getaffinity(0)
    with can.Bus(interface="lcm", channel=url) as bus:         # found through the can.interface entry point
        assert type(bus).__module__ == "canlink.pycan_lcm"
        pin()
        try:
            got, summary = receive_during(bus, lambda: sil_run(url, tmp_path))
        finally:
            os.sched_setaffinity(0, mask)
        stats = dict(bus.stats)
    ticks = summary["ticks"]
    per_id = Counter(m.arbitration_id for m in got)
    assert len(per_id) >= 10 and dict(per_id) == expected_counts(per_id, ticks), (per_id, stats)
    assert {m.channel for m in got} == {"BRAKE_PLANT_TX", "BRAKE_ECU_TX"}
    codec = Codec.open()
    checkers = {ch: FrameChecker(codec) for ch in ("BRAKE_PLANT_TX", "BRAKE_ECU_TX")}
    verdicts = Counter(checkers[m.channel].verdict(m.arbitration_id, bytes(m.data)) for m in got)
    assert set(verdicts) <= {"ok"}, verdicts                   # E2E as the firmware receiver: in order, once


def test_pycan_lcm_send_reaches_another_bus_not_its_own(tmp_path):
    url = url_for(2)
    with can.Bus(interface="lcm", channel=url) as a, can.Bus(interface="lcm", channel=url) as b:
        a.send(can.Message(arbitration_id=0x123, data=b"\x01\x02\x03", is_extended_id=False))
        m = b.recv(5)
        assert m is not None and (m.arbitration_id, bytes(m.data), m.channel) == (0x123, b"\x01\x02\x03",
                                                                                 "BRAKE_PYCAN_TX")
        assert a.recv(0.3) is None


def _wait_for(proc, needle: str, timeout: float = 30.0) -> str:
    """Read proc's stderr until a line with needle (the tool is listening)."""
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        seen.append(line)
        if needle in line:
            return line
    pytest.fail(f"no {needle!r} from {proc.args}: {''.join(seen)}")


def _read_log(path) -> list[can.Message]:
    return list(can.LogReader(str(path)))


@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_can_monitor_lcm_log_read_back_by_python_can(tmp_path, suffix):
    url = url_for(3 if suffix == ".blf" else 4)
    log = tmp_path / f"run{suffix}"
    mon = subprocess.Popen([PY, os.path.join(ROOT, "tools", "can_monitor.py"), "-i", "lcm", "-c", url, "--log",
                            str(log), "--summary-json", str(tmp_path / "mon.json")],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, preexec_fn=pin)
    try:
        _wait_for(mon, "listening on lcm:")
        summary = sil_run(url, tmp_path)
        time.sleep(0.5)
    finally:
        mon.send_signal(signal.SIGTERM)          # the monitor's normal end: outputs written
        mon.communicate(timeout=60)
    assert mon.returncode == 0
    frames = _read_log(log)
    per_id = Counter(m.arbitration_id for m in frames)
    assert len(per_id) >= 10 and dict(per_id) == expected_counts(per_id, summary["ticks"]), per_id
    mon_summary = json.loads((tmp_path / "mon.json").read_text())
    assert mon_summary["frames"] == len(frames)
    assert [n for n in os.listdir(tmp_path) if n.startswith(".")] == []      # no temporary left


def test_python_can_logger_module_over_lcm_writes_blf(tmp_path):
    url = url_for(5)
    log = tmp_path / "logger.blf"
    logger = subprocess.Popen([PY, "-m", "can.logger", "-i", "lcm", "-c", url, "-f", str(log)],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path,
                              preexec_fn=pin)
    try:
        line = logger.stdout.readline()           # "Connected to LcmBus: ..." once the bus is open
        assert "LcmBus" in line, line
        summary = sil_run(url, tmp_path)
        time.sleep(0.5)
    finally:
        logger.send_signal(signal.SIGINT)
        logger.communicate(timeout=60)
    per_id = Counter(m.arbitration_id for m in _read_log(log))
    assert len(per_id) >= 10 and dict(per_id) == expected_counts(per_id, summary["ticks"]), per_id
