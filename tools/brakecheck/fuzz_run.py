"""Run the libFuzzer targets of tests/fuzz/ and count their executions.

  tools/fuzz_run.py --fuzz-dir build/fuzz --runs 200000 --mode smoke --jobs 2 fuzz_can_rx fuzz_calib_image

Each target runs for --runs executions (libFuzzer -runs) from its generated
seed corpus (FUZZ_DIR/seeds/TARGET) into a working corpus
(FUZZ_DIR/MODE/corpus/TARGET: fresh for smoke, kept and resumed for long),
with crash artefacts in FUZZ_DIR/MODE/artifacts and the log in
FUZZ_DIR/MODE/TARGET.log. A target passes when libFuzzer exits 0 after all
--runs executions (counted from its final stats) with no crash, leak, timeout
or sanitizer report. Results go to FUZZ_DIR/MODE/results.json (long: merged
with the other targets' last runs); exit 1 if a target failed, 2 on bad usage.
"""
import argparse
import concurrent.futures
import datetime
import json
import os
import re
import shutil
import subprocess
import sys
import time

# Per target: longest input and extra options. The calibration images are
# ~5.4 kB of text; the CAN input format reads at most 32 ticks anyway.
TARGET_OPTS = {
    "fuzz_can_rx": {"max_len": 1024},
    "fuzz_calib_image": {"max_len": 8192, "dict": "fuzz_calib_image.dict"},
    "fuzz_can_rx_dt1": {"max_len": 1024, "seeds": "fuzz_can_rx"},  # fuzz_can_rx with ticks >= 1 us
}
EXECUTED = re.compile(r"^stat::number_of_executed_units:\s*(\d+)", re.M)
EXEC_PER_S = re.compile(r"^stat::average_exec_per_sec:\s*(\d+)", re.M)
SEED = re.compile(r"INFO: Seed: (\d+)")
PROBLEM = re.compile(r"ERROR: (AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|libFuzzer)|"
                     r"runtime error:|invariant violated|SUMMARY: ")


def fail(msg):
    print(f"fuzz_run.py: {msg}", file=sys.stderr)
    sys.exit(2)


def first_problem(log):
    for line in log.splitlines():
        if PROBLEM.search(line):
            return line.strip()[:300]
    return ""


def run_target(name, args, out_dir):
    exe = os.path.join(args.fuzz_dir, name)
    seeds = os.path.join(args.fuzz_dir, "seeds", TARGET_OPTS.get(name, {}).get("seeds", name))
    if not os.access(exe, os.X_OK):
        return {"target": name, "ok": False, "executions": 0, "detail": f"{exe}: not built (make fuzz-build)"}
    if not os.path.isdir(seeds):
        return {"target": name, "ok": False, "executions": 0, "detail": f"{seeds}: no seed corpus"}
    corpus = os.path.join(out_dir, "corpus", name)
    if args.mode == "smoke" and os.path.isdir(corpus):
        shutil.rmtree(corpus)
    os.makedirs(corpus, exist_ok=True)
    artifacts = os.path.join(out_dir, "artifacts")
    os.makedirs(artifacts, exist_ok=True)
    opts = TARGET_OPTS.get(name, {})
    cmd = [exe, f"-runs={args.runs}", f"-max_len={opts.get('max_len', 4096)}", "-timeout=10",
           "-rss_limit_mb=2048", "-print_final_stats=1", f"-artifact_prefix={artifacts}/{name}-"]
    if args.max_total_time > 0:
        cmd.append(f"-max_total_time={args.max_total_time}")
    if args.seed is not None:
        cmd.append(f"-seed={args.seed}")
    if "dict" in opts and os.path.exists(os.path.join(args.fuzz_dir, opts["dict"])):
        cmd.append(f"-dict={os.path.join(args.fuzz_dir, opts['dict'])}")
    cmd += [corpus, seeds]
    log_path = os.path.join(out_dir, f"{name}.log")
    before = set(os.listdir(artifacts))
    t0 = time.monotonic()
    with open(log_path, "w", encoding="utf-8") as log_f:
        log_f.write(" ".join(cmd) + "\n")
        log_f.flush()
        r = subprocess.run(cmd, stdout=log_f, stderr=subprocess.STDOUT)
    seconds = time.monotonic() - t0
    with open(log_path, encoding="utf-8", errors="replace") as f:
        log = f.read()
    m = EXECUTED.search(log)
    executions = int(m.group(1)) if m else 0
    # only this target's (artefacts are named <target>-crash-..., targets may run side by side)
    new_artifacts = sorted(a for a in set(os.listdir(artifacts)) - before if a.startswith(f"{name}-"))
    problem = first_problem(log)
    ok = r.returncode == 0 and not new_artifacts and not problem and executions >= args.runs
    detail = ""
    if not ok:
        if problem or new_artifacts:
            detail = f"{problem or 'crash'}; input {', '.join(os.path.join(artifacts, a) for a in new_artifacts)}"
        elif executions < args.runs:
            detail = f"stopped after {executions} of {args.runs} executions (exit {r.returncode})"
        else:
            detail = f"libFuzzer exit {r.returncode}"
        detail += f"; log {log_path}"
    seed = SEED.search(log)
    eps = EXEC_PER_S.search(log)
    return {"target": name, "ok": ok, "executions": executions, "runs_requested": args.runs,
            "seconds": round(seconds, 1), "exec_per_sec": int(eps.group(1)) if eps else None,
            "seed": int(seed.group(1)) if seed else None, "corpus_units": len(os.listdir(corpus)),
            "exit_code": r.returncode, "log": log_path, "detail": detail}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("targets", nargs="+", help="fuzz target names (binaries in --fuzz-dir)")
    ap.add_argument("--fuzz-dir", default="build/fuzz", help="folder of the binaries and seeds/")
    ap.add_argument("--runs", type=int, required=True, help="executions per target (libFuzzer -runs)")
    ap.add_argument("--mode", choices=("smoke", "long"), default="smoke",
                    help="smoke: fresh corpus, fixed seed 1; long: corpus kept between runs")
    ap.add_argument("--seed", type=int, help="libFuzzer -seed (default: 1 for smoke, random for long)")
    ap.add_argument("--max-total-time", type=int, default=0,
                    help="stop a target after this many seconds (a target stopped early fails)")
    ap.add_argument("--jobs", type=int, default=1, help="targets run side by side (default 1)")
    args = ap.parse_args()
    if args.jobs <= 0:
        fail(f"--jobs: must be > 0, got {args.jobs}")
    if args.runs <= 0:
        fail(f"--runs: must be > 0, got {args.runs}")
    if args.seed is None and args.mode == "smoke":
        args.seed = 1
    out_dir = os.path.join(args.fuzz_dir, args.mode)
    os.makedirs(out_dir, exist_ok=True)
    # Each target is its own libFuzzer process (one thread): --jobs of them run side by side, the
    # lines and results in the targets' order.
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(lambda name: run_target(name, args, out_dir), args.targets))
    for name, res in zip(args.targets, results):
        status = "ok  " if res["ok"] else "FAIL"
        print(f"[{status}] fuzz {name}: {res['executions']} executions in {res.get('seconds', 0)} s"
              f"{(' - ' + res['detail']) if res['detail'] else ''}", flush=True)
    res_path = os.path.join(out_dir, "results.json")
    if args.mode == "long" and os.path.exists(res_path):
        # keep the other targets' last long runs (targets may run one at a time)
        with open(res_path, encoding="utf-8") as f:
            ran = {r["target"] for r in results}
            results = [r for r in json.load(f).get("results", []) if r.get("target") not in ran] + results
    doc = {"mode": args.mode, "date": datetime.date.today().isoformat(), "runs_requested": args.runs,
           "results": results}
    tmp = os.path.join(out_dir, f"results.json.tmp{os.getpid()}")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    os.replace(tmp, res_path)
    return 0 if all(r["ok"] for r in results if r["target"] in args.targets) else 1


if __name__ == "__main__":
    sys.exit(main())
