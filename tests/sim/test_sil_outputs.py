"""build/host/sil's output files (host_sim/outfile.c), options and progress line.

A device, FIFO or symlink given as an output is written in place and survives the run (root made
every regular-file replacement of /dev/null or /dev/stdout a real hazard); a regular file is
still replaced atomically; - is stdout; SIGINT/SIGTERM leave no temporary; a repeated
single-valued option is refused by name; a run longer than 2 s wall shows a progress line on a
terminal only, and --quiet silences it.
"""

from __future__ import annotations

import json
import os
import pty
import select
import signal
import stat
import subprocess
import threading
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
SHORT = ["--brake-z", "0.3", "--v0-kmh", "30"]


def sil(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([SIL, *args], capture_output=True, text=True, timeout=120, **kw)


def one_line_error(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


def no_tmp(folder) -> list[str]:
    return [n for n in os.listdir(folder) if n.endswith(".tmp") or ".tmp." in n]


def cruise_cycle(path, seconds: int) -> None:
    """A cycle that drives 15 m/s for most of `seconds` (long, cheap runs)."""
    with open(path, "w") as f:
        f.write("time_s,speed_mps\n0,0\n20,15\n")
        f.write(f"{seconds - 20},15\n{seconds},0\n")


def test_outputs_char_device_summary_and_trace_stays_char_device(tmp_path):
    dev = tmp_path / "null"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    r = sil(*SHORT, "--summary-json", str(tmp_path / "s.json"), "--trace-csv", str(dev))
    assert r.returncode == 0, r.stderr
    r = sil(*SHORT, "--summary-json", str(dev), "--ctrl-trace-csv", str(tmp_path / "c.csv"))
    assert r.returncode == 0, r.stderr
    assert stat.S_ISCHR(os.lstat(dev).st_mode) and os.major(os.lstat(dev).st_rdev) == 1
    assert no_tmp(tmp_path) == []


def test_outputs_full_device_one_line_exit_2_device_kept_no_other_output(tmp_path):
    full = tmp_path / "full"
    os.mknod(full, stat.S_IFCHR | 0o666, os.makedev(1, 7))      # /dev/full: every write fails ENOSPC
    trace = tmp_path / "t.csv"
    mf4 = tmp_path / "t.mf4"
    line = one_line_error(sil(*SHORT, "--summary-json", str(full), "--trace-csv", str(trace), "--trace-mf4", str(mf4)))
    assert line.startswith(f"sil: {full}: cannot write") and "No space left" in line
    assert stat.S_ISCHR(os.lstat(full).st_mode)
    assert sorted(os.listdir(tmp_path)) == ["full"]       # neither the trace nor the MDF 4 file was put in place
    # a failed run leaves the old files as they were
    trace.write_text("old trace\n")
    mf4.write_text("old mf4\n")
    one_line_error(sil(*SHORT, "--summary-json", str(full), "--trace-csv", str(trace), "--trace-mf4", str(mf4)))
    assert trace.read_text() == "old trace\n" and mf4.read_text() == "old mf4\n"
    assert sorted(os.listdir(tmp_path)) == ["full", "t.csv", "t.mf4"]


def test_outputs_fifo_written_in_place_reader_gets_the_summary(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = {}

    def reader():
        with open(fifo) as f:
            got["text"] = f.read()

    t = threading.Thread(target=reader)
    t.start()
    r = sil(*SHORT, "--summary-json", str(fifo))
    t.join(30)
    assert r.returncode == 0, r.stderr
    assert json.loads(got["text"])["vehicle"] == "ma2020"
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert no_tmp(tmp_path) == []


def test_outputs_symlink_followed_link_kept_target_replaced(tmp_path):
    target = tmp_path / "real.json"
    target.write_text("old\n")
    os.chmod(target, 0o640)
    link = tmp_path / "link.json"
    link.symlink_to("real.json")
    dangling = tmp_path / "dangling.csv"
    dangling.symlink_to("made_by_the_run.csv")
    r = sil(*SHORT, "--summary-json", str(link), "--trace-csv", str(dangling))
    assert r.returncode == 0, r.stderr
    assert os.path.islink(link) and os.readlink(link) == "real.json"
    assert json.loads(target.read_text())["vehicle"] == "ma2020"
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o640          # a replaced file keeps its mode
    assert os.path.islink(dangling)
    assert (tmp_path / "made_by_the_run.csv").read_text().startswith("time_s,")
    assert no_tmp(tmp_path) == []


def test_outputs_regular_file_replaced_atomically_new_inode(tmp_path):
    out = tmp_path / "s.json"
    out.write_text("old\n")
    before = os.stat(out).st_ino
    r = sil(*SHORT, "--summary-json", str(out))
    assert r.returncode == 0, r.stderr
    assert os.stat(out).st_ino != before and json.loads(out.read_text())["vehicle"] == "ma2020"


def test_outputs_dash_is_stdout_report_lines_move_to_stderr(tmp_path):
    r = sil(*SHORT, "--summary-json", "-", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["vehicle"] == "ma2020"
    assert "sil: ma2020 brake_z:" in r.stderr
    assert os.listdir(tmp_path) == []                    # no file named '-'
    r = sil(*SHORT, "--trace-csv", "-", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith("time_s,speed_mps,") and os.listdir(tmp_path) == []


def test_outputs_directory_target_one_line_exit_2(tmp_path):
    line = one_line_error(sil(*SHORT, "--summary-json", str(tmp_path)))
    assert line == f"sil: {tmp_path}: cannot write (is a directory)"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_outputs_signal_during_run_leaves_no_tmp(tmp_path, sig):
    cycle = tmp_path / "long.csv"
    cruise_cycle(cycle, 20000)
    out = tmp_path / "out"
    out.mkdir()
    p = subprocess.Popen([SIL, "--cycle", str(cycle), "--trace-csv", str(out / "t.csv"), "--ctrl-trace-csv",
                          str(out / "c.csv"), "--summary-json", str(out / "s.json"), "--trace-mf4",
                          str(out / "t.mf4")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         env={**os.environ, "TMPDIR": str(tmp_path)})
    deadline = time.monotonic() + 20
    while not (out / "t.csv.tmp").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert (out / "t.csv.tmp").exists(), "the run never opened its trace"
    time.sleep(0.2)
    p.send_signal(sig)
    p.communicate(timeout=30)
    assert p.returncode == -sig
    assert os.listdir(out) == []
    assert [n for n in os.listdir(tmp_path) if n.startswith("sil_mf4_")] == []   # --trace-mf4's private CSV


@pytest.mark.parametrize("args, opt", [
    (["--brake-z", "0.3", "--brake-z", "0.4"], "--brake-z"),
    (["--brake-z", "0.3", "--vehicle", "ma2020", "--vehicle", "yang2020"], "--vehicle"),
    (["--brake-z", "0.3", "--summary-json", "a.json", "--summary-json", "b.json"], "--summary-json"),
    (["--brake-z", "0.3", "--link", "inproc", "--link-fault", "bms-crc@1:1", "--link-fault", "bms-dlc@1:1"],
     "--link-fault"),
])
def test_options_single_valued_given_twice_named_exit_2(tmp_path, args, opt):
    line = one_line_error(sil(*args, cwd=tmp_path))
    assert line == f"sil: {opt}: given twice (it takes one value)"
    assert os.listdir(tmp_path) == []


def test_options_fault_stays_repeatable(tmp_path):
    r = sil(*SHORT, "--fault", "wheel-fl-zero@0.5", "--fault", "wheel-rr-zero@0.5",
            "--summary-json", str(tmp_path / "s.json"))
    assert r.returncode == 0, r.stderr
    assert len(json.loads((tmp_path / "s.json").read_text())["faults"]) == 2


def _run_on_pty(args) -> tuple[int, str]:
    """Run sil with stderr on a pseudo-terminal (stdout to a pipe); (exit status, what the pty got)."""
    master, slave = pty.openpty()
    p = subprocess.Popen([SIL, *args], stdout=subprocess.PIPE, stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    chunks = []
    while True:
        ready, _, _ = select.select([master], [], [], 60)
        if not ready:
            break
        try:
            data = os.read(master, 4096)
        except OSError:          # EIO: the child closed its end
            break
        if not data:
            break
        chunks.append(data)
    p.communicate(timeout=60)
    os.close(master)
    return p.returncode, b"".join(chunks).decode("utf-8", "replace")


def test_progress_on_terminal_after_2_s_quiet_or_file_silent(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    cycle = tmp_path / "long.csv"
    cruise_cycle(cycle, 30000)          # cruising is calm (5 ms substeps): 3 000-10 000x real time, 3-10 s

    def to_file():
        with open(tmp_path / "err.txt", "w") as err:
            r = subprocess.run([SIL, "--cycle", str(cycle)], stdout=subprocess.PIPE, stderr=err, timeout=300)
        return r.returncode, (tmp_path / "err.txt").read_text()

    def timed(fn, *a):
        t0 = time.monotonic()
        out = fn(*a)
        return out, time.monotonic() - t0

    # The three runs at once (each gets slower, which only lengthens what they must show).
    with ThreadPoolExecutor(3) as ex:
        tty = ex.submit(timed, _run_on_pty, ["--cycle", str(cycle)])
        quiet = ex.submit(timed, _run_on_pty, ["--cycle", str(cycle), "--quiet"])
        fil = ex.submit(timed, to_file)
        (rc, text), wall = tty.result()
        (rc_q, text_q), wall_q = quiet.result()
        (rc_f, text_f), wall_f = fil.result()
    if min(wall, wall_q, wall_f) < 2.5:
        pytest.fail(f"a run took {min(wall, wall_q, wall_f):.1f} s: too short to show the progress line (needs > 2 s)")
    assert rc == 0 and " / 30000 s simulated, " in text and "x real time" in text and "%" in text
    assert "30000 / 30000 s simulated, 100 %" in text            # the last line shows where the run ended
    assert rc_q == 0 and "simulated" not in text_q
    assert rc_f == 0 and "simulated" not in text_f


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(x) for x in f.read().split()]
    except OSError:
        return []


def test_outputs_sigterm_during_mf4_conversion_ends_converter_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    p = subprocess.Popen([SIL, *SHORT, "--trace-csv", str(out / "t.csv"), "--trace-mf4", str(out / "t.mf4")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env={**os.environ, "TMPDIR": str(tmp_path)})
    deadline = time.monotonic() + 30
    child = []
    while not child and time.monotonic() < deadline and p.poll() is None:
        child = _children(p.pid)
        time.sleep(0.01)
    assert child, "the converter never started"
    p.send_signal(signal.SIGTERM)
    p.communicate(timeout=30)
    assert p.returncode == -signal.SIGTERM
    deadline = time.monotonic() + 30                     # the converter is gone (or a zombie) soon after
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{child[0]}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                    break
        except OSError:
            break
        time.sleep(0.05)
    assert time.monotonic() < deadline, "the converter went on after the sil died"
    time.sleep(0.2)
    assert os.listdir(out) == []          # the outputs are put in place together, after the conversion
    assert [n for n in os.listdir(tmp_path) if n != "out"] == []


def test_outputs_dev_stdout_and_dev_fd_redirected_to_a_file_written_through_the_descriptor(tmp_path):
    """As root, /dev/stdout used to be replaced by a regular file; redirected to a file, the rename
    went over that file. Now the descriptor itself is written: same inode, whole JSON."""
    out = tmp_path / "out.json"
    with open(out, "w") as fh:
        ino = os.fstat(fh.fileno()).st_ino
        r = subprocess.run([SIL, *SHORT, "--summary-json", "/dev/stdout"], stdout=fh, stderr=subprocess.PIPE,
                           text=True, timeout=60)
    assert r.returncode == 0 and "sil: ma2020 brake_z:" in r.stderr       # report lines moved to stderr
    assert os.stat(out).st_ino == ino and json.loads(out.read_text())["vehicle"] == "ma2020"
    assert os.path.islink("/dev/stdout") or stat.S_ISCHR(os.lstat("/dev/stdout").st_mode)
    fd3 = tmp_path / "fd3.csv"
    with open(fd3, "w") as fh:
        r = subprocess.run([SIL, *SHORT, "--trace-csv", f"/dev/fd/{fh.fileno()}"], pass_fds=(fh.fileno(),),
                           capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert fd3.read_text().startswith("time_s,speed_mps,") and no_tmp(tmp_path) == []


def test_outputs_ecu_trace_to_char_device_stays_char_device(tmp_path):
    """sil --ecu-trace-csv is written by build/host/brake_ecu (host_sim/ecu/ecu_trace.c): same rule."""
    dev = tmp_path / "null"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    r = sil(*SHORT, "--link", "lcm", "--ecu-trace-csv", str(dev))
    assert r.returncode == 0, r.stderr
    assert stat.S_ISCHR(os.lstat(dev).st_mode) and no_tmp(tmp_path) == []
    r = sil(*SHORT, "--link", "lcm", "--ecu-trace-csv", str(tmp_path / "e.csv"))
    assert r.returncode == 0 and (tmp_path / "e.csv").read_text().startswith("ecu_time_us,")
