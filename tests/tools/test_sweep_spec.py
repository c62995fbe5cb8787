"""tools/sweep.py's spec: scenario generation (lists, ranges, seeded draws, product) and bad
specs refused with one line naming the file and the field, exit 2, before anything runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from brakesim import sweep
from brakeutil import paths

GOOD = """
[sweep]
name = "t"
batch = 4
samples = 3
seed = 11

[fixed]
vehicle = "ma2020"
max_time = 60

[vary]
brake_z = [0.2, 0.5]
v0_kmh = { start = 40, stop = 100, step = 30 }
mu = { uniform = [0.3, 1.0] }
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return p


def test_load_spec_grid_and_draws_product_in_order(tmp_path):
    spec = sweep.load_spec(write(tmp_path, GOOD))
    assert len(spec.scenarios) == 2 * 3 * 3
    assert [s["v0_kmh"] for s in spec.scenarios[:9]] == [40.0] * 3 + [70.0] * 3 + [100.0] * 3
    assert all(s["brake_z"] == 0.2 for s in spec.scenarios[:9])
    mus = [s["mu"] for s in spec.scenarios[:3]]
    # The same draws at every grid point, inside the range, not all equal.
    assert all(s["mu"] == mus[i % 3] for i, s in enumerate(spec.scenarios))
    assert all(0.3 <= m < 1.0 for m in mus) and len(set(mus)) == 3
    assert all(s["vehicle"] == "ma2020" and s["max_time"] == 60.0 for s in spec.scenarios)


def test_load_spec_same_spec_same_scenarios_and_hash(tmp_path):
    a = sweep.load_spec(write(tmp_path, GOOD))
    b = sweep.load_spec(write(tmp_path, GOOD))
    assert a.scenarios == b.scenarios and a.sha256 == b.sha256
    c = sweep.load_spec(write(tmp_path, GOOD.replace("seed = 11", "seed = 12")))
    assert c.sha256 != a.sha256 and c.scenarios[0]["mu"] != a.scenarios[0]["mu"]


def test_load_spec_count_range_and_set_keys(tmp_path):
    spec = sweep.load_spec(write(tmp_path, """
[fixed]
brake_z = 0.3
[fixed.set]
"abs.slip_target" = 0.12
[vary]
soc0 = { start = 0.1, stop = 0.9, count = 5 }
[vary.set]
"regen.max_torque_front_Nm" = [100, 150]
"""))
    assert [s["soc0"] for s in spec.scenarios[::2]] == [0.1, 0.3, 0.5, 0.7, 0.9]
    assert spec.scenarios[1]["set"] == {"abs.slip_target": 0.12, "regen.max_torque_front_Nm": 150}


def test_load_spec_normal_clip_stays_inside(tmp_path):
    spec = sweep.load_spec(write(tmp_path, """
[sweep]
samples = 200
[fixed]
brake_z = 0.3
[vary]
grade_pct = { normal = [0.0, 5.0], clip = [-8.0, 8.0] }
"""))
    g = [s["grade_pct"] for s in spec.scenarios]
    assert min(g) >= -8.0 and max(g) <= 8.0 and (min(g) == -8.0 or max(g) == 8.0)


BAD = [
    ("unknown option", GOOD.replace("brake_z = [", "brake_zz = ["), "vary.brake_zz", "unknown option"),
    ("output option", GOOD.replace("max_time = 60", 'summary_json = "x.json"'), "fixed.summary_json",
     "not allowed"),
    ("link option", GOOD.replace("max_time = 60", 'link = "lcm"'), "fixed.link", "not allowed"),
    ("empty range", GOOD.replace("start = 40, stop = 100, step = 30", "start = 100, stop = 40, step = 30"),
     "vary.v0_kmh", "empty range"),
    ("zero step", GOOD.replace("step = 30", "step = 0"), "vary.v0_kmh.step", "must not be 0"),
    ("empty list", GOOD.replace("brake_z = [0.2, 0.5]", "brake_z = []"), "vary.brake_z.values", "empty list"),
    ("bad type", GOOD.replace("brake_z = [0.2, 0.5]", 'brake_z = [0.2, "hard"]'), "vary.brake_z.values[1]",
     "finite number"),
    ("bad fixed type", GOOD.replace("max_time = 60", 'max_time = "long"'), "fixed.max_time", "finite number"),
    ("flag type", GOOD.replace("max_time = 60", "launch = 1"), "fixed.launch", "true or false"),
    ("uniform empty", GOOD.replace("uniform = [0.3, 1.0]", "uniform = [1.0, 0.3]"), "vary.mu.uniform",
     "empty range"),
    ("normal sd", GOOD.replace("uniform = [0.3, 1.0]", "normal = [0.5, 0.0]"), "vary.mu.normal",
     "standard deviation"),
    ("draw without samples", GOOD.replace("samples = 3\n", ""), "sweep.samples", "needed by the random axis"),
    ("samples without draws", GOOD.replace("mu = { uniform = [0.3, 1.0] }", "mu = [0.5]"), "sweep.samples",
     "no random axis"),
    ("unknown section", GOOD + "\n[extra]\nx = 1\n", "extra", "unknown section"),
    ("unknown sweep key", GOOD.replace("batch = 4", "batches = 4"), "sweep.batches", "unknown key"),
    ("batch type", GOOD.replace("batch = 4", "batch = 4.5"), "sweep.batch", "whole number"),
    ("fixed and vary", GOOD.replace("max_time = 60", "max_time = 60\nmu = 0.5"), "vary.mu", "also in fixed"),
    ("axis form", GOOD.replace("start = 40, stop = 100, step = 30", "from = 40, to = 100"), "vary.v0_kmh",
     "expected a list"),
    ("set key", GOOD + '\n[fixed.set]\nnodot = 1\n', 'fixed.set."nodot"', "section.field"),
    ("refused by the SIL", GOOD.replace("brake_z = [0.2, 0.5]", "brake_z = [0.2, 3.0]"), "vary.brake_z",
     "sil: --brake-z:"),
    ("refused fixed", GOOD.replace("max_time = 60", 'strategy = "fastest"'), "fixed.strategy",
     "sil: --strategy:"),
    ("not TOML", "[sweep\nname=", "", "not TOML"),
]


@pytest.mark.parametrize("case,text,fld,problem", BAD, ids=[b[0] for b in BAD])
def test_main_bad_spec_one_line_naming_field_exit_2(case, text, fld, problem, tmp_path, capsys):
    spec = write(tmp_path, text)
    out = tmp_path / "out"
    rc = sweep.main([str(spec), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1, err
    assert err.startswith(f"{spec}: {fld}: " if fld else f"{spec}: "), err
    assert problem in err, err
    assert not out.exists(), "nothing may run or be written for a bad spec"


def test_sweep_command_bad_spec_exit_2_one_line(tmp_path):
    spec = write(tmp_path, GOOD.replace("brake_z = [", "brakez = ["))
    r = subprocess.run([sys.executable, str(paths.tool("sweep.py")), str(spec), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == f"{spec}: vary.brakez: unknown option (not in sil --help)\n"


def test_run_batch_refused_scenario_error_row_others_kept(tmp_path):
    """A scenario the SIL refuses is a row with the CLI's line; its neighbours run; the part
    and the merge keep all three."""
    spec = sweep.load_spec(write(tmp_path, "[fixed]\nmax_time = 60\n[vary]\nbrake_z = [0.2, 0.4, 0.6]\n"))
    items = sweep.batch_items(spec, 0)
    items[1] = (1, dict(items[1][1], mu=-1.0))
    res = sweep.run_batch(items)
    rows = res["rows"]
    assert [r["scenario_id"] for r in rows] == [0, 1, 2] and res["cpu_s"] > 0.0
    cli = subprocess.run([str(paths.SIL), "--max-time", "60", "--brake-z", "0.4", "--mu", "-1.0"],
                         capture_output=True, text=True, timeout=60)
    assert cli.returncode == 2 and rows[1]["error"] == cli.stderr.strip()
    assert rows[0]["error"] is None and rows[2]["error"] is None and rows[2]["z"] == 0.6
    out = tmp_path / "out"
    (out / sweep.PARTS_DIR).mkdir(parents=True)
    sweep.write_part(out, 0, rows, spec, {})
    t = sweep.merge(out, spec, out / sweep.RESULTS_NAME).to_pylist()
    assert [r["scenario_id"] for r in t] == [0, 1, 2]
    assert t[1]["recovery_pct"] is None and t[0]["recovery_pct"] > 0.0 and t[1]["in.brake_z"] == 0.4


def test_main_set_key_cli_refuses_names_set_field(tmp_path, capsys):
    """Calibration keys go to sil as --set KEY=VALUE; what the CLI refuses (an unknown key, or
    --set itself where the CLI has no such option) names the spec's set table."""
    spec = write(tmp_path, '[fixed]\nbrake_z = 0.3\n[fixed.set]\n"no_such.key" = 1.0\n')
    rc = sweep.main([str(spec), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert err.startswith((f'{spec}: fixed.set."no_such.key": sil: ', f"{spec}: fixed.set: sil: --set")), err


@pytest.mark.parametrize("name", sorted(p.name for p in (paths.TOOLS / "sweeps").glob("*.toml")))
def test_load_spec_shipped_specs_valid(name):
    spec = sweep.load_spec(paths.TOOLS / "sweeps" / name)
    assert spec.scenarios and spec.batch >= 1
    if name == "robustness.toml":
        assert len(spec.scenarios) == 10_000
        lo_hi = {a.option: (min(a.values), max(a.values)) for a in spec.axes}
        assert lo_hi["brake_z"][0] >= 0.05 and lo_hi["brake_z"][1] <= 1.0
        assert lo_hi["mass_scale"][0] >= 0.85 and lo_hi["mass_scale"][1] <= 1.15
        assert lo_hi["grade_pct"][0] >= -8.0 and lo_hi["grade_pct"][1] <= 8.0
