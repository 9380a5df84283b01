"""The ``hybrid-sim`` command line.

    hybrid-sim run FILE [--scenario NAME] [--scenario_text YAML] [--out DIR]
                        [--meshcat] [--html]
    hybrid-sim validate FILE [--scenario NAME] [--scenario_text YAML]
    hybrid-sim list FILE
    hybrid-sim diagram FILE [--scenario NAME] [--out-dir DIR]
    hybrid-sim analyze FILE [--scenario NAME] [--json] [--out DIR]
    hybrid-sim design FILE [--scenario NAME] [--json] [--out DIR]
    hybrid-sim identify [--json]
    hybrid-sim robustness FILE [--sweep NAME] [--results DIR] [--out DIR] [--json]
    hybrid-sim tune FILE [--scenario NAME] [--stiffness LO HI] [--tvr-factor LO HI] [--verify ...]
                    [--damping-range LO HI] [--pareto]
    hybrid-sim build-fmus [--force] [--out-dir DIR]
    hybrid-sim export-ssp FILE [--scenario NAME] [--scenario_text YAML] [--out X.ssp]
                          [--fmi-version 2|3] [--no-output-lead]
    hybrid-sim sweep FILE [--sweep NAME] [--workers N] [--dask ADDRESS] [--out DIR]
                          [--resume] [--keep-signals] [--scenario_text YAML] [--dry-run]
                          [--allow-large-sweep] [--points-per-worker N]

Exit codes: 0 success; 2 bad input, every user error (a message names the file,
the field, the value and what is allowed; also an output folder that cannot be
written); 3 a run that failed part-way or failed a health check (its results
are written; for a sweep: some point failed); 130 interrupted (Ctrl-C; a
sweep's table holds what finished); 1 only for a bug of ours ("please
report"). ``--debug`` shows tracebacks.
"""

import argparse
import dataclasses
import json
import sys
import traceback
import warnings
from pathlib import Path

from hybrid_systems.errors import ConfigError, HybridSystemsError
from hybrid_systems.scenario_file import list_scenarios
from hybrid_systems.schema.common import UNEQUAL_T_VR_SPREAD_S

__all__ = ["main"]

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_RUN_FAILED = 0, 1, 2, 3
# 128 + SIGINT, the shell's convention for Ctrl-C.
EXIT_INTERRUPTED = 130


def _add_scenario_args(p, *, text=True):
    p.add_argument("file", help="scenario YAML file")
    p.add_argument("--scenario", default=None,
                   help="scenario name in the file (needed when it holds several)")
    p.add_argument("--allow-unstable-coupling", action="store_true",
                   help="run an FMU environment whose explicit coupling is predicted unstable "
                        "(a warning instead of exit 2; the health checks judge the run)")
    if text:
        p.add_argument("--scenario_text", default=None,
                       help="YAML overrides applied on top of the scenario")


def _parser():
    parser = argparse.ArgumentParser(
        prog="hybrid-sim",
        description="Velocity-based hybrid force/motion control of redundant arms in Drake.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_scenario_commands(sub)
    _add_analysis_commands(sub)
    _add_sweep_commands(sub)
    _add_tune_command(sub)
    _add_fmu_commands(sub)
    return parser


def _add_scenario_commands(sub):
    """run, validate, list, diagram: the commands over a scenario file's runs."""
    p = sub.add_parser("run", help="simulate a scenario and write its results")
    _add_scenario_args(p)
    p.add_argument("--out", default=None, help="output folder (default: results/<scenario>)")
    p.add_argument("--meshcat", action="store_true",
                   help="start a Meshcat viewer bound to localhost and keep it open at the end")
    p.add_argument("--html", action="store_true",
                   help="write a self-contained replay (replay.html) into the output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("validate", help="check a scenario without running it")
    _add_scenario_args(p)

    p = sub.add_parser("list", help="list the scenarios of a file")
    p.add_argument("file")

    p = sub.add_parser("diagram", help="write the built diagram's Graphviz (.dot, and .svg "
                                       "when graphviz is installed)")
    _add_scenario_args(p)
    p.add_argument("--out-dir", default=None, help="folder (default: the current folder)")
    p.add_argument("--all", action="store_true", help="every scenario of the file")


def _add_analysis_commands(sub):
    """analyze, design, identify: the design models, no simulation."""
    p = sub.add_parser("analyze", help="eigenvalues of eq. (8)/(13) and the alpha bounds")
    _add_scenario_args(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--out", default=None, help="folder for the plots (default: results/<scenario>_analysis)")

    p = sub.add_parser("design", help="design D for a target damping ratio")
    _add_scenario_args(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--out", default=None,
                   help="folder for the resolved scenario (default: results/<scenario>_design)")

    p = sub.add_parser("identify", help="identify T_VR of the realistic velocity loop")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--kind", choices=["pi", "ideal"], default="pi")
    p.add_argument("--time-constants-s", default=None,
                   help="design T_VR per joint, s: 7 comma-separated values, or 'unequal' "
                        "for the studies' assumed spread (schema.common.UNEQUAL_T_VR_SPREAD_S); "
                        "default: the schema's 0.03 s on every joint")


def _add_sweep_commands(sub):
    """sweep and robustness: many runs, and their outcomes beside the predictions."""
    p = sub.add_parser("sweep", help="run a sweep of scenario variations (docs/sweeps.md)")
    p.add_argument("file", help="sweep YAML file")
    p.add_argument("--sweep", default=None,
                   help="sweep name in the file (needed when it holds several)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the CPUs available; 0: run the "
                        "points in this process; ignored with --dask)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster: its scheduler address (tcp://host:8786), or "
                        "local:N to start a local cluster of N worker processes")
    p.add_argument("--out", default=None, help="sweep folder (default: results/<sweep>)")
    p.add_argument("--resume", action="store_true",
                   help="skip the points that already have a result in the folder")
    p.add_argument("--keep-signals", action="store_true",
                   help="keep every point's run folder (signals.csv, plot.png, ...) under "
                        "points/NNNN/")
    p.add_argument("--scenario_text", default=None,
                   help="YAML overrides applied to every point (on top of the sweep's "
                        "overrides)")
    p.add_argument("--dry-run", action="store_true",
                   help="count the points, validate them (a sample above the limit of "
                        "--allow-large-sweep), estimate the time from a short run of one "
                        "point, write sweep_resolved.yaml, run nothing")
    p.add_argument("--allow-large-sweep", action="store_true",
                   help="run a sweep of more points than the limit (10,000): a sample is "
                        "validated up front, every other point just before it runs")
    p.add_argument("--points-per-worker", type=int, default=None, metavar="N",
                   help="replace a local worker process by a fresh one after N points, "
                        "which bounds its memory (default: 40; 0: never)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("robustness", help="a finished sweep's outcomes beside the design "
                                          "models' predictions: maps and agreement "
                                          "(docs/robustness.md)")
    p.add_argument("file", help="the sweep file the results came from")
    p.add_argument("--sweep", default=None, help="sweep name in the file")
    p.add_argument("--results", default=None,
                   help="the sweep's results folder (default: results/<sweep>)")
    p.add_argument("--out", default=None, help="folder for the maps (default: the results folder)")
    p.add_argument("--json", action="store_true", help="machine-readable summary")


def _add_tune_command(sub):
    """tune: robust gains over an uncertainty box."""
    p = sub.add_parser("tune", help="robust gains: the controller's D (or B and M), K_P, P "
                                    "and posture gain that keep one contact phase over an "
                                    "uncertainty box with the least worst-case settling "
                                    "(docs/tune.md)")
    _add_scenario_args(p)
    p.add_argument("--stiffness", type=float, nargs=2, default=(250.0, 4000.0),
                   metavar=("LOW", "HIGH"), help="true environment stiffness range, N/m")
    p.add_argument("--stiffness-samples", type=int, default=5)
    p.add_argument("--tvr-factor", type=float, nargs=2, default=(0.5, 2.0),
                   metavar=("LOW", "HIGH"), help="factor on every joint's T_VR")
    p.add_argument("--tvr-samples", type=int, default=3,
                   help="T_VR factors of the common range (ends included), or with "
                        "--tvr-ranges the Sobol points inside the per-joint box")
    p.add_argument("--tvr-ranges", nargs="+", default=None, metavar="LOW,HIGH",
                   help="a true T_VR range per joint, s (one LOW,HIGH pair per joint, in "
                        "joint order): replaces --tvr-factor")
    p.add_argument("--tvr-corners", choices=["diagonal", "all"], default="diagonal",
                   help="per-joint box corners sampled: every joint low / every joint high, "
                        "or all 2^n")
    p.add_argument("--speeds", type=float, nargs="+", default=None,
                   help="approach speeds, m/s (default: the scenario's)")
    p.add_argument("--duration", type=float, default=6.0,
                   help="run length of every box sample, s (long enough to settle)")
    p.add_argument("--timing-margin", type=float, default=None,
                   help="contact-timing margin of the model, s (each sample also evaluated "
                        "with the contact this much earlier and later; 0: off; default "
                        "the model's measured timing error bound, 5e-5; docs/tune.md)")
    p.add_argument("--force-margin", type=float, default=None,
                   help="lift-off margin, N: one contact phase must also hold with the "
                        "contact threshold raised by this and the separation one log "
                        "period shorter (default the model's measured force error bound, "
                        "0.008; negative: off; docs/tune.md)")
    p.add_argument("--maxiter", type=int, default=40,
                   help="differential evolution generations (40 x popsize 15: two seeds "
                        "agree within 9 %% on the Fig. 5 box, 30 x 8 did not; docs/tune.md)")
    p.add_argument("--popsize", type=int, default=15, help="population per tuned gain")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--verify", choices=["none", "tuned", "all"], default="tuned",
                   help="Drake sweeps over the box: none, the tuned gains, or also the "
                        "reference designs")
    p.add_argument("--workers", type=int, default=1, help="worker processes of the sweeps")
    p.add_argument("--damping-range", type=float, nargs=2, default=None, metavar=("LOW", "HIGH"),
                   help="search range of D_z (or B_z), N s/m (default 10 3000)")
    p.add_argument("--pareto", action="store_true",
                   help="print the Pareto front (stiffness range covered against worst "
                        "settling) even when the tuned gains cover the box (it is printed "
                        "whenever they do not)")
    p.add_argument("--out", default=None, help="folder (default: results/<scenario>_tune)")
    p.add_argument("--json", action="store_true", help="machine-readable output")


def _add_fmu_commands(sub):
    """build-fmus, export-ssp, export-controller: the FMUs and what is built from them."""
    p = sub.add_parser("build-fmus", help="build the project's FMUs (default: into the "
                       "per-user cache, where scenarios find them)")
    p.add_argument("--force", action="store_true", help="rebuild even when up to date")
    p.add_argument("--out-dir", default=None, metavar="DIR",
                   help="write the archives to DIR instead of the per-user cache "
                        "(override the cache with $HYBRID_SIM_CACHE_DIR)")

    p = sub.add_parser("export-ssp", help="write the experiment as an SSP package (arm, "
                       "controller, reference and environment FMUs) for libcosim and other "
                       "co-simulation tools")
    _add_scenario_args(p)
    p.add_argument("--out", default=None, metavar="X.ssp",
                   help="the package to write (default: <scenario>.ssp)")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="FMI version of the FMUs (default 2; the environment is the "
                        "scenario's own FMU)")
    p.add_argument("--no-output-lead", action="store_true",
                   help="the arm FMU's outputs at the end of each step (default: one step "
                        "ahead, which gives a Jacobi master the Drake loop's timing; "
                        "docs/fmus.md)")

    p = sub.add_parser("export-controller", help="write the scenario's hybrid controller as "
                       "FMI 2.0 and 3.0 FMUs with a vendor README (docs/vendors.md)")
    _add_scenario_args(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), action="append", default=None,
                   help="FMI version to write (repeatable; default: both)")


def _load(args):
    # lazy: validation loads pydrake; keeps it out of importing cli
    from hybrid_systems.validation import CouplingWarning
    # lazy: scenario loads pydrake; keeps it out of importing cli
    from hybrid_systems.scenario import load_scenario
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CouplingWarning)
        scenario, name, scenario_dir = load_scenario(
            args.file, args.scenario, scenario_text=getattr(args, "scenario_text", None),
            allow_unstable_coupling=getattr(args, "allow_unstable_coupling", False))
    for item in caught:
        print(f"warning: {item.message}", file=sys.stderr)
    return scenario, name, scenario_dir


class OutputFolderError(HybridSystemsError, PermissionError):
    """The output folder cannot be created or written."""


def _writable_folder(path):
    """Creates ``path`` and checks that files can be written into it (exit 2 if not)."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".hybrid_sim_write_check"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OutputFolderError(f"cannot write results into {path}: "
                                f"{exc.strerror or exc}; choose another folder with --out") from exc
    return path


def _cmd_run(args):
    # lazy: resolve loads pydrake; keeps it out of importing cli
    from hybrid_systems.resolve import resolve_scenario
    # lazy: runner loads pandas, pydrake; keeps it out of importing cli
    from hybrid_systems.runner import run_scenario
    scenario, name, scenario_dir = _load(args)
    # load_scenario validated it: resolve without validating a second time.
    scenario = resolve_scenario(scenario, scenario_dir, validate=False)
    out = _writable_folder(Path(args.out) if args.out else Path("results") / name)
    meshcat = None
    if args.meshcat:
        # lazy: pydrake.geometry is heavy; loaded only when this runs
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(host="localhost"))
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    result = run_scenario(scenario, name=name, out_dir=out, scenario_dir=scenario_dir,
                          meshcat=meshcat, html=args.html, progress=not args.no_progress,
                          debug=args.debug)
    m = result.metrics
    keys = ["status", "switch_time_s", "peak_force_N", "peak_contact_force_N", "contact_onsets",
            "force_settling_time_s", "final_force_N", "max_position_deviation_m",
            "realtime_rate"]
    print(f"{name}: " + ", ".join(f"{k}={_fmt(m.get(k))}" for k in keys))
    if not result.ok:
        print(f"run stopped early: {m.get('reason')}", file=sys.stderr)
    print(f"results in {out}/ (signals.csv, metrics.json, scenario_resolved.yaml, plot.png"
          f"{', replay.html' if args.html else ''})")
    if meshcat is not None:
        input("Meshcat is open; press Enter to quit.") if sys.stdin.isatty() else None
    return EXIT_OK if result.ok else EXIT_RUN_FAILED


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _cmd_validate(args):
    _, name, _ = _load(args)
    print(f"{args.file} [{name}]: valid")
    return EXIT_OK


def _cmd_list(args):
    for name, desc in list_scenarios(args.file):
        print(f"{name}\t{desc}")
    return EXIT_OK


def _cmd_diagram(args):
    # lazy: diagrams loads pydrake; keeps it out of importing cli
    from hybrid_systems.diagrams import write_diagram
    # lazy: scenario loads pydrake; keeps it out of importing cli
    from hybrid_systems.scenario import load_scenario
    names = [n for n, _ in list_scenarios(args.file)] if args.all else [args.scenario]
    for requested in names:
        scenario, name, scenario_dir = load_scenario(args.file, requested,
                                                     scenario_text=args.scenario_text)
        for p in write_diagram(scenario, name=name, scenario_dir=scenario_dir,
                               out_dir=args.out_dir):
            print(p)
    return EXIT_OK


def _cmd_analyze(args):
    # lazy: scenario_analysis loads pydrake, scipy.linalg; keeps it out of importing cli
    from hybrid_systems.scenario_analysis import analyze_scenario
    scenario, name, scenario_dir = _load(args)
    out = Path(args.out) if args.out else Path("results") / f"{name}_analysis"
    # _load validated it: analyzed without validating a second time (as `run`).
    report = analyze_scenario(scenario, out_dir=out, scenario_dir=scenario_dir, validate=False)
    if args.json:
        print(json.dumps(report["json"], indent=2))
    else:
        print(report["text"])
        print(f"plots in {out}/")
    return EXIT_OK


def _cmd_design(args):
    # lazy: scenario_analysis loads pydrake, scipy.linalg; keeps it out of importing cli
    from hybrid_systems.scenario_analysis import design_scenario
    scenario, name, scenario_dir = _load(args)
    out = Path(args.out) if args.out else Path("results") / f"{name}_design"
    # _load validated it: designed without validating a second time (as `run`).
    report = design_scenario(scenario, name=name, out_dir=out, scenario_dir=scenario_dir,
                             validate=False)
    if args.json:
        print(json.dumps(report["json"], indent=2))
    else:
        print(report["text"])
        print(f"resolved scenario with the designed gains: {report['resolved_path']}")
    return EXIT_OK


def _cmd_identify(args):
    # lazy: config loads pydrake; keeps it out of importing cli
    from hybrid_systems.config import IdealVelocityLoop, PiVelocityLoop
    # lazy: velocity_loop loads pydrake; keeps it out of importing cli
    from hybrid_systems.velocity_loop import identify_velocity_loop
    config = PiVelocityLoop() if args.kind == "pi" else IdealVelocityLoop()
    if args.time_constants_s is not None:
        config.time_constants_s = _parse_time_constants(args.time_constants_s)
    result = identify_velocity_loop(config=config)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(result.to_table())
    return EXIT_OK


def _parse_time_constants(text):
    """``--time-constants-s``: 'unequal' or comma-separated seconds, all > 0."""
    if text.strip() == "unequal":
        return list(UNEQUAL_T_VR_SPREAD_S)
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError("expected comma-separated numbers or 'unequal'",
                          field="--time-constants-s", value=text,
                          allowed="7 values > 0 (s), or unequal") from None
    if len(values) != 7 or not all(v > 0 and v < float("inf") for v in values):
        raise ConfigError("expected 7 time constants > 0, one per joint",
                          field="--time-constants-s", value=text,
                          allowed="7 values > 0 (s), or unequal")
    return values


def _cmd_sweep(args):
    # lazy: sweep loads pandas, pydrake, tqdm; keeps it out of importing cli
    from hybrid_systems.sweep import POINTS_PER_WORKER, load_sweep, resolve_sweep, run_sweep
    spec = load_sweep(args.file, args.sweep)
    resolved = resolve_sweep(spec, scenario_text=args.scenario_text,
                             allow_large=args.allow_large_sweep or args.dry_run,
                             progress=not args.no_progress)
    out = Path(args.out) if args.out else Path("results") / spec.name
    existed = out.exists()
    _writable_folder(out)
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
    # lazy: sweep loads pandas, pydrake, tqdm; keeps it out of importing cli
    from hybrid_systems.sweep import LOCK
    if {p.name for p in out.iterdir()} <= {LOCK}:
        (out / LOCK).unlink(missing_ok=True)
        out.rmdir()


def _dry_run(args, resolved, out):
    # lazy: sweep loads pandas, pydrake, tqdm; keeps it out of importing cli
    from hybrid_systems.sweep import (MAX_POINTS, default_workers, estimate_point_time,
                                      folder_lock, write_resolved)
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


def _cmd_robustness(args):
    # lazy: robustness loads pandas; keeps it out of importing cli
    from hybrid_systems.robustness import write_robustness_report
    # lazy: sweep loads pandas, pydrake, tqdm; keeps it out of importing cli
    from hybrid_systems.sweep import load_sweep, resolve_sweep
    spec = load_sweep(args.file, args.sweep)
    resolved = resolve_sweep(spec)
    results = Path(args.results) if args.results else Path("results") / spec.name
    out = _writable_folder(Path(args.out) if args.out else results)
    summary = write_robustness_report(resolved, results, out)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{spec.name}: {summary['points_ran_ok']} of {summary['points']} points ran ok "
              f"({summary['points_failed']} failed); bounced in simulation: "
              f"{summary['simulated_bounce']}, predicted: {summary['predicted_bounce']}; "
              f"prediction (unstable sampled loop) and simulation agree at "
              f"{summary['agreement_fraction']:.1%}")
        reduced = summary["reduced_model"]
        bounce = reduced["bounce"]
        settle = reduced["force_settling_time_s"]
        print(f"  the a-priori prediction is the {summary['a_priori_model']}: out of sample")
        provenance = ("nothing fitted; in-sample: its contact and sample-timing fixes were "
                      "found on this sweep" if reduced.get("in_sample")
                      else "nothing fitted: out of sample")
        print(f"  {reduced['model']} ({provenance}): predicted "
              f"{bounce['predicted_bounce']} bounces, agreement {bounce['agreement_fraction']:.1%}; "
              f"settling within 10 % at "
              f"{(settle.get('within_10_percent') or 0.0):.0%} of the {settle['points']} points "
              f"where both settle; failed runs predicted as health failures: "
              f"{reduced['health']['failed_runs_predicted']} of {reduced['health']['failed_runs']}")
        print(f"maps and table in {out}/ (robustness_maps.png, robustness.csv, robustness.json)")
    return EXIT_OK


def _tune_margins(args):
    """The TuneBox margin fields the command line sets (the others: TuneBox's defaults)."""
    margins = {}
    if args.timing_margin is not None:
        if args.timing_margin < 0:
            raise ConfigError("must be >= 0", field="--timing-margin", value=args.timing_margin,
                              allowed=">= 0 s (0: off)")
        margins["timing_margin_s"] = args.timing_margin
    if args.force_margin is not None:
        margins["force_margin_N"] = None if args.force_margin < 0 else args.force_margin
    return margins


def _cmd_tune(args):
    # lazy: tune loads pydrake; keeps it out of importing cli
    from hybrid_systems import tune as tuning
    # lazy: analysis.reduced_model loads pydrake; keeps it out of importing cli
    from hybrid_systems.analysis.reduced_model import MODEL_NAME
    scenario, name, scenario_dir = _load(args)
    out = _writable_folder(Path(args.out) if args.out else Path("results") / f"{name}_tune")
    box = tuning.TuneBox(stiffness_N_per_m=tuple(args.stiffness),
                         stiffness_samples=args.stiffness_samples,
                         time_constant_factor=tuple(args.tvr_factor),
                         time_constant_samples=args.tvr_samples,
                         time_constant_ranges_s=_tvr_ranges(args.tvr_ranges),
                         time_constant_corners=args.tvr_corners,
                         speeds_m_per_s=tuple(args.speeds or [scenario.reference.speed_m_per_s]),
                         duration_s=args.duration, **_tune_margins(args))
    model = tuning.BoxModel.build(scenario, name, scenario_dir, box)
    bounds = None
    if args.damping_range is not None:
        low, high = args.damping_range
        if not 0 < low < high:
            raise ConfigError("must be two values 0 < low < high", field="--damping-range",
                              value=list(args.damping_range), allowed="0 < LOW < HIGH, N s/m")
        bounds = {"damping_z": (low, high)}
    result = tuning.tune(model, maxiter=args.maxiter, popsize=args.popsize, seed=args.seed,
                         bounds=bounds)
    comparison = tuning.comparison_table(model, result)
    report = {"model": MODEL_NAME, "box": dataclasses.asdict(box),
              "controller": type(model.scenario.controller).__name__,
              "tuned_gain_names": model.gain_names,
              "tuned": {"damping_z_N_s_per_m": result.damping_z,
                        "position_gain_factor": result.position_gain_factor,
                        "position_gain_per_s": [float(v) for v in result.position_gain_per_s],
                        "velocity_feedback_z": result.velocity_feedback_z,
                        "mass_z_kg": result.mass_z,
                        "null_space_gain_per_s": result.null_space_gain_per_s,
                        "feasible": result.feasible, "evaluations": result.evaluations,
                        "optimizer": result.message},
              "predicted_comparison": comparison, "verification": {}}
    if args.pareto or not result.feasible:
        report["pareto_front"] = tuning.pareto_from_evaluations(model, result.evaluated)
    designs = {"tuned": result.gains}
    if args.verify == "all":
        designs.update({k.split(" ")[0].replace("-", "_"): v for k, v in
                        tuning.reference_designs(model).items()})
    if args.verify != "none":
        for label, gains in designs.items():
            table = tuning.verify(model, gains, out, label=label, workers=args.workers)
            table.to_csv(out / f"verification_{label}.csv", index=False)
            report["verification"][label] = {
                "summary": tuning.verification_summary(table, box.duration_s),
                "table": table.to_dict(orient="records")}
    (out / "tune.json").write_text(json.dumps(report, indent=2, default=float) + "\n")
    if args.json:
        print(json.dumps(report, indent=2, default=float))
        return EXIT_OK
    print(_tune_text(report, box))
    print(f"tuned scenario, sweeps and tables in {out}/")
    return EXIT_OK


def _tvr_ranges(pairs):
    """--tvr-ranges LOW,HIGH ... as ((low, high), ...), or None."""
    if pairs is None:
        return None
    ranges = []
    for i, pair in enumerate(pairs):
        try:
            low, high = (float(v) for v in pair.split(","))
        except ValueError:
            raise ConfigError("expected LOW,HIGH (two numbers, s)", field=f"--tvr-ranges[{i}]",
                              value=pair, allowed="LOW,HIGH with 0 < LOW <= HIGH") from None
        ranges.append((low, high))
    return tuple(ranges)


_INFEASIBLE = ("NO feasible gains found: no gain set in the search range keeps one contact "
               "phase without health failure at every sample; shown, the one with the "
               "fewest violations; the trade-off is the Pareto front below")


def _gains_text(names, gains):
    """One gain set as text, the kind's gains only (``tune.gain_space`` names)."""
    formats = {"damping_z": ("D_z" if "mass_z" not in names else "B_z", "{:.4g} N s/m"),
               "position_gain_factor": ("K_P", "{:.3g} x the scenario's"),
               "velocity_feedback_z": ("P_z", "{:.3g}"), "mass_z": ("M_z", "{:.4g} kg"),
               "null_space_gain_per_s": ("posture gain", "{:.3g} 1/s")}
    return ", ".join(f"{formats[n][0]} = {formats[n][1].format(gains[n])}" for n in names)


def _pareto_text(front, names):
    lines = ["Pareto front (from every gain set evaluated; stiffness range covered with one "
             "contact phase and no health failure, against the worst settling within it):",
             f"  {'range':>7s} {'stiffness (N/m)':>17s} {'worst settling':>15s}  gains"]
    for row in front:
        gains = _gains_text(names, row["gains"])
        lines.append(f"  {row['range_factor']:6.3g}x {row['low_N_per_m']:7.0f}-"
                     f"{row['high_N_per_m']:<7.0f}   {row['worst_settling_within_s']:12.3f} s  "
                     f"{gains}")
    if not front:
        lines.append("  (no evaluated gain set keeps one contact phase at any box stiffness)")
    return lines


def _tune_text(report, box):
    t = report["tuned"]
    if box.time_constant_ranges_s is None:
        tvr = (f"{box.time_constant_samples} T_VR factors {box.time_constant_factor[0]:g}-"
               f"{box.time_constant_factor[1]:g}")
    else:
        tvr = ("T_VR per joint in " + ", ".join(f"[{lo:g}, {hi:g}]"
                                                for lo, hi in box.time_constant_ranges_s)
               + f" s ({box.time_constant_corners} corners + {box.time_constant_samples} "
               "Sobol points)")
    names = report["tuned_gain_names"]
    tuned = {"damping_z": t["damping_z_N_s_per_m"], "mass_z": t["mass_z_kg"],
             "position_gain_factor": t["position_gain_factor"],
             "velocity_feedback_z": t["velocity_feedback_z"],
             "null_space_gain_per_s": t["null_space_gain_per_s"]}
    grid = (f"{box.stiffness_samples} stiffnesses {box.stiffness_N_per_m[0]:g}-"
            f"{box.stiffness_N_per_m[1]:g} N/m x {tvr} x speeds "
            f"{list(box.speeds_m_per_s)}, {box.duration_s:g} s runs, contact-timing margin "
            f"+-{box.timing_margin_s * 1e3:g} ms, lift-off margin "
            + ("off" if box.force_margin_N is None else
               f"+{box.force_margin_N * 1e3:g} mN on the contact threshold, separation one log "
               "period shorter"))
    lines = [f"box grid: {grid}",
             f"controller: {report['controller']}; tuned gains: {_gains_text(names, tuned)}"
             + (f" (K_P = {t['position_gain_per_s'][0]:.4g} 1/s)"
               if "position_gain_factor" in names else "")
             + f" ({'feasible' if t['feasible'] else _INFEASIBLE}; "
             f"{t['evaluations']} evaluations)",
             f"predicted by the {report['model']} (nothing fitted to Drake runs) on the box "
             "grid the optimizer saw (in-sample for the tuned gains; 'bounces' counts the "
             "lift-off margin too; the Drake verification below is the out-of-sample test):",
             f"  {'design':28s} {'bounces':>8s} {'health':>7s} {'unsettled':>9s} "
             f"{'worst settling':>15s}  gains"]
    for label, row in report["predicted_comparison"].items():
        lines.append(f"  {label:28s} {row['not_one_contact_phase']:8d} "
                     f"{row['health_failures']:7d} {row['not_settled']:9d} "
                     f"{row['worst_settling_s']:14.3f}s  {_gains_text(names, row)}")
    if "pareto_front" in report:
        lines += _pareto_text(report["pareto_front"], names)
    for label, v in report["verification"].items():
        s = v["summary"]
        lines.append(f"Drake verification of {label} ({s['points']} points, {s['ran_ok']} ran ok): "
                     f"one contact phase at {s['drake_one_contact_phase']} (model "
                     f"{s['model_one_contact_phase']}), bounce agreement "
                     f"{s['bounce_agreement']:.0%}, worst settling Drake "
                     f"{s['drake_worst_settling_s']:.3f} s / model {s['model_worst_settling_s']:.3f} s "
                     f"(not settled in Drake: {s['drake_not_settled']})")
        lines.append(f"  {'K_e':>7s} {'T_VR':>6s} {'speed':>6s} {'phases D/m':>10s} "
                     f"{'settling D/m (s)':>17s} {'rebound D/m':>12s}")
        for row in v["table"]:
            lines.append(f"  {row['stiffness_N_per_m']:7.0f} {row['T_VR_s']:6.3f} "
                         f"{row['speed_m_per_s']:6.3f} {row['drake_contact_phases']:5d}/"
                         f"{row['model_contact_phases']:<4d} {row['drake_settling_s']:8.3f}/"
                         f"{row['model_settling_s']:<8.3f} {row['drake_rebound']:6.3f}/"
                         f"{row['model_rebound']:<5.3f}")
    return "\n".join(lines)


def _cmd_build_fmus(args):
    # lazy: fmu_build loads pydrake; keeps it out of importing cli
    from hybrid_systems.fmu_build import build_fmus
    for path in build_fmus(out_dir=args.out_dir, force=args.force):
        print(path)
    return EXIT_OK


def _cmd_export_ssp(args):
    # lazy: ssp loads pydrake; keeps it out of importing cli
    from hybrid_systems.ssp import ssp_system, write_ssp
    scenario, name, scenario_dir = _load(args)
    system = ssp_system(scenario, scenario_dir, fmi_version=args.fmi_version, name=name,
                        output_lead=not args.no_output_lead)
    out = Path(args.out) if args.out is not None else Path(f"{name}.ssp")
    _writable_folder(out.resolve().parent)
    path = write_ssp(system, out)
    print(f"{name}: {path} ({len(system.components)} FMUs, {len(system.connections)} "
          f"connections, {system.duration_s:g} s at a {system.base_step_s:g} s base step)")
    return EXIT_OK


def _cmd_export_controller(args):
    # lazy: controller_export loads pydrake; keeps it out of importing cli
    from hybrid_systems.controller_export import export_controller
    # lazy: resolve loads pydrake; keeps it out of importing cli
    from hybrid_systems.resolve import resolve_scenario
    scenario, name, scenario_dir = _load(args)
    resolved = resolve_scenario(scenario, scenario_dir, validate=False)
    out = _writable_folder(Path(args.out))
    result = export_controller(resolved, name=name, out_dir=out,
                               fmi_versions=tuple(args.fmi_version or (2, 3)))
    for path in result.fmus:
        print(path)
    print(result.readme)
    return EXIT_OK


_COMMANDS = {
    "run": _cmd_run, "validate": _cmd_validate, "list": _cmd_list, "diagram": _cmd_diagram,
    "analyze": _cmd_analyze, "design": _cmd_design, "identify": _cmd_identify,
    "build-fmus": _cmd_build_fmus, "sweep": _cmd_sweep, "robustness": _cmd_robustness,
    "export-ssp": _cmd_export_ssp,
    "export-controller": _cmd_export_controller,
    "tune": _cmd_tune,
}


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except HybridSystemsError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # a bug of ours: short message unless --debug
        if args.debug:
            traceback.print_exc()
        print(f"internal error (a bug in hybrid-sim, please report it with the scenario and "
              f"the output of --debug): {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
