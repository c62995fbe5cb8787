# SPDX-License-Identifier: MIT
"""tools/can_inject.py and tools/can_monitor.py with --key-file (SecOC, docs/SECURITY.md), over
python-can's in-process `virtual` interface, with key files generated in tmp_path: genuine secured
frames (16-byte CAN FD) all verify in the monitor; every frame of each attack mode is rejected with
its verdict while the genuine frames around it still verify (the receivers stay synchronised);
a candump -L log with CAN FD frames gives the same verdicts offline; a bad key file or an attack
without one ends with one line and exit status 2, nothing sent; the trailers can_inject sends
are the firmware's (build/host/cmac_tool protect); and the freshness synchronisation: a sender
restarted at a higher freshness fails until its answer to the latest request is seen, then
verifies; forged answers, answers to an older request or without one, and stale ones are
rejected and change nothing."""
import json
import os
import subprocess
import uuid

import can
import pytest

from brakeutil import secoc, secoc_keys
from canlink import auth
from canlink import inject as can_inject
from canlink import monitor as can_monitor
from canlink.dbc import Codec
from test_can_tools import MonitorThread, inject

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CMAC_TOOL = os.path.join(ROOT, "build", "host", "cmac_tool")
NO_ERRORS = {"dlc": 0, "crc": 0, "repeated": 0, "sequence": 0}
NO_AUTH = {"ok": 0, "mac": 0, "freshness": 0, "unsecured": 0}
BMS_GOOD = ["--set", "bms_charge_power_limit_W=16777215", "--set", "bms_charge_current_limit_mA=150000"]
CODEC = Codec.open()
BMS_ID = CODEC.by_name["BMS_LIMITS"].frame_id


@pytest.fixture
def channel():
    return f"test-{uuid.uuid4().hex[:12]}"


@pytest.fixture
def key_file(tmp_path):
    path = tmp_path / "run.keys.toml"
    secoc_keys.generate(path)
    return str(path)


class KeyedMonitor(MonitorThread):
    """can_monitor.main --key-file in a thread on a virtual channel, ended by --count frames."""

    def __init__(self, channel, count, tmp_path, key_file, extra=()):
        super().__init__(channel, count, tmp_path, ["--key-file", key_file, *extra])


def msg_of_errors(summary, name):
    return {k: summary["messages"][name]["errors"][k] for k in NO_ERRORS}


def msg_of(summary, name):
    m = summary["messages"][name]
    return {k: m["errors"][k] for k in NO_ERRORS}, m["auth"]


def test_inject_key_file_sends_16_byte_can_fd_frames_with_brs(channel, key_file):
    with can.Bus(interface="virtual", channel=channel) as listener:
        inject(channel, "--msg", "BMS_LIMITS", *BMS_GOOD, "--key-file", key_file, "--count", "3")
        got = [listener.recv(timeout=1) for _ in range(3)]
        assert listener.recv(timeout=0) is None
    key = secoc_keys.load(key_file)[BMS_ID]
    for fv, m in enumerate(got, 1):
        assert m.is_fd and m.bitrate_switch and not m.is_extended_id and m.arbitration_id == BMS_ID
        assert len(m.data) == secoc.SECURED_BYTES
        payload = CODEC.encode(CODEC.by_name["BMS_LIMITS"], {"bms_charge_power_limit_W": 16777215,
                                                            "bms_charge_current_limit_mA": 150000}, fv - 1).data
        assert bytes(m.data) == secoc.protect(key, BMS_ID, payload, fv)


def test_monitor_genuine_secured_frames_all_verify_ok_and_decode(channel, tmp_path, key_file):
    with KeyedMonitor(channel, 5 + 2 + 2, tmp_path, key_file) as mon:
        inject(channel, "--msg", "BMS_LIMITS", *BMS_GOOD, "--key-file", key_file, "--count", "5")
        inject(channel, "--msg", "VCU_STATUS", "--set", "mode=normal", "--set", "z_q15=0.5",
               "--key-file", key_file, "--count", "2")
        inject(channel, "--msg", "VCU_DIAG_FORCES", "--key-file", key_file, "--count", "2")   # no E2E fields
    s = mon.summary()
    assert s["frames"] == 9 and s["errors"] == NO_ERRORS and s["auth"] == dict(NO_AUTH, ok=9)
    assert msg_of(s, "BMS_LIMITS") == (NO_ERRORS, dict(NO_AUTH, ok=5))
    assert msg_of(s, "VCU_DIAG_FORCES") == (NO_ERRORS, dict(NO_AUTH, ok=2))
    bms = s["messages"]["BMS_LIMITS"]["last"]
    assert (bms["bms_charge_power_limit_W"], bms["bms_charge_current_limit_mA"], bms["alive_counter"]) == \
        (16777215, 150000, 4)
    assert s["messages"]["VCU_STATUS"]["last"]["z_q15"] == 0.5
    assert all(line.split()[3:5] == ["ok", "ok"] for line in mon.lines()), mon.lines()


# attack -> the verdict every one of its frames must get
ATTACKS = {"nokey": "mac", "wrongkey": "mac", "replay": "freshness"}


@pytest.mark.parametrize("attack", sorted(ATTACKS))
def test_monitor_attack_frames_all_rejected_genuine_interleaved_still_verify(channel, tmp_path, key_file, attack):
    # genuine FV 1..3, then 4 periods of attacker + genuine (FV 4..7), then genuine FV 8..9
    with KeyedMonitor(channel, 3 + 2 * 4 + 2 + 1, tmp_path, key_file) as mon:
        inject(channel, "--msg", "BMS_LIMITS", *BMS_GOOD, "--key-file", key_file, "--count", "3")
        inject(channel, "--msg", "BMS_LIMITS", "--set", "bms_charge_power_limit_W=1", "--key-file", key_file,
               "--fv-start", "3", "--counter-start", "3", "--attack", attack, "--count", "4")
        inject(channel, "--msg", "BMS_LIMITS", *BMS_GOOD, "--key-file", key_file, "--fv-start", "7",
               "--counter-start", "7", "--count", "2")
        inject(channel, "--msg", "BMS_STATE", "--key-file", key_file)                   # another message
    s = mon.summary()
    errors, verdicts = msg_of(s, "BMS_LIMITS")
    assert verdicts == dict(NO_AUTH, ok=3 + 4 + 2, **{ATTACKS[attack]: 4})
    assert errors == NO_ERRORS, "rejected frames never reach the E2E check"
    assert msg_of(s, "BMS_STATE") == (NO_ERRORS, dict(NO_AUTH, ok=1))
    assert s["messages"]["BMS_LIMITS"]["last"]["bms_charge_power_limit_W"] == 16777215
    assert s["messages"]["BMS_LIMITS"]["last"]["alive_counter"] == 8
    assert s["messages"]["BMS_LIMITS"]["last_bad"]["auth"] == ATTACKS[attack]
    rejected = [line for line in mon.lines() if line.split()[4] != "ok"]
    assert len(rejected) == 4 and all(line.split()[3:5] == ["-", ATTACKS[attack]] for line in rejected)


@pytest.mark.parametrize("attack", sorted(ATTACKS))
def test_inject_attack_frame_layout_forgery_with_the_genuine_freshness_or_the_recorded_frame(channel, key_file,
                                                                                            attack):
    with can.Bus(interface="virtual", channel=channel) as listener:
        inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--fv-start", str(0x1233),
               "--attack", attack, "--count", "3")
        got = [bytes(listener.recv(timeout=1).data) for _ in range(6)]
        assert listener.recv(timeout=0) is None
    key = secoc_keys.load(key_file)[BMS_ID]
    genuine = got[0::2] if attack == "replay" else got[1::2]
    forged = got[1::2] if attack == "replay" else got[0::2]
    for k, g in enumerate(genuine):
        assert g == secoc.protect(key, BMS_ID, g[:8], 0x1234 + k), "genuine frames keep their own freshness"
    for g, f in zip(genuine, forged):
        if attack == "replay":
            assert f == genuine[0]
        else:
            assert f[:10] == g[:10], "the forgery: the genuine payload and freshness value"
            assert f[10:] != g[10:]
            if attack == "wrongkey":
                assert f == secoc.protect(auth.wrong_key(key), BMS_ID, g[:8], int.from_bytes(g[8:10], "big"))


@pytest.mark.parametrize("attack", ["nokey", "wrongkey"])
def test_monitor_attack_only_forgeries_do_not_use_up_the_next_freshness_value(channel, tmp_path, key_file, attack):
    with KeyedMonitor(channel, 3 + 2, tmp_path, key_file) as mon:
        inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--attack", attack, "--attack-only",
               "--count", "3")                                      # three forgeries, each with FV 1
        inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--count", "2")  # genuine FV 1, 2
    assert msg_of(mon.summary(), "BMS_LIMITS") == (NO_ERRORS, dict(NO_AUTH, ok=2, mac=3))


def test_monitor_replay_attack_only_sends_one_genuine_then_replays_rejected(channel, tmp_path, key_file):
    with KeyedMonitor(channel, 1 + 3, tmp_path, key_file) as mon:
        inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--attack", "replay", "--attack-only",
               "--count", "3")
    assert msg_of(mon.summary(), "BMS_LIMITS") == (NO_ERRORS, dict(NO_AUTH, ok=1, freshness=3))


def test_monitor_unsecured_frames_of_keyed_messages_reported_unsecured(channel, tmp_path, key_file):
    with KeyedMonitor(channel, 2 + 2 + 1, tmp_path, key_file) as mon:
        inject(channel, "--msg", "BMS_LIMITS", "--count", "2")                               # classic 8 bytes
        inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--fault", "wrong-dlc", "--count", "2")
        inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file)                      # genuine FV 1
    errors, verdicts = msg_of(mon.summary(), "BMS_LIMITS")
    assert verdicts == dict(NO_AUTH, ok=1, unsecured=4) and errors == NO_ERRORS


def test_monitor_secured_bad_crc_passes_auth_and_fails_e2e(channel, tmp_path, key_file):
    with KeyedMonitor(channel, 2 + 2, tmp_path, key_file) as mon:
        inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--count", "2")
        inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--fv-start", "2", "--counter-start", "2",
               "--fault", "bad-crc", "--count", "2")
    errors, verdicts = msg_of(mon.summary(), "BMS_LIMITS")
    assert verdicts == dict(NO_AUTH, ok=4) and errors == dict(NO_ERRORS, crc=2)


def test_monitor_fv_start_synchronises_receivers_to_the_base(channel, tmp_path, key_file):
    with KeyedMonitor(channel, 2 + 2, tmp_path, key_file, extra=("--fv-start", "70000")) as mon:
        inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--count", "2")     # FV 1, 2: stale
        inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--fv-start", "70000",
               "--counter-start", "2", "--count", "2")
    assert msg_of(mon.summary(), "BMS_LIMITS") == (NO_ERRORS, dict(NO_AUTH, ok=2, mac=2))


def test_parse_candump_line_can_fd_frame_gives_its_16_bytes():
    data = bytes(range(16))
    line = auth.candump_line(12.5, "vcan0", 0x200, data)
    assert line == "(12.500000) vcan0 200##1" + data.hex().upper()
    assert can_monitor.parse_candump_line("log", 1, line) == (12.5, 0x200, data, False, False, False)
    assert can_monitor.parse_candump_line("log", 1, "(1.0) can0 123##0" + data.hex())[2] == data


def test_parse_candump_line_can_fd_without_flags_digit_names_file_and_line():
    with pytest.raises(can_monitor.ToolError) as exc:
        can_monitor.parse_candump_line("dump.log", 7, "(1.0) vcan0 200##")
    assert str(exc.value).startswith("dump.log:7: CAN FD frame without its flags digit")


def test_monitor_candump_log_of_attacks_gives_the_same_verdicts(channel, tmp_path, key_file, capsys):
    capsys.readouterr()
    inject(channel, "--msg", "BMS_LIMITS", *BMS_GOOD, "--key-file", key_file, "--count", "2", "--echo")
    inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--fv-start", "2", "--counter-start", "2",
           "--attack", "wrongkey", "--count", "2", "--echo")
    inject(channel, "--msg", "BMS_LIMITS", "--key-file", key_file, "--fv-start", "4", "--counter-start", "4",
           "--attack", "replay", "--count", "2", "--echo")
    inject(channel, "--msg", "BMS_LIMITS", "--counter-start", "6", "--echo")               # unsecured
    dump = tmp_path / "dump.log"
    dump.write_text(capsys.readouterr().out, encoding="utf-8")
    assert "200##1" in dump.read_text(encoding="utf-8")
    summary = tmp_path / "s.json"
    rc = can_monitor.main(["--candump", str(dump), "--key-file", key_file, "--summary-json", str(summary)],
                          out=open(os.devnull, "w"))
    assert rc == 0
    s = json.loads(summary.read_text(encoding="utf-8"))
    assert s["frames"] == 2 + 4 + 4 + 1
    assert msg_of(s, "BMS_LIMITS") == (NO_ERRORS, dict(NO_AUTH, ok=2 + 2 + 2, mac=2, freshness=2, unsecured=1))
    assert s["messages"]["BMS_LIMITS"]["last"]["alive_counter"] == 5
    # without --key-file no auth fields: the DBC's 16-byte frames are E2E-checked over their payload,
    # not authenticated, so only E2E sees the attack: alive counters 0 1 2 2' 3 3' 4 4' 5 4' 6 (' the
    # attacker's, with the genuine counter): three repeated counters and the replay's jump back
    rc = can_monitor.main(["--candump", str(dump), "--summary-json", str(summary)], out=open(os.devnull, "w"))
    s = json.loads(summary.read_text(encoding="utf-8"))
    assert rc == 0 and "auth" not in s and "auth" not in s["messages"]["BMS_LIMITS"]
    assert msg_of_errors(s, "BMS_LIMITS") == dict(NO_ERRORS, repeated=3, sequence=1)


def _bad_key_files(tmp_path):
    not_toml = tmp_path / "not-toml.keys.toml"
    not_toml.write_text("this is [not toml\n", encoding="utf-8")
    short = tmp_path / "short.keys.toml"
    secoc_keys.generate(short)
    short.write_text("\n".join(line for line in short.read_text(encoding="utf-8").splitlines()
                               if not line.startswith("BMS_LIMITS")) + "\n", encoding="utf-8")
    return {"missing": (tmp_path / "none.keys.toml", "cannot read key file"),
            "not-toml": (not_toml, "not valid TOML"),
            "missing-key": (short, "keys.BMS_LIMITS: missing")}


@pytest.mark.parametrize("case", ["missing", "not-toml", "missing-key"])
def test_inject_bad_key_file_one_line_naming_file_exit_2_nothing_sent(channel, tmp_path, capsys, case):
    path, needle = _bad_key_files(tmp_path)[case]
    with can.Bus(interface="virtual", channel=channel) as listener:
        rc = can_inject.main(["--interface", "virtual", "--channel", channel, "--msg", "BMS_LIMITS",
                              "--key-file", str(path)])
        assert listener.recv(timeout=0) is None, "a frame was sent despite the error"
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"can_inject: --key-file: {path}: ") and needle in err, err


@pytest.mark.parametrize("case", ["missing", "not-toml", "missing-key"])
def test_monitor_bad_key_file_one_line_naming_file_exit_2_no_summary(tmp_path, capsys, case):
    path, needle = _bad_key_files(tmp_path)[case]
    dump = tmp_path / "dump.log"
    dump.write_text("(1.000000) vcan0 200#0011223344556677\n", encoding="utf-8")
    summary = tmp_path / "s.json"
    rc = can_monitor.main(["--candump", str(dump), "--key-file", str(path), "--summary-json", str(summary)])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"can_monitor: --key-file: {path}: ") and needle in err, err
    assert not summary.exists()


@pytest.mark.parametrize("args, needle", [
    (["--msg", "BMS_LIMITS", "--attack", "nokey"], "--attack nokey: needs --key-file"),
    (["--msg", "BMS_LIMITS", "--attack", "replay"], "--attack replay: needs --key-file"),
    (["--msg", "BMS_LIMITS", "--fv-start", "5"], "--fv-start: needs --key-file"),
    (["--msg", "BMS_LIMITS", "--attack-only"], "--attack-only: needs --attack"),
    (["--msg", "BMS_LIMITS", "--attack", "guess"], "argument --attack: invalid choice"),
])
def test_inject_attack_option_misuse_one_line_exit_2_nothing_sent(channel, capsys, args, needle):
    with can.Bus(interface="virtual", channel=channel) as listener:
        try:
            rc = can_inject.main(["--interface", "virtual", "--channel", channel, *args])
        except SystemExit as exc:       # argparse usage errors
            rc = exc.code
        assert listener.recv(timeout=0) is None, "a frame was sent despite the error"
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and err.startswith("can_inject: "), err
    assert needle in err, err


@pytest.mark.parametrize("args, needle", [
    (["--msg", "BMS_LIMITS", "--attack", "nokey", "--fault", "bad-crc"], "--attack nokey: not with --fault bad-crc"),
    (["--fault", "unknown-id-flood", "--attack", "wrongkey"], "--attack wrongkey: needs --msg"),
    (["--msg", "BMS_LIMITS", "--fv-start", "-1"], "--fv-start: must be 0..4294967294"),
    (["--msg", "BMS_LIMITS", "--fv-start", "4294967290", "--count", "6"], "pass the last freshness value"),
])
def test_inject_keyed_bad_options_one_line_exit_2_nothing_sent(channel, capsys, key_file, args, needle):
    with can.Bus(interface="virtual", channel=channel) as listener:
        rc = can_inject.main(["--interface", "virtual", "--channel", channel, "--key-file", key_file, *args])
        assert listener.recv(timeout=0) is None, "a frame was sent despite the error"
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and err.startswith("can_inject: "), err
    assert needle in err, err


def test_inject_fv_start_below_last_value_sends_one_frame_and_refuses_two(channel, key_file, capsys):
    base = ["--interface", "virtual", "--channel", channel, "--period-ms", "0", "--msg", "BMS_LIMITS",
            "--key-file", key_file, "--fv-start", str(secoc.FV_MAX - 1)]
    with can.Bus(interface="virtual", channel=channel) as listener:
        assert can_inject.main(base) == 0
        m = listener.recv(timeout=1)
        assert can_inject.main([*base, "--count", "2"]) == 2
        assert listener.recv(timeout=0) is None
    assert m.data[secoc.PAYLOAD_BYTES:secoc.PAYLOAD_BYTES + 2] == bytes([0xFF, 0xFF])
    assert "pass the last freshness value" in capsys.readouterr().err


def _trailers(out: str) -> list[tuple[int, bytes]]:
    frames = []
    for line in out.splitlines():
        _, fid, data, *_ = can_monitor.parse_candump_line("echo", 1, line)
        frames.append((fid, data))
    return frames


def test_inject_trailers_equal_firmware_cmac_tool_protect(channel, key_file, capsys):
    """Across the 16-bit edge of the freshness value, genuine and wrong-key frames."""
    assert os.access(CMAC_TOOL, os.X_OK), f"{CMAC_TOOL} not built (make builds it)"
    keys = secoc_keys.load(key_file)
    capsys.readouterr()
    fv_start = 0xFFFD
    inject(channel, "--msg", "DRIVER_DEMAND", "--set", "brake_pedal_permille=300", "--key-file", key_file,
           "--fv-start", str(fv_start), "--attack", "wrongkey", "--count", "5", "--echo")
    frames = _trailers(capsys.readouterr().out)
    assert len(frames) == 10
    demand = CODEC.by_name["DRIVER_DEMAND"].frame_id
    lines, expected = [], []
    for k, (fid, data) in enumerate(frames):
        assert fid == demand and len(data) == secoc.SECURED_BYTES
        fv = fv_start + 1 + k // 2
        key = keys[fid] if k % 2 else auth.wrong_key(keys[fid])     # forgery first, then the genuine frame
        lines.append(f"protect {key.hex()} {fid:04X} {data[:8].hex()} {fv:08X}")
        expected.append(data[8:].hex())
    r = subprocess.run([CMAC_TOOL], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == expected


def test_auth_checker_verdict_edges_exhausted_freshness_and_old_replay(key_file):
    keys = secoc_keys.load(key_file)
    key = keys[BMS_ID]
    payload = bytes(8)
    end = auth.AuthChecker(keys, secoc.FV_MAX - 1)
    assert end.check(BMS_ID, secoc.protect(key, BMS_ID, payload, secoc.FV_MAX)) == (auth.OK, payload)
    assert end.check(BMS_ID, secoc.protect(key, BMS_ID, payload, 5))[0] == auth.FRESHNESS, "nothing above FV_MAX"
    rx = auth.AuthChecker(keys, 0)
    first = secoc.protect(key, BMS_ID, payload, 1)
    assert rx.check(BMS_ID, first)[0] == auth.OK
    assert rx.check(BMS_ID, secoc.protect(key, BMS_ID, payload, 0x10000))[0] == auth.OK   # 65 535 lost frames
    assert rx.check(BMS_ID, secoc.protect(key, BMS_ID, payload, 0x10000))[0] == auth.FRESHNESS  # replay at once
    assert rx.check(BMS_ID, first)[0] == auth.FRESHNESS, "FV 1 is within 65 536 below L = 0x10000"
    assert rx.check(BMS_ID, secoc.protect(key, BMS_ID, payload, 0x10001))[0] == auth.OK
    assert rx.check(BMS_ID, first)[0] == auth.MAC, "a replay from 65 536 values or more back reads as mac"
    assert rx.check(BMS_ID, payload)[0] == auth.UNSECURED
    assert rx.check(BMS_ID, secoc.protect(key, BMS_ID, payload, 0x10002)) == (auth.OK, payload), "still in step"


# Freshness synchronisation in the monitor: requests and answers sent here over the virtual bus;
# the answers are built with brakeutil.secoc.sync_answer (checked against cryptography's CMAC in
# test_secoc_py.py).
REQ_VCU, RESP_NODES, REQ_NODES, RESP_VCU = 0x7E0, 0x7E1, 0x7E8, 0x7E9
NONCE_1 = bytes.fromhex("0102030405060708")
NONCE_2 = bytes.fromhex("a1a2a3a4a5a6a7a8")
NO_SYNC = {"ok": 0, "mac": 0, "no-request": 0, "stale": 0, "format": 0, "unknown": 0}


def send(channel, frame_id, data):
    with can.Bus(interface="virtual", channel=channel) as bus:
        bus.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False, is_fd=True,
                             bitrate_switch=True))


def bms(channel, key_file, fv_start, counter, count=1):
    """count genuine BMS_LIMITS frames of a sender whose last used FV is fv_start (first FV + 1)."""
    inject(channel, "--msg", "BMS_LIMITS", *BMS_GOOD, "--key-file", key_file, "--fv-start", str(fv_start),
           "--counter-start", str(counter), "--count", str(count))


def sync_of(summary, name):
    return summary["messages"][name]["sync_auth"]


def test_monitor_sender_restarted_higher_fv_fails_until_answer_then_verifies(channel, tmp_path, key_file):
    key = secoc_keys.load(key_file)[BMS_ID]
    with KeyedMonitor(channel, 2 + 2 + 1 + 1 + 2, tmp_path, key_file) as mon:
        bms(channel, key_file, 0, 0, 2)                    # FV 1, 2: the monitor's L = 2
        bms(channel, key_file, 200000, 2, 2)               # restarted at base 200000: FV 200001, 200002
        send(channel, REQ_VCU, NONCE_1)
        send(channel, RESP_NODES, secoc.sync_answer(RESP_NODES, BMS_ID, 200002, NONCE_1, key))
        bms(channel, key_file, 200002, 4, 2)               # FV 200003, 200004
    s = mon.summary()
    assert msg_of(s, "BMS_LIMITS") == (NO_ERRORS, dict(NO_AUTH, ok=2 + 2, mac=2))
    assert sync_of(s, "SECOC_SYNC_RESP_NODES") == dict(NO_SYNC, ok=1)
    assert s["sync_auth"] == dict(NO_SYNC, ok=1)
    assert s["messages"]["SECOC_SYNC_REQ_VCU"]["last"] == {"secoc_sync_nonce": int.from_bytes(NONCE_1, "big")}
    assert s["messages"]["SECOC_SYNC_RESP_NODES"]["last"] == {
        "secoc_sync_data_id": BMS_ID, "secoc_sync_fv": 200002,
        "secoc_sync_mac": int.from_bytes(secoc.sync_answer_mac(key, RESP_NODES, BMS_ID, 200002, NONCE_1), "big"),
        "secoc_sync_reserved": 0}
    verdicts = [ln.split()[4] for ln in mon.lines() if "BMS_LIMITS" in ln or "SECOC_SYNC_RESP" in ln]
    assert verdicts == ["ok", "ok", "mac", "mac", "ok", "ok", "ok"]


def test_monitor_forged_and_old_nonce_answers_rejected_change_nothing(channel, tmp_path, key_file):
    key = secoc_keys.load(key_file)[BMS_ID]
    frames = 2 + 1 + 2 + 2 + 1 + 1 + 1 + 2
    with KeyedMonitor(channel, frames, tmp_path, key_file) as mon:
        bms(channel, key_file, 0, 0, 2)                                    # ok, ok: L = 2
        bms(channel, key_file, 200000, 2)                                  # FV 200001: mac
        send(channel, REQ_VCU, NONCE_1)
        send(channel, REQ_VCU, NONCE_2)                                    # the latest request
        send(channel, RESP_NODES, secoc.sync_answer(RESP_NODES, BMS_ID, 200001, NONCE_2, auth.wrong_key(key)))
        send(channel, RESP_NODES, secoc.sync_answer(RESP_NODES, BMS_ID, 200001, NONCE_1, key))   # old nonce
        bms(channel, key_file, 200001, 3)                                  # FV 200002: still mac
        send(channel, RESP_NODES, secoc.sync_answer(RESP_NODES, BMS_ID, 200002, NONCE_2, key))   # ok: L = 200002
        bms(channel, key_file, 200002, 4)                                  # FV 200003: ok
        send(channel, RESP_NODES, secoc.sync_answer(RESP_NODES, BMS_ID, 5, NONCE_2, key))        # stale
        bms(channel, key_file, 200003, 5)                                  # FV 200004: ok, L was kept
    s = mon.summary()
    assert msg_of(s, "BMS_LIMITS") == (NO_ERRORS, dict(NO_AUTH, ok=2 + 1 + 1, mac=2))
    assert sync_of(s, "SECOC_SYNC_RESP_NODES") == dict(NO_SYNC, ok=1, mac=2, stale=1)
    bad = s["messages"]["SECOC_SYNC_RESP_NODES"]["last_bad"]
    assert bad["auth"] == "stale"


def test_monitor_answer_without_request_of_other_side_rejected_no_request(channel, tmp_path, key_file):
    keys = secoc_keys.load(key_file)
    vcu_id = CODEC.by_name["VCU_STATUS"].frame_id
    with KeyedMonitor(channel, 1 + 1 + 1 + 1 + 1 + 1, tmp_path, key_file) as mon:
        bms(channel, key_file, 0, 0)                                       # ok: L = 1
        send(channel, RESP_NODES, secoc.sync_answer(RESP_NODES, BMS_ID, 70000, NONCE_1, keys[BMS_ID]))
        send(channel, REQ_VCU, NONCE_1)                # the VCU's request: answered on 0x7E1, not 0x7E9
        send(channel, RESP_VCU, secoc.sync_answer(RESP_VCU, vcu_id, 70000, NONCE_1, keys[vcu_id]))
        bms(channel, key_file, 70000, 1)                                   # FV 70001: mac, L not moved
        bms(channel, key_file, 1, 2)                                       # FV 2: ok
    s = mon.summary()
    assert sync_of(s, "SECOC_SYNC_RESP_NODES") == dict(NO_SYNC, **{"no-request": 1})
    assert sync_of(s, "SECOC_SYNC_RESP_VCU") == dict(NO_SYNC, **{"no-request": 1})
    assert msg_of(s, "BMS_LIMITS") == (NO_ERRORS, dict(NO_AUTH, ok=2, mac=1))


def test_monitor_without_key_file_decodes_sync_messages_no_verdicts(channel, tmp_path):
    with MonitorThread(channel, 2, tmp_path) as mon:
        send(channel, REQ_NODES, NONCE_2)
        send(channel, RESP_VCU, bytes.fromhex("0120" "0001e240" "1122334455667788" "0000"))
    s = mon.summary()
    assert "sync_auth" not in s and "sync_auth" not in s["messages"]["SECOC_SYNC_RESP_VCU"]
    assert s["messages"]["SECOC_SYNC_REQ_NODES"]["last"] == {"secoc_sync_nonce": int.from_bytes(NONCE_2, "big")}
    assert s["messages"]["SECOC_SYNC_RESP_VCU"]["last"] == {
        "secoc_sync_data_id": 0x120, "secoc_sync_fv": 123456, "secoc_sync_mac": 0x1122334455667788,
        "secoc_sync_reserved": 0}
    assert s["errors"] == NO_ERRORS
