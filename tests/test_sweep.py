"""Sweeps that run: local pool and Dask equal to serial runs, resume, failures, dead
workers, Ctrl-C. Short Fig. 5 runs (0.45 s: contact at 0.17 s, switch at 0.32 s).

Marked slow (``pytest -m slow tests/test_sweep.py``), as each starts several
process pools or clusters that import Drake: the Ctrl-C test (two command-line
runs in subprocesses), the killed-worker and aborting-FMU tests (a broken pool,
then each suspect point alone in a fresh process: 25-40 s each), and the Dask
LocalCluster test (tests/test_sweep_scale.py runs a real scheduler and two
workers in the default suite).
"""

import functools
import inspect
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from hybrid_systems.runner import run_scenario
from hybrid_systems.scenario import load_scenario
from hybrid_systems.sweep import (JOURNAL, WORKER_DIED, SweepError, load_sweep, read_journal,
                                  resolve_sweep, run_point, run_sweep, timing_columns)
from hybrid_systems.sweep.results import flatten

REPO = Path(__file__).resolve().parents[1]
FIG5 = REPO / "scenarios" / "fig5_designed.yaml"
DURATION = 0.45


def _write_sweep(folder, factors, *, base=FIG5, name="quick", duration=DURATION, extra=None):
    overrides = {"duration_s": duration, **(extra or {})}
    path = Path(folder) / f"{name}.yaml"
    path.write_text(yaml.safe_dump({name: {"base": {"file": str(base)},
                                           "overrides": overrides, "factors": factors}}))
    return path


FOUR_POINTS = [{"path": "environment.stiffness_N_per_m", "values": [500.0, 2000.0]},
               {"path": "gain_design.damping_ratio", "values": [0.7, 1.0]}]


def _metrics_columns(frame):
    return frame.drop(columns=timing_columns(frame.columns))


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """The 4-point sweep, resolved, and its points run serially with run_scenario."""
    folder = tmp_path_factory.mktemp("quick")
    resolved = resolve_sweep(load_sweep(_write_sweep(folder, FOUR_POINTS)))
    serial = {}
    for p in resolved.points:
        scenario, name, sdir = load_scenario(FIG5, scenario_text=p.scenario_text)
        result = run_scenario(scenario, name=name, out_dir=folder / f"serial{p.index}",
                              scenario_dir=sdir, progress=False)
        serial[p.index] = result.metrics
    return resolved, serial, folder


@pytest.fixture(scope="module")
def pool_run(quick):
    resolved, _, folder = quick
    out = folder / "pool"
    summary = run_sweep(resolved, out, workers=2, progress=False)
    return summary, out


def _assert_equal_to_serial(table, serial):
    assert list(table["point"]) == [0, 1, 2, 3]
    assert set(table["status"]) == {"ok"}
    for _, row in table.iterrows():
        # Every metric of the serial run (nested ones flattened as in the table).
        expected = flatten({k: v for k, v in serial[row["point"]].items()
                            if k not in ("status", "reason")})
        expected = {k: v for k, v in expected.items() if not timing_columns([k])}
        assert expected
        for key, value in expected.items():
            if value is None:
                assert pd.isna(row[key]), (row["point"], key)
            else:
                assert row[key] == value, (row["point"], key, row[key], value)


def test_local_pool_equals_serial_runs(quick, pool_run):
    resolved, serial, _ = quick
    summary, out = pool_run
    assert (summary.ok, summary.failed, summary.skipped) == (4, 0, 0)
    table = pd.read_parquet(out / "runs.parquet")
    _assert_equal_to_serial(table, serial)
    csv = pd.read_csv(out / "runs.csv")
    assert list(csv.columns) == list(table.columns)
    assert csv["peak_contact_force_N"].tolist() == table["peak_contact_force_N"].tolist()
    # The varied values are columns named by their dotted paths.
    assert table["environment.stiffness_N_per_m"].tolist() == [500.0, 500.0, 2000.0, 2000.0]
    assert table["gain_design.damping_ratio"].tolist() == [0.7, 1.0, 0.7, 1.0]
    # Different points give different results (the axes act).
    assert table["designed_D_N_s_per_m[0]"].nunique() == 4
    assert all(w.startswith("pid ") for w in table["worker"])
    assert (table["point_wall_time_s"] > table["wall_time_s"]).all()
    assert table["content_hash"].nunique() == 4
    resolved_doc = yaml.safe_load((out / "sweep_resolved.yaml").read_text())
    assert [p["content_hash"] for p in resolved_doc["points"]] == list(table["content_hash"])
    assert not (out / "points").exists()  # no signals without keep_signals


def test_resume_skips_finished_points_and_a_second_run_is_identical(quick, pool_run, tmp_path):
    resolved, _, _ = quick
    _, out = pool_run
    full = pd.read_parquet(out / "runs.parquet")
    # The same folder without --resume is refused; with it nothing is left to run.
    with pytest.raises(SweepError, match="--resume"):
        run_sweep(resolved, out, workers=1, progress=False)
    lines = (out / JOURNAL).read_text().splitlines()
    again = run_sweep(resolved, out, workers=1, progress=False, resume=True)
    assert (again.skipped, again.ok) == (4, 4)
    assert (out / JOURNAL).read_text().splitlines() == lines
    # Half a journal (and a cut last line): the other half runs, in one worker.
    part = tmp_path / "part"
    part.mkdir()
    by_point = {json.loads(line)["index"]: line for line in lines}
    (part / JOURNAL).write_text(by_point[0] + "\n" + by_point[3] + "\n" + by_point[1][:40])
    summary = run_sweep(resolved, part, workers=1, progress=False, resume=True)
    assert (summary.skipped, summary.ok, summary.failed) == (2, 4, 0)
    assert len(read_journal(part / JOURNAL)) == 4  # the cut line did not spoil the next one
    resumed = pd.read_parquet(part / "runs.parquet")
    pd.testing.assert_frame_equal(_metrics_columns(resumed), _metrics_columns(full))
    assert set(resumed["worker"][[1, 2]]) != set(full["worker"][[1, 2]])
    # A second run from scratch, in this process and keeping every point's
    # run folder: the same table.
    fresh = tmp_path / "fresh"
    run_sweep(resolved, fresh, workers=0, progress=False, keep_signals=True)
    for i in range(4):
        folder = fresh / "points" / f"{i:04d}"
        for name in ("signals.csv", "metrics.json", "scenario_resolved.yaml", "plot.png"):
            assert (folder / name).is_file(), (i, name)
    assert json.loads((fresh / "points" / "0002" / "metrics.json").read_text())[
        "peak_contact_force_N"] == full["peak_contact_force_N"][2]
    pd.testing.assert_frame_equal(_metrics_columns(pd.read_parquet(fresh / "runs.parquet")),
                                  _metrics_columns(full))
    pd.testing.assert_frame_equal(_metrics_columns(pd.read_csv(fresh / "runs.csv")),
                                  _metrics_columns(pd.read_csv(out / "runs.csv")))


@pytest.mark.slow
def test_dask_local_cluster_equals_serial_runs(quick, tmp_path):
    pytest.importorskip("distributed")
    resolved, serial, _ = quick
    summary = run_sweep(resolved, tmp_path / "dask", dask="local:2", progress=False)
    assert (summary.ok, summary.failed) == (4, 0)
    table = pd.read_parquet(tmp_path / "dask" / "runs.parquet")
    _assert_equal_to_serial(table, serial)
    assert not any(w.startswith("pid ") for w in table["worker"])  # dask worker names


def _abort_on(task, *, index):
    """A task that kills its worker process for one chosen point."""
    if task.index == index:
        os.abort()
    return run_point(task)


FMU_BASE = """\
fmu_base:
  duration_s: {duration}
  controller: !ModifiedHybridController {{period_s: 0.04}}
  contact_switch: {{directions: [z], threshold_N: 0.3, release_threshold_N: 0.1,
                   return_to_position_after_s: 0.2, desired_force: [0.0]}}
  reference: {{direction: [0.0, 0.0, -1.0], speed_m_per_s: 0.03, distance_m: 0.008}}
  environment: !FmuEnvironment
    fmu_path: {fmu}
    parameters:
    - {{name: spring_stiffness, value: 1000.0, unit: N/m}}
    - {{name: {hook}, value: -1.0, unit: s}}
  gain_design: {{damping_ratio: [1.0], domain: discrete}}
"""


def _build_fmu_accepts_test_hooks():
    from hybrid_systems import fmu_build
    return "test_hooks" in inspect.signature(fmu_build.build_fmu).parameters


@pytest.fixture(scope="module")
def hook_fmu(tmp_path_factory):
    """A guided-spring FMU with the test hooks: a test build where the builder makes
    them (the shipped archives then have none), else the shipped one (fail_at_time)."""
    if _build_fmu_accepts_test_hooks():
        from hybrid_systems.fmu_build import build_fmu
        folder = tmp_path_factory.mktemp("fmu")
        return str(Path(build_fmu("GuidedSpring", 2, out_dir=folder, test_hooks=True)).resolve())
    return "fmus/GuidedSpring_fmi2.fmu"


def _fmu_sweep(folder, fmu, hook, times):
    base = Path(folder) / "fmu_base.yaml"
    base.write_text(FMU_BASE.format(duration=DURATION, fmu=fmu, hook=hook))
    return resolve_sweep(load_sweep(_write_sweep(
        folder, [{"path": "environment.parameters[1].value", "values": times}], base=base)))


@pytest.mark.slow
def test_a_failed_run_and_a_killed_worker_cost_their_points_only(tmp_path, hook_fmu):
    # Point 1's FMU fails at t = 0.2 s (fail_at_time); point 2's worker aborts.
    resolved = _fmu_sweep(tmp_path, hook_fmu, "fail_at_time", [-1.0, 0.2, -1.0, -1.0])
    summary = run_sweep(resolved, tmp_path / "out", workers=2, progress=False,
                        task_fn=functools.partial(_abort_on, index=2))
    table = pd.read_parquet(tmp_path / "out" / "runs.parquet")
    assert list(table["status"]) == ["ok", "failed", "failed", "ok"]
    assert "fail_at_time" in table["reason"][1]
    assert table["reason"][2].startswith(WORKER_DIED)
    assert pd.isna(table["reason"][0]) and pd.isna(table["reason"][3])
    assert table["simulated_time_s"][1] < 0.25
    assert table["simulated_time_s"][3] == pytest.approx(DURATION)
    assert (summary.ok, summary.failed) == (2, 2)
    assert summary.reasons[WORKER_DIED] == 1 and sum(summary.reasons.values()) == 2
    assert WORKER_DIED in str(summary)
    # Points 0 and 3 have the same results as the fault-free point 0.
    assert table["peak_contact_force_N"][0] == table["peak_contact_force_N"][3]


@pytest.mark.slow
@pytest.mark.skipif(not _build_fmu_accepts_test_hooks(),
                    reason="fmu_build.build_fmu does not accept test_hooks yet (abort_at_time "
                           "hook of the FMU builder)")
def test_an_fmu_that_aborts_its_process_costs_its_point_only(tmp_path, hook_fmu):
    resolved = _fmu_sweep(tmp_path, hook_fmu, "abort_at_time", [-1.0, -1.0, 0.2, -1.0])
    summary = run_sweep(resolved, tmp_path / "out", workers=2, progress=False)
    table = pd.read_parquet(tmp_path / "out" / "runs.parquet")
    assert list(table["status"]) == ["ok", "ok", "failed", "ok"]
    assert table["reason"][2].startswith(WORKER_DIED)
    assert (summary.ok, summary.failed) == (3, 1)


@pytest.mark.slow
def test_ctrl_c_leaves_a_valid_table_and_resume_finishes(tmp_path):
    sweep = _write_sweep(tmp_path, [{"path": "environment.stiffness_N_per_m",
                                     "linear_range": {"start": 500, "stop": 1500, "num": 6}}],
                         duration=1.0)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "hybrid_systems.cli", "sweep", str(sweep), "--out", str(out),
           "--workers", "1", "--no-progress"]
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    journal = out / JOURNAL
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.is_file() and journal.read_text().count("\n") >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C in a terminal: the whole group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err
    assert "leaked semaphore" not in err  # the terminated worker held no named semaphore
    table = pd.read_parquet(out / "runs.parquet")
    done = len(table)
    assert 2 <= done < 6
    assert set(table["status"]) == {"ok"}
    assert len(pd.read_csv(out / "runs.csv")) == done
    again = subprocess.run(cmd + ["--resume"], cwd=REPO, env=env, capture_output=True,
                           text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"({done} from an earlier run, skipped)" in again.stdout
    final = pd.read_parquet(out / "runs.parquet")
    assert list(final["point"]) == list(range(6)) and set(final["status"]) == {"ok"}
    pd.testing.assert_frame_equal(_metrics_columns(final.iloc[:done]), _metrics_columns(table))


def test_cli_sweep_reports_failed_points_with_exit_3(tmp_path, capsys, hook_fmu):
    from hybrid_systems.cli import main
    base = tmp_path / "fmu_base.yaml"
    base.write_text(FMU_BASE.format(duration=0.3, fmu=hook_fmu, hook="fail_at_time"))
    sweep = _write_sweep(tmp_path, [{"path": "environment.parameters[1].value",
                                     "values": [-1.0, 0.1]}], base=base, duration=0.3)
    out = tmp_path / "out"
    code = main(["sweep", str(sweep), "--workers", "0", "--out", str(out), "--no-progress"])
    stdout = capsys.readouterr().out
    assert code == 3
    assert "2/2 points, 1 ok, 1 failed" in stdout and "failed x1: FmuStepError" in stdout
    table = pd.read_csv(out / "runs.csv")
    assert list(table["status"]) == ["ok", "failed"]
    assert list(table["environment.parameters[1].value"]) == [-1.0, 0.1]


def test_points_without_kept_signals_skip_the_plot(quick, tmp_path, monkeypatch):
    from hybrid_systems import runner
    from hybrid_systems.sweep import tasks_for
    calls = []
    monkeypatch.setattr(runner, "plot_run", lambda *a, **k: calls.append(a))
    resolved, serial, _ = quick
    task = tasks_for(resolved)[0]
    outcome = run_point(task)
    assert outcome["status"] == "ok" and calls == []
    assert outcome["metrics"]["peak_contact_force_N"] == serial[0]["peak_contact_force_N"]
    kept = tasks_for(resolved, tmp_path, keep_signals=True)[0]
    assert run_point(kept)["status"] == "ok" and len(calls) == 1
