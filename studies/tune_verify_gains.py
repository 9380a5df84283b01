"""Drake verification over the Fig. 5 tune box of gains a ``hybrid-sim tune --verify none`` run chose.

``hybrid-sim tune`` re-runs its optimizer before it verifies; this verifies the
gains stored in a tune.json (its ``tuned`` entry) over the same box grid (5
stiffnesses 250-4000 N/m x T_VR 0.5x-2x, 6 s runs), with ``tune.verify``: the
table of Drake against the reduced model (docs/tune.md).

    PYTHONPATH=$PWD nice python3 studies/tune_verify_gains.py \\
        /tmp/seed0/tune.json /tmp/v_seed0 /tmp/seed1/tune.json /tmp/v_seed1
"""

import argparse
import json
from pathlib import Path

COLUMNS = ["stiffness_N_per_m", "T_VR_s", "drake_status", "drake_contact_phases",
           "model_contact_phases", "drake_settling_s", "model_settling_s", "drake_rebound",
           "model_rebound"]


def main(argv=None):
    from hybrid_systems import tune
    from hybrid_systems.scenario import load_scenario

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pairs", nargs="+", metavar="TUNE_JSON OUT_DIR")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if len(args.pairs) % 2:
        parser.error("give TUNE_JSON OUT_DIR pairs")
    scenario, name, folder = load_scenario(Path(__file__).resolve().parents[1]
                                           / "scenarios" / "fig5_designed.yaml")
    model = tune.BoxModel.build(scenario, name, folder, tune.TuneBox(duration_s=6.0))
    for source, out in zip(args.pairs[::2], args.pairs[1::2]):
        tuned = json.loads(Path(source).read_text())["tuned"]
        gains = {"damping_z": tuned["damping_z_N_s_per_m"],
                 "position_gain_factor": tuned["position_gain_factor"],
                 "velocity_feedback_z": tuned["velocity_feedback_z"]}
        table = tune.verify(model, gains, out, label="tuned", workers=args.workers)
        table.to_csv(Path(out) / "verification_tuned.csv", index=False)
        print(source, gains, tune.verification_summary(table, 6.0), flush=True)
        print(table[COLUMNS].to_string(), flush=True)


if __name__ == "__main__":
    main()
