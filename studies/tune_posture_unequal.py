"""Drake check of tuned gains on an unequal-T_VR box, posture gain tuned or as configured.

``hybrid-sim tune`` verifies in Drake only boxes whose scenario has equal T_VR (its
sweep scales one value). This study runs the same check for a scenario with the
studies' unequal spread (schema.common.UNEQUAL_T_VR_SPREAD_S x the box's factors,
given to the sweep as one 7-vector per point) and a posture null space: the tuned
gains of a ``hybrid-sim tune`` run (its tune.json) with the tuned posture gain, and
the same gains with another posture gain (``--posture-gains``), over the tune box's
grid, in Drake and in the reduced model (docs/tune.md, "The null-space posture").

    PYTHONPATH=$PWD nice python3 studies/tune_posture_unequal.py --tune-dir DIR \\
        --posture-gains tuned 1.0 --out DIR/posture_check
"""

import argparse
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The scenario of docs/tune.md's posture run: Fig. 5, the unequal spread, the posture
#: null space 0.3 rad off at joint 3 (as scenarios/sweeps/null_space_model_check.yaml).
SCENARIO_TEXT = (
    "{velocity_loop: !IdealVelocityLoop {time_constants_s: [0.06, 0.047622, 0.037798, 0.03, "
    "0.023811, 0.018899, 0.015]}, gain_design: {damping_ratio: [1.0], domain: discrete, "
    "time_constants_estimate_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]}, "
    "controller: {null_space: !PostureNullSpace {q_rest_rad: [0.3269, -0.5762, -0.6205, "
    "0.7825, -1.7087, 0.552, 1.0802], gain_per_s: 1.0}}}")


def sweep_text(box_model, scenario_file, name):
    """A sweep over the box grid with each point's T_VR as the 7-vector (spread x factor)."""
    import numpy as np

    base_t = np.asarray(box_model.scenario.velocity_loop.time_constants_s, dtype=float)
    ks = sorted({k for k, _, _ in box_model.samples})
    ts = sorted({t for _, t, _ in box_model.samples})
    vectors = [[round(float(v), 9) for v in base_t * t] for t in ts]
    return (f"{name}:\n  base: {{file: {Path(scenario_file).resolve()}, scenario: {name}}}\n"
            f"  factors:\n  - path: velocity_loop.time_constants_s\n    values: {vectors}\n"
            f"  - path: environment.stiffness_N_per_m\n    values: {ks}\n")


def _first(value):
    """The first joint's T_VR of a point (the table stores the vector as text)."""
    if isinstance(value, str):
        value = json.loads(value)
    return float(value[0])


def check(box_model, gains, out_dir, label, workers):
    """Drake and model over the box for one gain set: rows (K_e, factor, phases, settling)."""
    import pandas as pd

    from hybrid_systems import tune as tuning
    from hybrid_systems.scenario import dump_scenario
    from hybrid_systems.sweep import JOURNAL, load_sweep, resolve_sweep, run_sweep

    name = f"posture_{label}"
    scenario_file = out_dir / f"{name}.yaml"
    scenario_file.write_text(dump_scenario(tuning.tuned_scenario(box_model, gains), name))
    sweep_file = out_dir / f"{name}_sweep.yaml"
    sweep_file.write_text(sweep_text(box_model, scenario_file, name))
    resolved = resolve_sweep(load_sweep(sweep_file))
    results = out_dir / name
    run_sweep(resolved, results, workers=workers, progress=False,
              resume=(results / JOURNAL).exists())
    runs = pd.read_parquet(results / "runs.parquet")
    predicted = tuning.box_predictions_for_points(box_model, resolved, gains)
    rows = []
    for _, run in runs.iterrows():
        p = predicted[int(run["point"])]
        rows.append({"stiffness_N_per_m": float(run["environment.stiffness_N_per_m"]),
                     "T_VR_joint1_s": _first(run["velocity_loop.time_constants_s"]),
                     "status": run["status"], "drake_phases": int(run["contact_onsets"]),
                     "model_phases": int(p["contact_onsets"]),
                     "drake_settling_s": run["force_settling_time_s"],
                     "model_settling_s": p["force_settling_time_s"],
                     "drake_rebound": run["force_rebound_fraction"],
                     "model_rebound": p["force_rebound_fraction"]})
    return pd.DataFrame(rows)


def main(argv=None):
    from hybrid_systems import tune as tuning
    from hybrid_systems.scenario import load_scenario

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tune-dir", required=True, help="the hybrid-sim tune --out folder")
    parser.add_argument("--posture-gains", nargs="+", default=["tuned", "1.0"])
    parser.add_argument("--out", required=True)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args(argv)
    report = json.loads((Path(args.tune_dir) / "tune.json").read_text())
    stored = dict(report["box"])
    # A tune.json from before the lift-off margin has no force_margin_N: it was tuned
    # without one, so it is re-evaluated without one.
    stored.setdefault("force_margin_N", None)
    box = tuning.TuneBox(**{k: tuple(v) if isinstance(v, list) else v
                            for k, v in stored.items()})
    scenario, name, folder = load_scenario(ROOT / "scenarios" / "fig5_designed.yaml",
                                           scenario_text=SCENARIO_TEXT)
    model = tuning.BoxModel.build(scenario, name, folder, box)
    t = report["tuned"]
    tuned = {"damping_z": t["damping_z_N_s_per_m"],
             "position_gain_factor": t["position_gain_factor"],
             "velocity_feedback_z": t["velocity_feedback_z"],
             "null_space_gain_per_s": t["null_space_gain_per_s"]}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for value in args.posture_gains:
        gains = dict(tuned)
        if value != "tuned":
            gains["null_space_gain_per_s"] = float(value)
        label = "tuned" if value == "tuned" else f"gain_{value}"
        table = check(model, gains, out, label, args.workers)
        table.to_csv(out / f"{label}.csv", index=False)
        ok = table[table["status"] == "ok"]
        settle = ok["drake_settling_s"].fillna(2 * box.duration_s)
        print(f"posture gain {gains['null_space_gain_per_s']:.3g} 1/s ({label}): Drake one "
              f"contact phase at {int((ok['drake_phases'] == 1).sum())} of {len(table)} "
              f"(model {int((table['model_phases'] == 1).sum())}), bounce agreement "
              f"{((ok['drake_phases'] > 1) == (ok['model_phases'] > 1)).mean():.0%}, worst "
              f"settling Drake {settle.max():.3f} s / model "
              f"{table['model_settling_s'].fillna(2 * box.duration_s).max():.3f} s")
        print(table.round(3).to_string(index=False))


if __name__ == "__main__":
    main()
