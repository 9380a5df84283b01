"""Sweeps and robustness maps: many variations of one scenario, run in parallel.

A sweep file names a base scenario and the fields to vary (dotted paths as
the validator prints them); :func:`resolve_sweep` turns it into points,
each a whole validated scenario, before anything runs (a sample of them for a
sweep above MAX_POINTS or a dry run, the rest as they run); :func:`run_sweep`
runs them through a process pool or a Dask cluster into a folder with one
results row per point (``runs.parquet``, ``runs.csv``). Format and options:
docs/sweeps.md; command line: ``hybrid-sim sweep``.

    from hybrid_systems.sweep import load_sweep, resolve_sweep, run_sweep
    spec = load_sweep("scenarios/sweeps/sweep_fig5.yaml", "fig5_stiffness_damping")
    resolved = resolve_sweep(spec)
    summary = run_sweep(resolved, "results/sweep_fig5", workers=2)
"""

from hybrid_systems.sweep.execute import (DASK_CONNECT_TIMEOUT_S, INVALID_POINT,
                                          POINTS_PER_WORKER, WORKER_DIED, InlineExecutor,
                                          PointTask, default_workers, estimate_point_time, run_point, run_sweep,
                                          tasks_for, write_resolved)
from hybrid_systems.sweep.points import (MAX_POINTS, PointGrid, ResolvedSweep, SweepPoint,
                                         SweepPoints, expand_factors, resolve_field,
                                         resolve_sweep, sample_indices)
from hybrid_systems.sweep.results import (JOURNAL, LOCK, RESOLVED, TABLE_CSV, TABLE_PARQUET,
                                          TIMING_COLUMNS, SweepFolderBusyError, SweepSummary,
                                          code_version, folder_lock, read_journal,
                                          results_frame, timing_columns)
from hybrid_systems.sweep.spec import (SweepError, SweepPointError, SweepSpec, SweepSpecError,
                                       list_sweeps, load_sweep, parse_path, parse_sweep)

__all__ = [
    "SweepError", "SweepSpecError", "SweepPointError", "SweepSpec", "SweepPoint",
    "ResolvedSweep", "SweepSummary", "PointTask", "InlineExecutor", "load_sweep",
    "list_sweeps", "parse_sweep", "parse_path", "resolve_sweep", "resolve_field",
    "expand_factors", "run_sweep", "run_point", "tasks_for", "write_resolved",
    "results_frame", "read_journal", "code_version", "TIMING_COLUMNS", "timing_columns", "JOURNAL",
    "TABLE_PARQUET", "TABLE_CSV", "RESOLVED", "WORKER_DIED",
    "INVALID_POINT", "POINTS_PER_WORKER", "DASK_CONNECT_TIMEOUT_S", "MAX_POINTS", "PointGrid",
    "SweepPoints", "sample_indices", "estimate_point_time", "default_workers", "LOCK", "SweepFolderBusyError",
    "folder_lock",
]
