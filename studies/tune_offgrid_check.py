"""Drake check of the tuned Fig. 5 gains between the tune grid's points (docs/tune.md).

The tune grid is 5 stiffnesses x 3 T_VR factors; this checks the tuned gains
(``--tuned``, a scenario file ``hybrid-sim tune`` wrote: its D_z, K_P and P_z; default
docs/figures/tune/fig5_margin/tune_tuned.yaml; without it the first session's gains of
docs/figures/tune/fig5/) at 4 stiffnesses between them (354, 707,
1414, 2828 N/m) x 4 T_VR factors (0.5, 0.71, 1.41, 2): 16 points the optimizer never
evaluated, in Drake and in the reduced model.

    PYTHONPATH=$PWD nice python3 studies/tune_offgrid_check.py \
        --tuned docs/figures/tune/fig5_margin/tune_tuned.yaml --out /tmp/tune_offgrid
"""

import argparse
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TUNED = {"damping_z": 149.67241019670183, "position_gain_per_s": 3.063464829783745,
         "velocity_feedback_z": 0.7041938473006574}


def main(argv=None):
    from hybrid_systems import tune as tuning
    from hybrid_systems.scenario import load_scenario

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="/tmp/tune_offgrid")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--tuned", default=None,
                        help="scenario file written by hybrid-sim tune (default: the first "
                             "session's gains)")
    args = parser.parse_args(argv)
    tuned = dict(TUNED)
    if args.tuned is not None:
        ctl = load_scenario(args.tuned)[0].controller
        tuned = {"damping_z": float(ctl.damping_N_s_per_m[2]),
                 "position_gain_per_s": float(ctl.position_gain_per_s[0]),
                 "velocity_feedback_z": float(ctl.velocity_feedback_linear[2])}

    @dataclass
    class OffGrid(tuning.TuneBox):
        def grid(self, base_time_constants_s=None):
            return [(k, (t,), 0.03) for t in (0.5, 2 ** -0.5, 2 ** 0.5, 2.0)
                    for k in (250 * 2 ** 0.5, 500 * 2 ** 0.5, 1000 * 2 ** 0.5, 2000 * 2 ** 0.5)]

    scenario, name, folder = load_scenario(ROOT / "scenarios" / "fig5_designed.yaml")
    model = tuning.BoxModel.build(scenario, name, folder, OffGrid(duration_s=6.0))
    gains = (tuned["damping_z"], tuned["position_gain_per_s"] / model.nominal_position_gain_per_s[0],
             tuned["velocity_feedback_z"])
    table = tuning.verify(model, gains, args.out, label="tuned_offgrid", workers=args.workers)
    table.to_csv(Path(args.out) / "verification_tuned_offgrid.csv", index=False)
    print(tuning.verification_summary(table, 6.0))
    print(table.to_string())


if __name__ == "__main__":
    main()
