"""Shared helpers for the tools tests: the repository root, a scratch copy of
the parts of the tree the generator reads, and a runner for the CLI tools."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

# The tool packages (tools/brakecal, ...) are on the path through pytest.ini's pythonpath.
ROOT = Path(__file__).resolve().parents[2]

SOURCE = "tables/ma2020.toml"

# The generator runs the firmware's calib_check through this program (make
# builds it before the tests); scratch copies of the tree have no build/.
os.environ.setdefault("BRAKE_CALIB_CHECK_TOOL", str(ROOT / "build/host/calib_check_tool"))


def run_tool(script: Path, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(script), *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()} if folder.is_dir() else {}


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    """A copy of tools/, tables/ and the two interface headers, generated."""
    dst = tmp_path / "repo"
    shutil.copytree(ROOT / "tools", dst / "tools", ignore=shutil.ignore_patterns("__pycache__"))
    (dst / "tables").mkdir(parents=True)
    shutil.copy(ROOT / SOURCE, dst / SOURCE)
    for rel in ("firmware/brake_calib.h", "host_sim/plant_params.h"):
        (dst / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / rel, dst / rel)
    res = run_tool(dst / "tools/gen_tables.py", cwd=dst)
    assert res.returncode == 0, res.stderr
    return dst
