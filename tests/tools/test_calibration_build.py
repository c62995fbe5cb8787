"""A calibration that builds, flashes and names itself, end to end through make.

The build tests work on a scratch copy of the checkout (tracked files and
the build's objects, modification times kept, so make rebuilds only what an
edit touches: a few objects and a link, seconds): the real tables/ are never
modified. In the copy: an edited tables/ma2020.toml reaches the SIL through
plain `make build/host/sil` and changes its result, `make tables-check`
passes after it; `make target VEHICLE=yang2020` puts yang2020's calibration
(its source hash) into the image's calibration sector; one corrupted byte of
that sector makes the VCU's start-up check (app_init, run on the sector's
bytes by build/host/calib_boot) report the CRC fault and enter the safe
state.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import ROOT

ARM_OBJCOPY = "arm-none-eabi-objcopy"
ARM_NM = "arm-none-eabi-nm"
# Set-up stamps make must not remake in the copy (the venv is the shared one).
KEEP_OLD = ["-o", "build/venv/.stamp", "-o", "build/.apt-stamp", "-o", "build/.link-apt-stamp",
            "-o", "build/.tgt-apt-stamp", "-o", "build/lcm/gen/.stamp"]
BUILD_PARTS = ["build/host/obj", "build/tool/obj", "build/cortexm/obj", "build/lcm", "build/unity",
               "build/host/calib_check_tool",
               "build/.apt-stamp", "build/.link-apt-stamp", "build/.tgt-apt-stamp", "build/tables.stamp"]
Z35 = ["--brake-z", "0.35", "--v0-kmh", "80", "--launch", "--ramp-s", "0"]


def layout_version(tree: Path) -> int:
    """CALIB_LAYOUT_VERSION of the tree's firmware/brake_calib.h."""
    text = (tree / "firmware" / "brake_calib.h").read_text(encoding="utf-8")
    return int(re.search(r"#define CALIB_LAYOUT_VERSION (\d+)u", text).group(1))


def make(tree: Path, *targets: str, timeout: float = 600) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MAKE", "MFLAGS"))}
    env.pop("BRAKE_ROOT", None)
    # PGO=0: the chain from a TOML to the binaries is the same with the profile build, which adds the
    # instrumented SIL's re-training and every host object's rebuild to it (tens of seconds more).
    return subprocess.run(["make", "-j2", *KEEP_OLD, "PGO=0", *targets], cwd=tree, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    """A copy of the checkout: tracked files (as they are in the work tree) and the build's objects."""
    dst = tmp_path_factory.mktemp("checkout") / "repo"
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for rel in filter(None, files.decode().split("\0")):
        src = ROOT / rel
        if src.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)
    for rel in BUILD_PARTS:
        src = ROOT / rel
        if src.is_dir():
            shutil.copytree(src, dst / rel, symlinks=True)
        elif src.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)
    (dst / "build/venv").symlink_to((ROOT / "build/venv").resolve())
    return dst


def set_value(text: str, key: str, value: str) -> str:
    new, n = re.subn(rf"^({re.escape(key)} = \{{ value = )[^,]+,", rf"\g<1>{value},", text, count=1, flags=re.M)
    assert n == 1, key
    return new


def sil_summary(sil: Path, out: Path, *args: str) -> dict:
    r = subprocess.run([str(sil), *args, "--summary-json", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


def test_make_edited_toml_rebuilds_sil_changes_result_tables_check_passes(tree: Path, tmp_path: Path):
    r = make(tree, "build/host/sil")
    assert r.returncode == 0, r.stdout + r.stderr
    before = sil_summary(tree / "build/host/sil", tmp_path / "a.json", *Z35)
    src = tree / "tables/ma2020.toml"
    m0 = float(re.search(r"^mass_test_kg = \{ value = ([0-9.]+),", src.read_text(), flags=re.M).group(1))
    m1 = 1500.0
    src.write_text(set_value(src.read_text(), "mass_test_kg", f"{m1}"))
    r = make(tree, "build/host/sil")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "GEN" in r.stdout and "calib_ma2020.o" in r.stdout and "LD       build/host/sil" in r.stdout, r.stdout
    after = sil_summary(tree / "build/host/sil", tmp_path / "b.json", *Z35)
    # The new calibration is the one built in: its own source hash, and the
    # plant's kinetic energy at brake start, 1/2 m v^2, scales with the mass
    # (the brake-start speed is the same target, v0 = 80 km/h, within the
    # launch controller's few-cm/s overshoot: compared through v^2 exactly).
    assert after["calibration"]["source_hash"] != before["calibration"]["source_hash"]
    assert after["calibration"]["source"] == "tables/ma2020.toml"
    ek0 = before["kinetic_energy_J"] / before["v_brake_start_mps"] ** 2
    ek1 = after["kinetic_energy_J"] / after["v_brake_start_mps"] ** 2
    assert ek1 / ek0 == pytest.approx(m1 / m0, rel=2e-3)
    assert after["recovered_energy_J"] != before["recovered_energy_J"]
    r = make(tree, "tables-check")
    assert r.returncode == 0, r.stdout + r.stderr
    # Nothing left to do: a second make does not regenerate or relink.
    r = make(tree, "build/host/sil")
    assert r.returncode == 0 and "GEN" not in r.stdout and "LD" not in r.stdout, r.stdout


def sector(elf: Path, out: Path) -> bytes:
    subprocess.run([ARM_OBJCOPY, "-O", "binary", "-j", ".calib", str(elf), str(out)], check=True)
    return out.read_bytes()


def test_make_target_vehicle_yang2020_sector_holds_its_hash(tree: Path, tmp_path: Path):
    r = make(tree, "build/cortexm/vcu.elf", "build/cortexm/vcu_cal.bin", "VEHICLE=yang2020")
    assert r.returncode == 0, r.stdout + r.stderr
    elf = tree / "build/cortexm/vcu.elf"
    gen = (tree / "tables/generated/calib_yang2020.c").read_text()
    want = int(re.search(r"\.source_hash = 0x([0-9a-f]{8})u", gen).group(1), 16)
    data = sector(elf, tmp_path / "cal.bin")
    assert data == (tree / "build/cortexm/vcu_cal.bin").read_bytes()
    magic, version, length, source_hash = int.from_bytes(data[0:4], "little"), int.from_bytes(data[4:6], "little"), \
        int.from_bytes(data[6:8], "little"), int.from_bytes(data[8:12], "little")
    assert (magic, version, length, source_hash) == (0x4C414342, layout_version(tree), len(data), want)
    assert data[12:20] == b"yang2020"
    # The sector is where the linker script puts it, and vcu_calib (what the code reads) is it.
    nm = subprocess.run([ARM_NM, str(elf)], capture_output=True, text=True, check=True).stdout
    syms = {line.split()[2]: int(line.split()[0], 16) for line in nm.splitlines() if len(line.split()) == 3}
    assert syms["vcu_calib"] == syms["calib_yang2020"] == 0x08010000
    assert "calib_ma2020" not in syms
    # The code binary does not carry the sector (make flash-cal writes it alone).
    r = make(tree, "build/cortexm/vcu.bin", "VEHICLE=yang2020")
    assert r.returncode == 0, r.stdout + r.stderr
    assert data not in (tree / "build/cortexm/vcu.bin").read_bytes()
    # Back to the default: the link follows VEHICLE.
    r = make(tree, "build/cortexm/vcu.elf")
    assert r.returncode == 0, r.stdout + r.stderr
    assert sector(elf, tmp_path / "cal2.bin")[12:18] == b"ma2020"


def test_make_target_unknown_vehicle_fails_naming_it(tree: Path):
    r = make(tree, "build/cortexm/vcu.elf", "VEHICLE=nosuchcar")
    assert r.returncode != 0
    assert "VEHICLE=nosuchcar: no tables/nosuchcar.toml" in r.stderr


def test_calib_sector_one_byte_corrupted_start_up_reports_crc_safe_state(tree: Path, tmp_path: Path):
    r = make(tree, "build/cortexm/vcu.elf", "build/host/calib_boot", "VEHICLE=yang2020")
    assert r.returncode == 0, r.stdout + r.stderr
    data = bytearray(sector(tree / "build/cortexm/vcu.elf", tmp_path / "cal.bin"))
    boot = tree / "build/host/calib_boot"
    good = subprocess.run([str(boot), str(tmp_path / "cal.bin")], capture_output=True, text=True, check=True).stdout
    assert good.startswith("fault=ok rc=0 push_through=0 exec_active=0") and "tick_started=1" in good, good
    # One byte inside the tables (beta_b's), not the header: only the CRC can tell.
    at = 0x100
    data[at] ^= 0x04
    (tmp_path / "bad.bin").write_bytes(bytes(data))
    bad = subprocess.run([str(boot), str(tmp_path / "bad.bin")], capture_output=True, text=True, check=True).stdout
    assert bad.strip() == ("fault=crc rc=-2 push_through=1 exec_active=1 exec_latched=1 calib_invalid=1 "
                           "tick_started=0 kicks=0"), bad
    # The firmware check tool sees the same fault in the same bytes.
    tool = subprocess.run([str(tree / "build/host/calib_check_tool"), str(tmp_path / "bad.bin")], capture_output=True,
                          text=True)
    assert (tool.returncode, tool.stdout.strip()) == (1, "image crc")
    # A layout version this firmware does not read: the layout fault, same safe state.
    data[at] ^= 0x04
    data[4] = layout_version(tree) + 1
    (tmp_path / "layout.bin").write_bytes(bytes(data))
    lay = subprocess.run([str(boot), str(tmp_path / "layout.bin")], capture_output=True, text=True, check=True).stdout
    assert lay.startswith("fault=layout rc=-2 push_through=1 exec_active=1 exec_latched=1"), lay
