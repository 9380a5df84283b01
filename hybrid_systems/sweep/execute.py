"""Running a sweep's points through a ``concurrent.futures.Executor``.

Backends (all behind the standard Executor interface; no scheduler of our own):

- local (default): a ``ProcessPoolExecutor`` with the *spawn* start method;
  a worker imports Drake once and runs :data:`POINTS_PER_WORKER` points, then
  a fresh process replaces it (``max_tasks_per_child``: Drake's Python
  systems leak a little per run, docs/sweeps.md "Memory");
- Dask: ``distributed.Client(address).get_executor()``, the same task
  function (``dask="local:N"`` starts a ``LocalCluster`` of N processes);
- in-process (``workers=0``): the points run one after the other here (for
  debugging; a crash of a point is a crash of the sweep).

The sweep folder is locked for the whole run (``results.folder_lock``), the
Dask scheduler is reached before anything is written, and the points are made
one at a time as the workers take them (``points.SweepPoints``).

Each task carries the point's plain data (the resolved scenario's YAML text,
its name and folder): a worker builds its own diagram, since Drake diagrams
cannot be pickled. Workers get no Meshcat.

Reliability. A point whose run fails (``metrics["status"] == "failed"``) or
raises is recorded with its reason, and the sweep goes on. A worker that dies
hard (abort, segfault, OOM kill) breaks a ``ProcessPoolExecutor`` as a whole:
every future in flight fails with ``BrokenProcessPool`` and the other workers
are terminated, so the futures do not say whose process died. The points that
were in flight are therefore re-run, each alone in a fresh one-process pool:
the point that kills its worker again is recorded as failed (identified, not
guessed), the others get their results, and the sweep continues on a new
pool. (Dask retries a task whose worker died on other workers and reports
``KilledWorker`` after ``distributed.scheduler.allowed-failures``; that point
is recorded as failed.) Ctrl-C stops the workers and leaves the journal and a
valid table of what finished.
"""

import collections
import contextlib
import dataclasses
import multiprocessing
import os
import signal
import sys
import tempfile
import threading
import time
from concurrent.futures import (FIRST_COMPLETED, CancelledError, Executor, Future,
                                ProcessPoolExecutor, wait)
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import yaml
from tqdm import tqdm

from hybrid_systems.sweep.results import (JOURNAL, RESOLVED, Journal, SweepSummary,
                                          failure_kind, folder_lock, read_journal,
                                          results_frame, write_table)
from hybrid_systems.sweep.spec import SweepError, Tagged
from hybrid_systems.runner import run_scenario
from hybrid_systems.scenario import load_scenario
import hybrid_systems.runner

__all__ = [
    "PointTask",
    "run_point",
    "InlineExecutor",
    "run_sweep",
    "tasks_for",
    "write_resolved",
    "estimate_point_time",
    "default_workers",
    "WORKER_DIED",
    "INVALID_POINT",
    "POINTS_PER_WORKER",
    "DASK_CONNECT_TIMEOUT_S",
]

#: Reason prefix of a point whose worker process died.
WORKER_DIED = "worker process died"
#: Reason prefix of a point found invalid as it was about to run (a sweep above
#: MAX_POINTS, validated on a sample up front).
INVALID_POINT = "invalid point"
#: Points a local worker process runs before it is replaced by a fresh one
#: (``max_tasks_per_child``): Drake 1.51's Python LeafSystems leak about 2 MiB
#: a run in a loop (drake #23161, #23930), and a worker recycled every 40
#: points stays within 40 runs' growth of a fresh one's RSS (48 MiB, 1.17x, in
#: a 2,000-point soak of 0.15 s points), at the cost of one process start
#: (importing Drake, about 2-3 s) per 40 points (benchmarks/bench_sweep_soak.py;
#: docs/sweeps.md, "Memory").
POINTS_PER_WORKER = 40
#: Seconds to wait for a Dask scheduler before giving up (an address that does
#: not answer is an error, reported before anything is written).
DASK_CONNECT_TIMEOUT_S = 5


@dataclass(frozen=True)
class PointTask:
    """What a worker needs to run one point (plain, picklable data)."""

    index: int
    # Scenario name (the key of resolved_text).
    name: str
    # The whole resolved scenario, dump_scenario's YAML.
    resolved_text: str
    # Folder relative paths of the scenario are taken from (FMUs).
    scenario_dir: str
    content_hash: str
    # Run folder to keep (signals.csv, metrics.json, ...); None: a temporary
    # folder, deleted after the run.
    out_dir: Optional[str] = None


# ---------------------------------------------------------------------------
# The task (runs in the worker)


@contextlib.contextmanager
def _run_folder(task):
    if task.out_dir is not None:
        Path(task.out_dir).mkdir(parents=True, exist_ok=True)
        yield Path(task.out_dir)
    else:
        with tempfile.TemporaryDirectory(prefix="hybrid-sweep-") as tmp:
            yield Path(tmp)


def _worker_id():
    if "distributed" in sys.modules:
        try:
            # lazy: runs in a Dask worker only, where distributed is loaded already
            from distributed import get_worker
            return str(get_worker().name)
        except (ImportError, ValueError):
            pass
    return f"pid {os.getpid()}"


def _load_resolved(task):
    """The task's scenario, through load_scenario (validated before the sweep ran)."""
    with tempfile.TemporaryDirectory(prefix="hybrid-sweep-scenario-") as tmp:
        path = Path(tmp) / "scenario.yaml"
        path.write_text(task.resolved_text)
        scenario, _, _ = load_scenario(path, task.name, validate=False)
    return scenario


def run_point(task):
    """Runs one point; returns its outcome (a dict of plain data), never raises.

    The outcome: index, content_hash, status ('ok' or 'failed'), reason,
    failure ('run': the simulation failed; 'error': the point raised), the
    run's metrics, point_wall_time_s (the whole point in the worker: loading,
    building, simulating, writing), point_cpu_time_s (the worker process's
    CPU time over the same span) and worker.
    """
    start, cpu_start = time.perf_counter(), time.process_time()
    metrics, failure = {}, None
    try:
        scenario = _load_resolved(task)
        keep = task.out_dir is not None
        with _run_folder(task) as folder:
            # Without kept signals a point writes only metrics.json (into a
            # temporary folder): no plot, no signals.csv.
            result = run_scenario(scenario, name=task.name, out_dir=folder,
                                  scenario_dir=task.scenario_dir, progress=False, plot=keep,
                                  write_signals=keep)
        metrics = dict(result.metrics)
        status = metrics.get("status", "failed")
        reason = metrics.get("reason")
        if status != "ok":
            failure = "run"
            reason = reason or "the run reported status failed without a reason"
    except Exception as exc:  # recorded, the sweep goes on
        status, failure = "failed", "error"
        reason = f"{type(exc).__name__}: {exc}".strip()
    return {"index": task.index, "content_hash": task.content_hash, "status": status,
            "reason": reason, "failure": failure, "metrics": metrics,
            "point_wall_time_s": time.perf_counter() - start,
            "point_cpu_time_s": time.process_time() - cpu_start, "worker": _worker_id()}


def _init_worker():
    """Local pool worker: leave Ctrl-C to the parent; import Drake and the runner once.

    tqdm's default write lock is a multiprocessing RLock, a named semaphore in a
    spawned process; a worker terminated on Ctrl-C cannot unlink it, and the
    resource tracker then warns of a "leaked semaphore". The runner's (disabled)
    bars need no lock across processes: a thread lock does.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    tqdm.set_lock(threading.RLock())


def _failed(task, reason, failure):
    return {"index": task.index, "content_hash": task.content_hash, "status": "failed",
            "reason": reason, "failure": failure, "metrics": {}, "point_wall_time_s": None,
            "point_cpu_time_s": None, "worker": None}


# ---------------------------------------------------------------------------
# Executors


class InlineExecutor(Executor):
    """An Executor that runs each call at submit, in this process."""

    def submit(self, fn, /, *args, **kwargs):
        future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # delivered through the future, as a pool does
            if isinstance(exc, KeyboardInterrupt):
                raise
            future.set_exception(exc)
        return future


def _spawn_pool(workers, points_per_worker=None):
    return ProcessPoolExecutor(max_workers=workers,
                               mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_worker,
                               max_tasks_per_child=points_per_worker or None)


def _stop_pool(pool):
    """Stops a process pool now: running points are abandoned."""
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    for process in list(getattr(pool, "_processes", {}).values()):
        process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


class _LocalBackend:
    recoverable = True

    def __init__(self, workers, points_per_worker):
        self.workers = workers
        self.window = workers
        self.points_per_worker = points_per_worker

    def start(self):
        return _spawn_pool(self.workers, self.points_per_worker)

    def isolated(self):
        return _spawn_pool(1)

    def stop(self, executor):
        _stop_pool(executor)

    def close(self, executor):
        executor.shutdown(wait=True)

    def shutdown(self):
        pass


class _InlineBackend:
    recoverable = False
    window = 1
    workers = 1

    def start(self):
        return InlineExecutor()

    def stop(self, executor):
        pass

    def close(self, executor):
        pass

    def shutdown(self):
        pass


class _DaskBackend:
    recoverable = False

    def __init__(self, address):
        # lazy: distributed (0.3-0.5 s) for --dask only; local sweeps and their workers skip it
        from distributed import Client, LocalCluster
        self.cluster = None
        if address.startswith("local:"):
            count = address.split(":", 1)[1]
            if not count.isdigit() or int(count) < 1:
                raise SweepError("--dask local:N needs a number of workers >= 1",
                                 field="--dask", value=address,
                                 allowed="local:N or a scheduler address (tcp://host:8786)")
            self.cluster = LocalCluster(n_workers=int(count), threads_per_worker=1,
                                        processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(address, timeout=f"{DASK_CONNECT_TIMEOUT_S}s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise SweepError(f"cannot reach the Dask scheduler within "
                                 f"{DASK_CONNECT_TIMEOUT_S} s ({exc}); is `dask scheduler` "
                                 f"running there? Nothing was run or written",
                                 field="--dask", value=address,
                                 allowed="local:N or a scheduler address "
                                 "(tcp://host:8786)") from exc
        threads = sum(self.client.nthreads().values()) or 1
        self.workers = threads
        self.window = 2 * threads

    def start(self):
        return self.client.get_executor(pure=False)

    def stop(self, executor):
        executor.shutdown(wait=False)

    def close(self, executor):
        executor.shutdown(wait=True)

    def shutdown(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


# ---------------------------------------------------------------------------
# The driver


def _outcome(future, task):
    """The outcome of a finished future; None when its process pool broke."""
    try:
        return future.result()
    except BrokenProcessPool:
        return None
    except CancelledError:
        return _failed(task, "cancelled: the executor cancelled the point", "error")
    except Exception as exc:
        if type(exc).__name__ == "KilledWorker":  # Dask: the task's workers died
            return _failed(task, f"{WORKER_DIED}: {exc}", "worker_died")
        return _failed(task, f"{type(exc).__name__}: {exc}".strip(), "error")


def _isolate(backend, suspects, task_fn, record, live):
    """Re-runs the points in flight when a pool broke, each alone in its own process."""
    for k in range(0, len(suspects), backend.workers):
        group = suspects[k:k + backend.workers]
        pools = [backend.isolated() for _ in group]
        live.extend(pools)
        futures = {pool.submit(task_fn, t): t for pool, t in zip(pools, group)}
        wait(futures)
        for future, t in futures.items():
            outcome = _outcome(future, t)
            if outcome is None:
                outcome = _failed(t, f"{WORKER_DIED}: its process exited abruptly while "
                                     f"running this point alone in a fresh process (abort, "
                                     f"segfault or kill; BrokenProcessPool)", "worker_died")
            record(outcome)
        for pool in pools:
            pool.shutdown(wait=True)
            live.remove(pool)


class _Feed:
    """The tasks still to submit, made from an iterator one at a time (a lookahead of one)."""

    def __init__(self, tasks):
        self._tasks = iter(tasks)
        self._head = None
        self._advance()

    def _advance(self):
        self._head = next(self._tasks, None)

    def __bool__(self):
        return self._head is not None

    def peek(self):
        return self._head

    def pop(self):
        head = self._head
        self._advance()
        return head


def _drive(backend, tasks, task_fn, record):
    queue = _Feed(tasks)
    if not queue:
        return
    executor = backend.start()
    live = [executor]
    inflight = {}
    try:
        while queue or inflight:
            broken = False
            while queue and len(inflight) < backend.window:
                try:
                    future = executor.submit(task_fn, queue.peek())
                except BrokenProcessPool:  # a worker died since the last wait
                    broken = True
                    break
                inflight[future] = queue.pop()
            suspects = []
            if not broken:
                done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                for future in done:
                    t = inflight.pop(future)
                    outcome = _outcome(future, t)
                    if outcome is None:
                        suspects.append(t)
                    else:
                        record(outcome)
            if (suspects or broken) and backend.recoverable:
                # Broken pool: the rest in flight fail too (a point that
                # finished before the break keeps its result).
                wait(list(inflight))
                for future, t in list(inflight.items()):
                    outcome = _outcome(future, t)
                    if outcome is None:
                        suspects.append(t)
                    else:
                        record(outcome)
                inflight.clear()
                executor.shutdown(wait=True)
                live.remove(executor)
                suspects.sort(key=lambda t: t.index)
                _isolate(backend, suspects, task_fn, record, live)
                executor = backend.start() if queue else None
                if executor is not None:
                    live.append(executor)
            else:
                for t in suspects:
                    record(_failed(t, f"{WORKER_DIED} (BrokenProcessPool)", "worker_died"))
    except BaseException:
        for ex in live:
            backend.stop(ex)
        raise
    if executor is not None:
        backend.close(executor)


def _task(resolved, point, out_dir, keep_signals):
    folder = (str((Path(out_dir) / "points" / f"{point.index:04d}").resolve())
              if keep_signals else None)
    return PointTask(index=point.index, name=resolved.scenario_name,
                     resolved_text=point.resolved_text, scenario_dir=str(resolved.scenario_dir),
                     content_hash=point.content_hash, out_dir=folder)


def tasks_for(resolved, out_dir=None, *, keep_signals=False):
    """The PointTasks of a resolved sweep (run folders under ``out_dir/points``)."""
    return [_task(resolved, p, out_dir, keep_signals) for p in resolved.points]


def _plain_yaml(node):
    if isinstance(node, Tagged):
        return {f"!{node.tag}": {k: _plain_yaml(v) for k, v in node.items()}}
    if isinstance(node, dict):
        return {k: _plain_yaml(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_plain_yaml(v) for v in node]
    return node


def write_resolved(resolved, out_dir):
    """Writes sweep_resolved.yaml: the sweep and the overrides of every validated point.

    A sweep validated in full lists every point; one validated on a sample
    (a dry run, a sweep above MAX_POINTS) lists the sample, with
    ``points_total`` and ``points_listed: sample``. Written point by point
    (no document of all points in memory), then moved into place.
    """
    spec = resolved.spec
    raw = _plain_yaml(spec.raw) if spec.raw is not None else {}
    listed = resolved.sample if resolved.validated == "sample" else range(len(resolved.points))
    head = {
        "sweep": spec.name,
        "sweep_file": str(spec.filename),
        "description": spec.description,
        "base": {"file": str(spec.base_file), "scenario": resolved.scenario_name},
        "overrides": spec.overrides_text,
        "factors": raw.get("factors"),
        "code_version": resolved.code_version,
        "points_total": len(resolved.points),
        "points_listed": "sample" if resolved.validated == "sample" else "all",
    }
    path = Path(out_dir) / RESOLVED
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as f:
        f.write(yaml.safe_dump(head, sort_keys=False, width=100))
        f.write("points:\n")
        for index in listed:
            p = resolved.points[index]
            entry = {"index": p.index, "values": dict(p.values),
                     "scenario_text": p.scenario_text, "content_hash": p.content_hash}
            f.write(yaml.safe_dump([entry], sort_keys=False, width=100))
    os.replace(tmp, path)
    return path


def estimate_point_time(resolved, index=None, *, probe_s=0.2):
    """Estimated wall time of one point, in seconds, from a short run here.

    Runs point ``index`` (default: the first validated) in this process for
    ``min(duration_s, probe_s)`` simulated seconds and extrapolates linearly in
    simulated time: the time outside the simulation loop (loading, building,
    metrics) once, plus the loop's wall time scaled to the point's
    ``duration_s``. Returns (seconds, the probe's description). It does not
    see a point whose run is slower than the probe's (stiffer contact later
    on), nor other jobs that take the cores later.
    """
    if index is None:
        index = resolved.sample[0] if resolved.sample else 0
    point = resolved.points[index]
    task = _task(resolved, point, None, False)
    scenario = _load_resolved(task)
    duration = scenario.duration_s
    probe = dataclasses.replace(scenario, duration_s=min(duration, probe_s))
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="hybrid-sweep-probe-") as tmp:
        result = run_scenario(probe, name=task.name, out_dir=tmp,
                              scenario_dir=task.scenario_dir, progress=False, plot=False,
                              write_signals=False)
    total = time.perf_counter() - start
    loop = float(result.metrics.get("wall_time_s") or 0.0)
    simulated = float(result.metrics.get("simulated_time_s") or probe.duration_s)
    seconds = max(total - loop, 0.0) + loop * duration / max(simulated, 1e-9)
    return seconds, (f"point {index} run here for {simulated:g} s of its {duration:g} s "
                     f"({total:.2f} s wall, {loop:.2f} s of it in the simulation loop), "
                     f"extrapolated linearly")


def default_workers():
    """The CPUs this process may use (the default number of local workers)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _backend(dask, workers, points, points_per_worker):
    if dask:
        return _DaskBackend(dask)
    if workers == 0:
        return _InlineBackend()
    n = workers or default_workers()
    return _LocalBackend(max(1, min(n, points or 1)), points_per_worker)


def run_sweep(resolved, out_dir: "PathLike", *, workers: "Optional[int]" = None,
              dask: "Optional[str]" = None, resume: "bool" = False, keep_signals: "bool" = False,
              progress: "bool" = True, task_fn=run_point, table_interval_s=2.0,
              points_per_worker: "Optional[int]" = POINTS_PER_WORKER) -> "SweepSummary":
    """Runs a resolved sweep into ``out_dir``; returns a SweepSummary.

    ``workers``: local worker processes (default: the CPUs this process may
    use; 0: in this process). ``dask``: a scheduler address or ``local:N``
    (then ``workers`` is ignored). ``resume``: skip the points whose content
    hash has a result in the folder's journal; without it, a folder that
    holds a journal is refused. ``keep_signals``: keep each point's run
    folder under ``points/NNNN/``. ``task_fn``: the picklable task (default
    :func:`run_point`). ``points_per_worker``: a local worker process is
    replaced after this many points (None or 0: never; default
    :data:`POINTS_PER_WORKER`). The folder is locked for the whole sweep
    (:func:`~hybrid_systems.sweep.results.folder_lock`: a second sweep into
    it raises SweepFolderBusyError). The Dask scheduler is reached before
    anything is written. On Ctrl-C the table of what finished is written and
    KeyboardInterrupt re-raised (with ``summary`` attached).
    """
    out_dir = Path(out_dir)
    if workers is not None and workers < 0:
        raise SweepError("must be >= 0 (0: run in this process)", field="--workers",
                         value=workers)
    if points_per_worker is not None and points_per_worker < 0:
        raise SweepError("must be >= 0 (0: never replace a worker)",
                         field="--points-per-worker", value=points_per_worker)
    backend = _backend(dask, workers, len(resolved.points), points_per_worker)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        with folder_lock(out_dir):
            return _run_locked(resolved, out_dir, backend, resume=resume,
                               keep_signals=keep_signals, progress=progress, task_fn=task_fn,
                               table_interval_s=table_interval_s)
    finally:
        backend.shutdown()


def _run_locked(resolved, out_dir, backend, *, resume, keep_signals, progress, task_fn,
                table_interval_s):
    journal_path = out_dir / JOURNAL
    if not resume and journal_path.is_file() and journal_path.stat().st_size > 0:
        raise SweepError(f"the folder holds the results of an earlier sweep ({JOURNAL}); "
                         f"continue it with --resume or choose another --out",
                         field="--out", value=str(out_dir))
    write_resolved(resolved, out_dir)
    # Outcomes by point index: from the journal (by content hash) on resume,
    # then from this run. Points with the same resolved scenario share a hash
    # but are rows of their own.
    earlier = read_journal(journal_path) if resume else {}
    total = len(resolved.points)
    summary = SweepSummary(name=resolved.spec.name, out_dir=out_dir, total=total)
    outcomes = {}
    start = time.perf_counter()
    journal = Journal(journal_path)
    table = _TableWriter(resolved, outcomes, out_dir, table_interval_s)

    bar = tqdm(total=total, unit="pt", desc=resolved.spec.name, disable=not progress,
               file=sys.stderr, dynamic_ncols=True)
    counts = collections.Counter()

    def record(outcome):
        journal.append(outcome)
        outcomes[outcome["index"]] = outcome
        counts[outcome["status"]] += 1
        bar.update(1)
        bar.set_postfix(ok=counts["ok"], failed=counts["failed"], refresh=False)
        table()

    def tasks():
        """The points to run, resolved one at a time (skipped: on resume, found in the
        journal; recorded as failed: invalid, for a sweep validated on a sample)."""
        for index in range(total):
            point, bad = resolved.points.resolve(index) if hasattr(
                resolved.points, "resolve") else (resolved.points[index], None)
            if point is None:
                record(_invalid(index, bad))
            elif point.content_hash in earlier:
                outcomes[index] = earlier[point.content_hash]
                summary.skipped += 1
                bar.update(1)
            else:
                yield _task(resolved, point, out_dir, keep_signals)

    try:
        _drive(backend, tasks(), task_fn, record)
    except KeyboardInterrupt as exc:
        summary.interrupted = True
        exc.summary = summary
        raise
    finally:
        # Also on Ctrl-C or an error: the table of what finished.
        _finish(summary, outcomes, start, table, journal, bar)
    return summary


def _invalid(index, bad):
    message = "; ".join(f"{f or '<scenario>'}: {m}" for _, f, m, _ in bad)
    return {"index": index, "content_hash": None, "status": "failed",
            "reason": f"{INVALID_POINT}: {message}", "failure": "invalid", "metrics": {},
            "point_wall_time_s": None, "point_cpu_time_s": None, "worker": None}


class _TableWriter:
    """Rewrites the results table at most every ``interval_s``, and at least 10 times
    as far apart as one write takes (a table of many rows is not rewritten per point)."""

    def __init__(self, resolved, outcomes, out_dir, interval_s):
        self.resolved, self.outcomes, self.out_dir = resolved, outcomes, out_dir
        self.interval_s = interval_s
        self.next_s = 0.0

    def __call__(self, force=False):
        now = time.perf_counter()
        if force or now >= self.next_s:
            write_table(results_frame(self.resolved.points, self.outcomes,
                                      self.resolved.value_columns), self.out_dir)
            took = time.perf_counter() - now
            self.next_s = now + max(self.interval_s, 10.0 * took)


def _finish(summary, outcomes, start, table, journal, bar):
    bar.close()
    journal.close()
    table(force=True)
    summary.ok = sum(1 for o in outcomes.values() if o.get("status") == "ok")
    summary.failed = sum(1 for o in outcomes.values() if o.get("status") == "failed")
    summary.reasons.clear()
    for o in outcomes.values():
        if o["status"] != "ok":
            summary.reasons[failure_kind(o.get("reason"))] += 1
    summary.wall_time_s = time.perf_counter() - start
