"""The hardening tools fail when they must: tools/fuzz_run.py on a
crash, a sanitizer report or too few executions (stand-in fuzzers that print
libFuzzer's final stats), tools/misra_check.py on a finding no deviation
covers and on a malformed deviation list."""

from __future__ import annotations

import json
import shutil
import stat
from pathlib import Path

import pytest

from conftest import ROOT, run_tool

FUZZ_RUN = ROOT / "tools" / "fuzz_run.py"
MISRA = ROOT / "tools" / "misra_check.py"


def fake_fuzzer(fuzz_dir: Path, name: str, body: str) -> None:
    """A shell script in place of a libFuzzer binary, with a seed folder."""
    (fuzz_dir / "seeds" / name).mkdir(parents=True)
    exe = fuzz_dir / name
    exe.write_text("#!/bin/sh\n" + body)
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)


def stats(n: int) -> str:
    return f"echo 'stat::number_of_executed_units: {n}'\necho 'stat::average_exec_per_sec: 1000'\n"


def run_fuzz(fuzz_dir: Path, runs: int, *names: str):
    r = run_tool(FUZZ_RUN, "--fuzz-dir", str(fuzz_dir), "--runs", str(runs), "--mode", "smoke", *names)
    doc = json.loads((fuzz_dir / "smoke" / "results.json").read_text()) if r.returncode in (0, 1) else None
    return r, doc


def test_fuzz_run_all_runs_clean_passes_and_counts_executions(tmp_path):
    fake_fuzzer(tmp_path, "fz_ok", stats(500) + "exit 0\n")
    r, doc = run_fuzz(tmp_path, 500, "fz_ok")
    assert r.returncode == 0, r.stdout + r.stderr
    assert doc["results"][0]["ok"] and doc["results"][0]["executions"] == 500


def test_fuzz_run_fewer_executions_than_asked_fails(tmp_path):
    fake_fuzzer(tmp_path, "fz_short", stats(499) + "exit 0\n")
    r, doc = run_fuzz(tmp_path, 500, "fz_short")
    assert r.returncode == 1
    assert "stopped after 499 of 500" in doc["results"][0]["detail"]


def test_fuzz_run_sanitizer_report_fails_even_with_exit_0(tmp_path):
    fake_fuzzer(tmp_path, "fz_ubsan", "echo 'firmware/x.c:3:4: runtime error: division by zero'\n" + stats(500)
                + "exit 0\n")
    r, doc = run_fuzz(tmp_path, 500, "fz_ubsan")
    assert r.returncode == 1
    assert "runtime error: division by zero" in doc["results"][0]["detail"]


def test_fuzz_run_crash_artefact_fails_and_is_named(tmp_path):
    # libFuzzer writes the input to <artifact_prefix>crash-<sha1> and exits non-zero
    body = ('for a in "$@"; do case "$a" in -artifact_prefix=*) p="${a#-artifact_prefix=}";; esac; done\n'
            'echo x > "${p}crash-0123"\n' + stats(7) + "exit 1\n")
    fake_fuzzer(tmp_path, "fz_crash", body)
    r, doc = run_fuzz(tmp_path, 500, "fz_crash")
    assert r.returncode == 1
    assert "fz_crash-crash-0123" in doc["results"][0]["detail"]


def test_fuzz_run_zero_runs_is_usage_error(tmp_path):
    r = run_tool(FUZZ_RUN, "--fuzz-dir", str(tmp_path), "--runs", "0", "fz")
    assert r.returncode == 2
    assert "--runs" in r.stderr


needs_cppcheck = pytest.mark.skipif(shutil.which("cppcheck") is None,
                                    reason="cppcheck not installed (make test installs it)")


@needs_cppcheck
def test_misra_check_finding_without_deviation_fails(tmp_path):
    # fxp.c's findings are all covered by the real list; drop its zerodivcond entry
    lines = (ROOT / "tools" / "misra_deviations.txt").read_text().splitlines()
    trimmed = tmp_path / "dev.txt"
    trimmed.write_text("\n".join(ln for ln in lines if not ln.startswith("zerodivcond:")) + "\n")
    full = run_tool(MISRA, "--build", str(tmp_path / "b1"), "--deviations", str(ROOT / "tools" / "misra_deviations.txt"),
                    "firmware/fxp.c", cwd=ROOT)
    assert full.returncode == 0, full.stdout + full.stderr
    r = run_tool(MISRA, "--build", str(tmp_path / "b2"), "--deviations", str(trimmed), "firmware/fxp.c", cwd=ROOT)
    assert r.returncode == 1
    assert "UNJUSTIFIED firmware/fxp.c" in r.stdout and "zerodivcond" in r.stdout


def test_misra_check_malformed_deviation_line_is_usage_error(tmp_path):
    bad = tmp_path / "dev.txt"
    bad.write_text("# comment\nmisra-c2012-15.5 firmware/*.c\n")
    r = run_tool(MISRA, "--build", str(tmp_path / "b"), "--deviations", str(bad), "firmware/fxp.c", cwd=ROOT)
    assert r.returncode == 2
    assert f"{bad}:2:" in r.stderr
