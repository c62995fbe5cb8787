"""Drive-cycle files as users write them (host_sim/cycle.c): a UTF-8 BOM, blanks after commas,
CRLF, extra columns, km/h, more than 8192 rows and a per-sample grade_pct column drive the same
car as the plain file; a cycle longer than --max-time's bound and a bad field are refused with
one line naming the file, line and field."""

from __future__ import annotations

import json
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
# time_s, speed in km/h: a launch, a cruise and a stop, 90 s.
POINTS_KMH = [(0, 0.0), (5, 18.0), (15, 45.0), (40, 50.4), (60, 50.4), (75, 21.6), (85, 0.0), (90, 0.0)]


def run(tmp_path, name, *args) -> dict:
    out = tmp_path / f"{name}.json"
    r = subprocess.run([SIL, *args, "--summary-json", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    s = json.loads(out.read_text())
    s.pop("cycle")
    return s


def write(path, text: str, encoding="utf-8") -> str:
    with open(path, "w", encoding=encoding, newline="") as f:
        f.write(text)
    return str(path)


def plain_mps(tmp_path) -> str:
    rows = "".join(f"{t},{v / 3.6!r}\n" for t, v in POINTS_KMH)
    return write(tmp_path / "plain.csv", "time_s,speed_mps\n" + rows)


def test_cycle_bom_blanks_crlf_extra_columns_kmh_same_run_as_plain(tmp_path):
    base = run(tmp_path, "plain", "--cycle", plain_mps(tmp_path))
    rows = "".join(f"{t}, {v!r} ,note {t},\t7\r\n" for t, v in POINTS_KMH)
    messy = write(tmp_path / "messy.csv", "\ufefftime_s, speed_kmh , comment,extra\r\n" + rows + "\r\n")
    assert run(tmp_path, "messy", "--cycle", messy) == base


def test_cycle_more_than_8192_rows_accepted(tmp_path):
    # The trace stretched 10x in time (900 s) and sampled at 10 Hz: 9 001 rows (the old fixed limit was 8 192).
    lines = ["time_s,speed_mps"]
    for k in range(9001):
        u = k / 100                                   # the original trace's time, 0 .. 90 s
        i = max(j for j, (tt, _) in enumerate(POINTS_KMH[:-1]) if tt <= u)
        (t0, v0), (t1, v1) = POINTS_KMH[i], POINTS_KMH[i + 1]
        v = v0 + (v1 - v0) * (u - t0) / (t1 - t0)
        lines.append(f"{k / 10:g},{v / 3.6!r}")
    s = run(tmp_path, "dense", "--cycle", write(tmp_path / "dense.csv", "\n".join(lines) + "\n"))
    assert s["end_time_s"] == pytest.approx(900.0, abs=0.01)


def test_cycle_grade_column_constant_equals_grade_pct_option(tmp_path):
    plain = plain_mps(tmp_path)
    option = run(tmp_path, "option", "--cycle", plain, "--grade-pct", "3")
    rows = "".join(f"{t},{v / 3.6!r},3\n" for t, v in POINTS_KMH)
    column = run(tmp_path, "column", "--cycle", write(tmp_path / "g.csv", "time_s,speed_mps,grade_pct\n" + rows))
    assert column.pop("grade_pct") is None and option.pop("grade_pct") == 3
    assert column == option
    assert column["energy"]["grade_J"] > 0


def test_cycle_grade_column_varies_per_sample_between_flat_and_constant(tmp_path):
    """Uphill only from 40 s on: the potential energy gained lies strictly between the flat run's
    (0) and the run uphill all along; the climb after 40 s alone is m g h with h = sum v sin(theta) dt
    over the trace (the plant's own balance, checked by its energy error)."""
    plain = plain_mps(tmp_path)
    whole = run(tmp_path, "whole", "--cycle", plain, "--grade-pct", "4")
    rows = "".join(f"{t},{v / 3.6!r},{0 if t < 40 else 4}\n" for t, v in POINTS_KMH)
    part = run(tmp_path, "part", "--cycle", write(tmp_path / "g.csv", "time_s,speed_mps,grade_pct\n" + rows))
    assert 0 < part["energy"]["grade_J"] < whole["energy"]["grade_J"]
    assert abs(part["energy_balance_error_pct"]) < 0.01


def test_cycle_grade_column_and_grade_pct_option_refused(tmp_path):
    rows = "".join(f"{t},{v / 3.6!r},1\n" for t, v in POINTS_KMH)
    path = write(tmp_path / "g.csv", "time_s,speed_mps,grade_pct\n" + rows)
    r = subprocess.run([SIL, "--cycle", path, "--grade-pct", "2"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr == f"sil: --grade-pct: {path} has its own grade_pct column\n"


@pytest.mark.parametrize("text, where", [
    ("time_s,speed_mps\n0,0\n1e7,0\n", ":3: time_s: the cycle would last 1e+07 s, longer than 1e+06 s"),
    ("time_s,speed_mps,grade_pct\n0,0,0\n1,1,x\n", ":3: grade_pct: not a finite number ('x')"),
    ("time_s,speed_mps,grade_pct\n0,0,0\n1,1,60\n", ":3: grade_pct: must be within +-50 (got 60)"),
    ("time_s,speed_kmh\n0,0\n1,-3\n", ":3: speed_kmh: negative (-3)"),
    ("time_s,speed_mps,note\n0,0,a\n1,1\n", ":3: row: expected 3 comma-separated fields (as the header), got 2"),
    ("time_s,speed\n0,0\n1,1\n", ":1: speed_mps: header has no such column"),
    ("time_s,speed_mps,speed_kmh\n0,0,0\n", ":1: speed_kmh: column given twice"),
])
def test_cycle_bad_file_one_line_names_file_line_field_exit_2(tmp_path, text, where):
    path = write(tmp_path / "bad.csv", text)
    r = subprocess.run([SIL, "--cycle", path, "--summary-json", str(tmp_path / "s.json")],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith(f"sil: {path}{where}") and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "s.json").exists()
