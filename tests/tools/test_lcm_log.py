# SPDX-License-Identifier: MIT
"""tools/lcm_log_csv.py and tools/canlink/lcmlog.py on logs written here: the LCM fingerprint
computed from lcm/brake_link.lcm equals lcm-gen's (C constants and Python), bundles encoded by
lcm-gen's Python types decode to the same frames, every frame of a log becomes a CSV row with
the firmware receiver's E2E verdict, repeats and end markers are dropped, and a truncated or
foreign log ends with one line naming the event and its byte offset, exit 2, and no output."""
import csv
import importlib.util
import os
import re
import shutil
import struct
import subprocess
import sys

import pytest

from canlink import lcmlog
from canlink.dbc import Codec
from conftest import ROOT, run_tool

TOOL = ROOT / "tools" / "lcm_log_csv.py"
LCM_FILE = ROOT / "lcm" / "brake_link.lcm"
SYNC = 0xEDA1DA01
SESSION = 0x1234_5678_9A


def event(number: int, ts_us: int, channel: str, data: bytes) -> bytes:
    """One lcm-logger event as the log format documents it (written here, not by the tool)."""
    ch = channel.encode()
    return struct.pack(">IqqII", SYNC, number, ts_us, len(ch), len(data)) + ch + data


@pytest.fixture(scope="module")
def lcmgen_py(tmp_path_factory):
    """lcm-gen -p's Python types of lcm/brake_link.lcm (they need no LCM library)."""
    if shutil.which("lcm-gen") is None:
        pytest.skip("lcm-gen not installed (Debian liblcm-bin; make installs it)")
    out = tmp_path_factory.mktemp("lcmgen_py")
    subprocess.run(["lcm-gen", "-p", "--ppath", str(out), str(LCM_FILE)], check=True, capture_output=True)
    # Loaded as a package from its folder (its modules import each other as brakelink.*).
    pkg = out / "brakelink"
    spec = importlib.util.spec_from_file_location("brakelink", pkg / "__init__.py",
                                                  submodule_search_locations=[str(pkg)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules["brakelink"] = mod
    spec.loader.exec_module(mod)
    return mod


FRAME_BYTES = 16   # lcm/brake_link.lcm can_frame_t.data: room for an authenticated CAN FD frame


def bundle(gen, session: int, tick: int, frames) -> bytes:
    b = gen.can_bundle_t()
    b.session, b.tick, b.nframes = session, tick, len(frames)
    for fid, dlc, data in frames:
        f = gen.can_frame_t()
        f.id, f.dlc, f.data = fid, dlc, bytes(data).ljust(FRAME_BYTES, b"\0")
        b.frames.append(f)
    return b.encode()


def test_fingerprint_equals_lcm_gen_python_and_c(lcmgen_py, tmp_path):
    types = lcmlog.parse_lcm(str(LCM_FILE))
    for name, cls in (("brakelink.can_bundle_t", lcmgen_py.can_bundle_t),
                      ("brakelink.can_frame_t", lcmgen_py.can_frame_t)):
        assert struct.pack(">Q", lcmlog.fingerprint(types, name)) == cls._get_packed_fingerprint(), name
    subprocess.run(["lcm-gen", "-c", "--c-cpath", str(tmp_path), "--c-hpath", str(tmp_path), str(LCM_FILE)],
                   check=True, capture_output=True)
    for short in ("can_bundle_t", "can_frame_t"):
        text = (tmp_path / f"brakelink_{short}.c").read_text(encoding="utf-8")
        base = int(re.search(r"uint64_t hash = \(uint64_t\)(0x[0-9a-f]+)LL", text).group(1), 16)
        assert lcmlog.base_hash(types[f"brakelink.{short}"]) & (2**64 - 1) == base, short


def test_bundle_decoder_reads_lcm_gen_encoding(lcmgen_py):
    frames = [(0x100, 8, bytes(range(8))), (0x201, 7, b"\xff" * 7), (0x7FF, 0, b"")]
    data = bundle(lcmgen_py, -5, 2**40, frames)
    got = lcmlog.bundle_decoder().decode(lcmlog.BUNDLE_TYPE, data)
    assert (got["session"], got["tick"], got["nframes"]) == (-5, 2**40, 3)
    assert [(f["id"], f["dlc"], f["data"]) for f in got["frames"]] == [
        (fid, dlc, bytes(d).ljust(FRAME_BYTES, b"\0")) for fid, dlc, d in frames]
    with pytest.raises(ValueError, match="fingerprint"):
        lcmlog.bundle_decoder().decode(lcmlog.BUNDLE_TYPE, b"\0" * 8 + data[8:])
    with pytest.raises(ValueError, match="truncated"):
        lcmlog.bundle_decoder().decode(lcmlog.BUNDLE_TYPE, data[:-3])


def make_log(gen, path):
    """Two ticks each way, a repeated plant bundle, an end marker, a foreign channel, and on
    tick 1 a bad CRC (BMS_LIMITS), a wrong DLC (BMS_STATE) and an unknown ID."""
    codec = Codec.open()
    lim, st = codec.message("BMS_LIMITS"), codec.message("BMS_STATE")
    req = codec.message("VCU_MOTOR_REQ")
    good = [codec.encode(lim, {"bms_charge_power_limit_W": 30000 + k, "bms_charge_current_limit_mA": 150000},
                         k).data for k in range(2)]
    bad_crc = bytes([good[1][0] ^ 0x5A]) + good[1][1:]
    state = [codec.encode(st, {"bms_pack_voltage_mV": 144000, "bms_soc_permille": 400}, k).data for k in range(2)]
    reqs = [codec.encode(req, {"motor_torque_front_mNm": -1500 * (k + 1), "motor_torque_rear_mNm": 7}, k).data
            for k in range(2)]
    evs = [
        ("LCM_SELF_TEST", b"lcm self test"),
        ("BRAKE_PLANT_TX", bundle(gen, SESSION, 0, [(0x200, 8, good[0]), (0x201, 8, state[0])])),
        ("BRAKE_PLANT_TX", bundle(gen, SESSION, 0, [(0x200, 8, good[0]), (0x201, 8, state[0])])),   # re-sent
        ("BRAKE_ECU_TX", bundle(gen, SESSION, 0, [(0x100, 8, reqs[0])])),
        ("BRAKE_PLANT_TX", bundle(gen, SESSION, 1, [(0x200, 8, bad_crc), (0x201, 7, state[1][:7]),
                                                    (0x700, 8, b"\1" * 8)])),
        ("BRAKE_ECU_TX", bundle(gen, SESSION, 1, [(0x100, 8, reqs[1])])),
        ("BRAKE_PLANT_TX", bundle(gen, SESSION, -1, [])),
    ]
    blob = b"".join(event(n, 1_000_000 + 5000 * n, ch, data) for n, (ch, data) in enumerate(evs))
    path.write_bytes(blob)
    return blob


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_convert_one_csv_rows_verdicts_and_values(lcmgen_py, tmp_path):
    log = tmp_path / "run.lcmlog"
    make_log(lcmgen_py, log)
    out = tmp_path / "run.csv"
    r = run_tool(TOOL, str(log), "--out", str(out), "--no-plot")
    assert r.returncode == 0, r.stderr
    rows = read_csv(out)
    got = [(int(x["tick"]), x["channel"], x["message"], x["e2e"]) for x in rows]
    assert got == [
        (0, "BRAKE_PLANT_TX", "BMS_LIMITS", "ok"), (0, "BRAKE_PLANT_TX", "BMS_STATE", "ok"),
        (0, "BRAKE_ECU_TX", "VCU_MOTOR_REQ", "ok"),
        (1, "BRAKE_PLANT_TX", "BMS_LIMITS", "crc"), (1, "BRAKE_PLANT_TX", "BMS_STATE", "dlc"),
        (1, "BRAKE_PLANT_TX", "unknown", "unknown"), (1, "BRAKE_ECU_TX", "VCU_MOTOR_REQ", "ok")]
    assert rows[0]["bms_charge_power_limit_W"] == "30000" and rows[0]["bms_charge_current_limit_mA"] == "150000"
    assert rows[0]["time_s"] == "0.005000", "log time since the first event (the self-test one)"
    assert rows[6]["motor_torque_front_mNm"] == "-3000" and rows[6]["motor_torque_rear_mNm"] == "7"
    assert rows[4]["dlc"] == "7" and rows[4]["bms_soc_permille"] == "", "a short frame is not decoded"
    assert rows[5]["id"] == "0x700" and rows[5]["data_hex"] == "01" * 8
    assert int(rows[0]["session"]) == SESSION
    assert "1 repeats dropped, 1 end markers, 1 other-channel events" in r.stderr


def test_convert_keep_repeats_counts_the_repeat_as_repeated_counter(lcmgen_py, tmp_path):
    log = tmp_path / "run.lcmlog"
    make_log(lcmgen_py, log)
    r = run_tool(TOOL, str(log), "--out", str(tmp_path / "r.csv"), "--no-plot", "--keep-repeats")
    assert r.returncode == 0, r.stderr
    verdicts = [(x["tick"], x["message"], x["e2e"]) for x in read_csv(tmp_path / "r.csv")][:4]
    assert verdicts[2:4] == [("0", "BMS_LIMITS", "repeated"), ("0", "BMS_STATE", "repeated")]


def test_convert_out_dir_one_csv_per_message_and_default_plots(lcmgen_py, tmp_path):
    log = tmp_path / "run.lcmlog"
    make_log(lcmgen_py, log)
    out = tmp_path / "csv"
    r = run_tool(TOOL, str(log), "--out-dir", str(out))
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in out.iterdir())
    # DRIVER_DEMAND / VCU_STATUS / VCU_HYD_REQ are not in this log: only the torque plot has data
    assert names == ["BMS_LIMITS.csv", "BMS_STATE.csv", "VCU_MOTOR_REQ.csv", "motor_torque_requests.png",
                     "unknown.csv"]
    assert (out / "motor_torque_requests.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    req = read_csv(out / "VCU_MOTOR_REQ.csv")
    assert [(x["tick"], x["motor_torque_front_mNm"]) for x in req] == [("0", "-1500"), ("1", "-3000")]
    assert list(req[0])[:7] == ["time_s", "tick", "session", "channel", "dlc", "e2e", "data_hex"]
    assert [x["id"] for x in read_csv(out / "unknown.csv")] == ["0x700"]
    assert "no data for plot demand" in r.stderr


def one_line_error(r):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and lines[0].startswith("lcm_log_csv: "), r.stderr
    return lines[0]


@pytest.mark.parametrize("cut", ["header", "channel", "data"])
def test_convert_truncated_log_names_event_and_offset_and_writes_nothing(lcmgen_py, tmp_path, cut):
    blob = make_log(lcmgen_py, tmp_path / "full.lcmlog")
    starts = [m.start() for m in re.finditer(re.escape(struct.pack(">I", SYNC)), blob)]
    last = starts[-2]                       # the ECU's tick-1 bundle: event 5
    clen = struct.unpack_from(">I", blob, last + 20)[0]
    end = {"header": last + 10, "channel": last + 28 + clen - 2, "data": last + 28 + clen + 30}[cut]
    log = tmp_path / "trunc.lcmlog"
    log.write_bytes(blob[:end])
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    line = one_line_error(run_tool(TOOL, str(log), "--out-dir", str(out_dir)))
    assert f"{log}: event 5 at byte {last}: truncated" in line
    assert list(out_dir.iterdir()) == [], "no half-written output, no temporary files"
    line = one_line_error(run_tool(TOOL, str(log), "--out", str(tmp_path / "t.csv")))
    assert f"event 5 at byte {last}" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full.lcmlog", "out", "trunc.lcmlog"]


def test_convert_not_a_log_and_foreign_payload_exit_2(lcmgen_py, tmp_path):
    junk = tmp_path / "junk.lcmlog"
    junk.write_bytes(b"time_s,speed_mps\n0.0,1.0\n" * 4)
    line = one_line_error(run_tool(TOOL, str(junk), "--out", str(tmp_path / "j.csv")))
    assert f"{junk}: event 0 at byte 0: no event sync word" in line
    foreign = tmp_path / "foreign.lcmlog"
    foreign.write_bytes(event(0, 1, "BRAKE_ECU_TX", b"\0" * 40))
    line = one_line_error(run_tool(TOOL, str(foreign), "--out", str(tmp_path / "f.csv")))
    assert "event 0 at byte 0: channel BRAKE_ECU_TX: not a brakelink.can_bundle_t (fingerprint" in line
    only_other = tmp_path / "other.lcmlog"
    only_other.write_bytes(event(0, 1, "LCM_SELF_TEST", b"x"))
    line = one_line_error(run_tool(TOOL, str(only_other), "--out", str(tmp_path / "o.csv")))
    assert "no brakelink.can_bundle_t bundle" in line
    empty = tmp_path / "empty.lcmlog"
    empty.write_bytes(b"")
    assert "empty file" in one_line_error(run_tool(TOOL, str(empty), "--out", str(tmp_path / "e.csv")))
    assert not any(p.suffix in (".csv", ".png", ".tmp") for p in tmp_path.iterdir())


@pytest.mark.parametrize("spec, needle", [
    ("no_such_signal", "--plot no_such_signal: no such signal"),
    ("motor_speed_rpm", "ambiguous, give one of INV_FRONT_STATUS.motor_speed_rpm, INV_REAR_STATUS.motor_speed_rpm"),
    ("NO_MSG.x", "--plot NO_MSG: no such message"),
])
def test_convert_bad_plot_signal_exit_2(lcmgen_py, tmp_path, spec, needle):
    log = tmp_path / "run.lcmlog"
    make_log(lcmgen_py, log)
    line = one_line_error(run_tool(TOOL, str(log), "--out", str(tmp_path / "p.csv"), "--plot", spec))
    assert needle in line
    assert not (tmp_path / "p.csv").exists()


def test_convert_help_and_missing_output_option(tmp_path):
    r = run_tool(TOOL, "--help")
    assert r.returncode == 0 and "--out-dir" in r.stdout and "lcm-logger" in r.stdout
    line = one_line_error(run_tool(TOOL, str(tmp_path / "x.lcmlog")))
    assert "give --out FILE.csv, --out-dir DIR or --mf4 FILE.mf4" in line
    assert os.path.exists(TOOL)


def test_bundle_codec_encode_equals_lcm_gen_encoding(lcmgen_py):
    from canlink.pycan_lcm import BundleCodec
    frames = [(0x100, bytes(range(8))), (0x201, b"\xff" * 7), (0x7FF, b""), (0x130, bytes(range(16)))]
    assert BundleCodec().encode(-5, 2**40, frames) == bundle(lcmgen_py, -5, 2**40,
                                                              [(f, len(d), d) for f, d in frames])


def test_convert_mf4_channels_equal_per_message_csv_units_and_calib_header(lcmgen_py, tmp_path):
    import hashlib

    import numpy as np
    from asammdf import MDF

    from brakeutil.mf4 import read_header
    log = tmp_path / "run.lcmlog"
    make_log(lcmgen_py, log)
    calib = ROOT / "tables" / "ma2020.toml"
    r = run_tool(TOOL, str(log), "--out-dir", str(tmp_path / "csv"), "--mf4", str(tmp_path / "run.mf4"),
                 "--calib", str(calib), "--no-plot")
    assert r.returncode == 0, r.stderr
    codec = Codec.open()
    with MDF(str(tmp_path / "run.mf4")) as mdf:
        props = read_header(mdf)
        assert props["vehicle"] == "ma2020"
        assert props["calib_source_hash"] == hashlib.sha256(calib.read_bytes()).hexdigest()[:8]
        checked = 0
        for name in ("BMS_LIMITS", "BMS_STATE", "VCU_MOTOR_REQ"):
            msg = codec.message(name)
            rows = [row for row in read_csv(tmp_path / "csv" / f"{name}.csv")
                    if row[msg.signals[0].name] != ""]           # frames whose signals were decoded
            assert rows, name
            for sig in (s for s in msg.signals if s.name in rows[0]):
                ch = mdf.get(f"{name}.{sig.name}")
                assert np.array_equal(ch.timestamps, [float(row["time_s"]) for row in rows]), sig.name
                assert np.array_equal(ch.samples, [float(row[sig.name]) for row in rows]), sig.name
                assert ch.unit == (sig.unit or ""), sig.name
                checked += 1
            assert np.array_equal(mdf.get(f"{name}.tick").samples, [int(row["tick"]) for row in rows])
    assert checked >= 5
