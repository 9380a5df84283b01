"""Benchmark: what ``per_step_dispatch.no_python_witness_functions`` saves, A/B in one run.

Run: ``python benchmarks/bench_witness_dispatch.py [--repeats R] [--duration S] [--out F]``.

Two worker processes build the same cases; in the ``uncached`` one the
decorator is undone before anything is simulated (the attribute deleted from
every decorated class, so pydrake's per-step witness query is the failed
attribute lookup of before, hybrid_systems/per_step_dispatch.py), the
``cached`` one runs the code as it is. The workers take turns, never run at
the same time, and each round runs uncached, cached, uncached for every case
(the next round the other way round): a cached run's speed-up is its rate over
the mean of the two uncached runs around it, so a change of the machine's
speed affects both alike. Figures: medians over the rounds, wall and CPU.

Cases: ``fig5_native`` (scenarios/fig5_designed.yaml as the runner builds it:
3 Python LeafSystems), ``peg_point`` and ``peg_hydroelastic``
(``assembly_admittance_offset_1mm``, 4 Python LeafSystems), each with its
loggers. The speed-up times a ratio to the floor measured before the change
is that ratio after it (the floor holds no Python system: the decorator does
not change it).
"""

import argparse
import multiprocessing
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import median, write_json  # noqa: E402

__all__ = ["CASES", "run_ab", "main"]

CASES = ("fig5_native", "peg_point", "peg_hydroelastic")


def _undo_decorator():
    """Deletes DoGetWitnessFunctions from every decorated LeafSystem class (this process)."""
    # lazy: the worker imports the project only after it knows its mode
    from pydrake.systems.framework import LeafSystem

    import hybrid_systems.station  # noqa: F401  (imports the sensor and environments)
    import hybrid_systems.control.assembly_task  # noqa: F401
    import hybrid_systems.control.compliance_systems  # noqa: F401
    import hybrid_systems.control.decoupled  # noqa: F401
    from hybrid_systems.per_step_dispatch import _CPP_GET_WITNESS_FUNCTIONS

    undone, pending = [], list(LeafSystem.__subclasses__())
    while pending:
        cls = pending.pop()
        pending.extend(cls.__subclasses__())
        if cls.__dict__.get("DoGetWitnessFunctions") is _CPP_GET_WITNESS_FUNCTIONS:
            delattr(cls, "DoGetWitnessFunctions")
            undone.append(cls.__qualname__)
    return sorted(undone)


def _build(name, duration_s):
    # lazy: built in the worker, after its mode is set
    import bench_assembly
    import bench_realtime

    if name == "fig5_native":
        return bench_realtime.build_scenario_case("native", bench_realtime.NATIVE_SCENARIO,
                                                  duration_s=duration_s)
    contact_model = name.split("_", 1)[1]
    return bench_assembly.build_closed_loop(contact_model, duration_s=duration_s)


def _worker(mode, duration_s, connection):
    undone = _undo_decorator() if mode == "uncached" else []
    # lazy: after the mode is set
    import bench_realtime
    from common import python_leaf_systems

    cases = {name: _build(name, duration_s) for name in CASES}
    connection.send({"undone": undone,
                     "python_leaf_systems": {n: len(python_leaf_systems(c.diagram))
                                             for n, c in cases.items()}})
    while True:
        name = connection.recv()
        if name is None:
            break
        wall, cpu, _ = bench_realtime.time_advance_wall_cpu(cases[name])
        connection.send((wall, cpu))
    for case in cases.values():
        case.close()


def run_ab(*, repeats=7, duration_s=2.0, progress=print):
    """{case: {speedup_wall, speedup_cpu, samples...}, "undone": [...]}: cached over uncached."""
    context = multiprocessing.get_context("spawn")
    workers = {}
    for mode in ("uncached", "cached"):
        parent, child = context.Pipe()
        process = context.Process(target=_worker, args=(mode, duration_s, child), daemon=True)
        process.start()
        workers[mode] = (process, parent)
    info = {mode: connection.recv() for mode, (_, connection) in workers.items()}
    rates = {name: {"uncached": [], "cached": []} for name in CASES}
    speedups = {name: {"wall": [], "cpu": []} for name in CASES}

    def timed(mode, name):
        connection = workers[mode][1]
        connection.send(name)
        return connection.recv()

    try:
        for round_index in range(repeats):
            for name in CASES:
                before = timed("uncached", name)
                cached = timed("cached", name)
                after = timed("uncached", name)
                rates[name]["uncached"] += [before, after]
                rates[name]["cached"].append(cached)
                for index, key in enumerate(("wall", "cpu")):
                    speedups[name][key].append(cached[index] / (0.5 * (before[index]
                                                                       + after[index])))
                if progress:
                    progress(f"round {round_index + 1}/{repeats} {name}: cached/uncached "
                             f"wall {speedups[name]['wall'][-1]:.3f}, "
                             f"cpu {speedups[name]['cpu'][-1]:.3f}")
    finally:
        for process, connection in workers.values():
            connection.send(None)
            process.join(timeout=60)
    report = {"repeats": repeats, "duration_s": duration_s,
              "undone": info["uncached"]["undone"], "cases": {}}
    for name in CASES:
        report["cases"][name] = {
            "speedup_wall": median(speedups[name]["wall"]),
            "speedup_cpu": median(speedups[name]["cpu"]),
            "speedup_wall_samples": speedups[name]["wall"],
            "speedup_cpu_samples": speedups[name]["cpu"],
            "cached_realtime_rate": median([r[0] for r in rates[name]["cached"]]),
            "uncached_realtime_rate": median([r[0] for r in rates[name]["uncached"]]),
            "python_leaf_systems": info["cached"]["python_leaf_systems"][name],
        }
    return report


def format_report(report):
    lines = [f"cached / uncached witness dispatch, median of {report['repeats']} bracketed "
             f"rounds of {report['duration_s']} s (undone in the uncached worker: "
             f"{', '.join(report['undone'])})",
             f"{'case':<20}{'Python leaves':>14}{'speed-up wall':>15}{'speed-up cpu':>14}"
             f"{'rate cached':>13}{'uncached':>10}"]
    for name, row in report["cases"].items():
        lines.append(f"{name:<20}{row['python_leaf_systems']:>14}{row['speedup_wall']:>15.3f}"
                     f"{row['speedup_cpu']:>14.3f}{row['cached_realtime_rate']:>13.3f}"
                     f"{row['uncached_realtime_rate']:>10.3f}")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="bracketed rounds (median)")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated s per run")
    parser.add_argument("--out", help="also write the report as JSON")
    args = parser.parse_args(argv)
    report = run_ab(repeats=args.repeats, duration_s=args.duration)
    print(format_report(report))
    if args.out:
        write_json(Path(args.out), report)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
