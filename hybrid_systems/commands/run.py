"""``hybrid-sim run``: one simulation (the runner: Drake, pandas, tqdm; matplotlib only
when the run draws its plot)."""

import sys
from pathlib import Path

from pydrake.geometry import Meshcat, MeshcatParams

from hybrid_systems.commands.common import EXIT_OK, EXIT_RUN_FAILED, writable_folder
from hybrid_systems.commands.scenario import load_scenario_args
from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.runner import run_scenario

__all__ = ["cmd_run"]


def cmd_run(args):
    scenario, name, scenario_dir = load_scenario_args(args)
    # load_scenario validated it: resolve without validating a second time.
    scenario = resolve_scenario(scenario, scenario_dir, validate=False)
    out = writable_folder(Path(args.out) if args.out else Path("results") / name)
    meshcat = None
    if args.meshcat:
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
