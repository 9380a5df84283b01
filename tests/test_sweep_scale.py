"""Sweeps that scale: the folder lock, lazy points and large grids, dry runs with an
estimate, recycled workers, a Dask scheduler that does not answer, and a real
``dask scheduler`` with ``dask worker`` processes started from their command lines.

Most tests here replace the simulation by a cheap task (``_echo``): they test the
sweep machinery, not the runs (tests/test_sweep.py compares real runs).
"""

import itertools
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from hybrid_systems.cli import main
from hybrid_systems.sweep import (INVALID_POINT, JOURNAL, LOCK, MAX_POINTS, PointGrid,
                                  SweepError, SweepFolderBusyError, SweepPointError,
                                  SweepSpecError, expand_factors, folder_lock, load_sweep,
                                  resolve_sweep, run_sweep, sample_indices)

REPO = Path(__file__).resolve().parents[1]
FIG5 = REPO / "scenarios" / "fig5_designed.yaml"


def _sweep_file(folder, factors, *, name="s", overrides=None):
    path = Path(folder) / f"{name}.yaml"
    path.write_text(yaml.safe_dump({name: {"base": {"file": str(FIG5)},
                                           "overrides": overrides or {"duration_s": 0.3},
                                           "factors": factors}}))
    return path


MILLION = [{"path": "environment.stiffness_N_per_m",
            "log_range": {"start": 300, "stop": 3000, "num": 100}},
           {"path": "controller.damping_N_s_per_m[2]",
            "linear_range": {"start": 40, "stop": 300, "num": 100}},
           {"path": "sensor.noise_std_N", "linear_range": {"start": 0.0, "stop": 0.2, "num": 100}}]


def _echo(task):
    """A stand-in for run_point: no simulation, the worker's pid as its only metric."""
    return {"index": task.index, "content_hash": task.content_hash, "status": "ok",
            "reason": None, "failure": None, "metrics": {"pid": os.getpid()},
            "point_wall_time_s": 0.0, "point_cpu_time_s": 0.0, "worker": f"pid {os.getpid()}"}


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ---------------------------------------------------------------------------
# The folder lock


def _hold_lock(folder):
    """A process that holds the folder's lock until killed; returns it once it holds it."""
    code = ("import sys, time\n"
            "from hybrid_systems.sweep.results import folder_lock\n"
            "with folder_lock(sys.argv[1]):\n"
            "    print('locked', flush=True)\n"
            "    time.sleep(600)\n")
    proc = subprocess.Popen([sys.executable, "-c", code, str(folder)], cwd=REPO,
                            env=dict(os.environ, PYTHONPATH=str(REPO)),
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


def test_a_second_sweep_into_a_busy_folder_is_refused_and_a_dead_holder_blocks_nothing(
        tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    sweep = _sweep_file(tmp_path, [{"path": "environment.stiffness_N_per_m",
                                    "values": [500.0, 2000.0]}])
    holder = _hold_lock(out)
    try:
        assert main(["sweep", str(sweep), "--out", str(out), "--workers", "0",
                     "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert f"another sweep is running into {out}" in err
        assert f"process {holder.pid} holds its lock" in err
        assert not (out / JOURNAL).exists() and not (out / "runs.parquet").exists()
        # The API raises the typed error (a SweepError, exit 2 through the CLI).
        resolved = resolve_sweep(load_sweep(sweep))
        with pytest.raises(SweepFolderBusyError, match=str(holder.pid)):
            run_sweep(resolved, out, workers=0, progress=False, task_fn=_echo)
        assert issubclass(SweepFolderBusyError, SweepError)
    finally:
        holder.kill()  # as a crash: no clean-up, the lock file stays
        holder.wait()
    assert (out / LOCK).is_file()
    summary = run_sweep(resolved, out, workers=0, progress=False, task_fn=_echo)
    assert (summary.ok, summary.failed) == (2, 0)
    # While a sweep holds the folder, a lock attempt in this process fails too.
    with folder_lock(out):
        with pytest.raises(SweepFolderBusyError, match=str(os.getpid())):
            with folder_lock(out):
                pass


# ---------------------------------------------------------------------------
# Lazy points and large grids


def test_the_grid_decodes_points_in_product_order():
    factors = parse_factors([
        {"path": "environment.stiffness_N_per_m", "values": [500.0, 1000.0, 2000.0]},
        {"zip": [{"path": "controller.damping_N_s_per_m[2]", "values": [40.0, 80.0]},
                 {"path": "sensor.noise_std_N", "values": [0.0, 0.1]}]},
        {"pair": {"paths": ["gain_design.stiffness_estimate_N_per_m",
                            "gain_design.damping_ratio"],
                  "value": {"values": [1.0]}, "ratio": {"values": [0.5, 0.7]}}}])
    grid = PointGrid(factors)
    rows = expand_factors(factors)
    assert len(grid) == 3 * 2 * 2 == len(rows)
    assert [grid[i] for i in range(len(grid))] == rows
    assert grid[-1] == rows[-1]
    # itertools.product order: the first factor varies slowest.
    assert [r[0]["environment.stiffness_N_per_m"] for r in rows] == [
        v for v, _ in itertools.product([500.0, 1000.0, 2000.0], range(4))]
    with pytest.raises(IndexError):
        grid[12]
    # Corners: all first, all last, each factor at its last row with the others first.
    assert grid.corners() == [0, 1, 2, 8, 11]
    assert grid[8][0]["environment.stiffness_N_per_m"] == 2000.0
    assert grid[8][0]["controller.damping_N_s_per_m[2]"] == 40.0


def parse_factors(factors):
    from hybrid_systems.sweep import parse_sweep
    return parse_sweep("s", {"base": {"file": str(FIG5)}, "factors": factors},
                       filename=REPO / "scenarios" / "sweeps" / "x.yaml").factors


def test_a_million_point_grid_is_refused_without_the_flag_and_a_dry_run_samples_it(
        tmp_path, capsys):
    sweep = _sweep_file(tmp_path, MILLION)
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "1,000,000 points exceed the limit of 10,000" in err
    assert "(100 x 100 x 100)" in err and "--allow-large-sweep" in err and "--dry-run" in err
    assert not out.exists()
    assert main(["sweep", str(sweep), "--out", str(out), "--dry-run", "--workers", "2",
                 "--no-progress"]) == 0
    stdout = capsys.readouterr().out
    assert "sweep s: 1,000,000 points, a sample of" in stdout and "nothing run" in stdout
    assert "estimated time:" in stdout and "on 2 workers" in stdout
    assert "run it with --allow-large-sweep" in stdout
    doc = yaml.safe_load((out / "sweep_resolved.yaml").read_text())
    assert doc["points_total"] == 10 ** 6 and doc["points_listed"] == "sample"
    listed = [p["index"] for p in doc["points"]]
    assert listed[0] == 0 and listed[-1] == 10 ** 6 - 1 and 10 <= len(listed) <= 24
    assert all(len(p["content_hash"]) == 64 for p in doc["points"])
    assert not (out / JOURNAL).exists()
    # The estimate: point time x points / workers, from the printed figures.
    line = next(l for l in stdout.splitlines() if l.startswith("estimated time:"))
    total_s = float(line.split()[2])
    per_point_s = float(line.split(", ")[1].split()[0])
    assert total_s == pytest.approx(10 ** 6 * per_point_s / 2, rel=0.06)


def test_a_large_sweep_validates_a_sample_first_and_records_a_bad_point_as_it_comes(
        tmp_path):
    values = [500.0 + 10 * k for k in range(40)]
    sample = sample_indices(PointGrid(parse_factors(
        [{"path": "environment.stiffness_N_per_m", "values": values}])))
    bad = next(i for i in range(40) if i not in sample)
    values[bad] = -1.0
    spec = load_sweep(_sweep_file(tmp_path, [{"path": "environment.stiffness_N_per_m",
                                              "values": values}], overrides={
        "duration_s": 0.3, "gain_design": None}))
    with pytest.raises(SweepSpecError, match="40 points exceed the limit of 30"):
        resolve_sweep(spec, max_points=30)
    resolved = resolve_sweep(spec, max_points=30, allow_large=True)
    assert resolved.validated == "sample" and resolved.sample == sample
    summary = run_sweep(resolved, tmp_path / "out", workers=0, progress=False, task_fn=_echo)
    assert (summary.ok, summary.failed) == (39, 1)
    table = pd.read_parquet(tmp_path / "out" / "runs.parquet")
    assert list(table["point"]) == list(range(40))
    row = table.iloc[bad]
    assert row["status"] == "failed"
    assert row["reason"].startswith(f"{INVALID_POINT}: environment.stiffness_N_per_m: must be > 0")
    assert row["environment.stiffness_N_per_m"] == -1.0
    # The same sweep in full validation finds it before anything runs.
    with pytest.raises(SweepPointError, match=f"point {bad}: environment.stiffness_N_per_m"):
        resolve_sweep(spec)
    assert MAX_POINTS == 10_000


# ---------------------------------------------------------------------------
# Recycled workers


def test_local_workers_are_replaced_after_points_per_worker_points(tmp_path):
    spec = load_sweep(_sweep_file(tmp_path, [{"path": "environment.stiffness_N_per_m",
                                              "values": [500.0, 1000.0, 2000.0]}]))
    resolved = resolve_sweep(spec)
    run_sweep(resolved, tmp_path / "one", workers=1, progress=False, task_fn=_echo,
              points_per_worker=2)
    pids = list(pd.read_parquet(tmp_path / "one" / "runs.parquet")["pid"])
    assert pids[0] == pids[1] != pids[2]  # the worker was replaced after 2 points
    assert os.getpid() not in pids
    with pytest.raises(SweepError, match="--points-per-worker"):
        run_sweep(resolved, tmp_path / "bad", workers=1, progress=False, task_fn=_echo,
                  points_per_worker=-1)


# ---------------------------------------------------------------------------
# Dask


def test_an_unreachable_dask_scheduler_fails_fast_and_writes_nothing(tmp_path, capsys,
                                                                     monkeypatch):
    pytest.importorskip("distributed")
    sweep = _sweep_file(tmp_path, [{"path": "environment.stiffness_N_per_m",
                                    "values": [500.0, 2000.0]}])
    out = tmp_path / "out"
    address = f"tcp://127.0.0.1:{_free_port()}"
    assert main(["sweep", str(sweep), "--out", str(out), "--dask", address,
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--dask: cannot reach the Dask scheduler within 5 s" in err and address in err
    assert not out.exists()  # no folder, no empty table
    existing = tmp_path / "existing"
    existing.mkdir()
    from hybrid_systems.sweep import execute
    monkeypatch.setattr(execute, "DASK_CONNECT_TIMEOUT_S", 1)
    with pytest.raises(SweepError, match="cannot reach the Dask scheduler within 1 s"):
        run_sweep(resolve_sweep(load_sweep(sweep)), existing, dask=address, progress=False)
    assert list(existing.iterdir()) == []


def _start(args, log):
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, cwd=REPO,
                            env=dict(os.environ, PYTHONPATH=str(REPO)),
                            start_new_session=True)


def _wait_for_workers(address, count, timeout_s):
    from distributed import Client
    deadline = time.monotonic() + timeout_s
    with Client(address, timeout="10s") as client:
        while len(client.scheduler_info()["workers"]) < count:
            assert time.monotonic() < deadline, "the dask workers did not register"
            time.sleep(0.2)


def test_a_sweep_on_a_dask_scheduler_and_two_workers_started_from_the_command_line(tmp_path):
    pytest.importorskip("distributed")
    dask = Path(sys.executable).with_name("dask")
    if not dask.is_file():
        pytest.skip("the `dask` command is not installed beside this Python")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = []
    with open(tmp_path / "dask.log", "w") as log:
        try:
            procs.append(_start([str(dask), "scheduler", "--host", "127.0.0.1", "--port",
                                 str(port), "--no-dashboard"], log))
            for k in range(2):
                procs.append(_start([str(dask), "worker", address, "--nthreads", "1",
                                     "--nworkers", "1", "--host", "127.0.0.1",
                                     "--no-dashboard", "--name", f"cli-worker-{k}"], log))
            _wait_for_workers(address, 2, timeout_s=90)
            spec = load_sweep(_sweep_file(tmp_path, [{"path": "environment.stiffness_N_per_m",
                                                      "values": [500.0, 2000.0]}]))
            resolved = resolve_sweep(spec)
            summary = run_sweep(resolved, tmp_path / "out", dask=address, progress=False)
            assert (summary.ok, summary.failed) == (2, 0), str(summary)
            table = pd.read_parquet(tmp_path / "out" / "runs.parquet")
            assert set(table["worker"]) <= {"cli-worker-0", "cli-worker-1"}
            # The same points in this process give the same metrics.
            inline = run_sweep(resolved, tmp_path / "inline", workers=0, progress=False)
            assert inline.ok == 2
            here = pd.read_parquet(tmp_path / "inline" / "runs.parquet")
            for column in ("peak_contact_force_N", "final_force_N", "contact_onsets"):
                assert list(table[column]) == list(here[column]), column
        finally:
            for proc in reversed(procs):
                if proc.poll() is None:
                    os.killpg(proc.pid, signal.SIGTERM)
            for proc in procs:
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
    assert all(proc.poll() is not None for proc in procs)
