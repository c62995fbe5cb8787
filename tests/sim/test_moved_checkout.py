# SPDX-License-Identifier: MIT
"""A built checkout works wherever it is: build/host/sil finds the checkout
(tools/gen_tables.py, build/venv) from its own place at run time, nothing of
the folder it was built in is compiled in. A copy of the parts a
`--vehicle file.toml` run needs, in another folder, compiles the source with
the copy's own generator and gives the same result as the original; a
program outside any checkout says so in one line unless BRAKE_ROOT names one."""
import os
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
CASE = ["--brake-z", "0.35", "--v0-kmh", "80"]
# What gen_tables.py --image reads: the generator, the sources and the two interface headers.
PARTS = ("tools", "tables/ma2020.toml", "firmware/brake_calib.h", "host_sim/plant_params.h")


def env_without_root():
    env = dict(os.environ, BRAKE_PYTHON=sys.executable)
    env.pop("BRAKE_ROOT", None)
    env.pop("BRAKE_CALIB_CHECK_TOOL", None)  # the copy's own build/host/calib_check_tool
    return env


def run(sil, args, cwd, env):
    return subprocess.run([sil, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


@pytest.fixture
def moved(tmp_path):
    """A copy of the built SIL and the tree it needs at tmp/moved/."""
    if not os.access(SIL, os.X_OK):
        pytest.fail(f"{SIL} is not built (run make)")
    dst = tmp_path / "moved"
    for rel in PARTS:
        src = os.path.join(ROOT, rel)
        (dst / rel).parent.mkdir(parents=True, exist_ok=True)
        if os.path.isdir(src):
            shutil.copytree(src, dst / rel, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(src, dst / rel)
    (dst / "build" / "host").mkdir(parents=True)
    shutil.copy(SIL, dst / "build" / "host" / "sil")
    # The generator runs the firmware's calib_check through the built tool beside the SIL.
    shutil.copy(os.path.join(ROOT, "build", "host", "calib_check_tool"), dst / "build" / "host" / "calib_check_tool")
    return dst


def test_sil_vehicle_source_moved_checkout_same_result(moved, tmp_path):
    want = run(SIL, ["--vehicle", os.path.join(ROOT, "tables", "ma2020.toml"), *CASE], ROOT, env_without_root())
    assert want.returncode == 0, want.stderr
    sil = str(moved / "build" / "host" / "sil")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    by_abs = run(sil, ["--vehicle", str(moved / "tables" / "ma2020.toml"), *CASE], elsewhere, env_without_root())
    assert by_abs.returncode == 0, by_abs.stderr
    by_rel = run(sil, ["--vehicle", "tables/ma2020.toml", *CASE], moved, env_without_root())
    assert by_rel.returncode == 0, by_rel.stderr
    # The summary line names the vehicle by the path given; the figures after it must agree.
    figures = [r.stdout.split(":", 2)[-1] for r in (want, by_abs, by_rel)]
    assert figures[0] and figures[1] == figures[0] and figures[2] == figures[0]


def test_sil_vehicle_source_uses_copied_generator(moved, tmp_path):
    """The copy's generator is the one that runs: broken in the copy, the run fails with its message."""
    gen = moved / "tools" / "gen_tables.py"
    gen.write_text('import sys\nsys.exit("moved-copy generator ran")\n', encoding="utf-8")
    r = run(str(moved / "build" / "host" / "sil"), ["--vehicle", str(moved / "tables" / "ma2020.toml"), *CASE],
            tmp_path, env_without_root())
    assert r.returncode != 0
    assert "moved-copy generator ran" in r.stderr


def test_sil_outside_checkout_one_line_error_unless_brake_root(moved, tmp_path):
    lone = tmp_path / "bin" / "sil"
    lone.parent.mkdir()
    shutil.copy(SIL, lone)
    src = str(moved / "tables" / "ma2020.toml")
    r = run(str(lone), ["--vehicle", src, *CASE], tmp_path, env_without_root())
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "tools/gen_tables.py not found" in lines[0] and "BRAKE_ROOT" in lines[0], r.stderr
    ok = run(str(lone), ["--vehicle", src, *CASE], tmp_path, dict(env_without_root(), BRAKE_ROOT=str(moved)))
    assert ok.returncode == 0, ok.stderr
