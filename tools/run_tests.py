#!/usr/bin/env python3
"""Run every test suite of the project and print one closing line.

Suites: the integer-only check of firmware/, tables-check, every Unity test
program (plain and AddressSanitizer+UBSan builds), pytest, and the Cortex-M4
target (no #if in firmware/, same sources as the host, PIL, budgets), the SocketCAN link
inside a qemu VM with vcan (tools/vcan_vm.py), and the hardening checks: libFuzzer smoke runs,
MISRA (cppcheck) and firmware/ coverage. The last line
is `N passed, N failed` summed over all suites; the exit code is non-zero if
anything failed or a suite could not run.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

UNITY_SUMMARY = re.compile(r"^(\d+) Tests (\d+) Failures (\d+) Ignored", re.M)
FP_PATTERN = re.compile(r"\b(float|double)\b|<math\.h>|<tgmath\.h>|<complex\.h>")
ALLOWED_UNDEFINED = {"memset", "memcpy", "memmove"}
FUZZ_TARGETS = ("fuzz_can_rx", "fuzz_calib_image")
FUZZ_SMOKE_RUNS = 200000


class Tally:
    def __init__(self):
        self.passed = 0
        self.failed = 0

    def add(self, name, passed, failed, detail=""):
        self.passed += passed
        self.failed += failed
        status = "ok  " if failed == 0 else "FAIL"
        print(f"[{status}] {name}: {passed} passed, {failed} failed{(' - ' + detail) if detail else ''}",
              flush=True)


def strip_comments(src: str) -> str:
    src = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), src, flags=re.S)
    return re.sub(r"//[^\n]*", "", src)


def check_no_float(tally, build):
    bad = []
    for d in ("firmware",):
        for name in sorted(os.listdir(d)):
            if not name.endswith((".c", ".h")):
                continue
            path = os.path.join(d, name)
            with open(path, encoding="utf-8") as f:
                for lineno, line in enumerate(strip_comments(f.read()).splitlines(), 1):
                    if FP_PATTERN.search(line):
                        bad.append(f"{path}:{lineno}: {line.strip()}")
    tally.add("firmware source has no float/double/libm headers", 0 if bad else 1, 1 if bad else 0,
              "; ".join(bad[:3]))
    # Undefined symbols of the firmware objects: anything beyond mem* would be
    # a libm or soft-float helper, i.e. a floating-point or library dependency.
    objdir = os.path.join(build, "host", "obj", "firmware")
    objs = sorted(os.path.join(objdir, o) for o in os.listdir(objdir) if o.endswith(".o"))
    out = subprocess.run(["nm", "-u", *objs], capture_output=True, text=True, check=True).stdout
    own = set(subprocess.run(["nm", "--defined-only", *objs], capture_output=True, text=True,
                             check=True).stdout.split())
    undefined = sorted({ln.split()[-1] for ln in out.splitlines()
                        if ln.strip() and not ln.endswith(":") and " U " in f" {ln.strip()} "}
                       - own - ALLOWED_UNDEFINED)
    tally.add("firmware objects link no libm or float helpers", 0 if undefined else 1,
              1 if undefined else 0, ", ".join(undefined))
    fpobjs = os.path.join(build, "fpcheck", "firmware")
    ok = os.path.isdir(fpobjs) and any(n.endswith(".o") for n in os.listdir(fpobjs))
    tally.add("firmware compiles with FPU/SSE registers forbidden", 1 if ok else 0, 0 if ok else 1)


GUARD_IFNDEF = re.compile(r"^\s*#\s*ifndef\s+(\w+_H)\s*$")
CONDITIONAL = re.compile(r"^\s*#\s*(if|ifdef|ifndef|elif|elifdef|elifndef)\b")


def check_target(tally, build, python):
    """Cortex-M4 target: firmware/ has no #if but include guards; the target builds exactly the
    host's firmware sources; PIL bitwise over every tick (tools/pil.py); budgets
    (tools/target_report.py)."""
    bad = []
    for name in sorted(os.listdir("firmware")):
        if not name.endswith((".c", ".h")):
            continue
        path = os.path.join("firmware", name)
        with open(path, encoding="utf-8") as f:
            lines = strip_comments(f.read()).splitlines()
        for i, line in enumerate(lines):
            if not CONDITIONAL.match(line):
                continue
            m = GUARD_IFNDEF.match(line)
            nxt = next((ln.strip() for ln in lines[i + 1:] if ln.strip()), "")
            if name.endswith(".h") and m and re.fullmatch(r"#\s*define\s+" + m.group(1), nxt):
                continue
            bad.append(f"{path}:{i + 1}: {line.strip()}")
    tally.add("firmware/ has no #if other than include guards", 0 if bad else 1, 1 if bad else 0,
              "; ".join(bad[:3]))
    tgt = os.path.join(build, "cortexm")
    srcs = {n[:-2] for n in os.listdir("firmware") if n.endswith(".c")}
    objs = {}
    for variant, d in (("host", os.path.join(build, "host", "obj", "firmware")),
                       ("target", os.path.join(tgt, "obj", "firmware"))):
        objs[variant] = {n[:-2] for n in os.listdir(d) if n.endswith(".o")} if os.path.isdir(d) else set()
    same = srcs == objs["host"] == objs["target"]
    tally.add("target builds exactly the host's firmware sources (FW_SRCS)", 1 if same else 0, 0 if same else 1,
              "" if same else f"sources {sorted(srcs)}, host {sorted(objs['host'])}, target {sorted(objs['target'])}")
    r = subprocess.run([python, "tools/pil.py", "--elf", os.path.join(tgt, "pil.elf"),
                        "--recorder", os.path.join(build, "host", "pil_record"), "--out", os.path.join(tgt, "pil")],
                       capture_output=True, text=True)
    print(r.stdout.strip(), flush=True)
    res_path = os.path.join(tgt, "pil", "results.json")
    if r.returncode not in (0, 1) or not os.path.exists(res_path):
        tally.add("pil", 0, 1, (r.stdout + r.stderr).strip()[-300:])
    else:
        with open(res_path, encoding="utf-8") as f:
            for res in json.load(f)["results"]:
                if "skipped" in res:
                    tally.add(f"pil {res['strategy']} {res['case']} SKIPPED", 0, 0, res["skipped"])
                    continue
                ok = bool(res.get("identical") and res.get("replay_reproduces_host"))
                detail = res.get("error", "") or ("" if ok else json.dumps(res.get("first_difference")))
                tally.add(f"pil {res['strategy']} {res['case']}: target outputs bitwise equal to host at every tick",
                          1 if ok else 0, 0 if ok else 1, detail)
    with open(os.path.join(tgt, "vcu.su.txt"), encoding="utf-8") as f:
        su = f.read().split()
    r = subprocess.run([python, "tools/target_report.py", "--elf", os.path.join(tgt, "vcu.elf"),
                        "--pil-elf", os.path.join(tgt, "pil.elf"), "--su", *su,
                        "--pil-results", res_path, "--json", os.path.join(tgt, "report.json")],
                       capture_output=True, text=True)
    print(r.stdout.strip(), flush=True)
    rep_path = os.path.join(tgt, "report.json")
    if not os.path.exists(rep_path):
        tally.add("target budgets", 0, 1, (r.stdout + r.stderr).strip()[-300:])
        return
    with open(rep_path, encoding="utf-8") as f:
        for c in json.load(f)["checks"]:
            tally.add(f"target budget {c['name']}: {c['value']} <= {c['limit']}", 1 if c["ok"] else 0,
                      0 if c["ok"] else 1)


def check_vcan(tally, build, python):
    """SocketCAN link inside a real kernel (tools/vcan_vm.py: virtme-ng / qemu VM with vcan0):
    direct vs --link vcan equivalence per scenario and the candump / python-can reader checks."""
    out = os.path.join(build, "vcan")
    r = subprocess.run([python, "tools/vcan_vm.py", "--out", out], capture_output=True, text=True)
    print(r.stdout.strip(), flush=True)
    res_path = os.path.join(out, "results.json")
    if not os.path.exists(res_path):
        tally.add("vcan VM", 0, 1, (r.stdout + r.stderr).strip()[-300:])
        return
    with open(res_path, encoding="utf-8") as f:
        results = json.load(f)["results"]
    if not results:
        tally.add("vcan VM", 0, 1, "no results")
    for res in results:
        if res.get("skipped"):
            tally.add(f"vcan {res['name']} SKIPPED", 0, 0, res["skipped"])
            continue
        tally.add(f"vcan {res['name']}", 1 if res["ok"] else 0, 0 if res["ok"] else 1, res.get("detail", ""))


def check_hardening(tally, build, python):
    """Issue 6: fuzz smoke (tools/fuzz_run.py, make fuzz-smoke), MISRA (tools/misra_check.py, make
    misra) and coverage of firmware/ (tools/coverage.py, make coverage)."""
    fuzz_dir = os.path.join(build, "fuzz")
    r = subprocess.run([python, "tools/fuzz_run.py", "--fuzz-dir", fuzz_dir, "--runs", str(FUZZ_SMOKE_RUNS),
                        "--mode", "smoke", "--max-total-time", "300", *FUZZ_TARGETS], capture_output=True, text=True)
    res_path = os.path.join(fuzz_dir, "smoke", "results.json")
    if r.returncode not in (0, 1) or not os.path.exists(res_path):
        tally.add("fuzz smoke", 0, 1, (r.stdout + r.stderr).strip()[-300:])
    else:
        with open(res_path, encoding="utf-8") as f:
            for res in json.load(f)["results"]:
                tally.add(f"fuzz {res['target']}: {res['executions']} executions, no crash or sanitizer report",
                          1 if res["ok"] else 0, 0 if res["ok"] else 1, res.get("detail", ""))
    r = subprocess.run([python, "tools/misra_check.py", "--build", build, "--deviations",
                        "tools/misra_deviations.txt"], capture_output=True, text=True)
    last = (r.stdout.strip().splitlines() or [""])[-1]
    bad = [ln for ln in r.stdout.splitlines() if "UNJUSTIFIED" in ln]
    tally.add("misra (cppcheck MISRA C:2012, every finding a documented deviation)", 1 if r.returncode == 0 else 0,
              0 if r.returncode == 0 else 1, last if r.returncode == 0 else "; ".join(bad[:3]) or
              (r.stdout + r.stderr).strip()[-300:])
    r = subprocess.run([python, "tools/coverage.py", "--build", build], capture_output=True, text=True)
    sum_path = os.path.join(build, "coverage", "summary.json")
    if r.returncode not in (0, 1) or not os.path.exists(sum_path):
        tally.add("coverage firmware/", 0, 1, (r.stdout + r.stderr).strip()[-300:])
        return
    with open(sum_path, encoding="utf-8") as f:
        s = json.load(f)
    note = f"failing under coverage: {', '.join(s['failed_tests'])}" if s["failed_tests"] else ""
    for key, label in (("lines", "lines"), ("branches", "branches")):
        ok = s[f"{key}_pct"] >= s[f"min_{key}_pct"]
        tally.add(f"coverage firmware/ {label} {s[key + '_pct']:.2f} % >= {s['min_' + key + '_pct']} %",
                  1 if ok else 0, 0 if ok else 1, note)


def run_tables_check(tally, python):
    r = subprocess.run([python, "tools/gen_tables.py", "--check"], capture_output=True, text=True)
    tally.add("tables-check (tables/generated is up to date)", 1 if r.returncode == 0 else 0,
              0 if r.returncode == 0 else 1, (r.stdout + r.stderr).strip().replace("\n", "; ")[:300])


def run_unity(tally, build, results):
    for variant in ("host", "asan"):
        for kind in ("firmware", "sim"):
            d = os.path.join(build, variant, "test", kind)
            if not os.path.isdir(d):
                continue
            for name in sorted(os.listdir(d)):
                exe = os.path.join(d, name)
                if not os.access(exe, os.X_OK) or os.path.isdir(exe):
                    continue
                r = subprocess.run([exe], capture_output=True, text=True)
                log = os.path.join(results, f"{variant}-{kind}-{name}.txt")
                with open(log, "w", encoding="utf-8") as f:
                    f.write(r.stdout + r.stderr)
                m = UNITY_SUMMARY.search(r.stdout)
                label = f"unity {variant}/{kind}/{name}"
                if not m:
                    tally.add(label, 0, 1, f"no Unity summary, exit {r.returncode}, see {log}")
                    continue
                total, failures = int(m.group(1)), int(m.group(2))
                failed = failures + (1 if (r.returncode != 0 and failures == 0) else 0)
                detail = ""
                if failed:
                    fails = [ln for ln in r.stdout.splitlines() if ":FAIL" in ln]
                    detail = "; ".join(fails[:3]) or f"exit {r.returncode}, see {log}"
                tally.add(label, total - failures, failed, detail)


def run_pytest(tally, python, results):
    dirs = [d for d in ("tests/tools", "tests/sim") if os.path.isdir(d)]
    xml = os.path.join(results, "pytest.xml")
    r = subprocess.run([python, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        f"--junitxml={xml}", *dirs], capture_output=True, text=True)
    with open(os.path.join(results, "pytest.txt"), "w", encoding="utf-8") as f:
        f.write(r.stdout + r.stderr)
    if not os.path.exists(xml):
        tally.add("pytest", 0, 1, f"pytest did not run (exit {r.returncode})")
        return
    root = ET.parse(xml).getroot()
    suite = root if root.tag == "testsuite" else root.find("testsuite")
    total = int(suite.get("tests", 0))
    failed = int(suite.get("failures", 0)) + int(suite.get("errors", 0))
    skipped = int(suite.get("skipped", 0))
    detail = ""
    if failed:
        detail = "; ".join(ln for ln in r.stdout.splitlines() if ln.startswith("FAILED"))[:400]
    if total == 0:
        failed = 1
        detail = "no pytest test collected"
    tally.add("pytest " + " ".join(dirs), total - failed - skipped, failed, detail)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build", help="build folder (default: build)")
    ap.add_argument("--python", default=sys.executable, help="venv python for pytest and tools")
    args = ap.parse_args()
    results = os.path.join(args.build, "test-results")
    os.makedirs(results, exist_ok=True)
    tally = Tally()
    check_no_float(tally, args.build)
    run_tables_check(tally, args.python)
    run_unity(tally, args.build, results)
    run_pytest(tally, args.python, results)
    check_target(tally, args.build, args.python)
    check_vcan(tally, args.build, args.python)
    check_hardening(tally, args.build, args.python)
    print(f"logs: {results}")
    print(f"{tally.passed} passed, {tally.failed} failed")
    return 0 if tally.failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
