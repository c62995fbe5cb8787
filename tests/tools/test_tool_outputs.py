"""The tools' output rule (tools/brakeutil/files.py, the SIL's host_sim/outfile.c): a device, FIFO
or symlink target is written in place and survives, a symlink to a file keeps being a symlink, a
regular file is replaced atomically, "-" is stdout, and a signal leaves no temporary behind; the
same for can_monitor.py --summary-json / --log and lcm_log_csv.py --out, and python-can's BLF and
ASC readers give back what can_monitor --log wrote."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import threading

import can
import pytest

from brakeutil import files
from canlink import monitor as can_monitor
from conftest import ROOT, run_tool

CANDUMP = ROOT / "tools" / "can_monitor.py"
FRAMES = [(0x200, bytes.fromhex("1122334455667788")), (0x201, bytes.fromhex("0102030405060708")),
          (0x7FF, b""), (0x130, bytes(range(16)))]


def char_null(folder):
    dev = folder / "null"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    return dev


def leftovers(folder) -> list[str]:
    return sorted(n for n in os.listdir(folder) if n.endswith(".tmp") or n.startswith("."))


def test_write_atomic_char_device_fifo_symlink_dash(tmp_path, capsys):
    dev = char_null(tmp_path)
    files.write_atomic(dev, "x\n")
    assert stat.S_ISCHR(os.lstat(dev).st_mode)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = {}
    t = threading.Thread(target=lambda: got.setdefault("text", open(fifo).read()))
    t.start()
    files.write_atomic(fifo, "through the fifo\n")
    t.join(10)
    assert got["text"] == "through the fifo\n" and stat.S_ISFIFO(os.lstat(fifo).st_mode)
    (tmp_path / "real.txt").write_text("old")
    (tmp_path / "link.txt").symlink_to("real.txt")
    files.write_atomic(tmp_path / "link.txt", "new\n")
    assert os.path.islink(tmp_path / "link.txt") and (tmp_path / "real.txt").read_text() == "new\n"
    capsys.readouterr()
    files.write_atomic("-", "to stdout\n")
    assert capsys.readouterr().out == "to stdout\n" and not (tmp_path / "-").exists()
    assert leftovers(tmp_path) == []


def test_output_file_error_inside_block_leaves_old_file_and_no_temporary(tmp_path):
    out = tmp_path / "o.txt"
    out.write_text("old\n")
    with pytest.raises(RuntimeError):
        with files.output_file(out) as fh:
            fh.write("half")
            raise RuntimeError("stop")
    assert out.read_text() == "old\n" and leftovers(tmp_path) == []
    with pytest.raises(IsADirectoryError):
        files.write_atomic(tmp_path, "x")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_cleanup_on_signal_removes_temporaries_and_dies_of_the_signal(tmp_path, sig):
    script = (
        "import sys, time\n"
        "from brakeutil import files\n"
        "files.cleanup_on_signal()\n"
        f"with files.output_file({str(tmp_path / 'out.txt')!r}) as fh:\n"
        "    fh.write('partial'); fh.flush(); print('ready', flush=True); time.sleep(60)\n")
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT / "tools")})
    assert p.stdout.readline().strip() == "ready"
    assert len(leftovers(tmp_path)) == 1                 # the temporary exists while it writes
    p.send_signal(sig)
    p.communicate(timeout=30)
    assert p.returncode == -sig
    assert os.listdir(tmp_path) == []


def _candump(tmp_path):
    lines = []
    for k, (fid, data) in enumerate(FRAMES):
        sep = "##0" if len(data) > 8 else "#"
        lines.append(f"({1000 + k * 0.005:.6f}) vcan0 {fid:03X}{sep}{data.hex().upper()}")
    dump = tmp_path / "dump.log"
    dump.write_text("\n".join(lines) + "\n")
    return dump


def test_can_monitor_summary_json_to_char_device_and_dash(tmp_path, capsys):
    dev = char_null(tmp_path)
    dump = _candump(tmp_path)
    assert can_monitor.main(["--candump", str(dump), "--summary-json", str(dev)], out=open(os.devnull, "w")) == 0
    assert stat.S_ISCHR(os.lstat(dev).st_mode)
    capsys.readouterr()
    assert can_monitor.main(["--candump", str(dump), "--summary-json", "-"], out=open(os.devnull, "w")) == 0
    assert json.loads(capsys.readouterr().out)["frames"] == len(FRAMES)
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_can_monitor_log_written_by_python_can_read_back_frame_for_frame(tmp_path, suffix):
    dump = _candump(tmp_path)
    log = tmp_path / f"out{suffix}"
    assert can_monitor.main(["--candump", str(dump), "--log", str(log)], out=open(os.devnull, "w")) == 0
    back = list(can.LogReader(str(log)))
    assert [(m.arbitration_id, bytes(m.data), m.is_fd) for m in back] == [
        (fid, data, len(data) > 8) for fid, data in FRAMES]
    # ASC and BLF keep the times relative to the log's start
    assert [round(m.timestamp - back[0].timestamp, 6) for m in back] == [k * 0.005 for k in range(len(FRAMES))]
    assert leftovers(tmp_path) == []


def test_can_monitor_log_unknown_suffix_one_line_exit_2(tmp_path, capsys):
    rc = can_monitor.main(["--candump", str(_candump(tmp_path)), "--log", str(tmp_path / "x.trc")])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--log" in err[0] and "unknown log format .trc" in err[0]
    assert not (tmp_path / "x.trc").exists()


def _lcm_log(path):
    """A two-tick lcm-logger log of one DBC frame per tick (bundles by canlink.pycan_lcm.BundleCodec)."""
    import struct

    from canlink.dbc import Codec
    from canlink.pycan_lcm import BundleCodec
    codec = Codec.open()
    lim = codec.message("BMS_LIMITS")
    bc = BundleCodec()
    blob = b""
    for k in range(2):
        data = codec.encode(lim, {"bms_charge_power_limit_W": 30000, "bms_charge_current_limit_mA": 150000}, k).data
        payload = bc.encode(7, k, [(lim.frame_id, data)])
        ch = b"BRAKE_PLANT_TX"
        blob += struct.pack(">IqqII", 0xEDA1DA01, k, 1_000_000 + 5000 * k, len(ch), len(payload)) + ch + payload
    path.write_bytes(blob)
    return path


def test_lcm_log_csv_out_to_char_device_symlink_and_dash(tmp_path):
    log = _lcm_log(tmp_path / "run.lcmlog")
    dev = char_null(tmp_path)
    tool = ROOT / "tools" / "lcm_log_csv.py"
    r = run_tool(tool, str(log), "--out", str(dev), "--no-plot")
    assert r.returncode == 0, r.stderr
    assert stat.S_ISCHR(os.lstat(dev).st_mode)
    r = run_tool(tool, str(log), "--out", "-", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("time_s,tick,session,channel,id,message") and len(r.stdout.splitlines()) == 3
    (tmp_path / "real.csv").write_text("old\n")
    (tmp_path / "link.csv").symlink_to("real.csv")
    r = run_tool(tool, str(log), "--out", str(tmp_path / "link.csv"), "--no-plot")
    assert r.returncode == 0 and os.path.islink(tmp_path / "link.csv")
    assert (tmp_path / "real.csv").read_text().startswith("time_s,")
    assert not (tmp_path / "-").exists() and leftovers(tmp_path) == []
