"""All benchmarks of the project in one run: realtime rates, per-call costs, profile.

Run::

    python benchmarks/run_all.py            # full: 3 s runs, 11 bracketed rounds (~4 min)
    python benchmarks/run_all.py --quick    # smoke run: 1 s, 3 rounds (~20 s; ratios too noisy)

Prints a table and writes the same figures to benchmarks/results/benchmarks.json
(the folder is git-ignored). What each figure means: docs/benchmarks.md.
The benchmarks are not part of the test run (tests/test_benchmarks_smoke.py
only checks that this code runs and writes what it documents).
"""

import argparse
import datetime
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from breakdown import format_breakdown  # noqa: E402
from common import RESULTS_DIR, BenchmarkError, machine_info, write_json  # noqa: E402

import bench_per_call  # noqa: E402
import bench_realtime  # noqa: E402

__all__ = ["TARGETS", "PROFILES", "run", "check_targets", "format_table", "main"]

#: Targets of issues 7 and 23: (figure path in the report, comparison, threshold).
TARGETS = {
    "native_ratio_to_floor": (("realtime", "cases", "native", "ratio_to_floor"), ">=", 0.75),
    "fmu_ratio_to_floor": (("realtime", "cases", "fmu", "ratio_to_floor"), ">=", 0.6),
    # Issue 23: native at 0.85 of the floor; the FMU case no lower than before (0.558).
    "native_ratio_to_floor_issue_23": (
        ("realtime", "cases", "native", "ratio_to_floor"), ">=", 0.85),
    "fmu_ratio_to_floor_issue_23": (("realtime", "cases", "fmu", "ratio_to_floor"), ">=", 0.558),
    "controller_update_position_us": (
        ("per_call", "figures", "controller_update_position_us"), "<=", 100.0),
    "controller_update_mixed_us": (
        ("per_call", "figures", "controller_update_mixed_us"), "<=", 100.0),
    "controller_update_mixed_posture_null_space_us": (
        ("per_call", "figures", "controller_update_mixed_posture_null_space_us"), "<=", 100.0),
}

#: Run sizes of the two modes.
PROFILES = {
    "full": dict(duration_s=None, repeats=11, calls=2000, batches=7, fmu_steps=2000,
                 fmu_repeats=5),
    "quick": dict(duration_s=1.0, repeats=3, calls=300, batches=3, fmu_steps=500,
                  fmu_repeats=3),
}


def _lookup(report, path):
    value = report
    for key in path:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def check_targets(report):
    """{name: {figure, comparison, threshold, value, met}} for the TARGETS present."""
    out = {}
    for name, (path, comparison, threshold) in TARGETS.items():
        value = _lookup(report, path)
        if value is None:
            continue
        met = value >= threshold if comparison == ">=" else value <= threshold
        out[name] = {"figure": ".".join(path), "comparison": comparison,
                     "threshold": threshold, "value": value, "met": bool(met)}
    return out


def run(*, quick=False, cases=bench_realtime.CASES, profile=True, breakdown=True, progress=None,
        **overrides):
    """Runs everything; returns the report dict (see docs/benchmarks.md for the keys).

    ``overrides``: any of the PROFILES keys (duration_s, repeats, calls,
    batches, fmu_steps, fmu_repeats).
    """
    sizes = dict(PROFILES["quick" if quick else "full"])
    unknown = sorted(set(overrides) - set(sizes))
    if unknown:
        raise BenchmarkError(f"unknown run sizes {unknown}; known: {sorted(sizes)}")
    sizes.update(overrides)
    report = {
        "schema_version": 2,  # 2: bracketed ratios, ratio_samples, price list, exact replay
        "command": "python benchmarks/run_all.py" + (" --quick" if quick else ""),
        "mode": "quick" if quick else "full",
        "sizes": sizes,
        "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "machine": machine_info(),
    }
    report["realtime"] = bench_realtime.run_realtime(
        repeats=sizes["repeats"], duration_s=sizes["duration_s"], cases=tuple(cases),
        progress=progress)
    report["per_call"] = bench_per_call.run_per_call(
        calls=sizes["calls"], batches=sizes["batches"], fmu_steps=sizes["fmu_steps"],
        fmu_repeats=sizes["fmu_repeats"])
    if breakdown:
        report["breakdown"] = bench_realtime.run_breakdown(duration_s=sizes["duration_s"])
    if profile:
        report["profile"] = bench_realtime.profile_case("native", duration_s=sizes["duration_s"])
        report["profile_fmu"] = bench_realtime.profile_case("fmu", duration_s=sizes["duration_s"])
    report["targets"] = check_targets(report)
    return report


_PER_CALL_ROWS = [
    ("controller_update_position_us", "controller update, selection 0 (position)"),
    ("controller_update_mixed_us", "controller update, z force + 5 position rows"),
    ("controller_update_position_posture_null_space_us", "  same, posture null space, position"),
    ("controller_update_mixed_posture_null_space_us", "  same, posture null space, mixed"),
    ("controller_law_position_us", "controller law alone (compute_command), position"),
    ("controller_law_mixed_us", "controller law alone (compute_command), mixed"),
    ("sensor_output_us", "F/T sensor CalcOutput"),
    ("sensor_ideal_reading_us", "F/T sensor ideal_reading alone"),
    ("contact_switch_outputs_us", "contact switch CalcOutput (5 outputs)"),
    ("reference_outputs_us", "reference CalcOutput (2 outputs)"),
    ("fmu_environment_step_us", "FmuEnvironment per 1 ms step (rig, minus plant)"),
    ("fmu_do_step_us", "  of which the FMU's own doStep"),
    ("fmu_wrapper_overhead_us", "  wrapper overhead (step - doStep)"),
    ("python_law_system_step_us", "same law as a Python system (rig, minus plant)"),
    ("fmu_rig_plant_alone_step_us", "rig plant alone per step"),
]


def format_table(report):
    """The report as text: realtime table, per-call table, targets."""
    lines = []
    rt = report["realtime"]
    duration = next(iter(rt["cases"].values()))["duration_s"]
    lines.append(f"Realtime rate = simulated / wall time of AdvanceTo({duration:g} s), median of "
                 f"{rt['repeats']} interleaved rounds ({report['mode']} mode)")
    lines.append(f"{'case':22s} {'realtime':>9s} {'ratio':>7s} {'cpu ratio':>9s} "
                 f"{'best ratio':>10s} {'excess/step':>12s}  python systems  to replay")
    for name, row in rt["cases"].items():
        replay = row.get("ratio_to_replay")
        lines.append(f"{name:22s} {row['realtime_rate']:9.3f} {row['ratio_to_floor']:7.3f} "
                     f"{row['cpu_ratio_to_floor']:9.3f} {row['best_ratio_to_floor']:10.3f} "
                     f"{row['excess_over_floor_per_step_us']:9.1f} us  "
                     f"{len(row['python_systems']):14d}"
                     + (f"  {replay:9.3f}" if replay is not None else ""))
    replay_row = rt["cases"].get("floor_replay", {})
    if "replay_final_state_error" in replay_row:
        lines.append(f"floor_replay: the native run's commands replayed; final plant state "
                     f"differs from the closed loop's by {replay_row['replay_final_state_error']:.1e}")
    floor = rt["floor"]
    lines.append(f"floor: constant qdot = J^+ [0 0 0 0 0 -5 mm/s] at q0; at the end "
                 f"{floor.get('point_contacts_at_end', '?')} contact(s), spring force "
                 f"{floor.get('spring_force_at_end_N', float('nan')):.2f} N; no Python system")
    lines.append("")
    pc = report["per_call"]
    op = pc["operating_point"]
    lines.append(f"Per call, us (median of {pc['batches']} batches x {pc['calls']} calls; inputs "
                 f"from t = {op['time_s']:.2f} s, f_z = {op['F_TCP_W_measured_z_N']:.2f} N)")
    figures = pc["figures"]
    lines.append(f"  {'':52s} {'median':>8s} {'best':>7s}")
    for key, label in _PER_CALL_ROWS:
        if key in figures:
            best = figures.get(key.replace("_us", "_best_us"))
            lines.append(f"  {label:52s} {figures[key]:8.1f}"
                         + (f" {best:7.1f}" if best is not None else ""))
    if figures.get("fmu_step_price_list"):
        lines.append("  FmuEnvironment's per-step pieces, priced in the simulation loop "
                     "(rig, us/step: increment, cumulative)")
        for row in figures["fmu_step_price_list"]:
            lines.append(f"    {row['piece']:72s} {row['increment_us']:6.1f} "
                         f"{row['cumulative_us']:6.1f}")
    for name, cost in report.get("breakdown", {}).items():
        lines.append("")
        lines.extend(format_breakdown(f"Fig. 5 {name}", cost))
    for key, label in (("profile", "native"), ("profile_fmu", "fmu")):
        if key not in report:
            continue
        prof = report[key]
        lines.append("")
        lines.append(f"Profile of one {label} run ({prof['simulated_time_s']:.2f} s simulated, "
                     "cProfile): project functions, calls per simulated second, share of wall")
        for function, rate in list(prof["project_calls_per_simulated_s"].items())[:8]:
            share = prof["project_total_time_fraction"][function]
            lines.append(f"  {function:60s} {rate:7.0f}/s  {100 * share:5.1f}%")
    lines.append("")
    lines.append("Targets")
    for name, t in report["targets"].items():
        lines.append(f"  {name:48s} {t['value']:9.3f} {t['comparison']} {t['threshold']:<7g} "
                     f"{'met' if t['met'] else 'MISSED'}")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs (about 15 s)")
    parser.add_argument("--out", type=Path, default=RESULTS_DIR / "benchmarks.json",
                        help="JSON output (default: benchmarks/results/benchmarks.json)")
    parser.add_argument("--cases", nargs="+", default=list(bench_realtime.CASES),
                        choices=list(bench_realtime.CASES), help="realtime cases (floor first)")
    parser.add_argument("--no-profile", action="store_true", help="skip the cProfile run")
    parser.add_argument("--no-breakdown", action="store_true",
                        help="skip the per-period cost breakdown (instrumented runs)")
    parser.add_argument("--quiet", action="store_true", help="no per-repetition progress")
    for key in PROFILES["full"]:
        parser.add_argument(f"--{key.replace('_', '-')}", type=float if key == "duration_s" else int,
                            default=None, help=f"override the mode's {key}")
    args = parser.parse_args(argv)
    overrides = {key: getattr(args, key) for key in PROFILES["full"]
                 if getattr(args, key) is not None}
    report = run(quick=args.quick, cases=args.cases, profile=not args.no_profile,
                 breakdown=not args.no_breakdown,
                 progress=None if args.quiet else (lambda text: print(text, flush=True)),
                 **overrides)
    print(format_table(report))
    print(f"wrote {write_json(args.out, report)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
