"""Benchmark: the peg-in-hole closed loop's ratio to its floor, A/B between two source trees, in one run.

Run: ``python benchmarks/bench_assembly_ab.py --before OTHER_TREE [--after .]
[--rounds 9] [--duration 2] [--contact-models point hydroelastic] [--out F]``.

Two worker processes, one per tree (each imports ``hybrid_systems`` and
``benchmarks/bench_assembly.py`` of its own tree), build the same pair per
contact model: the closed loop of ``assembly_admittance_offset_1mm`` as the
runner builds it and its C++-only replay floor (:func:`bench_assembly.build_pair`).
They take turns: in each round, per contact model, the "before" worker times
floor, closed loop, floor, then the "after" worker does the same (the order of
the two sides alternates from round to round), so a change of the machine's
load reaches both alike within seconds. Per round and side the ratio to floor
is the closed loop's rate over the mean of its two floor runs, as in
bench_assembly.py; per contact model the figure is the median over the rounds
of after / before of the two ratios of a round (``gain``), beside each side's
median ratio; the same from the process's CPU time (``cpu_gain``: time spent
waiting for a core on a busy machine is not in it). ``--duration`` is the simulated time per run (from t = 0: the
approach, the chamfer contact and the start of the insertion at 2 s; the
whole 6 s adds the hold at the end).

Before timing, each worker hashes whole runs of the scenario's 6 s for both
contact models (every logged sample and the final discrete state,
``bench_per_call_ab._whole_run_digests``); different hashes are an error (the
trees must compute the same thing for the figures to compare).
"""

import argparse
import json
import sys
from pathlib import Path

# The two-tree driver's helpers (stdlib only, like this driver: it imports no tree).
from bench_per_call_ab import median, read_reply, start_worker

HERE = Path(__file__).resolve().parent

__all__ = ["run_ab"]


def _worker(contact_models, duration_s):
    from bench_assembly import build_pair
    from bench_per_call_ab import _whole_run_digests
    from bench_realtime import time_advance_wall_cpu

    digests = _whole_run_digests()
    pairs = {model: build_pair(model, duration_s=duration_s) for model in contact_models}
    print(json.dumps({"whole_run_sha256": digests}), flush=True)
    for line in sys.stdin:
        command = line.split()
        if not command or command[0] == "quit":
            break
        model = command[1]
        closed, floor = pairs[model]
        before = time_advance_wall_cpu(floor)
        rate, cpu, _ = time_advance_wall_cpu(closed)
        after = time_advance_wall_cpu(floor)
        print(json.dumps({"ratio": rate / (0.5 * (before[0] + after[0])),
                          "cpu_ratio": cpu / (0.5 * (before[1] + after[1])), "closed_rate": rate,
                          "floor_rates": [before[0], after[0]]}), flush=True)
    for closed, floor in pairs.values():
        closed.close()
        floor.close()
    return 0


def _start(tree, contact_models, duration_s):
    return start_worker("bench_assembly_ab.py", tree,
                        ["--duration", str(duration_s), "--contact-models", *contact_models])


def run_ab(before, after, *, rounds=9, duration_s=2.0, contact_models=("point", "hydroelastic"),
           progress=None):
    """{contact model: {gain, gains, before_ratio, after_ratio, ...}} and the hash check."""
    trees = {"before": Path(before).resolve(), "after": Path(after).resolve()}
    workers = {side: _start(tree, contact_models, duration_s) for side, tree in trees.items()}
    try:
        digests = {side: read_reply(workers[side], trees[side])["whole_run_sha256"]
                   for side in workers}
        if digests["before"] != digests["after"]:
            raise RuntimeError(f"whole peg-in-hole runs differ between the trees: {digests}")
        samples = {model: {"before": [], "after": []} for model in contact_models}
        for k in range(rounds):
            order = ("before", "after") if k % 2 == 0 else ("after", "before")
            for model in contact_models:
                for side in order:
                    workers[side].stdin.write(f"round {model}\n")
                    workers[side].stdin.flush()
                    samples[model][side].append(read_reply(workers[side], trees[side]))
                if progress is not None:
                    b, a = samples[model]["before"][-1], samples[model]["after"][-1]
                    progress(f"round {k + 1}/{rounds} {model}: before {b['ratio']:.3f}, after "
                             f"{a['ratio']:.3f} (floor {b['floor_rates'][0]:.2f}x realtime)")
    finally:
        for process in workers.values():
            if process.poll() is None:
                process.stdin.write("quit\n")
                process.stdin.close()
                process.wait(timeout=120)
    report = {"trees": {k: str(v) for k, v in trees.items()}, "rounds": rounds,
              "duration_s": duration_s, "whole_run_sha256": digests["after"],
              "contact_models": {}}
    for model, sides in samples.items():
        gains = [a["ratio"] / b["ratio"] for a, b in zip(sides["after"], sides["before"])]
        cpu_gains = [a["cpu_ratio"] / b["cpu_ratio"]
                     for a, b in zip(sides["after"], sides["before"])]
        report["contact_models"][model] = {
            "gain": median(gains), "gains": gains,
            "cpu_gain": median(cpu_gains), "cpu_gains": cpu_gains,
            "before_cpu_ratio": median([b["cpu_ratio"] for b in sides["before"]]),
            "after_cpu_ratio": median([a["cpu_ratio"] for a in sides["after"]]),
            "before_ratio": median([b["ratio"] for b in sides["before"]]),
            "after_ratio": median([a["ratio"] for a in sides["after"]]),
            "before_ratios": [b["ratio"] for b in sides["before"]],
            "after_ratios": [a["ratio"] for a in sides["after"]],
            "floor_rates": [r for side in sides.values() for s in side for r in s["floor_rates"]],
        }
    return report


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, help="the reference source tree")
    parser.add_argument("--after", type=Path, default=HERE.parent, help="the tree measured")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--duration", type=float, default=2.0,
                        help="simulated time per timed run, s")
    parser.add_argument("--contact-models", nargs="+", default=["point", "hydroelastic"],
                        choices=["point", "hydroelastic"])
    parser.add_argument("--out", type=Path, default=None, help="also write the report as JSON")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--tree", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        sys.path.insert(0, str(args.tree / "benchmarks"))
        return _worker(args.contact_models, args.duration)
    if args.before is None:
        parser.error("--before is required")
    if args.rounds < 1 or not args.duration > 0:
        parser.error("--rounds must be >= 1 and --duration > 0")
    report = run_ab(args.before, args.after, rounds=args.rounds, duration_s=args.duration,
                    contact_models=tuple(args.contact_models), progress=print)
    for model, digest in report["whole_run_sha256"].items():
        print(f"whole peg-in-hole run, {model}: identical in both trees (sha256 {digest[:16]})")
    for model, row in report["contact_models"].items():
        print(f"{model:13s} ratio to floor: before {row['before_ratio']:.3f}, after "
              f"{row['after_ratio']:.3f}; after / before per round: median {row['gain']:.3f} "
              f"(range {min(row['gains']):.3f}-{max(row['gains']):.3f}, {len(row['gains'])} "
              f"rounds); CPU: before {row['before_cpu_ratio']:.3f}, after "
              f"{row['after_cpu_ratio']:.3f}, after / before {row['cpu_gain']:.3f}")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2))
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
