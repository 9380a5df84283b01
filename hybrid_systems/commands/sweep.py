"""``hybrid-sim sweep``: many runs (the sweep package: the runner, pandas, tqdm)."""

import sys
from pathlib import Path

from hybrid_systems.commands.common import (EXIT_INTERRUPTED, EXIT_OK, EXIT_RUN_FAILED,
                                            writable_folder)
from hybrid_systems.errors import HybridSystemsError
from hybrid_systems.sweep import (LOCK, MAX_POINTS, POINTS_PER_WORKER, default_workers,
                                  estimate_point_time, folder_lock, load_sweep, resolve_sweep,
                                  run_sweep, write_resolved)

__all__ = ["cmd_sweep"]


def cmd_sweep(args):
    spec = load_sweep(args.file, args.sweep)
    resolved = resolve_sweep(spec, scenario_text=args.scenario_text,
                             allow_large=args.allow_large_sweep or args.dry_run,
                             progress=not args.no_progress)
    out = Path(args.out) if args.out else Path("results") / spec.name
    existed = out.exists()
    writable_folder(out)
    if args.dry_run:
        return _dry_run(args, resolved, out)
    per_worker = (POINTS_PER_WORKER if args.points_per_worker is None
                  else args.points_per_worker)
    try:
        summary = run_sweep(resolved, out, workers=args.workers, dask=args.dask,
                            resume=args.resume, keep_signals=args.keep_signals,
                            progress=not args.no_progress, points_per_worker=per_worker)
    except KeyboardInterrupt as exc:
        summary = getattr(exc, "summary", None)
        if summary is None:
            raise
        print(summary, file=sys.stderr)
        return EXIT_INTERRUPTED
    except HybridSystemsError:
        if not existed:  # nothing ran (e.g. no Dask scheduler): leave no empty folder
            _remove_empty_sweep_folder(out)
        raise
    print(summary)
    return EXIT_OK if summary.failed == 0 else EXIT_RUN_FAILED


def _remove_empty_sweep_folder(out):
    if {p.name for p in out.iterdir()} <= {LOCK}:
        (out / LOCK).unlink(missing_ok=True)
        out.rmdir()


def _dry_run(args, resolved, out):
    count = len(resolved.points)
    with folder_lock(out):
        path = write_resolved(resolved, out)
    if resolved.validated == "sample":
        checked = (f"a sample of {len(resolved.sample)} validated (the grid's corners and "
                   f"evenly spaced points; the others are validated as they run)")
    else:
        checked = "every point validated"
    print(f"sweep {resolved.spec.name}: {count:,} points, {checked}; nothing run")
    seconds, how = estimate_point_time(resolved)
    if args.dask:
        print(f"estimated time: {seconds:.2g} s a point, {count * seconds:.3g} s of work for "
              f"the Dask cluster's workers to share ({how})")
    else:
        workers = max(args.workers if args.workers is not None else default_workers(), 1)
        total = count * seconds / workers
        print(f"estimated time: {total:.3g} s ({total / 3600:.3g} h) on {workers} worker"
              f"{'s' if workers != 1 else ''}, {seconds:.2g} s a point ({how})")
    if count > MAX_POINTS:
        print(f"above the limit of {MAX_POINTS:,} points: run it with --allow-large-sweep")
    print(f"points in {path}")
    return EXIT_OK
