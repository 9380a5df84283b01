"""Benchmark: per-call cost of the Python systems, A/B between two source trees, in one run.

Run: ``python benchmarks/bench_per_call_ab.py --before OTHER_TREE [--after .]
[--rounds 9] [--calls 300] [--out F]``.

Two worker processes, one per tree (each imports ``hybrid_systems`` and the
benchmarks of its own tree), build the same timers:

- Fig. 5 (:func:`bench_per_call.mid_contact_context`, z force-controlled):
  the controller's update (``position`` and ``mixed`` selections, with and
  without the posture null space), the sensor's and the contact switch's
  ``CalcOutput`` of all outputs, the reference's;
- peg-in-hole (``assembly_admittance_offset_1mm``, point contact, simulated to
  ``--peg-time`` s, fixed-input contexts as :func:`bench_per_call.fixed_input_context`):
  the admittance controller's update, the sensor's output, the task latch's
  update and its ``task_outputs`` (time nudged per call so nothing is cached).

They take turns: one batch of ``calls`` calls of every timer in the "before"
worker, then in the "after" one, ``rounds`` times, so a change of the machine's
load affects both alike. Per timer: the median over the rounds of the ratio
after / before of the two batches of a round (``speedup`` = before / after),
and each side's median batch mean, us. Before timing, the values the timers
produce at their operating points (commands, virtual states, readings,
outputs) are compared between the two trees bit for bit; a difference is an
error (the trees must compute the same thing for the figures to compare).
``--whole-runs`` compares whole peg-in-hole runs too (point and hydroelastic,
the scenario's 6 s: every logged sample and the final discrete state; the
regression digests of tests/test_regression_digest.py cover Fig. 3-5 only).
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

__all__ = ["run_ab", "median", "read_reply", "start_worker"]

PEG_TIME_S = 1.5


# --------------------------------------------------------------------------
# Worker (runs inside one tree)


def _worker_timers(peg_time_s):
    """({name: fn(k)}, {name: values}) of the tree this process imports."""
    import numpy as np

    from bench_assembly import build_closed_loop
    from bench_per_call import _controller_timers, fixed_input_context, mid_contact_context
    from bench_per_call import output_timer
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    timers, values = {}, {}
    mid = mid_contact_context()
    root = mid.root_context
    fig5_timers, commands = _controller_timers(mid)
    timers.update({f"fig5_{k}": v for k, v in fig5_timers.items() if "_update_" in k})
    values.update({f"fig5_{k}": v for k, v in commands.items()})
    for name in ("sensor", "contact_switch", "reference"):
        system = mid.station.systems[name]
        context = fixed_input_context(system, system.GetMyContextFromRoot(root))
        timers[f"fig5_{name}_outputs"] = output_timer(system, context, nudge_time=True)
        output = system.AllocateOutput()
        system.CalcOutput(context, output)
        values[f"fig5_{name}_outputs"] = [np.asarray(output.get_vector_data(i).value()).tolist()
                                          for i in range(output.num_ports())]

    case = build_closed_loop("point", duration_s=max(3.0, 2 * peg_time_s))
    simulator = Simulator(case.diagram)
    ApplySimulatorConfig(case.simulator_config, simulator)
    simulator.Initialize()
    simulator.AdvanceTo(peg_time_s)
    peg_root = simulator.get_context()
    systems = case.station.systems
    controller, sensor, latch = systems["controller"], systems["sensor"], systems["task"].latch

    def update_timer(system, context):
        t0 = context.get_time()

        def timer(k):
            context.SetTime(t0 + k * 1e-9)
            system.EvalUniquePeriodicDiscreteUpdate(context)
        return timer

    for name, system in (("controller", controller), ("task_latch", latch)):
        context = fixed_input_context(system, system.GetMyContextFromRoot(peg_root))
        timers[f"peg_{name}_update"] = update_timer(system, context)
        update = system.EvalUniquePeriodicDiscreteUpdate(context)
        values[f"peg_{name}_update"] = [np.asarray(update.get_vector(i).value()).tolist()
                                        for i in range(update.num_groups())]
    context = fixed_input_context(sensor, sensor.GetMyContextFromRoot(peg_root))
    timers["peg_sensor_output"] = output_timer(sensor, context)
    values["peg_sensor_output"] = sensor.ideal_reading(context).tolist()
    context = fixed_input_context(latch, latch.GetMyContextFromRoot(peg_root))
    port = latch.GetOutputPort("task_outputs")
    t0 = context.get_time()

    def task_outputs(k):
        context.SetTime(t0 + k * 1e-9)
        port.Eval(context)
    timers["peg_task_outputs"] = task_outputs
    values["peg_task_outputs"] = np.asarray(port.Eval(context)).tolist()
    return timers, values, (mid, case)


def _whole_run_digests():
    """{contact model: sha256 of the peg-in-hole closed loop's logs and final discrete state}."""
    import hashlib

    import numpy as np

    from bench_assembly import CONTACT_MODELS, build_closed_loop
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
    from pydrake.systems.primitives import VectorLogSink

    digests = {}
    for model in CONTACT_MODELS:
        case = build_closed_loop(model)
        simulator = Simulator(case.diagram)
        ApplySimulatorConfig(case.simulator_config, simulator)
        simulator.Initialize()
        simulator.AdvanceTo(case.duration_s)
        root = simulator.get_context()
        digest = hashlib.sha256()
        for system in case.diagram.GetSystems():
            if isinstance(system, VectorLogSink):
                log = system.FindLog(root)
                digest.update(log.sample_times().tobytes())
                digest.update(log.data().tobytes())
        discrete = root.get_discrete_state()
        for group in range(discrete.num_groups()):
            digest.update(np.asarray(discrete.get_vector(group).CopyToVector()).tobytes())
        digests[model] = digest.hexdigest()
        case.close()
    return digests


def _worker(peg_time_s, whole_runs):
    import time

    timers, values, keep = _worker_timers(peg_time_s)
    if whole_runs:
        values["peg_whole_run_sha256"] = _whole_run_digests()
    for fn in timers.values():
        fn(0)
    print(json.dumps({"values": values}, allow_nan=True), flush=True)
    k = 1
    for line in sys.stdin:
        command = line.split()
        if not command or command[0] == "quit":
            break
        calls = int(command[1])
        batch = {}
        for name, fn in timers.items():
            start = time.perf_counter()
            for _ in range(calls):
                fn(k)
                k += 1
            batch[name] = (time.perf_counter() - start) / calls * 1e6
        print(json.dumps(batch), flush=True)
    del keep
    return 0


# --------------------------------------------------------------------------
# Driver


def median(values):
    """The median of a non-empty list (stdlib only: the driver imports no tree)."""
    ordered = sorted(values)
    mid = len(ordered) // 2
    return ordered[mid] if len(ordered) % 2 else 0.5 * (ordered[mid - 1] + ordered[mid])


def start_worker(script, tree, arguments):
    """``script`` (a file next to this one) as a worker process of ``tree``: that tree's
    ``hybrid_systems`` on the path and as the working folder, JSON lines on stdout."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    return subprocess.Popen(
        [sys.executable, str(HERE / script), "--worker", "--tree", str(tree), *arguments],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env, cwd=str(tree))


def _start(tree, peg_time_s, whole_runs):
    return start_worker("bench_per_call_ab.py", tree,
                        ["--peg-time", str(peg_time_s)] + (["--whole-runs"] if whole_runs else []))


def read_reply(process, tree):
    """The worker's next JSON line; RuntimeError naming the tree if it ended."""
    line = process.stdout.readline()
    if not line:
        raise RuntimeError(f"the worker of {tree} ended early (exit {process.wait()})")
    return json.loads(line)


def run_ab(before, after, *, rounds=9, calls=300, peg_time_s=PEG_TIME_S, whole_runs=False):
    """{timer: {before_us, after_us, ratio_after_to_before, speedup}} and the check.

    ``whole_runs``: also compare the hashes of whole peg-in-hole runs (both
    contact models, the scenario's duration: every logged sample and the final
    discrete state) between the trees.
    """
    trees = {"before": Path(before).resolve(), "after": Path(after).resolve()}
    workers = {side: _start(tree, peg_time_s, whole_runs) for side, tree in trees.items()}
    try:
        values = {side: read_reply(workers[side], trees[side])["values"] for side in workers}
        differing = sorted(name for name in values["before"]
                           if json.dumps(values["before"][name]) != json.dumps(
                               values["after"].get(name)))
        if differing:
            raise RuntimeError(f"the trees compute different values for {differing}")
        samples = {side: [] for side in workers}
        for _ in range(rounds):
            for side in ("before", "after"):
                workers[side].stdin.write(f"batch {calls}\n")
                workers[side].stdin.flush()
                samples[side].append(read_reply(workers[side], trees[side]))
    finally:
        for process in workers.values():
            if process.poll() is None:
                process.stdin.write("quit\n")
                process.stdin.close()
                process.wait(timeout=60)
    figures = {}
    for name in samples["before"][0]:
        ratios = [a[name] / b[name] for a, b in zip(samples["after"], samples["before"])]
        ratio = median(ratios)
        figures[name] = {"before_us": median([b[name] for b in samples["before"]]),
                         "after_us": median([a[name] for a in samples["after"]]),
                         "ratio_after_to_before": ratio, "speedup": 1.0 / ratio,
                         "ratios": ratios}
    return {"trees": {k: str(v) for k, v in trees.items()}, "rounds": rounds, "calls": calls,
            "peg_time_s": peg_time_s, "values_identical": True,
            "whole_run_sha256": values["after"].get("peg_whole_run_sha256"), "figures": figures}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, help="the reference source tree")
    parser.add_argument("--after", type=Path, default=HERE.parent, help="the tree measured")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--calls", type=int, default=300, help="calls per batch")
    parser.add_argument("--peg-time", type=float, default=PEG_TIME_S,
                        help="simulated time of the peg-in-hole operating point, s")
    parser.add_argument("--whole-runs", action="store_true",
                        help="also compare whole peg-in-hole runs (both contact models) bit for bit")
    parser.add_argument("--out", type=Path, default=None, help="also write the report as JSON")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--tree", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        sys.path.insert(0, str(args.tree / "benchmarks"))
        return _worker(args.peg_time, args.whole_runs)
    if args.before is None:
        parser.error("--before is required")
    if args.rounds < 1 or args.calls < 1:
        parser.error("--rounds and --calls must be >= 1")
    report = run_ab(args.before, args.after, rounds=args.rounds, calls=args.calls,
                    peg_time_s=args.peg_time, whole_runs=args.whole_runs)
    print("values at the operating points: identical in both trees")
    for model, digest in (report["whole_run_sha256"] or {}).items():
        print(f"whole peg-in-hole run, {model}: identical in both trees (sha256 {digest[:16]})")
    print(f"{'timer':52s} {'before us':>10s} {'after us':>10s} {'after/before':>13s}")
    for name, row in report["figures"].items():
        print(f"{name:52s} {row['before_us']:10.2f} {row['after_us']:10.2f} "
              f"{row['ratio_after_to_before']:13.3f}")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2))
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
