"""``hybrid-sim tune``: robust gains over an uncertainty box (the reduced model and
SciPy's differential evolution; Drake sweeps to verify), and its text report."""

import dataclasses
import json
from pathlib import Path

from hybrid_systems import tune as tuning
from hybrid_systems.analysis.reduced_model import MODEL_NAME
from hybrid_systems.commands.common import EXIT_OK, writable_folder
from hybrid_systems.commands.scenario import load_scenario_args
from hybrid_systems.errors import ConfigError

__all__ = ["cmd_tune"]


def _tune_margins(args):
    """The TuneBox margin fields the command line sets (the others: TuneBox's defaults)."""
    margins = {}
    if args.timing_margin is not None:
        if args.timing_margin < 0:
            raise ConfigError("must be >= 0", field="--timing-margin", value=args.timing_margin,
                              allowed=">= 0 s (0: off)")
        margins["timing_margin_s"] = args.timing_margin
    if args.force_margin is not None:
        margins["force_margin_N"] = None if args.force_margin < 0 else args.force_margin
    return margins


def cmd_tune(args):
    scenario, name, scenario_dir = load_scenario_args(args)
    out = writable_folder(Path(args.out) if args.out else Path("results") / f"{name}_tune")
    box = tuning.TuneBox(stiffness_N_per_m=tuple(args.stiffness),
                         stiffness_samples=args.stiffness_samples,
                         time_constant_factor=tuple(args.tvr_factor),
                         time_constant_samples=args.tvr_samples,
                         time_constant_ranges_s=_tvr_ranges(args.tvr_ranges),
                         time_constant_corners=args.tvr_corners,
                         speeds_m_per_s=tuple(args.speeds or [scenario.reference.speed_m_per_s]),
                         duration_s=args.duration, **_tune_margins(args))
    model = tuning.BoxModel.build(scenario, name, scenario_dir, box)
    bounds = None
    if args.damping_range is not None:
        low, high = args.damping_range
        if not 0 < low < high:
            raise ConfigError("must be two values 0 < low < high", field="--damping-range",
                              value=list(args.damping_range), allowed="0 < LOW < HIGH, N s/m")
        bounds = {"damping_z": (low, high)}
    result = tuning.tune(model, maxiter=args.maxiter, popsize=args.popsize, seed=args.seed,
                         bounds=bounds)
    comparison = tuning.comparison_table(model, result)
    report = {"model": MODEL_NAME, "box": dataclasses.asdict(box),
              "controller": type(model.scenario.controller).__name__,
              "tuned_gain_names": model.gain_names,
              "tuned": {"damping_z_N_s_per_m": result.damping_z,
                        "position_gain_factor": result.position_gain_factor,
                        "position_gain_per_s": [float(v) for v in result.position_gain_per_s],
                        "velocity_feedback_z": result.velocity_feedback_z,
                        "mass_z_kg": result.mass_z,
                        "null_space_gain_per_s": result.null_space_gain_per_s,
                        "feasible": result.feasible, "evaluations": result.evaluations,
                        "optimizer": result.message},
              "predicted_comparison": comparison, "verification": {}}
    if args.pareto or not result.feasible:
        report["pareto_front"] = tuning.pareto_from_evaluations(model, result.evaluated)
    designs = {"tuned": result.gains}
    if args.verify == "all":
        designs.update({k.split(" ")[0].replace("-", "_"): v for k, v in
                        tuning.reference_designs(model).items()})
    if args.verify != "none":
        for label, gains in designs.items():
            table = tuning.verify(model, gains, out, label=label, workers=args.workers)
            table.to_csv(out / f"verification_{label}.csv", index=False)
            report["verification"][label] = {
                "summary": tuning.verification_summary(table, box.duration_s),
                "table": table.to_dict(orient="records")}
    (out / "tune.json").write_text(json.dumps(report, indent=2, default=float) + "\n")
    if args.json:
        print(json.dumps(report, indent=2, default=float))
        return EXIT_OK
    print(_tune_text(report, box))
    print(f"tuned scenario, sweeps and tables in {out}/")
    return EXIT_OK


def _tvr_ranges(pairs):
    """--tvr-ranges LOW,HIGH ... as ((low, high), ...), or None."""
    if pairs is None:
        return None
    ranges = []
    for i, pair in enumerate(pairs):
        try:
            low, high = (float(v) for v in pair.split(","))
        except ValueError:
            raise ConfigError("expected LOW,HIGH (two numbers, s)", field=f"--tvr-ranges[{i}]",
                              value=pair, allowed="LOW,HIGH with 0 < LOW <= HIGH") from None
        ranges.append((low, high))
    return tuple(ranges)


_INFEASIBLE = ("NO feasible gains found: no gain set in the search range keeps one contact "
               "phase without health failure at every sample; shown, the one with the "
               "fewest violations; the trade-off is the Pareto front below")


def _gains_text(names, gains):
    """One gain set as text, the kind's gains only (``tune.gain_space`` names)."""
    formats = {"damping_z": ("D_z" if "mass_z" not in names else "B_z", "{:.4g} N s/m"),
               "position_gain_factor": ("K_P", "{:.3g} x the scenario's"),
               "velocity_feedback_z": ("P_z", "{:.3g}"), "mass_z": ("M_z", "{:.4g} kg"),
               "null_space_gain_per_s": ("posture gain", "{:.3g} 1/s")}
    return ", ".join(f"{formats[n][0]} = {formats[n][1].format(gains[n])}" for n in names)


def _pareto_text(front, names):
    lines = ["Pareto front (from every gain set evaluated; stiffness range covered with one "
             "contact phase and no health failure, against the worst settling within it):",
             f"  {'range':>7s} {'stiffness (N/m)':>17s} {'worst settling':>15s}  gains"]
    for row in front:
        gains = _gains_text(names, row["gains"])
        lines.append(f"  {row['range_factor']:6.3g}x {row['low_N_per_m']:7.0f}-"
                     f"{row['high_N_per_m']:<7.0f}   {row['worst_settling_within_s']:12.3f} s  "
                     f"{gains}")
    if not front:
        lines.append("  (no evaluated gain set keeps one contact phase at any box stiffness)")
    return lines


def _tune_text(report, box):
    t = report["tuned"]
    if box.time_constant_ranges_s is None:
        tvr = (f"{box.time_constant_samples} T_VR factors {box.time_constant_factor[0]:g}-"
               f"{box.time_constant_factor[1]:g}")
    else:
        tvr = ("T_VR per joint in " + ", ".join(f"[{lo:g}, {hi:g}]"
                                                for lo, hi in box.time_constant_ranges_s)
               + f" s ({box.time_constant_corners} corners + {box.time_constant_samples} "
               "Sobol points)")
    names = report["tuned_gain_names"]
    tuned = {"damping_z": t["damping_z_N_s_per_m"], "mass_z": t["mass_z_kg"],
             "position_gain_factor": t["position_gain_factor"],
             "velocity_feedback_z": t["velocity_feedback_z"],
             "null_space_gain_per_s": t["null_space_gain_per_s"]}
    grid = (f"{box.stiffness_samples} stiffnesses {box.stiffness_N_per_m[0]:g}-"
            f"{box.stiffness_N_per_m[1]:g} N/m x {tvr} x speeds "
            f"{list(box.speeds_m_per_s)}, {box.duration_s:g} s runs, contact-timing margin "
            f"+-{box.timing_margin_s * 1e3:g} ms, lift-off margin "
            + ("off" if box.force_margin_N is None else
               f"+{box.force_margin_N * 1e3:g} mN on the contact threshold, separation one log "
               "period shorter"))
    lines = [f"box grid: {grid}",
             f"controller: {report['controller']}; tuned gains: {_gains_text(names, tuned)}"
             + (f" (K_P = {t['position_gain_per_s'][0]:.4g} 1/s)"
               if "position_gain_factor" in names else "")
             + f" ({'feasible' if t['feasible'] else _INFEASIBLE}; "
             f"{t['evaluations']} evaluations)",
             f"predicted by the {report['model']} (nothing fitted to Drake runs) on the box "
             "grid the optimizer saw (in-sample for the tuned gains; 'bounces' counts the "
             "lift-off margin too; the Drake verification below is the out-of-sample test):",
             f"  {'design':28s} {'bounces':>8s} {'health':>7s} {'unsettled':>9s} "
             f"{'worst settling':>15s}  gains"]
    for label, row in report["predicted_comparison"].items():
        lines.append(f"  {label:28s} {row['not_one_contact_phase']:8d} "
                     f"{row['health_failures']:7d} {row['not_settled']:9d} "
                     f"{row['worst_settling_s']:14.3f}s  {_gains_text(names, row)}")
    if "pareto_front" in report:
        lines += _pareto_text(report["pareto_front"], names)
    for label, v in report["verification"].items():
        s = v["summary"]
        lines.append(f"Drake verification of {label} ({s['points']} points, {s['ran_ok']} ran ok): "
                     f"one contact phase at {s['drake_one_contact_phase']} (model "
                     f"{s['model_one_contact_phase']}), bounce agreement "
                     f"{s['bounce_agreement']:.0%}, worst settling Drake "
                     f"{s['drake_worst_settling_s']:.3f} s / model {s['model_worst_settling_s']:.3f} s "
                     f"(not settled in Drake: {s['drake_not_settled']})")
        lines.append(f"  {'K_e':>7s} {'T_VR':>6s} {'speed':>6s} {'phases D/m':>10s} "
                     f"{'settling D/m (s)':>17s} {'rebound D/m':>12s}")
        for row in v["table"]:
            lines.append(f"  {row['stiffness_N_per_m']:7.0f} {row['T_VR_s']:6.3f} "
                         f"{row['speed_m_per_s']:6.3f} {row['drake_contact_phases']:5d}/"
                         f"{row['model_contact_phases']:<4d} {row['drake_settling_s']:8.3f}/"
                         f"{row['model_settling_s']:<8.3f} {row['drake_rebound']:6.3f}/"
                         f"{row['model_rebound']:<5.3f}")
    return "\n".join(lines)
