# SPDX-License-Identifier: MIT
"""Variants of the shipped vehicle calibration sources for SIL tests."""
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def no_feedback_source(tmp_path, vehicle):
    """A copy of tables/<vehicle>.toml whose ESC reports no circuit pressures
    (hydraulic.pressure_feedback = "none"): the hydraulic pressure monitor then
    cannot see the modulator. Returns the copy's path."""
    key = 'pressure_feedback = { value = "circuit"'
    text = open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), encoding="utf-8").read()
    assert text.count(key) == 1
    path = tmp_path / f"{vehicle}_nofb.toml"
    path.write_text(text.replace(key, 'pressure_feedback = { value = "none"'), encoding="utf-8")
    return str(path)
