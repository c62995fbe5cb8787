"""Mutation check of the firmware: the tests must notice a broken safety mechanism.

  tools/mutation.py [--mutants tests/mutants.toml] [--build build] [--only ID ...] [--list]

The list file (TOML) names each mutant: an id, the file, an exact source
snippet that must occur exactly once in it, its replacement, and what the
change breaks; its [kill] table names the pytest files run after the Unity
programs. The tool keeps one scratch copy of the checkout in
BUILD/mutation/src (its build/ links the checkout's venv and Unity, objects are
kept between mutants, so only what a mutant touches is rebuilt), checks that
the unmutated copy passes the kill suite, then per mutant: applies it, builds
the SIL, the ECU process and every host Unity program, runs every Unity
program, then the pytest files with -x, and restores the file. A mutant is
killed when a test fails (or hangs past its timeout), survived when all pass.

A snippet that does not occur exactly once, a replacement equal to its
snippet, or a mutant that does not compile is an error of the list: exit 2
with the list file and the mutant's id, never "killed". Exit 1 if a mutant
survived or the unmutated copy fails, 0 if every mutant was killed.
Results: BUILD/mutation/results.json and results.md (rewritten whole after
each mutant).
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from brakeutil.files import write_atomic

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_LIST = ROOT / "tests" / "mutants.toml"
UNITY_TIMEOUT_S = 120
PYTEST_TIMEOUT_S = 1800
ID_RE = re.compile(r"^[a-z0-9][a-z0-9_.-]*$")


class ListError(Exception):
    """An error of the mutant list (exit 2)."""


def load_list(path: Path) -> tuple[list[dict], list[str]]:
    """(mutants, pytest files) of the list file; ListError on a malformed entry."""
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ListError(f"{path}: {e}") from e
    kill = doc.get("kill", {})
    pytest_files = kill.get("pytest", [])
    if not isinstance(pytest_files, list) or not all(isinstance(p, str) for p in pytest_files):
        raise ListError(f"{path}: [kill] pytest must be a list of paths")
    mutants = doc.get("mutant", [])
    if not isinstance(mutants, list) or not mutants:
        raise ListError(f"{path}: no [[mutant]] entries")
    seen = set()
    for n, m in enumerate(mutants, 1):
        mid = m.get("id")
        if not isinstance(mid, str) or not ID_RE.match(mid):
            raise ListError(f"{path}: mutant #{n}: id missing or not [a-z0-9_.-]")
        if mid in seen:
            raise ListError(f"{path}: mutant {mid}: id used twice")
        seen.add(mid)
        for key in ("file", "find", "replace", "breaks"):
            if not isinstance(m.get(key), str) or (key != "replace" and not m[key]):
                raise ListError(f"{path}: mutant {mid}: '{key}' missing or not a string")
        if m["find"] == m["replace"]:
            raise ListError(f"{path}: mutant {mid}: replacement equals the snippet")
        extra = set(m) - {"id", "file", "find", "replace", "breaks"}
        if extra:
            raise ListError(f"{path}: mutant {mid}: unknown keys {sorted(extra)}")
    return mutants, pytest_files


def check_snippets(path: Path, mutants: list[dict], tree: Path) -> None:
    """Every snippet occurs exactly once in its file of tree."""
    for m in mutants:
        src = tree / m["file"]
        if not src.is_file():
            raise ListError(f"{path}: mutant {m['id']}: file {m['file']} does not exist")
        n = src.read_text(encoding="utf-8").count(m["find"])
        if n != 1:
            raise ListError(f"{path}: mutant {m['id']}: snippet occurs {n} times in {m['file']} (must be once)")


def source_files(root: Path) -> list[str]:
    """The checkout's files (tracked and new, not ignored), relative paths."""
    r = subprocess.run(["git", "-C", str(root), "ls-files", "-co", "--exclude-standard", "-z"],
                       capture_output=True, check=False)
    if r.returncode == 0:
        return sorted(p for p in r.stdout.decode().split("\0") if p and (root / p).is_file())
    out = []
    for dirpath, dirnames, filenames in os.walk(root):
        rel = Path(dirpath).relative_to(root)
        dirnames[:] = [d for d in dirnames if not (rel == Path(".") and d == "build") and d != ".git"
                       and d != "__pycache__"]
        out.extend(str(rel / f) for f in filenames)
    return sorted(out)


def sync_scratch(root: Path, scratch: Path) -> None:
    """Make scratch a copy of root's sources; unchanged files keep their time
    stamps, so the kept objects stay valid. Its build/ has no venv and no
    Unity of its own: make is given the checkout's Unity (see make), and no
    target built here needs the venv."""
    files = source_files(root)
    wanted = set(files)
    for rel in files:
        src, dst = root / rel, scratch / rel
        data = src.read_bytes()
        if dst.is_file() and dst.read_bytes() == data:
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes(data)
        shutil.copymode(src, dst)
    for dirpath, dirnames, filenames in os.walk(scratch):
        rel_dir = Path(dirpath).relative_to(scratch)
        if rel_dir == Path("."):
            dirnames[:] = [d for d in dirnames if d != "build"]
        dirnames[:] = [d for d in dirnames if d not in ("__pycache__", ".pytest_cache")]
        for f in filenames:
            rel = str(rel_dir / f) if rel_dir != Path(".") else f
            if rel not in wanted:
                (scratch / rel).unlink()
    (scratch / "build").mkdir(exist_ok=True)


def run_tree(cmd: list[str], cwd: Path, timeout_s: float, env: dict | None = None) -> subprocess.CompletedProcess:
    """Run cmd in its own process group; on a timeout or an interruption the
    whole group goes (pytest's SIL runs and their ECU processes with it).
    TimeoutExpired is raised again for the caller."""
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout_s)
    except BaseException:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.communicate()
        raise
    return subprocess.CompletedProcess(cmd, p.returncode, out, err)


def unity_sources(tree: Path) -> list[str]:
    return sorted(glob.glob("tests/firmware/test_*.c", root_dir=tree) + glob.glob("tests/sim/test_*.c", root_dir=tree))


def build_targets(tree: Path) -> list[str]:
    progs = [f"build/host/test/{s[len('tests/'):-2]}" for s in unity_sources(tree)]
    return ["build/host/sil", "build/host/brake_ecu", *progs]


def make(tree: Path, build: Path, jobs: int) -> subprocess.CompletedProcess:
    # UNITY_DIR: the checkout's copy, so the scratch build never fetches
    # Unity or builds a venv (their rules hang off build/venv/.stamp).
    unity = build / "unity"
    if not (unity / "unity.c").is_file():
        raise ListError(f"{unity}/unity.c missing (run make unity)")
    # PGO=0: a mutant is judged by what it computes, and the profile build would rebuild every object per mutant.
    return run_tree(["make", f"-j{jobs}", "--no-print-directory", "PGO=0", f"UNITY_DIR={unity}", *build_targets(tree)], tree,
                    PYTEST_TIMEOUT_S)


def run_suite(tree: Path, python: str, pytest_files: list[str]) -> tuple[bool, str]:
    """(passed, what failed first): every host Unity program, then pytest -x."""
    for prog in build_targets(tree)[2:]:
        try:
            r = run_tree([str(tree / prog)], tree, UNITY_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            return False, f"{prog}: no end within {UNITY_TIMEOUT_S} s"
        if r.returncode != 0:
            fails = [ln for ln in r.stdout.splitlines() if ":FAIL" in ln]
            name = fails[0].split(":")[2] if fails and len(fails[0].split(":")) > 2 else f"exit {r.returncode}"
            return False, f"{Path(prog).name}::{name}"
    if not pytest_files:
        return True, ""
    env = dict(os.environ, BRAKE_PYTHON=python)
    cmd = [python, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *pytest_files]
    try:
        r = run_tree(cmd, tree, PYTEST_TIMEOUT_S, env)
    except subprocess.TimeoutExpired:
        return False, f"pytest: no end within {PYTEST_TIMEOUT_S} s"
    if r.returncode == 0:
        return True, ""
    if r.returncode != 1:
        raise RuntimeError(f"pytest could not run (exit {r.returncode}):\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    failed = [ln.split(" ", 2)[1] for ln in r.stdout.splitlines() if ln.startswith(("FAILED ", "ERROR "))]
    return False, failed[0] if failed else "pytest failed"


def touch_now(path: Path) -> None:
    """Newer than every object, so make rebuilds what depends on it."""
    now = time.time()
    os.utime(path, (now, now))


def report_md(results: list[dict], total_s: float) -> str:
    lines = ["| mutant | file | result | killed by | time (s) | breaks |", "|---|---|---|---|---:|---|"]
    for r in results:
        lines.append(f"| {r['id']} | {r['file']} | {r['result']} | {r['killed_by']} | {r['time_s']:.1f} | "
                     f"{r['breaks']} |")
    killed = sum(r["result"] == "killed" for r in results)
    lines.append("")
    lines.append(f"{killed} of {len(results)} mutants killed, {len(results) - killed} survived, "
                 f"{total_s:.0f} s in all.")
    return "\n".join(lines) + "\n"


def _terminate(signum, _frame):
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGTERM, _terminate)  # restore the mutated file and end the child group
    ap = argparse.ArgumentParser(description="Apply each listed firmware mutant; the kill suite (every host "
                                 "Unity program + the list's pytest files) must fail on every one.")
    ap.add_argument("--mutants", type=Path, default=DEFAULT_LIST, help="mutant list (default tests/mutants.toml)")
    ap.add_argument("--build", type=Path, default=ROOT / "build", help="build folder (default build)")
    ap.add_argument("--python", default=sys.executable, help="Python that runs pytest (default this one)")
    ap.add_argument("--jobs", type=int, default=2, help="make -j (default 2)")
    ap.add_argument("--only", action="append", metavar="ID", help="this mutant only (repeatable)")
    ap.add_argument("--list", action="store_true", help="print the mutants and exit")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the unmutated run of the kill suite (for re-running one mutant while writing a test)")
    a = ap.parse_args(argv)

    try:
        mutants, pytest_files = load_list(a.mutants)
        if a.only:
            unknown = sorted(set(a.only) - {m["id"] for m in mutants})
            if unknown:
                raise ListError(f"{a.mutants}: no mutant {', '.join(unknown)}")
            mutants = [m for m in mutants if m["id"] in a.only]
        check_snippets(a.mutants, mutants, ROOT)
        for p in pytest_files:
            if not (ROOT / p).is_file():
                raise ListError(f"{a.mutants}: [kill] pytest file {p} does not exist")
    except ListError as e:
        print(f"mutation: {e}", file=sys.stderr)
        return 2
    if a.list:
        for m in mutants:
            print(f"{m['id']:<40} {m['file']:<22} {m['breaks']}")
        return 0

    build = a.build.resolve()
    # The suites run inside the scratch copy: a relative interpreter path
    # (make passes build/venv/bin/python3) must not be looked up there.
    a.python = os.path.abspath(a.python)
    if not os.access(a.python, os.X_OK):
        print(f"mutation: --python {a.python} is not an executable", file=sys.stderr)
        return 2
    out = build / "mutation"
    scratch = out / "src"
    out.mkdir(parents=True, exist_ok=True)
    t_all = time.monotonic()
    print(f"mutation: {len(mutants)} mutants; scratch copy {scratch}", flush=True)
    try:
        sync_scratch(ROOT, scratch)
        r = make(scratch, build, a.jobs)
    except ListError as e:
        print(f"mutation: {e}", file=sys.stderr)
        return 2
    if r.returncode != 0:
        print(f"mutation: the unmutated copy does not build:\n{r.stdout[-3000:]}{r.stderr[-3000:]}", file=sys.stderr)
        return 2
    if not a.no_baseline:
        t0 = time.monotonic()
        ok, what = run_suite(scratch, a.python, pytest_files)
        if not ok:
            print(f"mutation: the unmutated copy fails the kill suite ({what}); fix that first", file=sys.stderr)
            return 1
        print(f"mutation: unmutated copy passes the kill suite in {time.monotonic() - t0:.0f} s", flush=True)

    results: list[dict] = []
    width = max(len(m["id"]) for m in mutants)
    for n, m in enumerate(mutants, 1):
        path = scratch / m["file"]
        original = path.read_text(encoding="utf-8")
        t0 = time.monotonic()
        path.write_text(original.replace(m["find"], m["replace"], 1), encoding="utf-8")
        touch_now(path)
        try:
            r = make(scratch, build, a.jobs)
            if r.returncode != 0:
                tail = "\n".join((r.stdout + r.stderr).splitlines()[-15:])
                print(f"mutation: {a.mutants}: mutant {m['id']} ({m['file']}) does not compile:\n{tail}",
                      file=sys.stderr)
                return 2
            ok, what = run_suite(scratch, a.python, pytest_files)
        finally:
            path.write_text(original, encoding="utf-8")
            touch_now(path)
        dt = time.monotonic() - t0
        res = {"id": m["id"], "file": m["file"], "breaks": m["breaks"], "result": "survived" if ok else "killed",
               "killed_by": what, "time_s": round(dt, 1)}
        results.append(res)
        print(f"[{n:>2}/{len(mutants)}] {m['id']:<{width}} {res['result'].upper():<8} {dt:6.1f} s  {what}",
              flush=True)
        total = time.monotonic() - t_all
        write_atomic(out / "results.json", json.dumps({"mutants": results, "total_s": round(total, 1)}, indent=2)
                     + "\n")
        write_atomic(out / "results.md", report_md(results, total))

    total = time.monotonic() - t_all
    print()
    print(report_md(results, total), end="")
    survivors = [r["id"] for r in results if r["result"] == "survived"]
    if survivors:
        print(f"mutation: survived: {', '.join(survivors)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
