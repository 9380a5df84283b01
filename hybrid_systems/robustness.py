"""Robustness maps: a finished sweep's simulated outcomes beside the design models' predictions.

For each point of a sweep (re-resolved from the sweep file, so the exact
scenario each worker ran), ``analysis.robustness.predict_force_loop``
evaluates the 1-D and the full sampled force loop at the plant's TRUE
values with the gains actually used. The table joins that with the run's
metrics from ``runs.parquet``; the maps draw, over two varied axes, the
simulated contact phases, force rebound, settling time against f_d and peak
force, with the predicted stability boundary (spectral radius 1) and the
points where prediction and simulation disagree on "bounces or not".

Two predictors, both evaluated at the TRUE plant values (docs/robustness.md):

- the a-priori criterion: the sampled linear loop is unstable (spectral
  radius >= 1), ``predicted_predicted_bounce``;
- the reduced hybrid model (``analysis.reduced_model``): the switched,
  sampled, unilateral loop simulated, scored by ``metrics.compute_metrics``;
  its columns are ``predicted_reduced_*`` (contact phases, rebound, peaks,
  settling, health). It has no parameter read off any sweep; its form
  (contact onset, sample timing, second-order kinematics) was found on the
  sweeps of ``reduced_model.DEVELOPED_ON_SWEEPS``, so its figures are
  in-sample there and out of sample on every other sweep.

Definitions:
- simulated bounce: more than one contact phase (``contact_onsets > 1``);
- a point whose run failed (health, error) counts as a bounce in neither
  column and is listed apart: it is not a data point (the reduced model's
  predicted health failure is scored against these separately).
"""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from pydrake.common.yaml import yaml_load_typed

from hybrid_systems.analysis import reduced_model, reduced_point
from hybrid_systems.analysis.reduced_model import DEVELOPED_ON_SWEEPS, MODEL_NAME
from hybrid_systems.analysis.robustness import predict_force_loop
from hybrid_systems.config import Scenario
from hybrid_systems.errors import ConfigError
from hybrid_systems.resolve import resolve_scenario

__all__ = ["prediction_table", "robustness_table", "agreement", "reduced_model_validation",
           "plot_maps", "write_robustness_report", "REDUCED_BOUNCE", "A_PRIORI_BOUNCE"]

#: Prediction columns of the two predictors' "bounces" verdicts.
A_PRIORI_BOUNCE = "predicted_predicted_bounce"
REDUCED_BOUNCE = "predicted_reduced_bounce"

#: Simulated-outcome columns drawn on the maps, with their labels.
MAP_METRICS = (
    ("contact_onsets", "contact phases"),
    ("force_rebound_fraction", "force rebound after the peak"),
    ("force_settling_time_s", "force settling against f_d (s)"),
    ("peak_contact_force_N", "peak contact force (N)"),
)


def _resolved_points(resolved_sweep):
    for point in resolved_sweep.points:
        scenario = yaml_load_typed(schema=Scenario, data=point.resolved_text,
                                   child_name=resolved_sweep.scenario_name)
        yield point.index, resolve_scenario(scenario, resolved_sweep.scenario_dir,
                                            validate=False)


def reduced_predictions(resolved_list):
    """``predicted_reduced_*`` columns of the reduced hybrid model for ResolvedScenarios."""
    points = [reduced_point.point_from_resolved(r) for r in resolved_list]
    rows = []
    for result in reduced_model.predict(points):
        row = {f"predicted_reduced_{k}": result[k] for k in reduced_model.PREDICTED_COLUMNS}
        row["predicted_reduced_max_tcp_speed_m_per_s"] = result["predicted_max_tcp_speed_m_per_s"]
        row["predicted_reduced_health_failure"] = result["predicted_health_failure"]
        row[REDUCED_BOUNCE] = bool(result["contact_onsets"] > 1)
        rows.append(row)
    return rows


def prediction_table(resolved_sweep) -> pd.DataFrame:
    """One row per point: its number (``point``) and both predictors' ``predicted_*`` columns."""
    indices, resolved_list, rows = [], [], []
    for index, resolved in _resolved_points(resolved_sweep):
        try:
            p = predict_force_loop(resolved).to_dict()
        except ConfigError as exc:
            # The a-priori model is the hybrid laws' sampled loop: a compliant
            # sweep has no such prediction to set the report's maps against.
            raise ConfigError(
                f"the robustness report sets the runs against the a-priori sampled loop of the "
                f"hybrid laws, which does not cover this sweep ({exc}); for an admittance or "
                f"impedance sweep compare the reduced model with the runs by "
                f"studies/compliant_model_check.py", field="controller",
                value=type(resolved.scenario.controller).__name__,
                allowed=["ModifiedHybridController", "ClassicalHybridController",
                         "DecoupledHybridController"]) from exc
        p.pop("one_d_poles_z")
        indices.append(index)
        resolved_list.append(resolved)
        rows.append({"point": index, **{f"predicted_{k}": v for k, v in p.items()}})
    for row, reduced in zip(rows, reduced_predictions(resolved_list)):
        row.update(reduced)
    return pd.DataFrame(rows)


def _stored_runs(results_dir):
    """The runs of a sweep: ``runs.parquet``, or the run columns of a stored robustness.csv."""
    results_dir = Path(results_dir)
    parquet = results_dir / "runs.parquet"
    if parquet.is_file():
        return pd.read_parquet(parquet)
    stored = results_dir / "robustness.csv"
    if stored.is_file():
        runs = pd.read_csv(stored)
        return runs[[c for c in runs.columns if not c.startswith("predicted_")]]
    raise ConfigError("no sweep results here (run the sweep first): neither runs.parquet nor "
                      "a stored robustness.csv", field="results", value=str(results_dir))


def robustness_table(resolved_sweep, results_dir) -> pd.DataFrame:
    """The sweep's runs (``runs.parquet`` or a stored robustness.csv) joined with
    :func:`prediction_table` on ``point``."""
    runs = _stored_runs(results_dir)
    return runs.merge(prediction_table(resolved_sweep), on="point", how="left")


def agreement(table: pd.DataFrame, predicted: str = A_PRIORI_BOUNCE) -> dict:
    """Fraction of the points that ran where prediction and simulation agree on bouncing.

    ``predicted``: the prediction column (default: the sampled loop is
    unstable; ``REDUCED_BOUNCE``: the reduced hybrid model's contact phases).
    """
    ok = table[table["status"] == "ok"]
    simulated = ok["contact_onsets"] > 1
    predicted = ok[predicted].astype(bool)
    agree = simulated == predicted
    disagree = ok[~agree]
    return {
        "points": int(len(table)),
        "points_ran_ok": int(len(ok)),
        "points_failed": int((table["status"] != "ok").sum()),
        "failed_reasons": sorted(set(table.loc[table["status"] != "ok", "reason"].astype(str))),
        "simulated_bounce": int(simulated.sum()),
        "predicted_bounce": int(predicted.sum()),
        "agreement_fraction": float(agree.mean()) if len(ok) else math.nan,
        "bounce_not_predicted": disagree[simulated[~agree]]["point"].tolist(),
        "predicted_not_simulated": disagree[~simulated[~agree]]["point"].tolist(),
    }


def _errors(simulated, predicted, *, relative):
    both = np.isfinite(simulated) & np.isfinite(predicted)
    if relative:
        both &= np.abs(simulated) > 0
    if not both.any():
        return {"points": 0}
    error = predicted[both] - simulated[both]
    if relative:
        error = error / np.abs(simulated[both])
    magnitude = np.abs(error)
    return {"points": int(both.sum()), "median_abs": float(np.median(magnitude)),
            "max_abs": float(np.max(magnitude)), "within_10_percent": float(np.mean(
                magnitude <= 0.10)) if relative else None}


def _column(frame, name):
    return pd.to_numeric(frame[name], errors="coerce").to_numpy(dtype=float)


def reduced_model_validation(table: pd.DataFrame) -> dict:
    """The reduced hybrid model scored against a sweep's Drake runs (JSON-ready).

    Bounce agreement (:func:`agreement`), the errors in rebound (absolute,
    fraction of the peak), controlled and overall peak force and settling
    time (relative, where both are defined; settling: where both settle),
    the points where one settles and the other not, and the failed runs the
    model predicts as health failures. Nothing of the model was read off
    these runs; ``in_sample`` is set by :func:`write_robustness_report` from the
    sweep's name (``reduced_model.DEVELOPED_ON_SWEEPS``).
    """
    ok = table[table["status"] == "ok"]
    failed = table[table["status"] != "ok"]
    summary = {"model": MODEL_NAME, "in_sample": False,
               "bounce": agreement(table, predicted=REDUCED_BOUNCE)}
    for metric, relative in (("force_rebound_fraction", False),
                             ("controlled_peak_force_N", True),
                             ("peak_contact_force_N", True),
                             ("force_settling_time_s", True)):
        summary[metric] = _errors(_column(ok, metric), _column(ok, f"predicted_reduced_{metric}"),
                                  relative=relative)
    settled = np.isfinite(_column(ok, "force_settling_time_s"))
    predicted_settled = np.isfinite(_column(ok, "predicted_reduced_force_settling_time_s"))
    summary["settles_in_one_only"] = ok.loc[settled != predicted_settled, "point"].tolist()
    health = ok["predicted_reduced_health_failure"].astype(bool)
    summary["health"] = {
        "failed_runs": int(len(failed)),
        "failed_runs_predicted": int(failed["predicted_reduced_health_failure"].astype(bool).sum()),
        "ok_runs_predicted_to_fail": ok.loc[health, "point"].tolist()}
    disagree = ok[(ok["contact_onsets"] > 1) != ok[REDUCED_BOUNCE].astype(bool)]
    summary["disagreements"] = [
        {"point": int(r["point"]), "simulated_contact_onsets": int(r["contact_onsets"]),
         "predicted_contact_onsets": int(r["predicted_reduced_contact_onsets"]),
         "simulated_rebound": float(r["force_rebound_fraction"]),
         "predicted_rebound": float(r["predicted_reduced_force_rebound_fraction"])}
        for _, r in disagree.iterrows()]
    return summary


def _grid(table, x, y, column):
    xs = np.sort(table[x].unique())
    ys = np.sort(table[y].unique())
    Z = np.full((len(ys), len(xs)), np.nan)
    for _, row in table.iterrows():
        value = row.get(column)
        if row["status"] == "ok" and value is not None and np.isfinite(value):
            Z[np.searchsorted(ys, row[y]), np.searchsorted(xs, row[x])] = float(value)
    return xs, ys, Z


def plot_maps(table: pd.DataFrame, *, x: str, y: str, out_png, title: str,
              x_label=None, y_label=None):
    """Four maps over (x, y): the MAP_METRICS, with the predicted boundary and disagreements."""
    # lazy: matplotlib takes ~0.3 s to import; only a map that is drawn needs it (no pyplot:
    # a Figure of its own renders with Agg and holds no global state)
    from matplotlib import figure, ticker

    fig = figure.Figure(figsize=(11, 8.5), constrained_layout=True)
    axes = fig.subplots(2, 2)
    xs, ys, rho = _grid(table, x, y, "predicted_full_loop_spectral_radius")
    _, _, reduced = _grid(table.assign(_b=table[REDUCED_BOUNCE].astype(float)), x, y, "_b")
    failed = table[table["status"] != "ok"]
    ok = table[table["status"] == "ok"]
    wrong = ok[(ok["contact_onsets"] > 1) != ok[REDUCED_BOUNCE].astype(bool)]
    for ax, (column, label) in zip(axes.flat, MAP_METRICS):
        _, _, Z = _grid(table, x, y, column)
        mesh = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=label)
        if np.isfinite(rho).any() and np.nanmin(rho) < 1.0 < np.nanmax(rho):
            ax.contour(xs, ys, rho, levels=[1.0], colors="red", linewidths=2)
        ax.plot([], [], color="red", lw=2, label="predicted |z|max = 1")
        if np.isfinite(reduced).any() and np.nanmin(reduced) < 0.5 < np.nanmax(reduced):
            ax.contour(xs, ys, reduced, levels=[0.5], colors="white", linestyles="--",
                       linewidths=1.5)
        ax.plot([], [], color="white", ls="--", lw=1.5,
                label="reduced model: bounce boundary")
        if len(wrong):
            ax.scatter(wrong[x], wrong[y], marker="x", color="white", s=60,
                       label="reduced model disagrees")
        if len(failed):
            ax.scatter(failed[x], failed[y], marker="s", facecolors="none", edgecolors="red",
                       s=70, label="run failed (health)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(ticker.NullFormatter())
        ax.yaxis.set_minor_formatter(ticker.NullFormatter())
        ax.set_xticks(xs[::2], [f"{v:.3g}" for v in xs[::2]])
        ax.set_yticks(ys[::2], [f"{v:.3g}" for v in ys[::2]])
        ax.set_facecolor("#cccccc")
        ax.set_xlabel(x_label or x)
        ax.set_ylabel(y_label or y)
        ax.set_title(label)
        ax.legend(loc="lower left", fontsize=7, facecolor="#999999")
    fig.suptitle(title)
    fig.savefig(out_png, dpi=110)
    return Path(out_png)


#: Short axis labels of the varied columns the robustness sweeps use.
AXIS_LABELS = {
    "environment.stiffness_N_per_m / gain_design.stiffness_estimate_N_per_m":
        "true K_e / estimated K_e",
    "velocity_loop.time_constants_s / gain_design.time_constants_estimate_s":
        "true T_VR / estimated T_VR",
    "environment.stiffness_N_per_m": "true K_e (N/m)",
    "velocity_loop.time_constants_s": "true T_VR (s)",
    "controller.period_s": "sample period Ts (s)",
    "reference.speed_m_per_s": "approach speed (m/s)",
}


def _numeric(table, column):
    return pd.api.types.is_numeric_dtype(table[column])


def _categories(table, resolved_sweep):
    """Varied columns that are not numbers (e.g. gain_design.domain): one map each."""
    return [c for c in resolved_sweep.value_columns
            if c in table and not _numeric(table, c) and table[c].nunique() > 1]


def _axes_of(table, resolved_sweep):
    ratios = [c for c in resolved_sweep.value_columns if " / " in c]
    if len(ratios) >= 2:
        return ratios[0], ratios[1]
    columns = [c for c in resolved_sweep.value_columns
               if c in table and _numeric(table, c) and table[c].nunique() > 1]
    if len(columns) < 2:
        raise ConfigError("a map needs two varied axes", field="sweep",
                          value=list(resolved_sweep.value_columns))
    return columns[0], columns[1]


def write_robustness_report(resolved_sweep, results_dir, out_dir=None) -> dict:
    """robustness.csv, robustness.json (agreement) and robustness_maps.png; returns the summary."""
    table = robustness_table(resolved_sweep, results_dir)
    out_dir = Path(out_dir) if out_dir is not None else Path(results_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    table.to_csv(out_dir / "robustness.csv", index=False)
    summary = agreement(table)
    summary["a_priori_model"] = ("sampled linear loop at the contact posture "
                                 "(analysis.full_loop), unstable = bounce; no fitted parameter")
    summary["reduced_model"] = reduced_model_validation(table)
    summary["reduced_model"]["in_sample"] = resolved_sweep.spec.name in DEVELOPED_ON_SWEEPS
    x, y = _axes_of(table, resolved_sweep)
    summary["axes"] = [x, y]
    categories = _categories(table, resolved_sweep)
    groups = table.groupby(categories) if categories else [((), table)]
    summary["maps"] = []
    for key, part in groups:
        key = key if isinstance(key, tuple) else (key,)
        suffix = "".join(f"_{value}" for value in key)
        png = out_dir / f"robustness_maps{suffix}.png"
        where = ", ".join(f"{c} = {v}" for c, v in zip(categories, key))
        plot_maps(part, x=x, y=y, out_png=png,
                  title=f"{resolved_sweep.spec.name}{': ' + where if where else ''}: simulated "
                        f"outcome; |z|max = 1 (red), reduced model (white)",
                  x_label=AXIS_LABELS.get(x), y_label=AXIS_LABELS.get(y))
        summary["maps"].append(png.name)
    (out_dir / "robustness.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
