"""Scenario sweeps on Dask: grids and seeded Monte Carlo studies over the SIL's options.

  tools/sweep.py SPEC.toml [--out DIR] [--scheduler tcp://HOST:PORT] [--workers N]
                 [--quiet] [--fresh] [--max-batches N] [--doc FILE.md] [--figures DIR]
                 [--title T] [--no-report]

SPEC describes the scenario space (docs in README.md, "Sweeps"):

  [sweep]                      name, batch (scenarios per Dask task, default 50),
                               samples (random draws), seed
  [fixed]                      options of every scenario: brake_z = 0.3, vehicle = "ma2020", ...
  [fixed.set]                  calibration keys for sil --set KEY=VALUE
  [vary]                       one axis per option:
      mu = [0.3, 0.85]                           a list (also { values = [...] })
      v0_kmh = { start = 20, stop = 120, step = 20 }   a range, stop included when on the step
      soc0 = { start = 0.1, stop = 0.9, count = 5 }    evenly spaced, both ends included
      brake_z = { uniform = [0.05, 1.0] }        a seeded random draw per sample
      grade_pct = { normal = [0, 3], clip = [-8, 8] }  (mean, standard deviation), clipped
  [vary.set]                   calibration keys as axes, same forms

Scenarios are the cartesian product of the list/range axes, crossed with the
`samples` random draws (every random axis drawn from its own stream of
`seed`, the same draws at every grid point). Options are the keywords of
brakesim.run (sil's options with `_` for `-`). Everything is checked before
anything runs; a bad spec gives one line `SPEC: field: problem`, exit 2.

Each worker runs its batches in-process through build/host/libbrakesim.so.
Finished batches are kept as part files (DIR/parts/), so a rerun computes only
what is missing; a scenario the SIL refuses becomes a row with its error line.
At the end the parts are merged into DIR/results.parquet (atomically), one row
per scenario: scenario_id, the inputs (`in.<option>`), every summary figure
(the energy terms as `energy.<term>`, lists and objects as JSON text), the
calibration's CRC-32 and source SHA-256, the software version and `error`.
Then DIR/report/ (or --doc/--figures): plots and the invariants of every row
(brakesim.sweep_report).

Exit status: 0 done, 1 some scenario failed or an invariant does not hold,
2 bad spec or set-up, 3 stopped early (--max-batches), 130 interrupted.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brakeutil import paths

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_PARTIAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
BATCH_DEFAULT = 50
SCENARIOS_MAX = 10_000_000
RESULTS_NAME = "results.parquet"
MANIFEST_NAME = "manifest.json"
PARTS_DIR = "parts"

# Options a sweep must not give: the sweep owns the outputs, and links / real time
# need processes and sockets of their own, not a worker's loop.
DENIED = {
    "help": "not a run option",
    "summary_json": "the sweep collects the summary itself",
    "trace_csv": "the sweep writes no traces",
    "trace_every": "the sweep writes no traces",
    "ctrl_trace_csv": "the sweep writes no traces",
    "ecu_trace_csv": "the sweep writes no traces",
    "trace_mf4": "the sweep writes no traces",
    "link": "a sweep runs the controller in the worker's process",
    "link_fault": "needs --link",
    "timing": "needs --link",
    "rt_priority": "needs --link",
    "ecu_cpu": "needs --link",
    "ecu": "needs --link",
    "lcm_url": "needs --link",
    "can_if": "needs --link",
    "key_file": "needs --link",
    "freshness_dir": "needs --link",
    "quiet": "the sweep prints nothing per run anyway",
}
# Value kinds of the options whose kind is known (others: any scalar).
NUMERIC = {"brake_z", "v0_kmh", "mu", "mu_left", "mu_right", "soc0", "battery_temp_c", "motor_temp_c",
           "grade_pct", "max_time", "ramp_s", "mass_scale"}
FLAGS = {"launch", "no_road_load"}
STRINGS = {"vehicle", "strategy", "hydraulic", "rear_limit", "cycle"}
REPEATED = {"fault"}   # a list in [fixed] gives the option once per item
SWEEP_KEYS = {"name": str, "batch": int, "samples": int, "seed": int}


class SpecError(Exception):
    """One line: `SPEC: field: problem`."""


@dataclass
class Axis:
    field: str            # where it is in the spec: vary.mu, vary.set."k"
    option: str           # brakesim.run keyword, or set:KEY
    kind: str             # grid | random
    values: list = field(default_factory=list)


@dataclass
class Spec:
    path: Path
    name: str
    batch: int
    samples: int | None
    seed: int
    fixed: dict
    fixed_set: dict
    axes: list[Axis]
    scenarios: list[dict]          # [{option: value, "set": {...}}], in scenario_id order
    sha256: str                    # of the scenario list: what a resume must match

    def column(self, option: str) -> str:
        return "in." + (option.replace("set:", "set.", 1))


# ---------------------------------------------------------------- spec

def sil_options(sil: Path = paths.SIL) -> set[str]:
    """The options build/host/sil knows, from its --help text, as keywords (brake_z ...)."""
    try:
        r = subprocess.run([str(sil), "--help"], capture_output=True, text=True, timeout=30)
    except OSError as e:
        raise SpecError(f"{sil}: cannot run ({e.strerror}; make build/host/sil)") from None
    names = set(re.findall(r"^\s+--([a-z0-9][a-z0-9-]*)", r.stdout, re.M))
    if not names:
        raise SpecError(f"{sil}: --help lists no options")
    return {n.replace("-", "_") for n in names}


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_value(spec: str, fld: str, option: str, v: Any) -> Any:
    """A scalar value of option, its kind checked; numbers of numeric options as float."""
    if option.startswith("set:"):
        if isinstance(v, bool) or not (isinstance(v, str) or _is_num(v)):
            raise SpecError(f"{spec}: {fld}: a calibration value must be a number or a string (got {v!r})")
        return v
    if option in NUMERIC:
        if not _is_num(v):
            raise SpecError(f"{spec}: {fld}: must be a finite number (got {v!r})")
        return float(v)
    if option in FLAGS:
        if not isinstance(v, bool):
            raise SpecError(f"{spec}: {fld}: a flag: true or false (got {v!r})")
        return v
    if option in STRINGS or option in REPEATED:
        if not isinstance(v, str) or not v:
            raise SpecError(f"{spec}: {fld}: must be a non-empty string (got {v!r})")
        return v
    if isinstance(v, bool) or not (isinstance(v, str) or _is_num(v)):
        raise SpecError(f"{spec}: {fld}: must be a number or a string (got {v!r})")
    return v


def _grid_values(spec: str, fld: str, option: str, a: dict) -> list:
    keys = set(a)
    if keys == {"values"}:
        vals = a["values"]
        if not isinstance(vals, list):
            raise SpecError(f"{spec}: {fld}.values: must be a list")
        if not vals:
            raise SpecError(f"{spec}: {fld}.values: empty list")
        return [_check_value(spec, f"{fld}.values[{i}]", option, v) for i, v in enumerate(vals)]
    if keys in ({"start", "stop", "step"}, {"start", "stop", "count"}):
        for k in sorted(keys):
            if not _is_num(a[k]):
                raise SpecError(f"{spec}: {fld}.{k}: must be a finite number (got {a[k]!r})")
        start, stop = float(a["start"]), float(a["stop"])
        if "step" in a:
            step = float(a["step"])
            if step == 0.0:
                raise SpecError(f"{spec}: {fld}.step: must not be 0")
            n = math.floor((stop - start) / step + 1e-9) + 1
            if n < 1:
                raise SpecError(f"{spec}: {fld}: empty range (start {start:g}, stop {stop:g}, step {step:g})")
            vals = [round(start + i * step, 12) for i in range(n)]
        else:
            if isinstance(a["count"], float) or a["count"] < 1:
                raise SpecError(f"{spec}: {fld}.count: must be a whole number >= 1 (got {a['count']!r})")
            n = int(a["count"])
            if n == 1:
                vals = [start]
            else:
                vals = [round(start + (stop - start) * i / (n - 1), 12) for i in range(n)]
        if n > SCENARIOS_MAX:
            raise SpecError(f"{spec}: {fld}: {n} values (at most {SCENARIOS_MAX})")
        if option not in NUMERIC and not option.startswith("set:") and (option in FLAGS or option in STRINGS):
            raise SpecError(f"{spec}: {fld}: a range needs a numeric option")
        return [_check_value(spec, fld, option, v) for v in vals]
    raise SpecError(f"{spec}: {fld}: expected a list, {{values}}, {{start, stop, step}}, {{start, stop, count}}, "
                    f"{{uniform = [lo, hi]}} or {{normal = [mean, sd]}} (got keys {sorted(keys)})")


def _random_values(spec: str, fld: str, option: str, a: dict, samples: int | None, seed: int) -> list:
    import numpy as np

    if samples is None:
        raise SpecError(f"{spec}: sweep.samples: needed by the random axis {fld}")
    if option in FLAGS or option in STRINGS or option in REPEATED:
        raise SpecError(f"{spec}: {fld}: a random draw needs a numeric option")
    kind = "uniform" if "uniform" in a else "normal"
    extra = set(a) - {kind, "clip", "seed"}
    if extra:
        raise SpecError(f"{spec}: {fld}.{sorted(extra)[0]}: unknown key (known: {kind}, clip, seed)")
    pair = a[kind]
    if not (isinstance(pair, list) and len(pair) == 2 and all(_is_num(x) for x in pair)):
        raise SpecError(f"{spec}: {fld}.{kind}: must be two finite numbers (got {pair!r})")
    p0, p1 = float(pair[0]), float(pair[1])
    if kind == "uniform" and not p0 < p1:
        raise SpecError(f"{spec}: {fld}.uniform: empty range (low {p0:g} must be below high {p1:g})")
    if kind == "normal" and not p1 > 0.0:
        raise SpecError(f"{spec}: {fld}.normal: the standard deviation must be > 0 (got {p1:g})")
    s = a.get("seed", seed)
    if isinstance(s, bool) or not isinstance(s, int) or s < 0:
        raise SpecError(f"{spec}: {fld}.seed: must be a whole number >= 0 (got {s!r})")
    # One stream per axis: the axis's name salts the seed, so adding an axis leaves the others' draws alone.
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([s, zlib.crc32(option.encode())])))
    x = rng.uniform(p0, p1, samples) if kind == "uniform" else rng.normal(p0, p1, samples)
    if "clip" in a:
        c = a["clip"]
        if not (isinstance(c, list) and len(c) == 2 and all(_is_num(v) for v in c) and c[0] < c[1]):
            raise SpecError(f"{spec}: {fld}.clip: must be [low, high] with low < high (got {c!r})")
        x = np.clip(x, float(c[0]), float(c[1]))
    return [float(v) for v in x]


def _axis(spec: str, fld: str, option: str, a: Any, samples: int | None, seed: int) -> Axis:
    if isinstance(a, list):
        a = {"values": a}
    if not isinstance(a, dict):
        raise SpecError(f"{spec}: {fld}: an axis is a list or a table (got {a!r})")
    if "uniform" in a or "normal" in a:
        if "uniform" in a and "normal" in a:
            raise SpecError(f"{spec}: {fld}: uniform or normal, not both")
        return Axis(fld, option, "random", _random_values(spec, fld, option, a, samples, seed))
    return Axis(fld, option, "grid", _grid_values(spec, fld, option, a))


def _check_option(spec: str, fld: str, name: str, known: set[str]) -> None:
    if name in DENIED:
        raise SpecError(f"{spec}: {fld}: not allowed in a sweep ({DENIED[name]})")
    if name not in known:
        raise SpecError(f"{spec}: {fld}: unknown option (not in sil --help)")


def _set_key(spec: str, fld: str, key: str) -> None:
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)+", key):
        raise SpecError(f"{spec}: {fld}: a calibration key is section.field (got {key!r})")


def load_spec(path: Path, known: set[str] | None = None) -> Spec:
    """Read and check SPEC; SpecError (one line naming the file and the field) on any problem."""
    path = Path(path)
    spec = str(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise SpecError(f"{spec}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError:
        raise SpecError(f"{spec}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"{spec}: not TOML ({e})") from None
    for k in doc:
        if k not in ("sweep", "fixed", "vary"):
            raise SpecError(f"{spec}: {k}: unknown section (known: sweep, fixed, vary)")
    sw = doc.get("sweep", {})
    if not isinstance(sw, dict):
        raise SpecError(f"{spec}: sweep: must be a table")
    for k, v in sw.items():
        if k not in SWEEP_KEYS:
            raise SpecError(f"{spec}: sweep.{k}: unknown key (known: {', '.join(SWEEP_KEYS)})")
        if isinstance(v, bool) or not isinstance(v, SWEEP_KEYS[k]):
            raise SpecError(f"{spec}: sweep.{k}: must be {'a string' if SWEEP_KEYS[k] is str else 'a whole number'}"
                            f" (got {v!r})")
    name = sw.get("name", path.stem)
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise SpecError(f"{spec}: sweep.name: letters, digits, '.', '_' and '-' only (got {name!r})")
    batch = sw.get("batch", BATCH_DEFAULT)
    if not 1 <= batch <= 100_000:
        raise SpecError(f"{spec}: sweep.batch: must be in 1..100000 (got {batch})")
    samples = sw.get("samples")
    if samples is not None and not 1 <= samples <= SCENARIOS_MAX:
        raise SpecError(f"{spec}: sweep.samples: must be in 1..{SCENARIOS_MAX} (got {samples})")
    seed = sw.get("seed", 0)
    if seed < 0:
        raise SpecError(f"{spec}: sweep.seed: must be >= 0 (got {seed})")
    if known is None:
        known = sil_options()

    fixed_doc = doc.get("fixed", {})
    vary_doc = doc.get("vary", {})
    for sec, d in (("fixed", fixed_doc), ("vary", vary_doc)):
        if not isinstance(d, dict):
            raise SpecError(f"{spec}: {sec}: must be a table")
    fixed: dict = {}
    fixed_set: dict = {}
    for k, v in fixed_doc.items():
        fld = f"fixed.{k}"
        if k == "set":
            if not isinstance(v, dict):
                raise SpecError(f"{spec}: fixed.set: must be a table of KEY = VALUE")
            for sk, sv in _flatten_keys(v):
                _set_key(spec, f'fixed.set."{sk}"', sk)
                fixed_set[sk] = _check_value(spec, f'fixed.set."{sk}"', "set:" + sk, sv)
            continue
        _check_option(spec, fld, k, known)
        if k in REPEATED and isinstance(v, list):
            fixed[k] = [_check_value(spec, f"{fld}[{i}]", k, x) for i, x in enumerate(v)]
        else:
            fixed[k] = _check_value(spec, fld, k, v)
    axes: list[Axis] = []
    for k, v in vary_doc.items():
        fld = f"vary.{k}"
        if k == "set":
            if not isinstance(v, dict):
                raise SpecError(f"{spec}: vary.set: must be a table of KEY = axis")
            for sk, sv in _flatten_keys(v, axis=True):
                f2 = f'vary.set."{sk}"'
                _set_key(spec, f2, sk)
                if sk in fixed_set:
                    raise SpecError(f"{spec}: {f2}: also in fixed.set")
                axes.append(_axis(spec, f2, "set:" + sk, sv, samples, seed))
            continue
        _check_option(spec, fld, k, known)
        if k in fixed:
            raise SpecError(f"{spec}: {fld}: also in fixed")
        if k in FLAGS and isinstance(v, list) and all(isinstance(x, bool) for x in v) and v:
            axes.append(Axis(fld, k, "grid", list(v)))
            continue
        axes.append(_axis(spec, fld, k, v, samples, seed))
    if samples is not None and not any(a.kind == "random" for a in axes):
        raise SpecError(f"{spec}: sweep.samples: no random axis (uniform, normal) to draw")
    grid = [a for a in axes if a.kind == "grid"]
    rand = [a for a in axes if a.kind == "random"]
    total = math.prod(len(a.values) for a in grid) * (samples if rand else 1)
    if total > SCENARIOS_MAX:
        raise SpecError(f"{spec}: vary: {total} scenarios (at most {SCENARIOS_MAX})")
    scenarios = []
    import itertools

    for point in itertools.product(*[a.values for a in grid]):
        for j in range(samples if rand else 1):
            sc: dict = dict(fixed)
            sets = dict(fixed_set)
            for a, v in list(zip(grid, point)) + [(a, a.values[j]) for a in rand]:
                if a.option.startswith("set:"):
                    sets[a.option[4:]] = v
                else:
                    sc[a.option] = v
            if sets:
                sc["set"] = sets
            scenarios.append(sc)
    sha = hashlib.sha256(json.dumps(scenarios, sort_keys=True).encode()).hexdigest()
    return Spec(path, name, batch, samples, seed, fixed, fixed_set, axes, scenarios, sha)


def _flatten_keys(d: dict, axis: bool = False, prefix: str = ""):
    """TOML's dotted keys nest: {regen: {max: 1}} -> ("regen.max", 1). An axis table
    (values/start/uniform ...) is a leaf."""
    leaf_keys = {"values", "start", "stop", "step", "count", "uniform", "normal", "clip", "seed"}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not (axis and set(v) & leaf_keys):
            yield from _flatten_keys(v, axis, key + ".")
        else:
            yield key, v


def scenario_inputs(spec: Spec, sc: dict) -> dict:
    row = {}
    for k, v in sc.items():
        if k == "set":
            for sk, sv in v.items():
                row[spec.column("set:" + sk)] = sv if not isinstance(sv, (list, dict)) else json.dumps(sv)
        elif isinstance(v, list):
            row[spec.column(k)] = json.dumps(v)
        else:
            row[spec.column(k)] = v
    return row


# ---------------------------------------------------------------- runs (on the workers)

STRING_FIELDS = {"vehicle", "strategy", "hydraulic", "rear_limit", "scenario", "cycle"}
BOOL_FIELDS = {"launch", "road_load", "stopped", "cycle_followed"}
INT_FIELDS = {"ticks", "diag_flags_seen", "diag_faults_seen"}


def flatten_summary(s: dict) -> dict:
    """A summary as one row: numbers as float (the integer counters as int), the energy
    terms as energy.<term>, lists and objects as <key>_json."""
    row: dict = {}
    for k, v in s.items():
        if k == "energy" and isinstance(v, dict):
            for kk, vv in v.items():
                row[f"energy.{kk}"] = None if vv is None else float(vv)
        elif isinstance(v, (dict, list)):
            row[f"{k}_json"] = json.dumps(v, sort_keys=True)
        elif k in INT_FIELDS and isinstance(v, int):
            row[k] = v
        elif isinstance(v, bool) or isinstance(v, str) or v is None:
            row[k] = v
        else:
            row[k] = float(v)
    return row


def run_batch(items: list[tuple[int, dict]]) -> dict:
    """Run (scenario_id, options) pairs in this process: {"rows": one row each (error rows
    included), "cpu_s": the process CPU time the batch took (kept out of the rows, which must
    not depend on where or when they ran)}."""
    from brakesim import sim

    cpu0 = time.process_time()
    rows = []
    for sid, opts in items:
        row: dict = {"scenario_id": sid}
        try:
            res = sim.run_full(**opts)
            row.update(flatten_summary(res.summary))
            row["calib_crc32"] = res.calib_crc32
            row["software_version"] = res.version
            row["error"] = None
        except sim.SimError as e:
            row["error"] = str(e)
        except Exception as e:  # a broken scenario must not lose the batch
            row["error"] = f"sweep: {type(e).__name__}: {e}"
        rows.append(row)
    return {"rows": rows, "cpu_s": time.process_time() - cpu0}


# ---------------------------------------------------------------- output files

def schema_for(rows: list[dict], in_types: dict):
    import pyarrow as pa

    cols: dict = {"scenario_id": pa.int64()}
    cols.update(in_types)
    for r in rows:
        for k, v in r.items():
            if k in cols and cols[k] != pa.null():
                continue
            if k in BOOL_FIELDS or isinstance(v, bool):
                t = pa.bool_()
            elif k in INT_FIELDS or k == "calib_crc32":
                t = pa.int64()
            elif k in STRING_FIELDS or k.endswith("_json") or k in ("error", "software_version",
                                                                   "calib_source_sha256") or isinstance(v, str):
                t = pa.string()
            elif v is None:
                t = pa.null()
            else:
                t = pa.float64()
            cols[k] = t
    for k in ("error", "software_version", "calib_source_sha256"):
        cols.setdefault(k, pa.string())
    cols.setdefault("calib_crc32", pa.int64())
    return pa.schema([(k, t) for k, t in cols.items()])


def input_types(spec: Spec) -> dict:
    import pyarrow as pa

    types = {}
    for col, vals in _input_values(spec).items():
        if all(isinstance(v, bool) for v in vals):
            types[col] = pa.bool_()
        elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            types[col] = pa.float64() if any(isinstance(v, float) for v in vals) else pa.int64()
        else:
            types[col] = pa.string()
    return types


def _input_values(spec: Spec) -> dict:
    out: dict = {}
    for k, v in spec.fixed.items():
        out[spec.column(k)] = [json.dumps(v)] if isinstance(v, list) else [v]
    for k, v in spec.fixed_set.items():
        out[spec.column("set:" + k)] = [v]
    for a in spec.axes:
        out[spec.column(a.option)] = a.values
    return out


def _atomic_write_table(table, path: Path) -> None:
    import pyarrow.parquet as pq

    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def source_sha256(vehicle: str) -> str | None:
    """SHA-256 of the calibration source a --vehicle value names (a registry name is
    tables/<name>.toml, which the build compiles into the registry)."""
    p = Path(vehicle)
    if not p.is_file():
        p = paths.ROOT / "tables" / f"{vehicle}.toml"
    try:
        return hashlib.sha256(p.read_bytes()).hexdigest()
    except OSError:
        return None


def part_path(out: Path, k: int) -> Path:
    return out / PARTS_DIR / f"batch-{k:06d}.parquet"


def write_part(out: Path, k: int, rows: list[dict], spec: Spec, sha_by_vehicle: dict) -> None:
    import pyarrow as pa

    items = batch_items(spec, k)
    full = []
    for (sid, sc), r in zip(items, sorted(rows, key=lambda r: r["scenario_id"])):
        assert r["scenario_id"] == sid
        row = {"scenario_id": sid}
        row.update(scenario_inputs(spec, sc))
        row.update({kk: vv for kk, vv in r.items() if kk != "scenario_id"})
        row["calib_source_sha256"] = sha_by_vehicle.get(str(sc.get("vehicle", "ma2020")))
        full.append(row)
    schema = schema_for(full, input_types(spec))
    table = pa.Table.from_pylist(full, schema=schema)
    _atomic_write_table(table, part_path(out, k))


def batch_count(spec: Spec) -> int:
    return (len(spec.scenarios) + spec.batch - 1) // spec.batch


def batch_items(spec: Spec, k: int) -> list[tuple[int, dict]]:
    lo = k * spec.batch
    return [(i, spec.scenarios[i]) for i in range(lo, min(lo + spec.batch, len(spec.scenarios)))]


def done_batches(out: Path, spec: Spec) -> set[int]:
    """Batches with a complete part file (rows = the batch's scenario ids)."""
    import pyarrow.parquet as pq

    done = set()
    for p in sorted((out / PARTS_DIR).glob("batch-*.parquet")):
        m = re.fullmatch(r"batch-(\d{6})\.parquet", p.name)
        if not m:
            continue
        k = int(m.group(1))
        want = [sid for sid, _ in batch_items(spec, k)]
        try:
            ids = pq.read_table(p, columns=["scenario_id"]).column(0).to_pylist()
        except Exception:
            p.unlink()  # unreadable: computed again
            continue
        if ids == want:
            done.add(k)
        else:
            p.unlink()
    return done


def merge(out: Path, spec: Spec, dest: Path):
    """All parts into dest (atomically), rows in scenario_id order; checks none lost or doubled."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = [pq.read_table(part_path(out, k)) for k in range(batch_count(spec))]
    table = pa.concat_tables(tables, promote_options="default")
    ids = table.column("scenario_id").to_pylist()
    if ids != list(range(len(spec.scenarios))):
        raise RuntimeError(f"{out}: the parts hold {len(ids)} rows, {len(set(ids))} distinct, "
                           f"for {len(spec.scenarios)} scenarios")
    table = table.replace_schema_metadata({b"sweep.spec": str(spec.path).encode(),
                                           b"sweep.scenarios_sha256": spec.sha256.encode()})
    _atomic_write_table(table, dest)
    return table


def clean_temporaries(out: Path) -> None:
    for d in (out, out / PARTS_DIR):
        for p in d.glob(".*.tmp"):
            try:
                p.unlink()
            except FileNotFoundError:
                pass


# ---------------------------------------------------------------- preflight

def preflight(spec: Spec) -> None:
    """Run the first scenario and, per axis, the scenarios at its extremes (every value of a
    non-numeric axis) in this process: what the SIL refuses becomes a SpecError naming the field."""
    from brakesim import sim

    base = spec.scenarios[0]
    probes: list[tuple[str, dict]] = [("fixed", base)]
    for a in spec.axes:
        nums = [v for v in a.values if _is_num(v)]
        picks = [min(nums), max(nums)] if len(nums) == len(a.values) else list(dict.fromkeys(a.values))
        for v in picks[:50]:
            sc = json.loads(json.dumps(base))
            if a.option.startswith("set:"):
                sc.setdefault("set", {})[a.option[4:]] = v
            else:
                sc[a.option] = v
            probes.append((a.field, sc))
    where = {sim.option_name(k): f"fixed.{k}" for k in spec.fixed}
    where.update({sim.option_name(a.option): a.field for a in spec.axes if not a.option.startswith("set:")})
    set_fields = (["fixed.set"] if spec.fixed_set else []) + [a.field for a in spec.axes if a.option.startswith("set:")]
    if set_fields:
        where["--set"] = set_fields[0]
    for fld, sc in probes:
        try:
            sim.run_full(**sc)
        except sim.SimError as e:
            m = re.match(r"sil: (--[a-z0-9-]+):", str(e))
            named = where.get(m.group(1)) if m else None
            for key, f in [(k, f'fixed.set."{k}"') for k in spec.fixed_set] + \
                    [(a.option[4:], a.field) for a in spec.axes if a.option.startswith("set:")]:
                if key in str(e):   # the CLI names the calibration key it refuses
                    named = f
                    break
            raise SpecError(f"{spec.path}: {named or fld}: {e}") from None


# ---------------------------------------------------------------- engine

class Progress:
    def __init__(self, total: int, done: int, enabled: bool):
        self.total, self.done, self.enabled = total, done, enabled
        self.t0 = time.monotonic()
        self.start_done = done

    def add(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        frac = self.done / self.total if self.total else 1.0
        rate = (self.done - self.start_done) / max(time.monotonic() - self.t0, 1e-9)
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\rsweep [{bar:<30}] {self.done}/{self.total} scenarios, {rate:.0f}/s, "
                         f"eta {eta:.0f} s ")
        sys.stderr.flush()

    def end(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def _start_client(args):
    import logging

    from distributed import Client, LocalCluster

    if args.scheduler:
        return Client(args.scheduler, timeout="20s"), None
    n = args.workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
                           silence_logs=logging.CRITICAL)
    return Client(cluster), cluster


def compute(spec: Spec, out: Path, args, todo: list[int], progress: Progress) -> float:
    """Run the batches todo on the cluster; part file per finished batch. Returns the workers'
    CPU seconds."""
    from distributed import as_completed

    client, cluster = _start_client(args)
    sha_by_vehicle = {str(v): source_sha256(str(v)) for v in
                      {sc.get("vehicle", "ma2020") for sc in spec.scenarios}}
    cpu_s = 0.0
    try:
        limit = len(todo) if args.max_batches is None else min(args.max_batches, len(todo))
        futs = {}
        for k in todo[:limit]:
            f = client.submit(run_batch, batch_items(spec, k), key=f"sweep-{spec.sha256[:12]}-{k:06d}",
                              pure=False, retries=1)
            futs[f] = k
        for f in as_completed(futs):
            k = futs[f]
            try:
                res = f.result()
                rows = res["rows"]
                cpu_s += res["cpu_s"]
            except Exception as e:  # the batch's task failed on every try (e.g. workers lost running it)
                why = f"sweep: batch {k} failed on the cluster: {type(e).__name__}: {e}".splitlines()[0]
                rows = [{"scenario_id": sid, "error": why} for sid, _ in batch_items(spec, k)]
            write_part(out, k, rows, spec, sha_by_vehicle)
            f.release()
            progress.add(len(rows))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return cpu_s


def _sigterm(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="sweep.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("spec", type=Path)
    ap.add_argument("--out", type=Path, help="results folder (default build/sweeps/<name>)")
    ap.add_argument("--scheduler", help="an existing Dask scheduler, tcp://HOST:PORT (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, help="LocalCluster workers (default: the cores)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--fresh", action="store_true", help="discard the folder's earlier results first")
    ap.add_argument("--max-batches", type=int, help="compute at most N batches now, then stop (exit 3)")
    ap.add_argument("--doc", type=Path, help="write the report's markdown here (default OUT/report/REPORT.md)")
    ap.add_argument("--figures", type=Path, help="the report's PNGs (default: beside the markdown)")
    ap.add_argument("--title", help="the report's title")
    ap.add_argument("--no-report", action="store_true")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, _sigterm)
    try:
        spec = load_spec(args.spec)
        if args.workers is not None and args.workers < 1:
            raise SpecError("--workers: must be >= 1")
        if args.max_batches is not None and args.max_batches < 0:
            raise SpecError("--max-batches: must be >= 0")
        out = args.out or (paths.BUILD / "sweeps" / spec.name)
        preflight(spec)
    except SpecError as e:
        print(e, file=sys.stderr)
        return EXIT_USAGE
    from brakesim import sim

    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / PARTS_DIR).mkdir(exist_ok=True)
        manifest = {"spec": str(args.spec), "scenarios": len(spec.scenarios), "batch": spec.batch,
                    "scenarios_sha256": spec.sha256, "software_version": sim.version()}
        same = ("scenarios", "batch", "scenarios_sha256", "software_version")
        mpath = out / MANIFEST_NAME
        if args.fresh:
            for p in (out / PARTS_DIR).glob("*.parquet"):
                p.unlink()
            (out / RESULTS_NAME).unlink(missing_ok=True)
        elif mpath.exists():
            old = json.loads(mpath.read_text())
            if {k: old.get(k) for k in same} != {k: manifest[k] for k in same}:
                what = ("another software version" if old.get("software_version") != manifest["software_version"]
                        and old.get("scenarios_sha256") == spec.sha256 else "other scenarios (another spec, seed "
                        "or batch)")
                print(f"sweep: {out}: holds the results of {what}; use another --out or --fresh", file=sys.stderr)
                return EXIT_USAGE
        from brakeutil.files import write_atomic

        write_atomic(mpath, json.dumps(manifest, indent=2) + "\n")
        clean_temporaries(out)
        done = done_batches(out, spec)
        todo = [k for k in range(batch_count(spec)) if k not in done]
        n_done = sum(len(batch_items(spec, k)) for k in done)
        progress = Progress(len(spec.scenarios), n_done, sys.stderr.isatty() and not args.quiet)
        t0 = time.monotonic()
        load0 = os.getloadavg()[0]
        cpu_s = compute(spec, out, args, todo, progress) if todo else 0.0
        progress.end()
        elapsed = time.monotonic() - t0
        left = [k for k in range(batch_count(spec)) if not part_path(out, k).exists()]
        if left:
            if not args.quiet:
                print(f"sweep: {out}: {len(left)} of {batch_count(spec)} batches left; run again to go on",
                      file=sys.stderr)
            return EXIT_PARTIAL
        table = merge(out, spec, out / RESULTS_NAME)
    except KeyboardInterrupt:
        clean_temporaries(out)
        print(f"\nsweep: interrupted; the finished batches are kept in {out / PARTS_DIR}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except sim.SimError as e:
        print(e, file=sys.stderr)
        return EXIT_USAGE
    errors = sum(1 for e in table.column("error").to_pylist() if e is not None)
    if not args.quiet:
        print(f"sweep: {len(spec.scenarios)} scenarios ({len(todo)} batches computed in {elapsed:.1f} s, "
              f"{cpu_s:.1f} s of worker CPU, load average {load0:.2f} at the start; {errors} failed) -> "
              f"{out / RESULTS_NAME}")
    ok = errors == 0
    if not args.no_report:
        from brakesim import sweep_report

        doc = args.doc or (out / "report" / "REPORT.md")
        figs = args.figures or doc.parent
        holds = sweep_report.write_report(out / RESULTS_NAME, doc, figs, spec_path=args.spec,
                                          elapsed_s=elapsed if todo else None, cpu_s=cpu_s, load=load0,
                                          workers=args.workers,
                                          scheduler=args.scheduler, title=args.title)
        ok = ok and holds
        if not args.quiet:
            print(f"sweep: report {doc}")
    return EXIT_OK if ok else EXIT_FAILED
