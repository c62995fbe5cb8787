"""tools/sweep.py on Dask: rows equal single CLI runs, a real scheduler with two `dask worker`
processes gives the LocalCluster's rows, a worker killed mid-sweep loses and doubles nothing,
an interrupted sweep resumed gives the uninterrupted sweep's Parquet."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from brakesim import sim, sweep
from brakeutil import paths

ROOT = paths.ROOT
SWEEP = paths.tool("sweep.py")
DASK = Path(sys.executable).parent / "dask"
N = 200
BATCHES = 40
SPEC = f"""
[sweep]
name = "cluster_test"
batch = {N // BATCHES}
samples = {N}
seed = 424242

[fixed]
vehicle = "ma2020"
max_time = 150.0

[vary]
brake_z = {{ uniform = [0.05, 1.0] }}
v0_kmh = {{ uniform = [20.0, 130.0] }}
mu = {{ uniform = [0.2, 1.0] }}
soc0 = {{ uniform = [0.1, 0.98] }}
mass_scale = {{ uniform = [0.85, 1.15] }}
grade_pct = {{ uniform = [-8.0, 8.0] }}
"""


def sweep_cmd(spec: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, str(SWEEP), str(spec), "--out", str(out), "--quiet", "--no-report", *extra]


def run_sweep(spec: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(sweep_cmd(spec, out, *extra), capture_output=True, text=True, timeout=300)


def temporaries(out: Path) -> list[Path]:
    return [p for p in out.rglob("*") if p.name.endswith(".tmp")]


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("spec") / "cluster_test.toml"
    p.write_text(SPEC)
    return p


@pytest.fixture(scope="module")
def reference(spec_file, tmp_path_factory) -> Path:
    """The uninterrupted LocalCluster sweep (2 workers)."""
    out = tmp_path_factory.mktemp("ref")
    r = run_sweep(spec_file, out, "--workers", "2")
    assert r.returncode == 0, r.stderr
    return out / sweep.RESULTS_NAME


def same_rows(a: Path, b: Path) -> None:
    ta, tb = pq.read_table(a), pq.read_table(b)
    assert ta.schema.names == tb.schema.names
    assert ta.equals(tb), "the rows differ"


def test_sweep_localcluster_rows_complete_with_identity(reference):
    t = pq.read_table(reference)
    assert t.num_rows == N
    assert t.column("scenario_id").to_pylist() == list(range(N))
    rows = t.to_pylist()
    assert all(r["error"] is None for r in rows), [r["error"] for r in rows if r["error"]][:3]
    assert {r["software_version"] for r in rows} == {sim.version()}
    assert len({r["calib_crc32"] for r in rows}) == 1 and rows[0]["calib_crc32"] > 0
    assert len(rows[0]["calib_source_sha256"]) == 64
    for col in ("in.brake_z", "in.v0_kmh", "in.mu", "in.soc0", "in.mass_scale", "in.grade_pct",
                "recovery_pct", "stop_distance_m", "energy.residual_J", "curve_i_violation_actual_s"):
        assert col in t.schema.names


def test_sweep_twenty_random_rows_equal_single_cli_runs(spec_file, reference, tmp_path):
    spec = sweep.load_spec(spec_file)
    rows = pq.read_table(reference).to_pylist()
    for sid in random.Random(2026).sample(range(N), 20):
        js = tmp_path / f"{sid}.json"
        args = sim.cli_args(spec.scenarios[sid])
        r = subprocess.run([str(paths.SIL), *args, "--summary-json", str(js)], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 0, r.stderr
        cli = sweep.flatten_summary(json.loads(js.read_text()))
        row = rows[sid]
        for k, v in cli.items():
            assert row[k] == v or (v != v and row[k] is None), (sid, k, row[k], v)
        # The inputs recorded are the ones the CLI was given.
        assert row["in.brake_z"] == spec.scenarios[sid]["brake_z"]
        assert row["in.mass_scale"] == spec.scenarios[sid]["mass_scale"]


def test_sweep_interrupted_by_max_batches_resumed_same_parquet(spec_file, reference, tmp_path):
    out = tmp_path / "resumed"
    r = run_sweep(spec_file, out, "--workers", "2", "--max-batches", "7")
    assert r.returncode == sweep.EXIT_PARTIAL, r.stderr
    assert len(list((out / "parts").glob("*.parquet"))) == 7
    assert not (out / sweep.RESULTS_NAME).exists()
    r = run_sweep(spec_file, out, "--workers", "2")
    assert r.returncode == 0, r.stderr
    same_rows(out / sweep.RESULTS_NAME, reference)
    assert temporaries(out) == []


def test_sweep_interrupted_by_signal_resumed_same_parquet(spec_file, reference, tmp_path):
    out = tmp_path / "sigint"
    p = subprocess.Popen(sweep_cmd(spec_file, out, "--workers", "2"), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "parts").glob("*.parquet"))) < 3:
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    done = len(list((out / "parts").glob("*.parquet")))
    if p.returncode == 0:
        pytest.fail(f"the sweep ended before the signal ({done} parts): make the spec longer")
    assert p.returncode == sweep.EXIT_INTERRUPTED, err
    assert "interrupted" in err and done < BATCHES
    assert not (out / sweep.RESULTS_NAME).exists() and temporaries(out) == []
    r = run_sweep(spec_file, out, "--workers", "2")
    assert r.returncode == 0, r.stderr
    same_rows(out / sweep.RESULTS_NAME, reference)


def test_sweep_other_spec_same_folder_refused(spec_file, reference, tmp_path):
    other = tmp_path / "other.toml"
    other.write_text(SPEC.replace("seed = 424242", "seed = 1"))
    r = run_sweep(other, reference.parent)
    assert r.returncode == 2 and "other scenarios" in r.stderr and r.stderr.count("\n") == 1


@contextmanager
def dask_cluster(tmp: Path, workers: int = 2):
    """A real `dask scheduler` and `dask worker` processes (no nanny: a killed worker stays dead)
    on 127.0.0.1; yields (address, worker processes)."""
    from distributed import Client

    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    sfile = tmp / "scheduler.json"
    logs = []
    procs = []

    def start(args, name):
        log = open(tmp / f"{name}.log", "w")
        logs.append(log)
        p = subprocess.Popen([str(DASK), *args], env=env, stdout=log, stderr=subprocess.STDOUT, cwd=tmp)
        procs.append(p)
        return p

    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file",
               str(sfile)], "scheduler")
        deadline = time.monotonic() + 60
        while not sfile.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        addr = json.loads(sfile.read_text())["address"]
        assert addr.startswith("tcp://127.0.0.1:")
        ws = [start(["worker", addr, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
                     "--name", f"w{i}"], f"worker{i}") for i in range(workers)]
        with Client(addr, timeout="30s") as c:
            c.wait_for_workers(workers, timeout=60)
        yield addr, ws
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for log in logs:
            log.close()


def test_sweep_real_scheduler_two_workers_rows_equal_localcluster(spec_file, reference, tmp_path):
    with dask_cluster(tmp_path) as (addr, _):
        out = tmp_path / "real"
        r = run_sweep(spec_file, out, "--scheduler", addr)
        assert r.returncode == 0, r.stderr
    same_rows(out / sweep.RESULTS_NAME, reference)


def test_sweep_worker_killed_mid_sweep_no_row_lost_or_doubled(spec_file, reference, tmp_path):
    with dask_cluster(tmp_path) as (addr, ws):
        out = tmp_path / "killed"
        p = subprocess.Popen(sweep_cmd(spec_file, out, "--scheduler", addr), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        from distributed import Client

        with Client(addr, timeout="30s") as c:
            deadline = time.monotonic() + 120
            busy = []
            while time.monotonic() < deadline and not busy:
                if len(list((out / "parts").glob("*.parquet"))) >= 4:
                    # A worker with a batch in progress: its loss must cost that batch nothing.
                    names = {a: w["name"] for a, w in c.scheduler_info()["workers"].items()}
                    busy = [names[a] for a, keys in c.processing().items() if keys and a in names]
                time.sleep(0.005)
            done_at_kill = len(list((out / "parts").glob("*.parquet")))
            assert busy, "no worker was running a batch"
            victim = ws[int(str(busy[0])[1:])]
            assert victim.poll() is None, "the worker must still be running when it is killed"
            victim.kill()
        _, err = p.communicate(timeout=240)
        assert p.returncode == 0, err
        assert victim.wait(timeout=10) == -signal.SIGKILL
    assert done_at_kill < BATCHES, "the sweep ended before the kill: make the spec longer"
    t = pq.read_table(out / sweep.RESULTS_NAME)
    ids = t.column("scenario_id").to_pylist()
    assert ids == list(range(N)) and len(set(ids)) == N
    assert t.column("error").null_count == N
    same_rows(out / sweep.RESULTS_NAME, reference)
