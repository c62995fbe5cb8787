"""Link bench (make bench): lockstep ticks per second and real-time latency over the links.

For each link (--links, default lcm; vcan needs AF_CAN, i.e. inside the VM of tools/vcan_vm.py,
which --vm boots with `vcan_vm.py --bench`):
- lockstep: `sil --cycle UDDS --max-time LOCKSTEP_S --link L`, ticks / wall seconds (the wall
  time includes starting and stopping build/host/brake_ecu);
- realtime: `sil ... --max-time REALTIME_S --link L --timing realtime --rt-priority P` (plant and
  ECU with SCHED_FIFO at P and locked memory where the system grants it), the summary's latency
  p50 / p99 / max (us), the lateness (latency minus the ECU's deliberate half-period offset),
  deadline misses at the control rate, and the latency histogram of all runs together.
Each is repeated RUNS times; the table quotes the median with the range of the runs. Unless
--no-pacing, `build/host/bench --pacing` first measures the machine's own wake-up lateness of a
bare loop at the control tick, and `cyclictest` (Debian rt-tests) measures the same host's
wake-up latency at the same interval and priority for REALTIME_S: the floors under the
real-time figures, from the same run. Writes --json atomically. Bad options: one line, exit
status 2.
"""
import argparse
import datetime
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from brakeutil import paths
from brakeutil.files import write_atomic

ROOT = str(paths.ROOT)
UDDS = str(paths.CYCLES / "udds.csv")
RUN_TIMEOUT_S = 900


def fail(msg):
    print(f"link_bench: {msg}", file=sys.stderr)
    return 2


def run_sil(sil, args, tmp):
    summary = os.path.join(tmp, "s.json")
    t0 = time.monotonic()
    r = subprocess.run([sil, *args, "--summary-json", summary], capture_output=True, text=True,
                       timeout=RUN_TIMEOUT_S)
    wall = time.monotonic() - t0
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1]
        raise RuntimeError(f"{' '.join(os.path.basename(x) for x in [sil, *args])}: {last}")
    with open(summary, encoding="utf-8") as f:
        return json.load(f), wall


def med_range(xs):
    xs = [x for x in xs if x is not None]
    if not xs:
        return None
    return {"median": statistics.median(xs), "min": min(xs), "max": max(xs), "runs": xs}


def lateness(latency_us, tick_us):
    """Latency minus the ECU's deliberate schedule offset: it steps half a period after the plant's frames."""
    return None if latency_us is None or latency_us < 0 else latency_us - tick_us // 2


def add_hist(total, h):
    if total is None:
        return {"bin_us": h["bin_us"], "counts": list(h["counts"])}
    if total["bin_us"] != h["bin_us"] or len(total["counts"]) != len(h["counts"]):
        raise RuntimeError("latency histograms of different bins")
    total["counts"] = [x + y for x, y in zip(total["counts"], h["counts"])]
    return total


def bench_link(sil, link, a, tmp):
    link_args = ["--link", link] + (["--can-if", a.can_if] if link == "vcan" else [])
    base = ["--cycle", a.cycle]
    rates = []
    for _ in range(a.runs):
        s, wall = run_sil(sil, [*base, "--max-time", str(a.lockstep_s), *link_args], tmp)
        rates.append(s["ticks"] / wall)
    rt = {"p50": [], "p99": [], "max": [], "misses": [], "ticks": [], "late99": [], "latemax": [], "fifo": []}
    hist = None
    for k in range(a.runs):
        print(f"link_bench: {link} realtime run {k + 1}/{a.runs} ({a.realtime_s:g} s)", file=sys.stderr, flush=True)
        s, _ = run_sil(sil, [*base, "--max-time", str(a.realtime_s), *link_args, "--timing", "realtime",
                             "--rt-priority", str(a.rt_priority)], tmp)
        r = s["realtime"]
        rt["p50"].append(r["latency_p50_us"])
        rt["p99"].append(r["latency_p99_us"])
        rt["max"].append(r["latency_max_us"])
        rt["late99"].append(lateness(r["latency_p99_us"], r["tick_us"]))
        rt["latemax"].append(lateness(r["latency_max_us"], r["tick_us"]))
        rt["misses"].append(r["deadline_misses"])
        rt["ticks"].append(r["ticks"])
        rt["fifo"].append(r["plant_sched_fifo"])
        tick_us = r["tick_us"]
        hist = add_hist(hist, r["latency_histogram"])
    return {"lockstep_s": a.lockstep_s, "lockstep_ticks_per_s": med_range(rates),
            "realtime_s": a.realtime_s, "realtime_ticks": rt["ticks"][0], "rt_priority": a.rt_priority,
            "tick_us": tick_us,
            "sched_fifo": all(rt["fifo"]),
            "latency_p50_us": med_range(rt["p50"]), "latency_p99_us": med_range(rt["p99"]),
            "latency_max_us": med_range(rt["max"]), "lateness_p99_us": med_range(rt["late99"]),
            "lateness_max_us": med_range(rt["latemax"]), "deadline_misses": med_range(rt["misses"]),
            "deadline_misses_total": sum(rt["misses"]), "latency_histogram": hist}


CYCLIC_MAX_US = 10000   # cyclictest's histogram range (-h): latencies beyond it count as overflows


def cyclictest(seconds, interval_us, priority):
    """cyclictest on this host, one thread, memory locked, at the control interval and priority:
    {min_us, avg_us, max_us, p99_us, cycles, overflows}. None when rt-tests is not installed."""
    exe = shutil.which("cyclictest")
    if exe is None:
        return None
    cmd = [exe, "-q", "-m", "-t1", f"-p{priority}", f"-i{interval_us}", f"-D{int(round(seconds))}",
           f"-h{CYCLIC_MAX_US}"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1]
        raise RuntimeError(f"cyclictest: {last}")
    counts = {}
    figs = {}
    for line in r.stdout.splitlines():
        m = re.match(r"^(\d+)\s+(\d+)\s*$", line)
        if m:
            counts[int(m.group(1))] = int(m.group(2))
            continue
        m = re.match(r"^# (Min|Avg|Max) Latencies:\s+(\d+)", line)
        if m:
            figs[m.group(1).lower()] = int(m.group(2))
        m = re.match(r"^# Histogram Overflows:\s+(\d+)", line)
        if m:
            figs["overflows"] = int(m.group(1))
    n = sum(counts.values()) + figs.get("overflows", 0)
    if n == 0 or "max" not in figs:
        raise RuntimeError(f"cyclictest: no histogram in its output ({' '.join(cmd)})")
    rank, seen, p99 = (99 * n + 99) // 100, 0, None
    for us in sorted(counts):
        seen += counts[us]
        if seen >= rank:
            p99 = us
            break
    return {"min_us": figs.get("min"), "avg_us": figs.get("avg"), "max_us": figs["max"], "p99_us": p99,
            "cycles": n, "overflows": figs.get("overflows", 0), "interval_us": interval_us, "priority": priority,
            "seconds": int(round(seconds))}


def pacing(bench, seconds):
    r = subprocess.run([bench, "--pacing", str(seconds), "--json"], capture_output=True, text=True,
                       timeout=RUN_TIMEOUT_S)
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1]
        raise RuntimeError(f"bench --pacing {seconds}: {last}")
    return json.loads(r.stdout)


def fmt(m, nd=0):
    if m is None:
        return "n/a"
    f = (lambda x: f"{x:.{nd}f}")
    return f"{f(m['median'])} ({f(m['min'])}-{f(m['max'])})"


def table(res):
    lines = [f"link bench {res['date']} ({res['runs']} runs each; median (min-max))",
             "| link | lockstep ticks/s | realtime ticks | SCHED_FIFO | latency p50 us | p99 us | max us | "
             "lateness p99 us | lateness max us | deadline misses (all runs) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for link, r in sorted(res["links"].items()):
        fifo = r.get("sched_fifo")
        lines.append(f"| {link}{' (VM)' if r.get('in_vm') else ''} | {fmt(r['lockstep_ticks_per_s'])} | "
                     f"{r['realtime_ticks']} | {'n/a' if fifo is None else ('yes' if fifo else 'no')} | "
                     f"{fmt(r['latency_p50_us'])} | {fmt(r['latency_p99_us'])} | "
                     f"{fmt(r['latency_max_us'])} | {fmt(r.get('lateness_p99_us'))} | {fmt(r.get('lateness_max_us'))} | "
                     f"{fmt(r['deadline_misses'])} ({r.get('deadline_misses_total', 'n/a')}) |")
    for link, r in sorted(res["links"].items()):
        h = r.get("latency_histogram")
        if not h:
            continue
        total = sum(h["counts"])
        peak = max(h["counts"]) or 1
        lines.append(f"latency histogram, {link}{' (VM)' if r.get('in_vm') else ''} ({total} ticks, "
                     f"{h['bin_us']} us bins):")
        for i, c in enumerate(h["counts"]):
            if c == 0:
                continue
            lo = i * h["bin_us"]
            label = f">= {lo}" if i == len(h["counts"]) - 1 else f"{lo}-{lo + h['bin_us']}"
            lines.append(f"  {label:>11} us {c:7d} {'#' * max(1, round(40 * c / peak))}")
    c = res.get("cyclictest")
    if c:
        lines.append(f"cyclictest (same run, {c['seconds']} s, interval {c['interval_us']} us, SCHED_FIFO "
                     f"{c['priority']}, memory locked): min {c['min_us']} us, avg {c['avg_us']} us, p99 "
                     f"{c['p99_us']} us, max {c['max_us']} us, {c['overflows']} over {CYCLIC_MAX_US} us")
    elif "cyclictest" in res:
        lines.append("cyclictest: not installed (Debian rt-tests), no floor measured")
    for where, p in sorted(res.get("pacing", {}).items()):
        lines.append(f"bare {p['tick_us']} us loop ({where}, {p['pacing_periods']} periods): wake-up lateness "
                     f"p50 {p['late_p50_us']:.0f} us, p99 {p['late_p99_us']:.0f} us, max {p['late_max_us']:.0f} us, "
                     f"{p['late_over_half_tick']} periods later than half a tick")
    return "\n".join(lines)


def write_json(path, obj):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    write_atomic(path, json.dumps(obj, indent=1, sort_keys=True) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sil", default=os.path.join(ROOT, "build", "host", "sil"))
    ap.add_argument("--bench", default=os.path.join(ROOT, "build", "host", "bench"),
                    help="build/host/bench (for --pacing)")
    ap.add_argument("--links", default="lcm", help="comma-separated: lcm, vcan (default lcm)")
    ap.add_argument("--can-if", default="vcan0")
    ap.add_argument("--cycle", default=UDDS)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--lockstep-s", type=float, default=300.0, help="simulated seconds per lockstep run")
    ap.add_argument("--realtime-s", type=float, default=60.0, help="wall (= simulated) seconds per realtime run")
    ap.add_argument("--pacing-s", type=float, default=20.0, help="seconds of the bare-loop jitter baseline")
    ap.add_argument("--no-pacing", action="store_true", help="skip the bare-loop and cyclictest baselines")
    ap.add_argument("--rt-priority", type=int, default=80,
                    help="SCHED_FIFO priority of the real-time runs and of cyclictest (1..99; 0: none)")
    ap.add_argument("--vm", action="store_true", help="also run the vcan bench inside the VM (tools/vcan_vm.py)")
    ap.add_argument("--vm-out", default=os.path.join(ROOT, "build", "bench", "vcan"))
    ap.add_argument("--vm-lockstep-s", type=float, default=60.0)
    ap.add_argument("--vm-realtime-s", type=float, default=10.0)
    ap.add_argument("--json", help="write the results here (atomic)")
    a = ap.parse_args()
    links = [x for x in a.links.split(",") if x]
    if not links or any(x not in ("lcm", "vcan") for x in links):
        return fail(f"--links: expected lcm and/or vcan, got '{a.links}'")
    if a.runs < 1:
        return fail("--runs: must be >= 1")
    if not 0 <= a.rt_priority <= 99:
        return fail(f"--rt-priority: expected 0..99, got {a.rt_priority}")
    if not (a.lockstep_s > 0 and a.realtime_s > 0 and a.pacing_s > 0):
        return fail("--lockstep-s, --realtime-s, --pacing-s: must be > 0")
    if not os.access(a.sil, os.X_OK):
        return fail(f"--sil: {a.sil}: not an executable (run make)")
    if not os.path.exists(a.cycle):
        return fail(f"--cycle: {a.cycle}: no such file")
    res = {"date": datetime.date.today().isoformat(), "runs": a.runs, "cycle": os.path.basename(a.cycle),
           "cpus": os.cpu_count(), "links": {}, "pacing": {}}
    try:
        if not a.no_pacing:
            res["pacing"]["host"] = pacing(a.bench, a.pacing_s)
        with tempfile.TemporaryDirectory() as tmp:
            for link in links:
                res["links"][link] = bench_link(a.sil, link, a, tmp)
        if not a.no_pacing:
            print(f"link_bench: cyclictest ({a.realtime_s:g} s)", file=sys.stderr, flush=True)
            # At the control tick the real-time runs used (the calibration's).
            tick_us = next(iter(res["links"].values()))["tick_us"]
            res["cyclictest"] = cyclictest(a.realtime_s, tick_us, max(a.rt_priority, 1))
    except (RuntimeError, subprocess.TimeoutExpired) as e:
        print(f"link_bench: FAIL {e}", file=sys.stderr)
        return 1
    if a.vm:
        vm = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "vcan_vm.py"), "--bench", "--runs",
                             str(a.runs), "--out", a.vm_out, "--bench-lockstep-s", str(a.vm_lockstep_s),
                             "--bench-realtime-s", str(a.vm_realtime_s)], capture_output=True, text=True)
        vm_json = os.path.join(a.vm_out, "bench.json")
        if vm.returncode != 0 or not os.path.exists(vm_json):
            print(f"link_bench: FAIL the vcan bench in the VM: {(vm.stdout + vm.stderr).strip()[-300:]}",
                  file=sys.stderr)
            return 1
        with open(vm_json, encoding="utf-8") as f:
            inner = json.load(f)
        for link, r in inner["links"].items():
            res["links"][link] = dict(r, in_vm=True)
        for where, p in inner.get("pacing", {}).items():
            res["pacing"]["VM" if where == "host" else where] = p
    print(table(res))
    if a.json:
        write_json(a.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
