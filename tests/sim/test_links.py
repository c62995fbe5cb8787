# SPDX-License-Identifier: MIT
"""Equivalence of the SIL's controller links: the same scenario with
brake_ctrl_step called directly, over in-process CAN frames (--link inproc)
and over LCM to the separate build/host/brake_ecu process in lockstep
(--link lcm, UDP multicast ttl=0) gives a byte-identical per-tick trace
(controller outputs, actuator response, plant state) and summary JSON. The
CAN signals map the firmware's integer units exactly, so all three are equal.
Also the --link options' bad-input contract, and the real-time mode (--timing
realtime): a run completes and reports latency and deadline misses
consistently, while lockstep summaries carry no real-time fields."""
import csv
import json
import os
import re
import signal
import subprocess
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
ECU = os.path.join(ROOT, "build", "host", "brake_ecu")

CASES = {
    "ma2020_z035_launch": ["--brake-z", "0.35", "--launch", "--ramp-s", "0"],
    "ma2020_z075_emergency": ["--brake-z", "0.75", "--v0-kmh", "80", "--ramp-s", "0"],
    "yang2020_efficiency_z02": ["--vehicle", "yang2020", "--strategy", "efficiency", "--brake-z", "0.2",
                                "--v0-kmh", "100", "--no-road-load"],
    "udds_first_120s_independent": ["--cycle", os.path.join(ROOT, "tables", "cycles", "udds.csv"),
                                    "--max-time", "120", "--hydraulic", "independent"],
}


def run(tmp_path, name, args, link):
    tag = link or "direct"
    summary = tmp_path / f"{name}.{tag}.json"
    trace = tmp_path / f"{name}.{tag}.csv"
    cmd = [SIL, *args, "--summary-json", str(summary), "--trace-csv", str(trace)]
    if link:
        cmd += ["--link", link]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return summary.read_bytes(), trace.read_bytes()


@pytest.mark.parametrize("name", sorted(CASES))
def test_links_direct_inproc_lcm_identical_every_tick(tmp_path, name):
    args = CASES[name]
    direct = run(tmp_path, name, args, None)
    inproc = run(tmp_path, name, args, "inproc")
    lcm = run(tmp_path, name, args, "lcm")
    assert direct[1].count(b"\n") > 100
    assert inproc[1] == direct[1], "inproc trace differs from the direct call"
    assert lcm[1] == inproc[1], "LCM trace differs from inproc"
    assert inproc[0] == direct[0] and lcm[0] == inproc[0], "summaries differ"


@pytest.mark.parametrize("args,needle", [
    (["--link", "can"], "--link: unknown link"),
    (["--link", "inproc", "--ecu", ECU], "--ecu: --ecu needs --link lcm or --link vcan"),
    (["--link", "vcan", "--lcm-url", "udpm://239.255.76.67:7667?ttl=0"], "--lcm-url: --lcm-url needs --link lcm"),
    (["--link", "lcm", "--can-if", "vcan0"], "--can-if: --can-if needs --link vcan"),
    (["--link", "vcan", "--can-if", "novcan9"], "--can-if: cannot open SocketCAN interface 'novcan9'"),
    (["--link", "lcm", "--ecu", "/nonexistent/brake_ecu"], "--ecu: /nonexistent/brake_ecu: not an executable"),
    (["--link-fault", "bms-crc@1:0.1"], "--link-fault: needs --link inproc, lcm or vcan"),
    (["--link", "inproc", "--link-fault", "bms-fire@1:0.1"], "--link-fault: unknown fault 'bms-fire'"),
    (["--link", "inproc", "--link-fault", "bms-crc@1"], "--link-fault: expected KIND@T:D"),
    (["--link", "lcm", "--timing", "fast"], "--timing: unknown timing 'fast' (known: lockstep, realtime)"),
    (["--timing", "realtime"], "--timing: realtime needs --link lcm or --link vcan"),
    (["--link", "inproc", "--timing", "realtime"], "--timing: realtime needs --link lcm or --link vcan"),
    (["--link", "inproc", "--ecu-trace-csv", "/tmp/ecu.csv"], "--ecu-trace-csv: needs --link lcm or --link vcan"),
    (["--link", "lcm", "--ecu-trace-csv", "/nonexistent/dir/ecu.csv"], "/nonexistent/dir/ecu.csv.tmp: cannot create"),
    (["--link", "lcm", "--rt-priority", "80"], "--rt-priority: needs --timing realtime"),
    (["--link", "lcm", "--ecu-cpu", "1"], "--ecu-cpu: needs --timing realtime"),
    (["--link", "lcm", "--timing", "realtime", "--rt-priority", "100"], "--rt-priority: not a whole number in 0..99"),
    (["--link", "lcm", "--timing", "realtime", "--ecu-cpu", "one"], "--ecu-cpu: not a whole number in 0..1023"),
])
def test_links_bad_option_one_line_exit_2_no_output(tmp_path, args, needle):
    out = tmp_path / "s.json"
    trace = tmp_path / "t.csv"
    r = subprocess.run([SIL, "--brake-z", "0.2", *args, "--summary-json", str(out), "--trace-csv", str(trace)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert not out.exists() and not trace.exists()
    assert not any(tmp_path.iterdir())


def test_brake_ecu_bad_option_one_line_exit_2():
    r = subprocess.run([ECU, "--session", "x", "--lcm-url", "udpm://239.255.76.67:7667?ttl=0"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert r.stderr.strip() == "brake_ecu: --session: not a whole number >= 0"


@pytest.mark.parametrize("args,line", [
    (["--timing", "fast"], "brake_ecu: --timing: unknown timing 'fast' (known: lockstep, realtime)"),
    (["--trace-csv", "/nonexistent/dir/e.csv"],
     "brake_ecu: --trace-csv: /nonexistent/dir/e.csv.tmp: cannot create (No such file or directory)"),
    (["--rt-priority", "-1"], "brake_ecu: --rt-priority: not a whole number in 0..99"),
    (["--cpu", "2048"], "brake_ecu: --cpu: not a whole number in 0..1023"),
])
def test_brake_ecu_bad_timing_or_trace_one_line_exit_2(args, line):
    r = subprocess.run([ECU, "--session", "1", "--lcm-url", "udpm://239.255.76.67:7667?ttl=0", *args],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert r.stderr.strip() == line


RT_ARGS = ["--brake-z", "0.5", "--v0-kmh", "30", "--ramp-s", "0"]   # about 1.9 s to standstill


def test_links_realtime_lcm_completes_reports_latency_and_misses(tmp_path):
    summary = tmp_path / "rt.json"
    ecu_trace = tmp_path / "ecu.csv"
    r = subprocess.run([SIL, *RT_ARGS, "--link", "lcm", "--timing", "realtime", "--summary-json", str(summary),
                        "--ecu-trace-csv", str(ecu_trace)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    s = json.loads(summary.read_text())
    assert s["stopped"], "the real-time run brakes to standstill"
    rt = s["realtime"]
    assert rt["link"] == "lcm" and rt["tick_us"] == 5000
    assert rt["ticks"] == s["ticks"], "one real-time tick per SIL tick"
    assert rt["answered"] + rt["unanswered"] == rt["ticks"]
    # Each tick begun is either answered before the next tick's deadline or counted as exactly one
    # miss (host_sim/link_rt.h), so a tick never answered is always a miss, and no tick misses twice.
    assert rt["unanswered"] <= rt["deadline_misses"] <= rt["ticks"]
    # A reply is a round trip, so no latency is zero, and the percentiles are ordered
    # (all defined when every tick was answered).
    lat = [rt["latency_p50_us"], rt["latency_p99_us"], rt["latency_max_us"]]
    if rt["unanswered"] == 0:
        assert 0 < lat[0] <= lat[1] <= lat[2], lat
    assert f"sil: realtime lcm: {rt['ticks']} ticks of 5000 us" in r.stdout
    # The histogram holds every answered tick once, in bins that cover the percentiles.
    h = rt["latency_histogram"]
    assert h["bin_us"] > 0 and sum(h["counts"]) == rt["answered"]
    if rt["unanswered"] == 0:
        top = len(h["counts"]) - 1
        assert h["counts"][min(lat[2] // h["bin_us"], top)] > 0
        assert not any(h["counts"][min(lat[2] // h["bin_us"], top) + 1:])
    assert isinstance(rt["plant_sched_fifo"], bool)
    # The ECU checks every period against its deadline and says how it was scheduled.
    assert re.search(r"brake_ecu: real time( \(SCHED_FIFO\))?: \d+ periods ended after their deadline", r.stderr)
    # The ECU stepped on its own clock (not tick x 5 ms) and recorded every step.
    with open(ecu_trace, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 100
    t = [int(x["ecu_time_us"]) for x in rows]
    assert t == sorted(t) and any(b - a != 5000 for a, b in zip(t, t[1:]))
    assert max(int(x["plant_tick"]) for x in rows) == s["ticks"] - 1


def test_links_realtime_cpu_refused_named_on_stderr_run_goes_on(tmp_path):
    """A part of the real-time scheduling the system refuses (here a CPU this machine does not
    have) is named in one line by the ECU, which runs on without it."""
    summary = tmp_path / "rt.json"
    r = subprocess.run([SIL, *RT_ARGS, "--max-time", "0.5", "--link", "lcm", "--timing", "realtime",
                        "--ecu-cpu", "1023", "--summary-json", str(summary)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    refused = [ln for ln in r.stderr.splitlines() if "no CPU affinity" in ln]
    assert len(refused) == 1 and refused[0].startswith("brake_ecu: real time: ") and \
        refused[0].endswith("; running without it"), r.stderr
    assert json.loads(summary.read_text())["realtime"]["ticks"] == 100


def test_links_lockstep_summary_has_no_realtime_fields_ecu_trace_on_tick_clock(tmp_path):
    summary = tmp_path / "ls.json"
    ecu_trace = tmp_path / "ecu.csv"
    r = subprocess.run([SIL, *RT_ARGS, "--link", "lcm", "--timing", "lockstep", "--summary-json", str(summary),
                        "--ecu-trace-csv", str(ecu_trace)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    s = json.loads(summary.read_text())
    assert "realtime" not in s and "realtime" not in r.stdout
    with open(ecu_trace, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == s["ticks"]
    assert [int(x["ecu_time_us"]) for x in rows] == [5000 * k for k in range(len(rows))]
    assert [int(x["plant_tick"]) for x in rows] == list(range(len(rows)))


def _children(pid):
    """PIDs whose parent is pid (from /proc)."""
    kids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat", encoding="utf-8") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                kids.append(int(d))
    return kids


def test_links_realtime_ecu_stalled_past_deadline_miss_counted_exec_safe_state_under_fifo(tmp_path):
    """The ECU is stopped (SIGSTOP) for 30 ms, as a preempted or stalled loop would be: that period
    ends after its deadline and is counted. With SCHED_FIFO the host is a real-time target and the
    miss is DIAG_ID_EXEC, whose latched safe state takes regen off both axles and brakes with the
    hydraulics alone; without SCHED_FIFO it is only counted and regen goes on."""
    summary = tmp_path / "rt.json"
    ecu_trace = tmp_path / "ecu.csv"
    p = subprocess.Popen([SIL, "--brake-z", "0.2", "--v0-kmh", "60", "--ramp-s", "0", "--max-time", "3",
                          "--link", "lcm", "--timing", "realtime", "--summary-json", str(summary),
                          "--ecu-trace-csv", str(ecu_trace)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        time.sleep(1.5)
        ecus = _children(p.pid)
        assert len(ecus) == 1, ecus
        os.kill(ecus[0], signal.SIGSTOP)
        time.sleep(0.03)
        os.kill(ecus[0], signal.SIGCONT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    m = re.search(r"brake_ecu: real time( \(SCHED_FIFO\))?: (\d+) periods ended after their deadline", err)
    assert m and int(m.group(2)) >= 1, err
    with open(ecu_trace, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    def regen_N(r):
        return int(r["force_regen_front_N"]) + int(r["force_regen_rear_N"])

    assert all(int(r["force_demand_N"]) > 0 for r in rows[10:]), "braking from the start to the end"
    assert regen_N(rows[100]) > 0, "regen brakes before the stall"
    if m.group(1):
        k = next(i for i, r in enumerate(rows) if i > 100 and regen_N(r) == 0)
        assert 1.0 < int(rows[k]["ecu_time_us"]) / 1e6 < 2.5, "regen goes when the stall came"
        # Within the 1 N of the split's rounding (firmware/ecu.h).
        assert all(regen_N(r) == 0 and abs(int(r["force_hyd_front_N"]) + int(r["force_hyd_rear_N"]) -
                                           int(r["force_demand_N"])) <= 1 for r in rows[k:]), \
            "latched: the hydraulics brake alone"
    else:
        assert all(regen_N(r) > 0 for r in rows[100:]), "without SCHED_FIFO a late period is counted, not acted on"
