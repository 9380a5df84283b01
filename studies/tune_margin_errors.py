"""The reduced model's measured errors on the shipped robustness sweeps, for tune's margin.

``hybrid-sim tune`` keeps one contact phase by the reduced model's verdict; at the
edge of the safe gains a model error decides it (docs/tune.md, "The safety
margin"). This study measures, on the stored Drake runs of the shipped sweeps
(docs/figures/robustness/<sweep>/robustness.csv) at points that are NOT the tune
box's grid points, the two errors that move the lift-off verdict:

- the contact force after the impact: |rebound_N Drake - rebound_N model| at the
  points that keep one contact phase in both (the regime the tuned gains live in);
- the contact instant: the model's impact peak with its contact moved by s
  (plate surface moved by speed x s) against Drake's, at the points whose
  contact-force peak is the impact (the 4 ms log sample in a 3 ms pulse: a shift
  of a fraction of a millisecond changes it);

and scores the margin verdict that tune uses (contact threshold raised by the
force margin, separation shortened by one log period) against Drake's verdict on
every point: a missed bounce there is a failure of the margin, a false alarm is
its cost.

    PYTHONPATH=$PWD nice python3 studies/tune_margin_errors.py \
        --out docs/figures/tune/margin_errors
"""

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd

from hybrid_systems import tune
from hybrid_systems.analysis import reduced_model, reduced_point
from hybrid_systems.robustness import _resolved_points
from hybrid_systems.sweep.points import resolve_sweep
from hybrid_systems.sweep.spec import load_sweep

SWEEP_FILE = Path("scenarios/sweeps/robustness.yaml")
STORED = Path("docs/figures/robustness")
#: Sweeps defined after the model's fixes, predictions committed before their Drake runs.
OUT_OF_SAMPLE = ("robustness_plate", "robustness_d20_speed")
IN_SAMPLE_FOR_FIXES = ("robustness_discrete", "robustness_continuous", "robustness_d40",
                       "robustness_d5", "robustness_speed_period", "robustness_panda",
                       "robustness_unequal")
#: The sweeps whose gains are the tune's reference designs on the Fig. 5 rig: their
#: points on the tune box's grid are left out (they are the box's own points).
SAME_GAINS_AS_TUNE_BOX = ("robustness_discrete", "robustness_continuous")
BOX_STIFFNESS = (250.0, 500.0, 1000.0, 2000.0, 4000.0)
BOX_T_VR = (0.015, 0.03, 0.06)
SHIFTS_MS = (0.05, 0.1, 0.25, 0.5, 1.0)


def _on_box(row):
    k = float(row["environment.stiffness_N_per_m"])
    t = tune._vector(row["velocity_loop.time_constants_s"])
    return (any(abs(k - b) < 1e-6 * b for b in BOX_STIFFNESS)
            and np.allclose(t, t[0]) and any(abs(t[0] - b) < 1e-6 for b in BOX_T_VR)
            and abs(float(row.get("reference.speed_m_per_s", 0.03)) - 0.03) < 1e-9)


def _simulate(points):
    """reduced_model.predict with signals (overflow of diverging points marked, not raised)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return reduced_model.predict(points, keep_signals=True)


def sweep_table(name):
    spec = load_sweep(SWEEP_FILE, name)
    resolved = dict(_resolved_points(resolve_sweep(spec)))
    runs = pd.read_csv(STORED / name / "robustness.csv")
    runs = runs[runs["status"] == "ok"].reset_index(drop=True)
    points = [reduced_point.point_from_resolved(resolved[int(i)]) for i in runs["point"]]
    nominal = _simulate(points)
    rows = []
    for run, p, r in zip(runs.to_dict("records"), points, nominal):
        margin_onsets = tune.margin_contact_onsets(r["signals"], log_period_s=p.log_period_s)
        # Each half of the margin alone: the force margin with the metric's separation,
        # and the separation one log period shorter at the metric's threshold.
        force_only = tune.margin_contact_onsets(r["signals"], log_period_s=0.0)
        separation_only = tune.margin_contact_onsets(r["signals"], log_period_s=p.log_period_s,
                                                     force_margin_N=0.0)
        rows.append({
            "sweep": name, "point": int(run["point"]),
            "out_of_sample": name in OUT_OF_SAMPLE,
            "on_tune_box": name in SAME_GAINS_AS_TUNE_BOX and _on_box(run),
            "drake_contact_phases": int(run["contact_onsets"]),
            "model_contact_phases": int(r["contact_onsets"]),
            "model_margin_contact_phases": int(margin_onsets),
            "model_force_margin_only_phases": int(force_only),
            "model_separation_margin_only_phases": int(separation_only),
            "drake_rebound_N": float(run["force_rebound_N"]),
            "model_rebound_N": float(r["force_rebound_N"]),
            "drake_peak_contact_N": float(run["peak_contact_force_N"]),
            "drake_controlled_peak_N": float(run["controlled_peak_force_N"]),
            "model_peak_contact_N": float(r["peak_contact_force_N"]),
            "speed_m_per_s": float(p.speed_m_per_s)})
    table = pd.DataFrame(rows)
    impact = (table["drake_peak_contact_N"] > 1.05 * table["drake_controlled_peak_N"]).to_numpy()
    for shift in SHIFTS_MS:
        peaks = {}
        for sign in (-1.0, 1.0):
            moved = [dataclasses.replace(p, gap_m=p.gap_m + sign * shift * 1e-3 * p.speed_m_per_s)
                     for p, hit in zip(points, impact) if hit]
            peaks[sign] = [r["peak_contact_force_N"] for r in reduced_model.predict(moved)]
        column = np.full(len(table), np.nan)
        if impact.any():
            drake = table["drake_peak_contact_N"].to_numpy()[impact]
            column[impact] = np.minimum(np.abs(np.asarray(peaks[-1.0]) - drake),
                                        np.abs(np.asarray(peaks[1.0]) - drake)) / drake
        table[f"peak_error_shift_{shift}ms"] = column
    table["impact_dominated"] = impact
    return table


def summarize(table):
    table = table[~table["on_tune_box"]]
    lines = []
    one = (table["drake_contact_phases"] == 1) & (table["model_contact_phases"] == 1)
    err = (table["drake_rebound_N"] - table["model_rebound_N"]).abs()
    impact_err = ((table["drake_peak_contact_N"] - table["model_peak_contact_N"]).abs()
                  / table["drake_peak_contact_N"])
    summary = {}
    for label, mask in (("out of sample (plate, d20_speed)", table["out_of_sample"]),
                        ("in-sample for the model's fixes, off the tune box",
                         ~table["out_of_sample"]),
                        ("all, off the tune box", table["out_of_sample"] | True)):
        m1 = mask & one
        imp = mask & table["impact_dominated"]
        drake_bounce = table["drake_contact_phases"] > 1
        missed = mask & drake_bounce & (table["model_contact_phases"] == 1)
        missed_margin = mask & drake_bounce & (table["model_margin_contact_phases"] == 1)
        false_margin = mask & ~drake_bounce & (table["model_margin_contact_phases"] > 1)
        false_nominal = mask & ~drake_bounce & (table["model_contact_phases"] > 1)
        false_force = mask & ~drake_bounce & (table["model_force_margin_only_phases"] > 1)
        false_separation = mask & ~drake_bounce & (table["model_separation_margin_only_phases"] > 1)
        missed_force = mask & drake_bounce & (table["model_force_margin_only_phases"] == 1)
        missed_separation = mask & drake_bounce & (table["model_separation_margin_only_phases"] == 1)
        row = {"points": int(mask.sum()), "one_phase_in_both": int(m1.sum()),
               "rebound_N_error_median": float(err[m1].median()),
               "rebound_N_error_p95": float(err[m1].quantile(0.95)),
               "rebound_N_error_max": float(err[m1].max()),
               "impact_points": int(imp.sum()),
               "impact_peak_error_max": float(impact_err[imp].max()),
               "impact_peak_error_median": float(impact_err[imp].median()),
               "drake_bounces": int((mask & drake_bounce).sum()),
               "bounces_missed_nominal": int(missed.sum()),
               "bounces_missed_with_margin": int(missed_margin.sum()),
               "false_alarms_nominal": int(false_nominal.sum()),
               "false_alarms_with_margin": int(false_margin.sum()),
               "false_alarms_force_margin_only": int(false_force.sum()),
               "false_alarms_separation_margin_only": int(false_separation.sum()),
               "bounces_missed_force_margin_only": int(missed_force.sum()),
               "bounces_missed_separation_margin_only": int(missed_separation.sum())}
        for shift in SHIFTS_MS:
            col = table[f"peak_error_shift_{shift}ms"]
            row[f"impact_peak_error_median_shift_{shift}ms"] = float(col[imp].median())
        summary[label] = row
        lines.append(f"{label}: {json.dumps(row, indent=1)}")
    return summary, "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweeps", nargs="*", default=list(IN_SAMPLE_FOR_FIXES + OUT_OF_SAMPLE))
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    table = pd.concat([sweep_table(name) for name in args.sweeps], ignore_index=True)
    table.to_csv(args.out / "margin_errors.csv", index=False)
    summary, text = summarize(table)
    (args.out / "margin_errors.json").write_text(json.dumps(summary, indent=1))
    per_sweep = table[~table["on_tune_box"]].groupby("sweep").apply(
        lambda t: pd.Series({
            "points": len(t),
            "missed_nominal": int(((t.drake_contact_phases > 1)
                                   & (t.model_contact_phases == 1)).sum()),
            "missed_margin": int(((t.drake_contact_phases > 1)
                                  & (t.model_margin_contact_phases == 1)).sum()),
            "false_margin": int(((t.drake_contact_phases == 1)
                                 & (t.model_margin_contact_phases > 1)).sum())}))
    text += "\n" + per_sweep.to_string()
    (args.out / "output.txt").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
