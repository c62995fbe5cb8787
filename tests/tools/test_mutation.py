# SPDX-License-Identifier: MIT
"""The mutation tool's list checks (tools/brakecheck/mutation.py): the real
list is well-formed and every snippet matches exactly once; a snippet that
matches zero or two times, a duplicate id, a replacement equal to its snippet
or a missing key is an error of the list (exit 2, naming the file and the id),
never a mutant run. The runs themselves are `make mutation`."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from brakecheck import mutation

ROOT = Path(__file__).resolve().parents[2]
LIST = ROOT / "tests" / "mutants.toml"

ENTRY = '''
[[mutant]]
id = "{id}"
file = "{file}"
find = \'\'\'{find}\'\'\'
replace = \'\'\'{replace}\'\'\'
breaks = "a test entry"
'''


def write_list(tmp_path, *entries, name="m.toml"):
    p = tmp_path / name
    p.write_text("[kill]\npytest = []\n" + "".join(ENTRY.format(**e) for e in entries), encoding="utf-8")
    return p


def run_tool(*args):
    return subprocess.run([sys.executable, str(ROOT / "tools" / "mutation.py"), *args], capture_output=True,
                          text=True, timeout=60)


def test_mutants_list_every_snippet_matches_once():
    mutants, pytest_files = mutation.load_list(LIST)
    mutation.check_snippets(LIST, mutants, ROOT)
    assert all((ROOT / p).is_file() for p in pytest_files)
    assert len({m["id"] for m in mutants}) == len(mutants)


def test_mutation_list_prints_every_mutant_exit_0():
    r = run_tool("--list")
    assert r.returncode == 0, r.stderr
    mutants, _ = mutation.load_list(LIST)
    assert [ln.split()[0] for ln in r.stdout.splitlines()] == [m["id"] for m in mutants]


@pytest.mark.parametrize("find, count", [("#define GUARD_TOL_N 99", 0), ("#define", None)],
                         ids=["absent", "several"])
def test_mutation_snippet_not_once_exit_2_names_id(tmp_path, find, count):
    p = write_list(tmp_path, {"id": "bad-one", "file": "firmware/guard.h", "find": find, "replace": "x"})
    r = run_tool("--mutants", str(p), "--list")
    assert r.returncode == 2
    assert "bad-one" in r.stderr and str(p) in r.stderr and "firmware/guard.h" in r.stderr
    if count is not None:
        assert f"occurs {count} times" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_mutation_bad_entries_exit_2(tmp_path):
    good = {"id": "a", "file": "firmware/guard.h", "find": "#define GUARD_TOL_N 2", "replace": "#define GUARD_TOL_N 4"}
    cases = [
        (write_list(tmp_path, good, dict(good), name="twice.toml"), "used twice"),
        (write_list(tmp_path, dict(good, replace=good["find"]), name="same.toml"), "equals the snippet"),
        (write_list(tmp_path, dict(good, file="firmware/nope.c"), name="nofile.toml"), "does not exist"),
        (write_list(tmp_path, dict(good, id="Bad Id"), name="badid.toml"), "id missing"),
    ]
    for path, why in cases:
        r = run_tool("--mutants", str(path), "--list")
        assert r.returncode == 2 and why in r.stderr, (why, r.stderr)


def test_mutation_only_unknown_id_exit_2():
    r = run_tool("--only", "no-such-mutant", "--list")
    assert r.returncode == 2 and "no-such-mutant" in r.stderr


def test_mutation_help_exit_0():
    r = run_tool("--help")
    assert r.returncode == 0 and "--only" in r.stdout and "--list" in r.stdout
