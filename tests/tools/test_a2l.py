# SPDX-License-Identifier: MIT
"""tools/gen_a2l.py against the images it describes, for build/host/brake_ecu and
the VCU image build/cortexm/vcu.elf (both built by make test): pya2l (a real
ASAM MCD-2 MC parser, ASAP2 1.71 with the version check on) parses each A2L
without an error or a warning; every field of the calibration field table
(tables/generated/calib_fields.c, compiled and run here: its own offsetof
rows) is a CHARACTERISTIC or an AXIS_PTS; and every address is `nm`'s
address of the application symbol plus the member's offset, computed here
by another route than the generator's: the offsets are a const table
compiled with the image's compiler and read back from the object's .rodata
bytes (the generator sizes arrays and reads `nm -S`)."""

from __future__ import annotations

import re
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from pya2l.parser import A2lParser

ROOT = Path(__file__).resolve().parents[2]
INCS = [f"-I{ROOT / d}" for d in ("firmware", "firmware/app", "hal", "tables/generated")]
TGT_ARCH = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=soft"]
IMAGES = {
    "host": dict(elf=ROOT / "build/host/brake_ecu", symbol="ecu_run", name="brake_ecu", cc=["gcc"], prefix=""),
    "vcu": dict(elf=ROOT / "build/cortexm/vcu.elf", symbol="vcu_app", name="vcu", cc=["arm-none-eabi-gcc"] + TGT_ARCH,
                prefix="arm-none-eabi-"),
}
# A2L measurement name prefix -> the member of app_t it is read from.
MEAS_ROOTS = {"out.": "out.", "in.": "ecu.last.", "ctrl.": "ecu.ctrl.", "app.": ""}


@pytest.fixture(scope="module")
def field_table(tmp_path_factory) -> list[tuple[str, str, int, int]]:
    """(key, type, count, offset) of every calib.* row, as the compiled table has them."""
    d = tmp_path_factory.mktemp("fields")
    main = d / "main.c"
    main.write_text('#include <stdio.h>\n#include "calib_fields.h"\nint main(void) {\n'
                    "for (unsigned i = 0; i < calib_field_count; i++) {\n"
                    "const calib_field_t *f = &calib_field_table[i];\n"
                    "if (f->which == CALIB_FIELD_IN_CALIB) printf(\"%s %u %u %zu\\n\", f->key, f->type, f->count, "
                    "f->offset); }\nreturn 0; }\n")
    exe = d / "fields"
    subprocess.run(["gcc", "-std=c11", *INCS, "-Ihost_sim", str(main), str(ROOT / "tables/generated/calib_fields.c"),
                    "-o", str(exe)], check=True, cwd=ROOT)
    rows = []
    for line in subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.splitlines():
        k, t, n, o = line.split()
        rows.append((k, t, int(n), int(o)))
    assert len(rows) > 40
    return rows


def generate(img: dict, out: Path) -> str:
    r = subprocess.run([sys.executable, str(ROOT / "tools/gen_a2l.py"), "--elf", str(img["elf"]), "--symbol",
                        img["symbol"], "--name", img["name"], "--cc", " ".join(img["cc"]), "--nm",
                        img["prefix"] + "nm", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return out.read_text()


def parse(text: str):
    with A2lParser() as p:
        tree = p.tree_from_a2l(text.encode(), enforce_version_check=True)
        assert p.warnings == []
    return tree.PROJECT.MODULE[0]


def nm_address(img: dict, symbol: str) -> int:
    out = subprocess.run([img["prefix"] + "nm", "--defined-only", str(img["elf"])], capture_output=True, text=True,
                         check=True).stdout
    hits = [int(p[0], 16) for p in (ln.split() for ln in out.splitlines()) if len(p) == 3 and p[2] == symbol]
    assert len(hits) == 1, f"{symbol}: {hits}"
    return hits[0]


def offsets_rodata(img: dict, exprs: list[str], tmp: Path) -> list[int]:
    """offsetof(app_t, e) for each e, as a const uint32_t table compiled with the image's compiler."""
    src = tmp / f"off_{img['name']}.c"
    obj = tmp / f"off_{img['name']}.o"
    binf = tmp / f"off_{img['name']}.bin"
    body = ",\n".join(f"    (uint32_t)offsetof(app_t, {e})" for e in exprs)
    src.write_text(f'#include <stddef.h>\n#include <stdint.h>\n#include "app.h"\n'
                   f"const uint32_t a2l_test_offsets[] = {{\n{body}\n}};\n")
    subprocess.run(img["cc"] + ["-std=c11", "-c", *INCS, str(src), "-o", str(obj)], check=True)
    subprocess.run([img["prefix"] + "objcopy", "-O", "binary", "--only-section=.rodata", str(obj), str(binf)],
                   check=True)
    raw = binf.read_bytes()
    return list(struct.unpack(f"<{len(exprs)}I", raw[:4 * len(exprs)]))


@pytest.mark.parametrize("which", sorted(IMAGES))
def test_gen_a2l_image_parses_every_field_at_nm_address(which, field_table, tmp_path):
    img = IMAGES[which]
    assert img["elf"].is_file(), f"{img['elf']} not built (make test builds it)"
    mod = parse(generate(img, tmp_path / f"{img['name']}.a2l"))
    chars = {c.Name.Value: c for c in mod.CHARACTERISTIC}
    axes = {a.Name.Value: a for a in mod.AXIS_PTS}
    addr = {k: c.Address.Value for k, c in chars.items()} | {k: a.Address.Value for k, a in axes.items()}
    assert sorted(addr) == sorted(k for k, *_ in field_table)
    assert not set(chars) & set(axes)
    meas = {m.Name.Value: m.ECU_ADDRESS.Address.Value for m in mod.MEASUREMENT}
    exprs = ["cal.working"]
    names = sorted(meas)
    for n in names:
        prefix = next(p for p in MEAS_ROOTS if n.startswith(p))
        exprs.append(MEAS_ROOTS[prefix] + n[len(prefix):])
    offs = offsets_rodata(img, exprs, tmp_path)
    base = nm_address(img, img["symbol"])
    for key, _, _, off in field_table:
        assert addr[key] == base + offs[0] + off, key
    for n, off in zip(names, offs[1:]):
        assert meas[n] == base + off, n
    # the outputs, the tick's key signals and the sample counter are measured
    for n in ("out.mode", "out.z_q15", "out.force_demand_N", "out.force_regen_front_N", "out.force_hyd_rear_N",
              "out.diag_active_mask", "out.motor_torque_front_mNm", "ctrl.regen.front_mNm", "app.ticks"):
        assert n in meas, n


def test_gen_a2l_conversions_layouts_and_axes(tmp_path):
    mod = parse(generate(IMAGES["host"], tmp_path / "brake_ecu.a2l"))
    cms = {c.Name.Value: c for c in mod.COMPU_METHOD}
    assert cms["CM_q15"].COEFFS_LINEAR.A.Value == pytest.approx(1.0 / 32768.0)
    assert cms["CM_milli"].COEFFS_LINEAR.A.Value == pytest.approx(1e-3)
    assert cms["CM_permille"].COEFFS_LINEAR.A.Value == pytest.approx(0.1)
    assert cms["CM_permille"].Unit.Value == "%"
    chars = {c.Name.Value: c for c in mod.CHARACTERISTIC}
    beta = chars["calib.beta_b_q15"]
    assert (beta.Type, beta.Conversion.Value, beta.Deposit.Value) == ("VALUE", "CM_q15", "RL_VALUE_UWORD")
    assert chars["calib.gear_ratio_front_milli"].Conversion.Value == "CM_milli"
    curve = chars["calib.curve_i_front_share_q15"]
    assert curve.Type == "CURVE"
    assert [a.AXIS_PTS_REF.AxisPoints.Value for a in curve.AXIS_DESCR] == ["calib.curve_i_z_q15"]
    qmap = chars["calib.eff_q_rear_q15"]
    assert qmap.Type == "MAP"
    assert [a.AXIS_PTS_REF.AxisPoints.Value for a in qmap.AXIS_DESCR] == ["calib.eff_q_speed_mmps",
                                                                        "calib.eff_q_force_N"]
    layouts = {r.Name.Value: r for r in mod.RECORD_LAYOUT}
    assert qmap.Deposit.Value in layouts
    # enumerations as verbal tables, the read-only fields marked
    assert chars["calib.strategy"].Conversion.Value == "CM_strategy"
    vt = {v.Name.Value for v in mod.COMPU_VTAB}
    assert {"VT_strategy", "VT_hyd_mode", "VT_demand_source", "VT_rear_limit", "VT_mode", "VT_bool"} <= vt
    for ro in ("calib.crc32", "calib.tick_us", "calib.name", "calib.source_hash"):
        assert chars[ro].READ_ONLY.Present, ro
    assert not beta.READ_ONLY.Present


def test_gen_a2l_unknown_symbol_exits_2(tmp_path):
    img = dict(IMAGES["host"], symbol="no_such_symbol")
    r = subprocess.run([sys.executable, str(ROOT / "tools/gen_a2l.py"), "--elf", str(img["elf"]), "--symbol",
                        img["symbol"], "--name", "x", "--cc", "gcc", "--out", str(tmp_path / "x.a2l")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert re.search(r"no_such_symbol found 0 times", r.stderr)
    assert not (tmp_path / "x.a2l").exists()
