"""Bad calibration values are refused where they are written: by the
generator (tools/gen_tables.py, which runs the firmware's own calib_check
through build/host/calib_check_tool) and by the SIL's loader, each time with
one line naming the key, a non-zero exit and nothing written; none of them
reaches the controller. The values are the ones a calibration engineer
found accepted before: beta_b 0.55 (below curve I), a 2 s hydraulic lag,
16002 kPa (not a whole CAN step of the ABS caps), a 1e30 kg car, a 4000 s
tick, and a .cal image with a hand-edited source hash.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, SOURCE

from brakecal import crc
from brakecal.vehicle import load_headers

GEN = ROOT / "tools/gen_tables.py"
SIL = ROOT / "build/host/sil"
MCP_16002 = "driver.mcp_breakpoints_kPa=[0, 100, 2600, 5100, 7600, 10100, 13000, 16002]"

# (case, --set overrides, key named, fragment of the reason)
BAD = [
    ("beta_b_below_curve_i", ["hydraulic.beta_b=0.55"], "hydraulic.beta_b",
     "0.55 outside [0.6575, 1): below curve I"),
    ("hyd_tau_2s", ["hydraulic.tau_s=2.0"], "hydraulic.tau_s",
     "hyd_tau_us = 2000000 outside [0, 200000] us"),
    ("pressure_max_16002", ["hydraulic.pressure_max_kPa=16002", MCP_16002], "hydraulic.pressure_max_kPa",
     "hyd_pressure_max_kPa = 16002 is not a multiple of ABS_CAP_STEP_kPa"),
    ("mass_1e30", ["vehicle.mass_test_kg=1e30"], "vehicle.mass_test_kg", "1e+30 outside [400, 3500] kg"),
    ("tick_4000s", ["controller.tick_us=4000000000"], "controller.tick_us",
     "tick_us = 4000000000 outside [1000, 50000] us"),
    ("wheelbase_9m", ["vehicle.wheelbase_m=9.0", "vehicle.cg_to_rear_m=7.8"], "vehicle.wheelbase_m",
     "9.0 outside [1.5, 4.5] m"),
    ("cells_for_72V", ["battery.cells_series=20"], "battery.cells_series",
     "outside which motor.voltage_nominal_V 144 V lies (need 35 .. 65 cells)"),
    ("unknown_key", ["hydraulic.beta=0.7"], "hydraulic.beta", "--set: no such key"),
]


def gen(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(GEN), *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("case,sets,key,fragment", BAD, ids=[b[0] for b in BAD])
def test_gen_tables_bad_value_one_line_names_key_nothing_written(tmp_path: Path, case, sets, key, fragment):
    out = tmp_path / "x.cal"
    res = gen("--image", str(out), SOURCE, *[a for s in sets for a in ("--set", s)])
    assert res.returncode == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert lines[0].startswith(f"{SOURCE}: {key}: "), lines[0]
    assert fragment in lines[0], lines[0]
    assert not out.exists()


@pytest.mark.parametrize("case,sets,key,fragment", BAD, ids=[b[0] for b in BAD])
def test_sil_set_bad_value_refused_before_any_run(tmp_path: Path, case, sets, key, fragment):
    summary = tmp_path / "s.json"
    res = subprocess.run([str(SIL), "--brake-z", "0.3", *[a for s in sets for a in ("--set", s)],
                          "--summary-json", str(summary)], capture_output=True, text=True, timeout=120)
    assert res.returncode != 0
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and f"tables/ma2020.toml: {key}: " in lines[0] and fragment in lines[0], res.stderr
    assert not summary.exists()


def test_gen_tables_set_good_value_changes_image_and_hash(tmp_path: Path):
    a, b = tmp_path / "a.cal", tmp_path / "b.cal"
    assert gen("--image", str(a), SOURCE).returncode == 0
    res = gen("--image", str(b), SOURCE, "--set", "hydraulic.beta_b=0.78")
    assert res.returncode == 0, res.stderr
    la, lb = a.read_text().splitlines(), b.read_text().splitlines()
    get = lambda lines, k: next(x for x in lines if x.startswith(k + " = ")).split(" = ")[1]
    assert get(lb, "calib.beta_b_q15") == str(round(0.78 * 32768)) != get(la, "calib.beta_b_q15")
    assert get(lb, "calib.source_hash") != get(la, "calib.source_hash")
    assert gen("--check-image", str(b)).returncode == 0


def test_gen_tables_set_given_twice_refused():
    res = gen("--image", "/nonexistent/x.cal", SOURCE, "--set", "hydraulic.beta_b=0.78", "--set", "hydraulic.beta_b=0.8")
    assert res.returncode == 2 and res.stderr.strip() == "--set: hydraulic.beta_b: given twice"


def _hand_edited(tmp_path: Path) -> Path:
    img = tmp_path / "y.cal"
    assert gen("--image", str(img), "tables/yang2020.toml").returncode == 0
    text = img.read_text()
    line = next(x for x in text.splitlines() if x.startswith("calib.source_hash = "))
    img.write_text(text.replace(line, "calib.source_hash = 305419896"))
    return img


def test_gen_tables_check_image_hand_edited_hash_refused_names_crc(tmp_path: Path):
    img = _hand_edited(tmp_path)
    res = gen("--check-image", str(img))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{img}: calib.crc32: ") and "edited by hand" in lines[0], lines


def test_sil_hand_edited_image_refused_names_crc(tmp_path: Path):
    img = _hand_edited(tmp_path)
    res = subprocess.run([str(SIL), "--vehicle", str(img), "--brake-z", "0.3"], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode != 0
    assert res.stderr.strip().startswith(f"sil: {img}: calib.crc32: 0x") and "edited by hand" in res.stderr


def test_sil_resealed_image_bad_value_firmware_names_field(tmp_path: Path):
    """An image whose CRC was recomputed over a bad value passes the CRC; the
    controller's own check then refuses it and the SIL names the field."""
    img = tmp_path / "m.cal"
    assert gen("--image", str(img), SOURCE).returncode == 0
    calib, _, _ = load_headers(ROOT)
    lines = img.read_text().splitlines()
    vals = {}
    from brakecal.fields import Value
    for x in lines:
        if x.startswith("calib."):
            k, v = x.split(" = ")
            f = calib.field(k[6:])
            vals[f.name] = Value(v.strip('"') if f.ctype == "char" else
                                 ([int(t) for t in v.split()] if f.is_array else int(v)), k)
    vals["hyd_tau_us"] = Value(2000000, "calib.hyd_tau_us")
    crc.seal(calib, vals)
    out = [("calib.hyd_tau_us = 2000000" if x.startswith("calib.hyd_tau_us = ") else
            f"calib.crc32 = {vals['crc32'].value}" if x.startswith("calib.crc32 = ") else x) for x in lines]
    img.write_text("\n".join(out) + "\n")
    res = subprocess.run([str(SIL), "--vehicle", str(img), "--brake-z", "0.3"], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode != 0
    assert res.stderr.strip() == (f"sil: {img}: calib.hyd_tau_us: refused by the firmware's calib_check "
                                  "(brake_ctrl_init error -2)"), res.stderr


def test_sil_set_on_image_refused(tmp_path: Path):
    img = tmp_path / "m.cal"
    assert gen("--image", str(img), SOURCE).returncode == 0
    res = subprocess.run([str(SIL), "--vehicle", str(img), "--set", "hydraulic.beta_b=0.78", "--brake-z", "0.3"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode != 0 and "--set: needs a calibration source" in res.stderr


ABSURD = ["1e200", "1e308", "-1e308", "0", "-1", "1e30", "x", "[]", "4000000000", "0.5", "true"]


def test_gen_tables_absurd_value_on_every_key_one_line_or_accepted_never_traceback(tmp_path: Path):
    """Every key of the source with values far outside any range (huge, negative, zero, the wrong
    type): the generator either accepts the value or refuses it in exactly one line naming that key
    (or the key the value reaches through a derived field); no exception escapes."""
    import contextlib
    import io
    import tomllib

    from brakecal.gen_tables import main

    doc = tomllib.loads((ROOT / SOURCE).read_text())
    keys = [f"{s}.{k}" for s in doc for k in doc[s]]
    problems = []
    for key in keys:
        for value in ABSURD:
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                rc = main(["--image", str(tmp_path / "x.cal"), str(ROOT / SOURCE), "--set", f"{key}={value}"])
            lines = err.getvalue().strip().splitlines()
            if rc not in (0, 2) or (rc == 2 and (len(lines) != 1 or not re_key(lines[0]))):
                problems.append((key, value, rc, lines[:2]))
    assert len(keys) > 100 and not problems, problems[:5]


def re_key(line: str) -> bool:
    """`<file>: <section.key>: <message>`: the refusal names a source key."""
    parts = line.split(": ", 2)
    return len(parts) == 3 and "." in parts[1] and " " not in parts[1]
