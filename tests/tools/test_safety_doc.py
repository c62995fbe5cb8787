# SPDX-License-Identifier: MIT
"""docs/SAFETY.md against the firmware (tools/safety_doc.py, make safety-doc):
the document is what the generator writes from docs/safety/failure_modes.toml
and firmware/diag.h / diag.c; every diagnostic is in a row; a row names only
diagnostics and SIL fault kinds that exist; a planned mechanism whose id now
exists must be switched to implemented; nothing that changes the
deceleration takes more than 100 ms to its safe state. Also the fault
matrix's diagnostics table against the firmware. The rule tests work on a
scratch copy of the sources they change, so each shows that its rule can fail."""

from __future__ import annotations

import copy
import re
import shutil
from pathlib import Path

import pytest

from brakecheck import safety_doc
from brakesim import fault_matrix
from brakeutil import firmware
from conftest import ROOT, run_tool

SOURCE = ROOT / "docs" / "safety" / "failure_modes.toml"
DOC = ROOT / "docs" / "SAFETY.md"


@pytest.fixture(scope="module")
def facts():
    return safety_doc.Facts(ROOT)


@pytest.fixture(scope="module")
def source():
    return safety_doc.load_source(SOURCE)


@pytest.fixture
def fw(tmp_path: Path) -> Path:
    """A copy of the firmware and host_sim sources the facts come from."""
    for rel in ("firmware/diag.h", "firmware/diag.c", "firmware/e2e.h", "firmware/can_msgs.h", "firmware/monitor.h",
                "host_sim/sil.c", "host_sim/link.c"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / rel, tmp_path / rel)
    (tmp_path / "tables" / "generated").mkdir(parents=True)
    for p in (ROOT / "tables" / "generated").glob("calib_*.c"):
        shutil.copy(p, tmp_path / "tables" / "generated" / p.name)
    return tmp_path


def row(source: dict, **match) -> dict:
    hits = [m for m in source["mode"] if all(m.get(k) == v for k, v in match.items())]
    assert hits, match
    return hits[0]


def add_diag(fw: Path, name: str, entry: str) -> None:
    """Add DIAG_ID name with diag_table entry (the initialiser's fields) to fw's diag.h / diag.c."""
    h = fw / "firmware" / "diag.h"
    count = len(firmware.diag_ids(ROOT))
    h.write_text(h.read_text().replace(f"#define DIAG_ID_COUNT {count}u",
                                       f"#define {name} {count}u /* new */\n#define DIAG_ID_COUNT {count + 1}u"))
    c = fw / "firmware" / "diag.c"
    text = c.read_text()
    start = text.index("diag_table[DIAG_ID_COUNT] = {")
    end = text.index("\n};\n", start)
    c.write_text(text[:end] + f"\n    [{name}] = {{{name}, {entry}}}," + text[end:])


def test_safety_doc_document_regenerated_unchanged():
    old, new, bad = safety_doc.generate(DOC, SOURCE)
    assert old == new, "docs/SAFETY.md is stale: run make safety-doc"
    assert not bad, "; ".join(bad)


def test_safety_doc_check_cli_current_tree_exits_0():
    res = run_tool(ROOT / "tools" / "safety_doc.py", "--check")
    assert res.returncode == 0, res.stderr


def test_safety_doc_check_cli_stale_document_exits_1(tmp_path: Path):
    doc = tmp_path / "SAFETY.md"
    doc.write_text(DOC.read_text(encoding="utf-8").replace("| H1 |", "| H1x |", 1), encoding="utf-8")
    res = run_tool(ROOT / "tools" / "safety_doc.py", "--check", "--doc", str(doc))
    assert res.returncode == 1 and "stale" in res.stderr
    assert "H1x" in doc.read_text(encoding="utf-8")  # --check writes nothing


def test_safety_doc_missing_marker_exits_2_one_line(tmp_path: Path):
    doc = tmp_path / "SAFETY.md"
    doc.write_text(DOC.read_text(encoding="utf-8").replace("<!-- safety:diag:end -->", ""), encoding="utf-8")
    res = run_tool(ROOT / "tools" / "safety_doc.py", "--doc", str(doc))
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and "safety:diag:end" in res.stderr


def test_safety_doc_current_source_no_problems(source, facts):
    assert safety_doc.problems(source, facts) == []


def test_problems_diag_id_in_no_row_reported(fw: Path, source):
    add_diag(fw, "DIAG_ID_NEW_CHECK", "DIAG_SEV_INFO, DIAG_REACT_NONE, false, 1u, 1u")
    bad = safety_doc.problems(source, safety_doc.Facts(fw))
    assert any("DIAG_ID_NEW_CHECK is in no failure-mode row" in b for b in bad), bad


def test_problems_unknown_diag_id_reported(source, facts):
    src = copy.deepcopy(source)
    row(src, status="implemented", diag="DIAG_ID_INV_FRONT")["diag"] = "DIAG_ID_INV_MIDDLE"
    bad = safety_doc.problems(src, facts)
    assert any("DIAG_ID_INV_MIDDLE is not a DIAG_ID_*" in b for b in bad), bad


def test_problems_unknown_fault_kind_reported(source, facts):
    src = copy.deepcopy(source)
    row(src, fault="wheel-fl-stuck")["fault"] = "wheel-fl-frozen"
    row(src, link_fault="bms-stop")["link_fault"] = "bms-silent"
    bad = safety_doc.problems(src, facts)
    assert any("'wheel-fl-frozen' does not exist" in b for b in bad), bad
    assert any("'bms-silent' does not exist" in b for b in bad), bad


def test_problems_fault_kinds_read_from_sil_source(fw: Path, source):
    sil = fw / "host_sim" / "sil.c"
    sil.write_text(sil.read_text().replace('{"pedal-a-high", false}', '{"pedal-a-full", false}'))
    bad = safety_doc.problems(source, safety_doc.Facts(fw))
    assert any("'pedal-a-high' does not exist" in b for b in bad), bad


def test_problems_planned_id_that_exists_must_switch(fw: Path, source):
    """A planned row naming an id that then appears in diag.h must switch (an
    accelerometer offset monitor's id, which no row or firmware has yet)."""
    src = copy.deepcopy(source)
    planned = row(src, status="planned", item="Accelerometer")
    planned["planned_diag"] = "DIAG_ID_DECEL_MON"
    assert not any("DIAG_ID_DECEL_MON" in b for b in safety_doc.problems(src, safety_doc.Facts(fw)))
    add_diag(fw, "DIAG_ID_DECEL_MON", "DIAG_SEV_DEGRADED, DIAG_REACT_REGEN_OFF_FRONT, false, 4u, 20u")
    bad = safety_doc.problems(src, safety_doc.Facts(fw))
    assert any("DIAG_ID_DECEL_MON exists in firmware/diag.h now: make the row implemented" in b
               for b in bad), bad
    # Switched as the message says (and the new id then covered), the rule is met.
    planned["status"] = "implemented"
    planned["diag"] = planned.pop("planned_diag")
    planned.pop("today")
    bad = safety_doc.problems(src, safety_doc.Facts(fw))
    assert not any("DIAG_ID_DECEL_MON" in b for b in bad), bad


def test_problems_planned_fault_kind_that_exists_must_switch(source, facts):
    src = copy.deepcopy(source)
    row(src, status="planned", item="Accelerometer", mode="offset")["planned_fault"] = "pedal-a-high"
    bad = safety_doc.problems(src, facts)
    assert any("'pedal-a-high' exists now" in b for b in bad), bad


def test_problems_decel_mode_over_100_ms_reported(fw: Path, source):
    """A debounce lengthened in diag.c pushes a deceleration-changing row past 100 ms."""
    c = fw / "firmware" / "diag.c"
    text = c.read_text()
    new = re.sub(r"(\[DIAG_ID_INV_FRONT\] = \{DIAG_ID_INV_FRONT, DIAG_SEV_DEGRADED, DIAG_REACT_REGEN_OFF_FRONT, "
                 r"false, )1u", r"\g<1>20u", text)
    assert new != text
    c.write_text(new)
    bad = safety_doc.problems(source, safety_doc.Facts(fw))
    assert any("above its limit of 100 ms (changes the deceleration)" in b and "inverter reports a fault" in b
               for b in bad), bad


def test_problems_e2e_timeout_counts_in_the_time(fw: Path, source, facts):
    """A longer E2E timeout (read from e2e.h) lengthens every loss row by the same amount."""
    r = row(source, link_fault="inv-front-stop")
    before = safety_doc.timing(r, facts)[0]
    e = fw / "firmware" / "e2e.h"
    e.write_text(e.read_text().replace("#define E2E_TIMEOUT_PERIODS 4u", "#define E2E_TIMEOUT_PERIODS 20u"))
    fw_facts = safety_doc.Facts(fw)
    assert safety_doc.timing(r, fw_facts)[0] == before + 16 * 5.0
    assert any("INV_FRONT_STATUS" in b and "above its limit" in b for b in safety_doc.problems(source, fw_facts))


def test_timing_frozen_wheel_adds_physics_monitor_and_debounce(source, facts):
    r = row(source, fault="wheel-fl-stuck")
    t, _ = safety_doc.timing(r, facts)
    d = facts.diag["DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE"]["debounce"]
    assert t == 5.0 + 45.0 + (facts.monitor["MONITOR_FROZEN_TICKS"] + d) * 5.0 + 5.0


def test_problems_gap_that_meets_its_limit_must_switch(source, facts):
    src = copy.deepcopy(source)
    r = row(src, status="gap", mode="offset")
    r["pre_ticks"] = "MONITOR_FROZEN_TICKS"
    bad = safety_doc.problems(src, facts)
    assert any("a gap that reaches its safe state" in b for b in bad), bad


def test_problems_planned_row_without_today_reported(source, facts):
    src = copy.deepcopy(source)
    del row(src, status="planned", item="Accelerometer", mode="offset")["today"]
    assert any("says nothing of today's behaviour" in b for b in safety_doc.problems(src, facts))


def test_safety_doc_every_listed_element_has_rows(source):
    """Every input, actuator, message and execution part the concept must cover."""
    items = " ".join(m["item"] for m in source["mode"])
    for element in ("Pedal travel A", "Pedal travel B", "Master-cylinder pressure", "Accelerator pedal",
                    "Wheel speed", "Motor speed", "Inverter status", "Delivered torque", "BMS", "Accelerometer",
                    "Hydraulic pressure actuation (front)", "Hydraulic pressure actuation (rear)",
                    "DRIVER_DEMAND", "INV_FRONT_STATUS", "INV_REAR_STATUS", "BMS_LIMITS", "BMS_STATE",
                    "WHEEL_SPEEDS_F", "WHEEL_SPEEDS_R", "ESC_ACCEL", "VCU_MOTOR_REQ", "VCU_HYD_REQ",
                    "Control tick", "Calibration", "Watchdog"):
        assert element in items, element
    hazards = {h["name"] for h in source["hazard"]}
    assert {"Unintended acceleration", "Loss of braking", "Over-braking", "Rear-first lock and yaw instability",
            "Regen at standstill", "Braking that does not follow the demand"} <= hazards


def test_fault_matrix_diag_table_block_matches_firmware():
    """docs/FAULT_MATRIX.md's diagnostics table is the firmware's (latched, debounce, heal from diag.c)."""
    text = (ROOT / "docs" / "FAULT_MATRIX.md").read_text(encoding="utf-8")
    begin, end = fault_matrix.TABLE_BEGIN, fault_matrix.TABLE_END
    block = text.split(begin, 1)[1].split(end, 1)[0]
    assert block == "\n" + fault_matrix.render_table(fault_matrix.diag_table(), firmware.tick_us(ROOT)), \
        "docs/FAULT_MATRIX.md's diagnostics table is stale: run tools/fault_matrix.py --table-only"


def test_fault_matrix_table_only_rewrites_stale_table(tmp_path: Path):
    doc = tmp_path / "FAULT_MATRIX.md"
    text = (ROOT / "docs" / "FAULT_MATRIX.md").read_text(encoding="utf-8")
    doc.write_text(text.replace("| 0 | `DIAG_ID_DEMAND_LOST`", "| 0 | `DIAG_ID_STALE`", 1), encoding="utf-8")
    res = run_tool(ROOT / "tools" / "fault_matrix.py", "--table-only", "--doc", str(doc))
    assert res.returncode == 0, res.stderr
    assert doc.read_text(encoding="utf-8") == text


def test_fault_matrix_main_writes_both_blocks_from_firmware_and_runs(tmp_path: Path, monkeypatch):
    """A full run rewrites the diagnostics table from the firmware and the runs' block (the SIL stubbed)."""
    doc = tmp_path / "FAULT_MATRIX.md"
    text = (ROOT / "docs" / "FAULT_MATRIX.md").read_text(encoding="utf-8")
    doc.write_text(text.replace("| 0 | `DIAG_ID_DEMAND_LOST`", "| 0 | `DIAG_ID_STALE`", 1), encoding="utf-8")
    result = {"fault": "DIAG_ID_INV_FRONT", "label": "stub run", "scenario": "z=0.35", "detect_ms": 10.0,
              "ftti_ms": 100, "excess_pct": 1.0, "curve_i_violation_s": 0.0, "stop_m": 79.1, "stop_allowed_m": 81.6,
              "abs_limit_m": None, "wheel_lock_max_s": 0.0, "reaction_broken": [],
              "checks": {"reported": True, "reaction": True}, "ok": True}
    (tmp_path / "out").mkdir()  # matrix() makes it; the stub does not
    monkeypatch.setattr(fault_matrix, "matrix", lambda sil, out, progress=None, jobs=2: (fault_matrix.diag_table(),
                                                                                    [result]))
    assert fault_matrix.main(["--sil", "/bin/true", "--out", str(tmp_path / "out"), "--doc", str(doc)]) == 0
    new = doc.read_text(encoding="utf-8")
    assert "DIAG_ID_STALE" not in new
    assert new.split(fault_matrix.TABLE_BEGIN, 1)[1].split(fault_matrix.TABLE_END, 1)[0] == \
        "\n" + fault_matrix.render_table(fault_matrix.diag_table(), firmware.tick_us(ROOT))
    runs = new.split(fault_matrix.BEGIN, 1)[1].split(fault_matrix.END, 1)[0]
    assert "| `DIAG_ID_INV_FRONT` | stub run | z=0.35 | 10 ms (100 ms) | 1.00 % | 79.1 / 81.6 m | held | pass |" in runs
    assert "### Diagnostics table" not in runs
