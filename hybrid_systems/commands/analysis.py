"""``analyze`` and ``design``: the design models, no simulation (SciPy, and matplotlib
for the maps ``analyze`` draws)."""

import json
from pathlib import Path

from hybrid_systems.commands.common import EXIT_OK
from hybrid_systems.commands.scenario import load_scenario_args
from hybrid_systems.scenario_analysis import analyze_scenario, design_scenario

__all__ = ["cmd_analyze", "cmd_design"]


def cmd_analyze(args):
    scenario, name, scenario_dir = load_scenario_args(args)
    out = Path(args.out) if args.out else Path("results") / f"{name}_analysis"
    # load_scenario_args validated it: analyzed without validating a second time (as `run`).
    report = analyze_scenario(scenario, out_dir=out, scenario_dir=scenario_dir, validate=False)
    if args.json:
        print(json.dumps(report["json"], indent=2))
    else:
        print(report["text"])
        print(f"plots in {out}/")
    return EXIT_OK


def cmd_design(args):
    scenario, name, scenario_dir = load_scenario_args(args)
    out = Path(args.out) if args.out else Path("results") / f"{name}_design"
    # load_scenario_args validated it: designed without validating a second time (as `run`).
    report = design_scenario(scenario, name=name, out_dir=out, scenario_dir=scenario_dir,
                             validate=False)
    if args.json:
        print(json.dumps(report["json"], indent=2))
    else:
        print(report["text"])
        print(f"resolved scenario with the designed gains: {report['resolved_path']}")
    return EXIT_OK
