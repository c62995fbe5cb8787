#!/usr/bin/env python3
"""Run every test suite of the project and print one closing line.

Suites: the integer-only check of firmware/ (every file below it), tables-check, every Unity test
program, pytest, the Cortex-M4 target (no #if in firmware/, same sources as the host, PIL in qemu,
budgets), the SocketCAN link inside a qemu VM with vcan (tools/vcan_vm.py), and the hardening
checks: libFuzzer smoke runs, MISRA (cppcheck) and firmware/ coverage.

Counting: a test counts once per configuration that is genuinely different. Each Unity program is
built twice (host-O2 and asan+ubsan) from the same source; one Unity test is therefore one test,
passed only if it passes in both builds, failed if it fails (or is missing) in either. The PIL
cases (cortex-m4 qemu) and the vcan cases (vcan vm) run the controller in another configuration
and count on their own. A skip (pytest skip or xfail, Unity ignore, a skipped PIL or vcan case)
is allowed only when tests/expected_skips.txt lists it with a reason; it is then shown with that
reason and counted as skipped. Any other skip is a failure.

Every failed line is printed again under `failed:` near the end, so the tail of a long log names
what failed. The line before the last names the configurations that ran (`configurations: ...`); the last line
is `N passed, N failed` (`, N skipped` appended when something was skipped), summed over all
suites. The exit code is non-zero if anything failed or a suite could not run.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

UNITY_SUMMARY = re.compile(r"^(\d+) Tests (\d+) Failures (\d+) Ignored", re.M)
# One result line per test: file:line:test_name:PASS | :FAIL: message | :IGNORE[: message].
UNITY_RESULT = re.compile(r"([\w./-]+\.c):(\d+):(\w+):(PASS|FAIL|IGNORE)\b(?::\s*(.*))?")
UNITY_VARIANTS = (("host", "host-O2"), ("asan", "asan+ubsan"))
SKIP_LIST = os.path.join("tests", "expected_skips.txt")
FP_PATTERN = re.compile(r"\b(float|double)\b|<math\.h>|<tgmath\.h>|<complex\.h>")
ALLOWED_UNDEFINED = {"memset", "memcpy", "memmove"}
FUZZ_TARGETS = ("fuzz_can_rx", "fuzz_calib_image")
FUZZ_SMOKE_RUNS = 200000


class Tally:
    def __init__(self, allowed_skips):
        self.passed = 0
        self.failed = 0
        self.skipped = 0
        self.allowed = allowed_skips        # id -> reason
        self.seen_skips = []                # (id, reason) of allowed skips that happened
        self.configurations = []
        self.failures = []                  # "[FAIL] ..." lines, repeated at the end of the run

    def add(self, name, passed, failed, detail="", skipped=0):
        self.passed += passed
        self.failed += failed
        self.skipped += skipped
        status = "ok  " if failed == 0 else "FAIL"
        extra = f", {skipped} skipped" if skipped else ""
        line = f"[{status}] {name}: {passed} passed, {failed} failed{extra}{(' - ' + detail) if detail else ''}"
        print(line, flush=True)
        if failed:
            self.failures.append(line)

    def skip(self, skip_id, why):
        """A skipped test: allowed (counted as skipped) only if the skip list names it; returns
        (skipped, failed) for the caller's line."""
        if skip_id in self.allowed:
            self.seen_skips.append((skip_id, self.allowed[skip_id]))
            return 1, 0
        line = f"[FAIL] unexpected skip {skip_id}: {why} (not in {SKIP_LIST})"
        print(line, flush=True)
        self.failures.append(line)
        return 0, 1

    def configuration(self, name):
        if name not in self.configurations:
            self.configurations.append(name)


def load_skip_list(path):
    """tests/expected_skips.txt: `<id> | <reason>` per line, # comments. Ids: pytest node ids,
    unity:<kind>/<program>::<test>, pil:<strategy>/<case>, vcan:<name>."""
    allowed = {}
    if not os.path.exists(path):
        return allowed
    with open(path, encoding="utf-8") as f:
        for lineno, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            skip_id, sep, reason = line.partition(" | ")
            if not sep or not reason.strip():
                raise SystemExit(f"run_tests: {path}:{lineno}: expected '<id> | <reason>'")
            allowed[skip_id.strip()] = reason.strip()
    return allowed


def source_files(top, exts):
    """Every file below top (recursively) ending in one of exts, sorted."""
    out = []
    for d, _, names in os.walk(top):
        out.extend(os.path.join(d, n) for n in names if n.endswith(exts))
    return sorted(out)


def strip_comments(src: str) -> str:
    src = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), src, flags=re.S)
    return re.sub(r"//[^\n]*", "", src)


def check_no_float(tally, build):
    bad = []
    for path in source_files("firmware", (".c", ".h")):
        with open(path, encoding="utf-8") as f:
            for lineno, line in enumerate(strip_comments(f.read()).splitlines(), 1):
                if FP_PATTERN.search(line):
                    bad.append(f"{path}:{lineno}: {line.strip()}")
    tally.add("firmware source has no float/double/libm headers", 0 if bad else 1, 1 if bad else 0,
              "; ".join(bad[:3]))
    # Undefined symbols of the firmware objects: anything beyond mem* and the HAL
    # (hal_*, the one boundary firmware may call) would be a libm or soft-float
    # helper, i.e. a floating-point or library dependency.
    objs = source_files(os.path.join(build, "host", "obj", "firmware"), (".o",))
    out = subprocess.run(["nm", "-u", *objs], capture_output=True, text=True, check=True).stdout
    own = set(subprocess.run(["nm", "--defined-only", *objs], capture_output=True, text=True,
                             check=True).stdout.split())
    undefined = sorted(sym for sym in {ln.split()[-1] for ln in out.splitlines()
                                       if ln.strip() and not ln.endswith(":") and " U " in f" {ln.strip()} "}
                       - own - ALLOWED_UNDEFINED
                       if not sym.startswith("hal_"))   # hal/hal.h is firmware's one allowed boundary
    tally.add("firmware objects link no libm or float helpers", 0 if undefined else 1,
              1 if undefined else 0, ", ".join(undefined))
    ok = bool(source_files(os.path.join(build, "fpcheck", "firmware"), (".o",)))
    tally.add("firmware compiles with FPU/SSE registers forbidden", 1 if ok else 0, 0 if ok else 1)


GUARD_IFNDEF = re.compile(r"^\s*#\s*ifndef\s+(\w+_H)\s*$")
CONDITIONAL = re.compile(r"^\s*#\s*(if|ifdef|ifndef|elif|elifdef|elifndef)\b")


def check_target(tally, build, python):
    """Cortex-M4 target: firmware/ has no #if but include guards; the target builds the host's
    firmware sources (controller and application loop) plus the VCU image's main; PIL bitwise over
    every tick (tools/pil.py); the CMAC on the target (tools/cmac_pil.py); budgets
    (tools/target_report.py)."""
    bad = []
    for path in source_files("firmware", (".c", ".h")):
        name = os.path.basename(path)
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
    # The controller (firmware/*.c, FW_SRCS) and the application loop (firmware/app/) are built
    # for both: the host's objects go into build/host/brake_ecu (and the tests), the target's into
    # vcu.elf. The one target-only source is the VCU image's main(); the host ECU process starts
    # from host_sim/ecu/brake_ecu_main.c instead.
    target_only = {"app/vcu_main"}
    srcs = {os.path.relpath(p, "firmware")[:-2] for p in source_files("firmware", (".c",))}
    objs = {}
    for variant, d in (("host", os.path.join(build, "host", "obj", "firmware")),
                       ("target", os.path.join(tgt, "obj", "firmware"))):
        objs[variant] = {os.path.relpath(p, d)[:-2] for p in source_files(d, (".o",))}
    same = objs["host"] == srcs - target_only and objs["target"] == srcs and target_only <= srcs
    tally.add("target builds the host's firmware sources (firmware/*.c, firmware/app/) and the VCU main",
              1 if same else 0, 0 if same else 1,
              "" if same else f"sources {sorted(srcs)}, host {sorted(objs['host'])}, target {sorted(objs['target'])}")
    r = subprocess.run([python, "tools/pil.py", "--elf", os.path.join(tgt, "pil.elf"),
                        "--recorder", os.path.join(build, "host", "pil_record"), "--out", os.path.join(tgt, "pil")],
                       capture_output=True, text=True)
    print(r.stdout.strip(), flush=True)
    res_path = os.path.join(tgt, "pil", "results.json")
    if r.returncode not in (0, 1) or not os.path.exists(res_path):
        tally.add("pil", 0, 1, (r.stdout + r.stderr).strip()[-300:])
    else:
        tally.configuration("cortex-m4 qemu")
        with open(res_path, encoding="utf-8") as f:
            for res in json.load(f)["results"]:
                if "skipped" in res:
                    skipped, failed = tally.skip(f"pil:{res['strategy']}/{res['case']}", res["skipped"])
                    tally.add(f"pil {res['strategy']} {res['case']} skipped", 0, failed, res["skipped"], skipped)
                    continue
                ok = bool(res.get("identical") and res.get("replay_reproduces_host"))
                detail = res.get("error", "") or ("" if ok else json.dumps(res.get("first_difference")))
                tally.add(f"pil {res['strategy']} {res['case']}: target outputs bitwise equal to host at every tick",
                          1 if ok else 0, 0 if ok else 1, detail)
    # The firmware's CMAC on the Cortex-M4 against Python cryptography and the host (tools/cmac_pil.py).
    r = subprocess.run([python, "tools/cmac_pil.py", "--elf", os.path.join(tgt, "cmac_pil.elf"),
                        "--tool", os.path.join(build, "host", "cmac_tool"), "--out", os.path.join(tgt, "cmac_pil")],
                       capture_output=True, text=True)
    print(r.stdout.strip(), flush=True)
    cmac_res = os.path.join(tgt, "cmac_pil", "results.json")
    if r.returncode not in (0, 1) or not os.path.exists(cmac_res):
        tally.add("cmac pil", 0, 1, (r.stdout + r.stderr).strip()[-300:])
    else:
        with open(cmac_res, encoding="utf-8") as f:
            res = json.load(f)
        ok = bool(res["identical"])
        tally.add(f"cmac pil: {res['cases']} target MACs equal to host and Python cryptography", 1 if ok else 0,
                  0 if ok else 1, "" if ok else json.dumps(res["first_differences"][:1]))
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
    else:
        tally.configuration("vcan vm")
    for res in results:
        if res.get("skipped"):
            skipped, failed = tally.skip(f"vcan:{res['name']}", res["skipped"])
            tally.add(f"vcan {res['name']} skipped", 0, failed, res["skipped"], skipped)
            continue
        tally.add(f"vcan {res['name']}", 1 if res["ok"] else 0, 0 if res["ok"] else 1, res.get("detail", ""))


def check_hardening(tally, build, python):
    """Hardening: fuzz smoke (tools/fuzz_run.py, make fuzz-smoke), MISRA (tools/misra_check.py, make
    misra) and coverage of firmware/ (tools/coverage.py, make coverage)."""
    fuzz_dir = os.path.join(build, "fuzz")
    r = subprocess.run([python, "tools/fuzz_run.py", "--fuzz-dir", fuzz_dir, "--runs", str(FUZZ_SMOKE_RUNS),
                        "--mode", "smoke", "--jobs", str(len(FUZZ_TARGETS)), "--max-total-time", "300",
                        *FUZZ_TARGETS], capture_output=True, text=True)
    res_path = os.path.join(fuzz_dir, "smoke", "results.json")
    if r.returncode not in (0, 1) or not os.path.exists(res_path):
        tally.add("fuzz smoke", 0, 1, (r.stdout + r.stderr).strip()[-300:])
    else:
        tally.configuration("libfuzzer+asan+ubsan")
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
    # The coverage build (-O0 --coverage) runs every Unity program once more; its pass/fail is
    # one check (the tests themselves are counted in run_unity), its thresholds two more.
    tally.configuration("gcov -O0")
    bad = s["failed_tests"]
    tally.add(f"coverage build: all {len(s['tests'])} Unity programs pass under gcc -O0 --coverage",
              0 if bad else 1, 1 if bad else 0, ", ".join(bad))
    for key, label in (("lines", "lines"), ("branches", "branches")):
        ok = s[f"{key}_pct"] >= s[f"min_{key}_pct"]
        tally.add(f"coverage firmware/ {label} {s[key + '_pct']:.2f} % >= {s['min_' + key + '_pct']} %",
                  1 if ok else 0, 0 if ok else 1)


def run_tables_check(tally, python):
    r = subprocess.run([python, "tools/gen_tables.py", "--check"], capture_output=True, text=True)
    tally.add("tables-check (tables/generated is up to date)", 1 if r.returncode == 0 else 0,
              0 if r.returncode == 0 else 1, (r.stdout + r.stderr).strip().replace("\n", "; ")[:300])


def parse_unity(stdout):
    """{test name: (status, message)} from a Unity program's result lines."""
    res = {}
    for line in stdout.splitlines():
        for m in UNITY_RESULT.finditer(line):
            res[m.group(3)] = (m.group(4), (m.group(5) or "").strip())
    return res


def run_unity(tally, build, results):
    """Each Unity program of tests/firmware and tests/sim, run in every variant it was built in;
    one test counts once: passed if it passed in every variant, failed if it failed or is missing
    in one, skipped (if listed) when ignored in one."""
    programs = {}       # (kind, name) -> {variant: (returncode, {test: (status, msg)}, summary, log)}
    for variant, _label in UNITY_VARIANTS:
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
                programs.setdefault((kind, name), {})[variant] = (
                    r.returncode, parse_unity(r.stdout), (int(m.group(1)), int(m.group(2)), int(m.group(3))) if m else None,
                    log)
    ran = [label for variant, label in UNITY_VARIANTS
           if any(variant in runs for runs in programs.values())]
    for label in ran:
        tally.configuration(label)
    variants = [variant for variant, label in UNITY_VARIANTS if label in ran]
    for (kind, name), runs in sorted(programs.items()):
        label = f"unity {kind}/{name} ({', '.join(lbl for v, lbl in UNITY_VARIANTS if v in runs)})"
        problems = []       # run-level failures, one count each
        for variant in variants:
            if variant not in runs:
                problems.append(f"not built for {variant}")
                continue
            rc, tests, summary, log = runs[variant]
            if summary is None:
                problems.append(f"{variant}: no Unity summary, exit {rc}, see {log}")
            elif summary[0] != len(tests):
                problems.append(f"{variant}: {summary[0]} tests in the summary, {len(tests)} result lines, see {log}")
            elif rc != 0 and summary[1] == 0:
                problems.append(f"{variant}: exit {rc} with no failed test (sanitizer?), see {log}")
        names = sorted({t for runs_v in runs.values() for t in runs_v[1]})
        passed = failed = skipped = 0
        fails = []
        for t in names:
            states = {v: runs[v][1].get(t, ("MISSING", "")) for v in runs}
            bad = {v: st for v, st in states.items() if st[0] in ("FAIL", "MISSING")}
            if bad:
                failed += 1
                v, (st, msg) = next(iter(sorted(bad.items())))
                fails.append(f"{t} ({v}: {st.lower()}{': ' + msg if msg else ''})")
            elif any(st[0] == "IGNORE" for st in states.values()):
                why = next(st[1] for st in states.values() if st[0] == "IGNORE") or "ignored"
                sk, fl = tally.skip(f"unity:{kind}/{name}::{t}", why)
                skipped += sk
                failed += fl
            else:
                passed += 1
        failed += len(problems)
        tally.add(label, passed, failed, "; ".join((fails + problems)[:3]), skipped)


def run_pytest(tally, python, results):
    dirs = [d for d in ("tests/tools", "tests/sim") if os.path.isdir(d)]
    xml = os.path.join(results, "pytest.xml")
    # xunit1 records each test's file, so the node id can be rebuilt for the skip list.
    r = subprocess.run([python, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-o", "junit_family=xunit1",
                        f"--junitxml={xml}", *dirs], capture_output=True, text=True)
    with open(os.path.join(results, "pytest.txt"), "w", encoding="utf-8") as f:
        f.write(r.stdout + r.stderr)
    if not os.path.exists(xml):
        tally.add("pytest", 0, 1, f"pytest did not run (exit {r.returncode})")
        return
    passed = failed = skipped = 0
    fails = []
    for tc in ET.parse(xml).getroot().iter("testcase"):
        node = pytest_node_id(tc)
        if tc.find("failure") is not None or tc.find("error") is not None:
            failed += 1
            fails.append(node)
            continue
        sk = tc.find("skipped")
        if sk is not None:
            kind = "xfail" if sk.get("type") == "pytest.xfail" else "skip"
            s_, f_ = tally.skip(node, f"{kind}: {sk.get('message', '')}")
            skipped += s_
            failed += f_
            continue
        passed += 1
    detail = "; ".join(fails)[:400]
    if passed + failed + skipped == 0:
        failed = 1
        detail = "no pytest test collected"
    elif r.returncode not in (0, 1):
        failed += 1
        detail = (detail + f"; pytest exit {r.returncode}").lstrip("; ")
    tally.add("pytest " + " ".join(dirs), passed, failed, detail, skipped)


def pytest_node_id(tc):
    """tests/sim/test_x.py::[Class::]test_name[param] from a xunit1 testcase."""
    path = tc.get("file", "")
    cls = tc.get("classname", "")
    module = path[:-3].replace("/", ".") if path.endswith(".py") else ""
    parts = [path or cls]
    if module and cls.startswith(module + "."):
        parts.extend(cls[len(module) + 1:].split("."))
    parts.append(tc.get("name", ""))
    return "::".join(parts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build", help="build folder (default: build)")
    ap.add_argument("--python", default=sys.executable, help="venv python for pytest and tools")
    args = ap.parse_args()
    results = os.path.join(args.build, "test-results")
    os.makedirs(results, exist_ok=True)
    tally = Tally(load_skip_list(SKIP_LIST))
    t_start = time.monotonic()
    times = []
    for name, suite, suite_args in (("integer-only", check_no_float, (tally, args.build)),
                                    ("tables-check", run_tables_check, (tally, args.python)),
                                    ("unity", run_unity, (tally, args.build, results)),
                                    ("pytest", run_pytest, (tally, args.python, results)),
                                    ("cortex-m4", check_target, (tally, args.build, args.python)),
                                    ("vcan vm", check_vcan, (tally, args.build, args.python)),
                                    ("hardening", check_hardening, (tally, args.build, args.python))):
        t0 = time.monotonic()
        suite(*suite_args)
        times.append(f"{name} {time.monotonic() - t0:.0f}")
    print(f"suite times, s: {', '.join(times)}; total {time.monotonic() - t_start:.0f}")
    print(f"logs: {results}")
    if tally.seen_skips:
        print(f"skipped, as {SKIP_LIST} allows:")
        for skip_id, reason in tally.seen_skips:
            print(f"  {skip_id}: {reason}")
    unused = sorted(set(tally.allowed) - {skip_id for skip_id, _ in tally.seen_skips})
    if unused:
        print(f"listed in {SKIP_LIST} but not skipped this run (remove if gone for good): {', '.join(unused)}")
    if tally.failures:
        # Repeated here so that the tail of a long log names what failed.
        print("failed:")
        for line in tally.failures:
            print(f"  {line[:600]}")
    print("configurations: " + (", ".join(tally.configurations) or "none"))
    print(f"{tally.passed} passed, {tally.failed} failed" + (f", {tally.skipped} skipped" if tally.skipped else ""))
    return 0 if tally.failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
