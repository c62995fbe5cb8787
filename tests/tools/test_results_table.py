# SPDX-License-Identifier: MIT
"""tools/results.py's tables mark the runs whose car did not follow its
cycle, and its block replacement leaves prose that names the markers alone."""

from __future__ import annotations

from pathlib import Path

from brakesim import results
from brakeutil.files import replace_block


def fake_summary(followed: bool) -> dict:
    return {"cycle_followed": followed, "trace_miss_rms_mps": 0.5 if followed else 2.1,
            "trace_miss_max_mps": 1.0 if followed else 9.7, "distance_shortfall_pct": 0.1 if followed else 4.7,
            "wheel_braking_energy_J": 2.0e6, "patch_braking_energy_J": 1.8e6, "recovered_energy_J": 1.5e6,
            "recovery_of_wheel_braking_pct": 75.0, "recovery_pct": 58.0}


def test_render_trace_cycle_not_followed_marked_with_note():
    runs = {f"{veh}_{fname[:-4]}_trace": fake_summary(fname != "us06.csv")
            for veh in results.VEHICLES for fname in results.TRACE_CYCLES.values()}
    lines = results.render_trace(runs)
    us06 = [ln for ln in lines if ln.startswith("| ma2020 | US06 |")]
    udds = [ln for ln in lines if ln.startswith("| ma2020 | UDDS |")]
    assert len(us06) == 1 and len(udds) == 1
    assert f"| no {results.NOT_FOLLOWED} |" in us06[0]
    assert f"75.00 % {results.NOT_FOLLOWED}" in us06[0] and f"58.00 % {results.NOT_FOLLOWED}" in us06[0]
    assert "| yes |" in udds[0] and results.NOT_FOLLOWED not in udds[0]
    assert results.NOT_FOLLOWED_NOTE in lines


def test_replace_block_markers_named_in_prose_prose_unchanged(tmp_path: Path):
    doc = tmp_path / "doc.md"
    doc.write_text("The block between `<!-- b -->` and `<!-- e -->` is generated.\n\n<!-- b -->\nold\n<!-- e -->\ntail\n",
                   encoding="utf-8")
    assert replace_block(doc, "<!-- b -->", "<!-- e -->", "new\n")
    assert doc.read_text(encoding="utf-8") == (
        "The block between `<!-- b -->` and `<!-- e -->` is generated.\n\n<!-- b -->\nnew\n<!-- e -->\ntail\n")


def test_replace_block_marker_line_missing_doc_unchanged(tmp_path: Path):
    doc = tmp_path / "doc.md"
    text = "Only prose names `<!-- b -->` and `<!-- e -->`.\n"
    doc.write_text(text, encoding="utf-8")
    assert not replace_block(doc, "<!-- b -->", "<!-- e -->", "new\n")
    assert doc.read_text(encoding="utf-8") == text
