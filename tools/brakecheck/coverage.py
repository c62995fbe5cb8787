"""Line and branch coverage of firmware/ from the Unity tests (gcc --coverage).

  tools/coverage.py --build build [--min-lines 95] [--min-branches 90]

Runs every test program of BUILD/cov/test/{firmware,sim} (built by
`make coverage-build`) after zeroing the counters, captures with lcov
(branch coverage on), keeps firmware/ only, writes the HTML report to
BUILD/coverage/html, the data to BUILD/coverage/firmware.info and
BUILD/coverage/summary.json (totals, per file, uncovered lines and branches),
and prints `coverage firmware/: lines X % (h/n), branches Y % (h/n)`.
Exit 1 if a test program failed or a total is below its minimum, 2 on usage
or tool errors.
"""
import argparse
import glob
import json
import os
import re
import subprocess
import sys

UNITY_SUMMARY = re.compile(r"^(\d+) Tests (\d+) Failures (\d+) Ignored", re.M)
LCOV_RC = ["--rc", "lcov_branch_coverage=1"]


def fail(msg):
    print(f"coverage.py: {msg}", file=sys.stderr)
    sys.exit(2)


def lcov(*args):
    r = subprocess.run(["lcov", "--quiet", *LCOV_RC, *args], capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"lcov {' '.join(args)}: {(r.stderr or r.stdout).strip()[-400:]}")
    return r.stdout


def parse_info(path, root):
    """Per source file: line hits and branch outcomes from an lcov tracefile."""
    files = {}
    cur = None
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if line.startswith("SF:"):
                name = os.path.relpath(line[3:], root)
                cur = files.setdefault(name, {"lines": {}, "branches": {}})
            elif line.startswith("DA:") and cur is not None:
                no, hits = line[3:].split(",")[:2]
                cur["lines"][int(no)] = cur["lines"].get(int(no), 0) + int(hits)
            elif line.startswith("BRDA:") and cur is not None:
                no, block, branch, taken = line[5:].split(",")
                key = (int(no), block, branch)
                n = 0 if taken == "-" else int(taken)
                cur["branches"][key] = cur["branches"].get(key, 0) + n
    return files


def pct(hit, total):
    return 100.0 * hit / total if total else 100.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build", help="build folder (default: build)")
    ap.add_argument("--min-lines", type=float, default=95.0, help="minimum line coverage of firmware/, %%")
    ap.add_argument("--min-branches", type=float, default=90.0, help="minimum branch coverage of firmware/, %%")
    args = ap.parse_args()
    root = os.getcwd()
    cov = os.path.join(args.build, "cov")
    out = os.path.join(args.build, "coverage")
    tests = sorted(p for p in glob.glob(os.path.join(cov, "test", "*", "*")) if os.access(p, os.X_OK))
    if not tests:
        fail(f"{cov}/test: no test programs (run make coverage-build)")
    os.makedirs(out, exist_ok=True)
    for gcda in glob.glob(os.path.join(cov, "**", "*.gcda"), recursive=True):
        os.remove(gcda)

    failed_tests = []
    for exe in tests:
        r = subprocess.run([exe], capture_output=True, text=True)
        m = UNITY_SUMMARY.search(r.stdout)
        if r.returncode != 0 or not m or int(m.group(2)) != 0:
            failed_tests.append(os.path.relpath(exe, cov))
    all_info = os.path.join(out, "all.info")
    fw_info = os.path.join(out, "firmware.info")
    lcov("--capture", "--directory", os.path.join(cov, "obj"), "--base-directory", root, "--output-file", all_info)
    lcov("--extract", all_info, os.path.join(root, "firmware", "*"), "--output-file", fw_info)
    r = subprocess.run(["genhtml", "--quiet", "--branch-coverage", "--legend", "--title", "firmware/ (Unity + SIL tests)",
                        "--output-directory", os.path.join(out, "html"), fw_info], capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"genhtml: {(r.stderr or r.stdout).strip()[-400:]}")

    files = parse_info(fw_info, root)
    per_file = {}
    lh = ln = bh = bn = 0
    for name in sorted(files):
        d = files[name]
        f_lh = sum(1 for h in d["lines"].values() if h > 0)
        f_bh = sum(1 for h in d["branches"].values() if h > 0)
        per_file[name] = {
            "lines": [f_lh, len(d["lines"])], "branches": [f_bh, len(d["branches"])],
            "uncovered_lines": sorted(no for no, h in d["lines"].items() if h == 0),
            "uncovered_branch_lines": sorted({k[0] for k, h in d["branches"].items() if h == 0}),
        }
        lh += f_lh
        ln += len(d["lines"])
        bh += f_bh
        bn += len(d["branches"])
    summary = {"lines_pct": round(pct(lh, ln), 2), "lines": [lh, ln], "branches_pct": round(pct(bh, bn), 2),
               "branches": [bh, bn], "min_lines_pct": args.min_lines, "min_branches_pct": args.min_branches,
               "tests": [os.path.relpath(t, cov) for t in tests], "failed_tests": failed_tests, "files": per_file,
               "html": os.path.join(out, "html", "index.html")}
    tmp = os.path.join(out, "summary.json.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")
    os.replace(tmp, os.path.join(out, "summary.json"))

    for name, d in per_file.items():
        print(f"  {name:24s} lines {pct(*d['lines']):6.2f} % ({d['lines'][0]}/{d['lines'][1]})  "
              f"branches {pct(*d['branches']):6.2f} % ({d['branches'][0]}/{d['branches'][1]})")
    print(f"coverage firmware/: lines {summary['lines_pct']:.2f} % ({lh}/{ln}), "
          f"branches {summary['branches_pct']:.2f} % ({bh}/{bn}); report {summary['html']}")
    ok = True
    if failed_tests:
        print(f"coverage: failing test programs: {', '.join(failed_tests)}")
        ok = False
    if summary["lines_pct"] < args.min_lines:
        print(f"coverage: lines {summary['lines_pct']:.2f} % below the minimum {args.min_lines} %")
        ok = False
    if summary["branches_pct"] < args.min_branches:
        print(f"coverage: branches {summary['branches_pct']:.2f} % below the minimum {args.min_branches} %")
        ok = False
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
