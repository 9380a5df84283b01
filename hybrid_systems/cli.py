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
import importlib
import sys
import traceback

from hybrid_systems.commands.common import (EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED,
                                            EXIT_OK, EXIT_RUN_FAILED)
from hybrid_systems.errors import HybridSystemsError

__all__ = ["main", "EXIT_OK", "EXIT_INTERNAL", "EXIT_BAD_INPUT", "EXIT_RUN_FAILED",
           "EXIT_INTERRUPTED"]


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


#: Each command's handler: (module of hybrid_systems.commands, function of it).
_COMMANDS = {
    "run": ("run", "cmd_run"),
    "validate": ("scenario", "cmd_validate"),
    "list": ("listing", "cmd_list"),
    "diagram": ("scenario", "cmd_diagram"),
    "analyze": ("analysis", "cmd_analyze"),
    "design": ("analysis", "cmd_design"),
    "identify": ("scenario", "cmd_identify"),
    "build-fmus": ("fmus", "cmd_build_fmus"),
    "sweep": ("sweep", "cmd_sweep"),
    "robustness": ("robustness", "cmd_robustness"),
    "export-ssp": ("fmus", "cmd_export_ssp"),
    "export-controller": ("fmus", "cmd_export_controller"),
    "tune": ("tune", "cmd_tune"),
}


def _handler(command):
    """The handler of ``command``, its module imported now."""
    module, function = _COMMANDS[command]
    # lazy: only this command's module, so `list` loads no Drake (tests/test_cli_imports.py)
    return getattr(importlib.import_module(f"hybrid_systems.commands.{module}"), function)


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        return _handler(args.command)(args)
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
