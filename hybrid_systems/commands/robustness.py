"""``hybrid-sim robustness``: a finished sweep's outcomes beside the design models'
predictions (the sweep package, the reduced model: SciPy, pandas; matplotlib for
the maps)."""

import json
from pathlib import Path

from hybrid_systems.commands.common import EXIT_OK, writable_folder
from hybrid_systems.robustness import write_robustness_report
from hybrid_systems.sweep import load_sweep, resolve_sweep

__all__ = ["cmd_robustness"]


def cmd_robustness(args):
    spec = load_sweep(args.file, args.sweep)
    resolved = resolve_sweep(spec)
    results = Path(args.results) if args.results else Path("results") / spec.name
    out = writable_folder(Path(args.out) if args.out else results)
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
