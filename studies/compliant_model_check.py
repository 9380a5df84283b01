"""The reduced model against Drake with the admittance and impedance laws (out of sample).

Reads a finished sweep of scenarios/sweeps/compliant_model_check.yaml and the model's
predictions written BEFORE the Drake runs
(docs/figures/reduced_model_compliant/<sweep>_predicted_before_drake.csv; they are
recomputed here and compared with the stored ones; ``--predict-only`` writes them), and
prints per point Drake / model:
contact phases, rebound, controlled and impact peak, settling; then the agreement.

    hybrid-sim sweep scenarios/sweeps/compliant_model_check.yaml --sweep compliant_admittance \\
        --workers 1 --out /tmp/compliant_admittance
    PYTHONPATH=$PWD python3 studies/compliant_model_check.py compliant_admittance \\
        --results /tmp/compliant_admittance
"""

import argparse
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = {"compliant_admittance": ROOT / "scenarios" / "sweeps" / "compliant_model_check.yaml",
          "compliant_impedance": ROOT / "scenarios" / "sweeps" / "compliant_model_check.yaml",
          "null_space_posture": ROOT / "scenarios" / "sweeps" / "null_space_model_check.yaml"}
STORED = ROOT / "docs" / "figures" / "reduced_model_compliant"


def predictions(sweep):
    """The model's prediction at every point of ``sweep`` (a DataFrame by point)."""
    import pandas as pd
    from pydrake.common.yaml import yaml_load_typed

    from hybrid_systems.analysis import reduced_model as rm
    from hybrid_systems.analysis import reduced_point as rp
    from hybrid_systems.config import Scenario
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.sweep import load_sweep, resolve_sweep

    resolved = resolve_sweep(load_sweep(SWEEPS[sweep], sweep))
    points = [rp.point_from_resolved(resolve_scenario(
        yaml_load_typed(schema=Scenario, data=p.resolved_text,
                        child_name=resolved.scenario_name), resolved.scenario_dir,
        validate=False)) for p in resolved.points]
    rows = [dict(point=p.index, stiffness_N_per_m=q.stiffness_N_per_m,
                 T_VR_s=float(q.time_constants_s[0]),
                 null_space_gain_per_s=q.null_space_gain_per_s,
                 **{f"predicted_{c}": x[c] for c in rm.PREDICTED_COLUMNS})
            for p, q, x in zip(resolved.points, points, rm.predict(points))]
    return pd.DataFrame(rows)


def compare(runs, predicted):
    """Per-point table and summary of Drake against the model."""
    table = runs.merge(predicted, on="point")
    ok = table[table["status"] == "ok"]
    bounce = (ok["contact_onsets"] > 1) == (ok["predicted_contact_onsets"] > 1)
    both = ok.dropna(subset=["force_settling_time_s", "predicted_force_settling_time_s"])
    rel = (both["predicted_force_settling_time_s"] - both["force_settling_time_s"]).abs() / \
        both["force_settling_time_s"].clip(lower=1e-9)
    peak = ((ok["predicted_controlled_peak_force_N"] - ok["controlled_peak_force_N"]).abs()
            / ok["controlled_peak_force_N"])
    summary = {"points": len(table), "ran_ok": len(ok),
               "bounced_drake": int((ok["contact_onsets"] > 1).sum()),
               "bounced_model": int((ok["predicted_contact_onsets"] > 1).sum()),
               "bounce_agreement": float(bounce.mean()),
               "phase_count_equal": int((ok["contact_onsets"]
                                         == ok["predicted_contact_onsets"]).sum()),
               "settling_within_10_percent": f"{int((rel <= 0.10).sum())} of {len(both)}",
               "controlled_peak_error_median_max": (float(np.median(peak)), float(peak.max())),
               "rebound_error_median_max": (
                   float((ok["predicted_force_rebound_fraction"]
                          - ok["force_rebound_fraction"]).abs().median()),
                   float((ok["predicted_force_rebound_fraction"]
                          - ok["force_rebound_fraction"]).abs().max()))}
    return table, summary


def main(argv=None):
    import pandas as pd

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", choices=["compliant_admittance", "compliant_impedance",
                                          "null_space_posture"])
    parser.add_argument("--results", help="the sweep's results folder")
    parser.add_argument("--predict-only", action="store_true",
                        help="write the predictions (before the Drake runs) and stop")
    args = parser.parse_args(argv)
    predicted = predictions(args.sweep)
    if args.predict_only:
        STORED.mkdir(parents=True, exist_ok=True)
        predicted.to_csv(STORED / f"{args.sweep}_predicted_before_drake.csv", index=False)
        print(predicted.to_string())
        return
    stored = pd.read_csv(STORED / f"{args.sweep}_predicted_before_drake.csv")
    same = np.allclose(stored.select_dtypes("number").to_numpy(dtype=float),
                       predicted[stored.columns].select_dtypes("number").to_numpy(dtype=float),
                       equal_nan=True)
    print(f"predictions equal the ones stored before the Drake runs: {same}")
    runs = pd.read_parquet(Path(args.results) / "runs.parquet")
    table, summary = compare(runs, predicted)
    columns = ["point", "stiffness_N_per_m", "T_VR_s", "null_space_gain_per_s", "status",
               "contact_onsets",
               "predicted_contact_onsets", "force_rebound_fraction",
               "predicted_force_rebound_fraction", "controlled_peak_force_N",
               "predicted_controlled_peak_force_N", "peak_contact_force_N",
               "predicted_peak_contact_force_N", "force_settling_time_s",
               "predicted_force_settling_time_s"]
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(table[columns].round(3).to_string(index=False))
    for key, value in summary.items():
        print(f"{key}: {value}")
    out = STORED / f"{args.sweep}_comparison.csv"
    table[columns].to_csv(out, index=False)
    print(f"table in {out}")


if __name__ == "__main__":
    main()
