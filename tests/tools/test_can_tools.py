# SPDX-License-Identifier: MIT
"""tools/can_monitor.py and tools/can_inject.py over python-can's in-process `virtual` interface:
each fault kind the injector makes is counted by the monitor exactly (and nothing else is), good
frames decode to the values set, a candump -L log of the injector's frames gives the same
verdicts offline, and bad input ends with one line and exit status 2, nothing sent. The shared
E2E module (tools/canlink) is checked against the firmware's own frames (build/host/can_msgs_tool)."""
import json
import os
import signal
import subprocess
import sys
import threading
import uuid

import can
import pytest

from canlink import e2e
from canlink import inject as can_inject
from canlink import monitor as can_monitor
from canlink.dbc import Codec, is_protected, is_secured, payload_signals

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TOOL = os.path.join(ROOT, "build", "host", "can_msgs_tool")
NO_ERRORS = {"dlc": 0, "crc": 0, "repeated": 0, "sequence": 0}
BMS_GOOD = ["--set", "bms_charge_power_limit_W=16777215", "--set", "bms_charge_current_limit_mA=150000"]
SAFETY_S = "30"     # the monitor ends on --count; this only keeps a broken run from hanging


@pytest.fixture
def channel():
    return f"test-{uuid.uuid4().hex[:12]}"


class MonitorThread:
    """can_monitor.main in a thread on a virtual channel, ended by --count frames."""

    def __init__(self, channel, count, tmp_path, extra=()):
        self.summary_path = tmp_path / f"summary-{channel}.json"
        self.argv = ["--interface", "virtual", "--channel", channel, "--count", str(count), "--duration", SAFETY_S,
                     "--lines", "--summary-json", str(self.summary_path), *extra]
        self.ready = threading.Event()
        self.rc = None
        self.out_path = tmp_path / f"lines-{channel}.txt"
        self.out = open(self.out_path, "w+", encoding="utf-8")
        self.thread = threading.Thread(target=self._run)

    def _run(self):
        self.rc = can_monitor.main(self.argv, out=self.out, on_ready=self.ready.set)

    def __enter__(self):
        self.thread.start()
        assert self.ready.wait(10), "monitor did not open the bus"
        return self

    def __exit__(self, *exc):
        self.thread.join(float(SAFETY_S) + 10)
        self.out.close()

    def summary(self):
        assert self.rc == 0
        with open(self.summary_path, encoding="utf-8") as f:
            return json.load(f)

    def lines(self):
        return self.out_path.read_text(encoding="utf-8").splitlines()


def inject(channel, *args):
    rc = can_inject.main(["--interface", "virtual", "--channel", channel, "--period-ms", "0", *args])
    assert rc == 0
    return rc


def errors_of(summary, name):
    return {k: summary["messages"][name]["errors"][k] for k in NO_ERRORS}


def test_monitor_good_frames_decode_to_the_values_set_without_errors(channel, tmp_path):
    with MonitorThread(channel, 5 + 2 + 2, tmp_path) as mon:
        inject(channel, "--msg", "BMS_LIMITS", *BMS_GOOD, "--count", "5")
        inject(channel, "--msg", "VCU_STATUS", "--set", "mode=normal", "--set", "z_q15=0.5", "--set",
               "force_demand_N=2727", "--set", "diag_flags=255", "--count", "2")
        inject(channel, "--msg", "VCU_MOTOR_REQ", "--set", "motor_torque_front_mNm=-8388608", "--set",
               "motor_torque_rear_mNm=8388607", "--count", "2")
    s = mon.summary()
    assert s["frames"] == 9 and s["errors"] == NO_ERRORS and s["unknown_frames"] == 0
    bms = s["messages"]["BMS_LIMITS"]
    assert bms["count"] == 5 and errors_of(s, "BMS_LIMITS") == NO_ERRORS
    assert bms["last"]["bms_charge_power_limit_W"] == 16777215
    assert bms["last"]["bms_charge_current_limit_mA"] == 150000
    assert bms["last"]["alive_counter"] == 4
    st = s["messages"]["VCU_STATUS"]["last"]
    assert (st["mode"], st["z_q15"], st["force_demand_N"], st["diag_flags"]) == (1, 0.5, 2727, 255)
    req = s["messages"]["VCU_MOTOR_REQ"]["last"]
    assert (req["motor_torque_front_mNm"], req["motor_torque_rear_mNm"]) == (-8388608, 8388607)


# (fault arguments, frames the fault sends, the error kind the monitor must count, expected count)
FAULTS = {
    "bad-crc": (["--fault", "bad-crc", "--counter-start", "3", "--count", "4"], 4, "crc", 4),
    # the frozen counter of the last good frame (2), like sil --link-fault bms-stale
    "stale-counter": (["--fault", "stale-counter", "--counter-start", "2", "--count", "4"], 4, "repeated", 4),
    "wrong-dlc": (["--fault", "wrong-dlc", "--dlc", "7", "--counter-start", "3", "--count", "4"], 4, "dlc", 4),
}


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_monitor_injected_fault_counts_exactly_that_error(channel, tmp_path, fault):
    args, frames, kind, expected = FAULTS[fault]
    with MonitorThread(channel, 3 + frames + 1, tmp_path) as mon:
        inject(channel, "--msg", "BMS_LIMITS", *BMS_GOOD, "--count", "3")              # counters 0, 1, 2
        inject(channel, "--msg", "BMS_LIMITS", "--set", "bms_charge_power_limit_W=1", *args)
        inject(channel, "--msg", "BMS_STATE", "--set", "bms_soc_permille=400")       # another message, clean
    s = mon.summary()
    want = dict(NO_ERRORS, **{kind: expected})
    assert errors_of(s, "BMS_LIMITS") == want
    assert s["errors"] == want, "only the faulted message has errors"
    assert errors_of(s, "BMS_STATE") == NO_ERRORS
    assert s["messages"]["BMS_LIMITS"]["count"] == 3 + frames
    # rejected frames leave the last valid values in place
    assert s["messages"]["BMS_LIMITS"]["last"]["bms_charge_power_limit_W"] == 16777215
    assert s["messages"]["BMS_LIMITS"]["last_bad"]["verdict"] == kind


def test_monitor_unknown_id_flood_counts_every_flood_frame_and_no_e2e_error(channel, tmp_path):
    with MonitorThread(channel, 3 + 3 * 8 + 3 * 3, tmp_path) as mon:
        inject(channel, "--msg", "BMS_LIMITS", *BMS_GOOD, "--count", "3")
        inject(channel, "--fault", "unknown-id-flood", "--count", "3")
        inject(channel, "--fault", "unknown-id-flood", "--flood-ids", "0x6A0,0x5FF,0x001", "--count", "3")
    s = mon.summary()
    assert s["errors"] == NO_ERRORS
    assert s["unknown_frames"] == 3 * 8 + 3 * 3
    want = {f"0x{i:03X}": 3 for i in list(range(0x700, 0x708)) + [0x6A0, 0x5FF, 0x001]}
    assert s["unknown_ids"] == want


def test_monitor_counter_jump_above_four_counts_one_sequence_error_and_resyncs(channel, tmp_path):
    with MonitorThread(channel, 3 + 3 + 1, tmp_path) as mon:
        inject(channel, "--msg", "BMS_LIMITS", "--count", "3")                        # 0, 1, 2
        inject(channel, "--msg", "BMS_LIMITS", "--counter-start", "7", "--count", "3")  # 7 (jump 5), 8, 9
        inject(channel, "--msg", "BMS_LIMITS", "--counter-start", "13")              # jump 4: accepted
    s = mon.summary()
    assert errors_of(s, "BMS_LIMITS") == dict(NO_ERRORS, sequence=1)


def test_monitor_sync_frames_shown_as_link_frames_or_hidden(channel, tmp_path):
    sync = bytes([5, 0, 0, 0, 0x44, 0x33, 0x22, 0x11])
    for hide, expected_frames in ((False, 2), (True, 2)):
        ch = f"{channel}-{int(hide)}"
        with MonitorThread(ch, expected_frames, tmp_path, extra=("--hide-sync",) if hide else ()) as mon:
            with can.Bus(interface="virtual", channel=ch) as bus:
                bus.send(can.Message(arbitration_id=0x7F0, data=sync, is_extended_id=False))
                bus.send(can.Message(arbitration_id=0x7F1, data=sync, is_extended_id=False))
        s = mon.summary()
        assert s["unknown_frames"] == 0 and s["errors"] == NO_ERRORS
        if hide:
            assert s["sync"] == {} and s["sync_hidden"] == 2
        else:
            assert s["sync"]["LINK_SYNC_PLANT"]["last"] == {"tick": 5, "session": 0x11223344}
            assert s["sync"]["LINK_SYNC_ECU"]["count"] == 1


def test_monitor_candump_log_of_injected_faults_gives_the_same_counts(channel, tmp_path, capsys):
    capsys.readouterr()
    inject(channel, "--msg", "BMS_LIMITS", *BMS_GOOD, "--count", "3", "--echo")
    inject(channel, "--msg", "BMS_LIMITS", "--fault", "bad-crc", "--count", "2", "--counter-start", "3", "--echo")
    inject(channel, "--msg", "BMS_LIMITS", "--fault", "wrong-dlc", "--count", "2", "--counter-start", "3", "--echo")
    inject(channel, "--fault", "unknown-id-flood", "--count", "1", "--echo")
    dump = tmp_path / "dump.log"
    dump.write_text(capsys.readouterr().out, encoding="utf-8")
    summary = tmp_path / "s.json"
    rc = can_monitor.main(["--candump", str(dump), "--summary-json", str(summary)], out=open(os.devnull, "w"))
    assert rc == 0
    s = json.loads(summary.read_text(encoding="utf-8"))
    assert s["frames"] == 3 + 2 + 2 + 8
    assert errors_of(s, "BMS_LIMITS") == dict(NO_ERRORS, crc=2, dlc=2)
    assert s["unknown_frames"] == 8
    assert s["messages"]["BMS_LIMITS"]["last"]["bms_charge_current_limit_mA"] == 150000


@pytest.mark.parametrize("args, needle", [
    (["--msg", "NO_SUCH_MSG"], "--msg NO_SUCH_MSG: no such message"),
    (["--msg", "BMS_LIMITS", "--set", "no_such_signal=1"], "--set no_such_signal: BMS_LIMITS has no such signal"),
    (["--msg", "BMS_LIMITS", "--set", "bms_charge_power_limit_W=16777216"], "outside the DBC range [0, 16777215]"),
    (["--msg", "VCU_MOTOR_REQ", "--set", "motor_torque_front_mNm=-8388609"], "outside the DBC range"),
    (["--msg", "VCU_STATUS", "--set", "mode=parking"], "VCU_STATUS.mode: not a number or one of"),
    (["--msg", "BMS_LIMITS", "--set", "crc8=1"], "is set by the E2E protection"),
    (["--msg", "BMS_LIMITS", "--set", "bms_soc"], "--set bms_soc: expected SIGNAL=VALUE"),
    (["--msg", "VCU_DIAG_FORCES", "--fault", "bad-crc"], "carries no CRC and alive counter"),
    (["--msg", "BMS_LIMITS", "--fault", "wrong-dlc", "--dlc", "8"], "--dlc: must be 0..8 and not"),
    (["--fault", "unknown-id-flood", "--flood-ids", "0x200"], "0x200 is BMS_LIMITS, not an unknown ID"),
    (["--fault", "bad-crc"], "--msg: required"),
    (["--msg", "BMS_LIMITS", "--count", "many"], "argument --count: invalid int value"),
    (["--msg", "BMS_LIMITS", "--fault", "flip-bits"], "argument --fault: invalid choice"),
])
def test_inject_bad_input_one_line_exit_2_nothing_sent(channel, capsys, args, needle):
    with can.Bus(interface="virtual", channel=channel) as listener:
        try:
            rc = can_inject.main(["--interface", "virtual", "--channel", channel, *args])
        except SystemExit as exc:       # argparse usage errors
            rc = exc.code
        assert listener.recv(timeout=0) is None, "a frame was sent despite the error"
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("can_inject: "), err
    assert needle in err, err


def test_monitor_bad_candump_line_names_file_and_line_exit_2(tmp_path, capsys):
    dump = tmp_path / "bad.log"
    dump.write_text("(1.000000) vcan0 200#0011223344556677\n(1.005000) vcan0 this-is-not-a-frame\n",
                    encoding="utf-8")
    summary = tmp_path / "s.json"
    rc = can_monitor.main(["--candump", str(dump), "--summary-json", str(summary)])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert f"{dump}:2: not a candump -L line" in err
    assert not summary.exists()


def test_monitor_missing_candump_and_bad_count_exit_2(tmp_path, capsys):
    assert can_monitor.main(["--candump", str(tmp_path / "none.log")]) == 2
    assert "--candump" in capsys.readouterr().err
    assert can_monitor.main(["--candump", str(tmp_path / "none.log"), "--count", "0"]) == 2
    assert "--count: must be a positive number" in capsys.readouterr().err


def test_monitor_ctrl_c_ends_cleanly_with_the_summary(tmp_path):
    summary = tmp_path / "s.json"
    proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "tools", "can_monitor.py"), "--interface", "virtual",
                             "--channel", "ctrl-c", "--summary-json", str(summary)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stderr.readline()          # printed once the bus is open
        assert "listening on virtual:ctrl-c" in first, first
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("can_monitor: 0 frames")
    assert "frames 0" in out, "the table is printed at the end"
    assert json.loads(summary.read_text(encoding="utf-8"))["frames"] == 0


def test_e2e_crc8_j1850_check_value_is_0x4b():
    assert e2e.crc8_j1850(b"123456789") == e2e.CRC8_CHECK == 0x4B


def test_codec_encode_equals_firmware_pack_for_every_message():
    """The shared Python E2E + cantools encode against firmware/can_msgs.c's frames."""
    assert os.access(TOOL, os.X_OK), f"{TOOL} not built (make builds it)"
    codec = Codec.open()
    lines, expected = [], []
    secured = [m for m in codec.db.messages if is_secured(m)]       # the firmware's messages (not SECOC_SYNC_*)
    assert len(secured) == 19
    for k, msg in enumerate(secured):
        raw = {}
        for s in payload_signals(msg):
            if s.name in ("crc8", "alive_counter"):
                continue
            lo = int(round(((s.minimum if s.minimum is not None else 0) - s.offset) / s.scale))
            hi = int(round(((s.maximum if s.maximum is not None else 1) - s.offset) / s.scale))
            raw[s.name] = hi if k % 2 else lo + (hi - lo) // 3
        counter = (3 * k + 1) % 16
        lines.append(f"pack {msg.name} {counter} " + " ".join(f"{n}={v}" for n, v in raw.items()))
        phys = {n: v * msg.get_signal_by_name(n).scale + msg.get_signal_by_name(n).offset for n, v in raw.items()}
        expected.append(codec.encode(msg, phys, counter).data.hex())
    r = subprocess.run([TOOL], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    got = r.stdout.split()
    assert len(got) == len(expected)
    for line, g, want in zip(lines, got, expected):
        assert g == want, f"{line}: firmware {g}, canlink {want}"
    kinds = {is_protected(m) for m in codec.db.messages}
    assert kinds == {True, False}, "the DBC has protected and unprotected messages"
