"""The studies of docs/assembly.md, run through the project's own run_scenario.

The sweep engine (hybrid_systems/sweep/, `hybrid-sim sweep`) is not on this
branch yet, so the study points are a plain loop over run_scenario, two worker
processes. Every point is a scenario of scenarios/assembly_peg_in_hole.yaml or
scenarios/assembly_guided_spring_compliance.yaml with a few fields changed
(listed per study below); each run writes its usual out-dir
(signals.csv, metrics.json, ...) and one line of the study's table (CSV).

    PYTHONPATH=$PWD python3 studies/assembly_study.py offset tilt --out /tmp/study
    PYTHONPATH=$PWD python3 studies/assembly_study.py guided --out /tmp/study
    PYTHONPATH=$PWD python3 studies/assembly_study.py report --out /tmp/study  # tables, plots
"""

import argparse
import copy
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
PEG = ROOT / "scenarios" / "assembly_peg_in_hole.yaml"
SPRING = ROOT / "scenarios" / "assembly_guided_spring_compliance.yaml"

#: Controller -> the scenario of assembly_peg_in_hole.yaml that holds its gains
#: (all designed for the 1e5 N/m contact at Ts = 4 ms, ratio 0.3; docs/assembly.md).
CONTROLLERS = {
    "admittance": "assembly_admittance_offset_1mm",
    "impedance": "assembly_impedance_offset_1mm",
    "modified": "assembly_hybrid_offset_1mm",
    "classical": "assembly_classical_offset_1mm",
}
OFFSETS_MM = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5)
TILTS_RAD = (0.01, 0.02, 0.03, 0.05)
CLEARANCES_MM = (0.1, 0.5)
GUIDED = ("fig5_designed", "guided_spring_classical_designed", "guided_spring_admittance_designed",
          "guided_spring_impedance_designed", "fig4_damping_5", "fig3_damping_40",
          "guided_spring_admittance_trial_and_error", "guided_spring_impedance_trial_and_error")


def _points(study):
    if study == "offset":
        for c in CLEARANCES_MM:
            for ctl in CONTROLLERS:
                for dx in OFFSETS_MM:
                    yield dict(study=study, controller=ctl, clearance_mm=c, offset_mm=dx,
                               tilt_rad=0.0)
    elif study == "tilt":
        for c in CLEARANCES_MM:
            for ctl in CONTROLLERS:
                for tilt in TILTS_RAD:
                    yield dict(study=study, controller=ctl, clearance_mm=c, offset_mm=0.0,
                               tilt_rad=tilt)
    elif study == "tilt_rot":
        # The tilt study at 0.1 mm with the tool's rotations about x and y compliant too.
        for ctl in CONTROLLERS:
            for tilt in TILTS_RAD:
                yield dict(study=study, controller=ctl, clearance_mm=0.1, offset_mm=0.0,
                           tilt_rad=tilt, compliant=["x", "y", "rx", "ry"])
    elif study == "hydro":
        # Spot checks of the offset study with hydroelastic contact (clearance 0.1 mm).
        for ctl in CONTROLLERS:
            for dx in (0.0, 1.0, 2.0):
                yield dict(study=study, controller=ctl, clearance_mm=0.1, offset_mm=dx,
                           tilt_rad=0.0, contact_model="hydroelastic")
    elif study == "guided":
        for name in GUIDED:
            yield dict(study=study, scenario=name)


def _scenario(point):
    from hybrid_systems.scenario import load_scenario
    if point["study"] == "guided":
        name = point["scenario"]
        path = SPRING if name.startswith("guided_spring") else ROOT / "scenarios" / f"{name}.yaml"
        return load_scenario(path, name)[0], name
    s = load_scenario(PEG, CONTROLLERS[point["controller"]])[0]
    env, task = s.environment, s.task
    env.clearance_m = 1e-3 * point["clearance_mm"]
    env.lateral_offset_m = [1e-3 * point["offset_mm"], 0.0]
    env.tilt_rad = [0.0, point["tilt_rad"]]
    if "contact_model" in point:
        env.contact_model = point["contact_model"]
    if "compliant" in point:
        task.compliant_directions = list(point["compliant"])
    if point["study"] in ("tilt", "tilt_rot"):
        # Tilt needs depth: a 12 mm hole, 10 mm target (docs/assembly.md section 4).
        env.hole_depth_m = 0.012
        task.target_depth_m = s.assembly_metrics.target_depth_m = 0.010
        s.duration_s = task.time_limit_s = s.assembly_metrics.time_limit_s = 8.0
    # Record every health check instead of stopping at the first violation.
    s.health.stop_on_violation = False
    name = (f"{point['study']}_{point['controller']}_c{point['clearance_mm']}"
            f"_dx{point['offset_mm']}_t{point['tilt_rad']}")
    return s, name


def run_point(args):
    point, out = args
    try:
        return _run_point(point, out)
    except Exception as exc:   # a point that cannot be built is a row, not the end
        return dict(point, status="error", reason=f"{type(exc).__name__}: {exc}")


def _run_point(point, out):
    from hybrid_systems.runner import run_scenario
    scenario, name = _scenario(point)
    scenario_dir = PEG.parent
    result = run_scenario(scenario, name=name, out_dir=Path(out) / name,
                          scenario_dir=scenario_dir, progress=False)
    m = result.metrics
    row = dict(point, name=name, status=m["status"], realtime_rate=m.get("realtime_rate"))
    failed_health = [k for k, v in m.get("health", {}).items() if not v["passed"]]
    row["health_failed"] = ",".join(failed_health)
    if "assembly" in m:
        a = m["assembly"]
        for key in ("success", "reason", "task_phase", "task_jam_reason", "insertion_time_s",
                    "peak_contact_force_N", "rms_contact_force_N", "impact_force_N",
                    "peak_lateral_force_N", "peak_torque_N_m", "jam_time_s", "max_depth_m",
                    "peak_wall_penetration_m", "contact_model", "final_lateral_error_m",
                    "final_depth_m", "depth_reached_time_s", "first_contact_time_s"):
            row[key] = a.get(key)
    else:
        sig = result.signals
        for key in ("peak_contact_force_N", "contact_onsets", "force_rebound_fraction",
                    "force_settling_time_s", "max_position_deviation_m", "final_force_N"):
            row[key] = m.get(key)
        lateral = ((sig["tcp_x_m"] - sig["tcp_x_m"].iloc[0]) ** 2
                   + (sig["tcp_y_m"] - sig["tcp_y_m"].iloc[0]) ** 2) ** 0.5
        row["max_xy_deviation_m"] = float(lateral.max())
        row["designed"] = json.dumps(m.get("designed_B_N_s_per_m") or m.get("designed_D_N_s_per_m"))
    return row


def _cell(row):
    if row.get("status") == "error":
        return "error"
    if bool(row["success"]):
        text = f"ok {row['insertion_time_s']:.2f} s, {row['peak_contact_force_N']:.1f} N"
    else:
        why = row.get("task_jam_reason") if isinstance(row.get("task_jam_reason"), str) else None
        if why is None and isinstance(row.get("reason"), str):
            # The task ended done but the real geometry says otherwise: its first reason.
            why = row["reason"].split(";")[0].split(":")[0].split(" (")[0]
        text = f"**fail** ({why or row['task_phase']}), {row['peak_contact_force_N']:.1f} N"
    if isinstance(row.get("health_failed"), str) and row["health_failed"]:
        text += f" [health: {row['health_failed']}]"
    return text


def report(out, figures):
    """Markdown tables of the studies and the success plots (docs/figures/)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    path = out / "hydro.csv"
    if path.is_file():
        table = pd.read_csv(path)
        print("\nhydroelastic spot checks, clearance 0.1 mm\n")
        print("| controller | offset (mm) | result | impact (N) | peak lateral (N) | realtime rate |")
        print("|---|---|---|---|---|---|")
        for _, r in table.iterrows():
            print(f"| {r['controller']} | {r['offset_mm']:g} | {_cell(r)} | "
                  f"{r['impact_force_N']:.1f} | {r['peak_lateral_force_N']:.2f} | "
                  f"{r['realtime_rate']:.2f} |")
    path = out / "tilt_rot.csv"
    if path.is_file():
        table = pd.read_csv(path)
        table["success"] = table["success"].astype(str) == "True"
        print("\ntilt, clearance 0.1 mm, x, y, rx, ry compliant\n")
        values = sorted(table["tilt_rad"].unique())
        print("| controller | " + " | ".join(f"{v:g}" for v in values) + " |")
        print("|---" * (len(values) + 1) + "|")
        for ctl in CONTROLLERS:
            rows = table[table.controller == ctl].set_index("tilt_rad")
            print(f"| {ctl} | " + " | ".join(_cell(rows.loc[v]) for v in values) + " |")
    for study, axis, label in (("offset", "offset_mm", "lateral offset (mm)"),
                               ("tilt", "tilt_rad", "tilt about y (rad)")):
        path = out / f"{study}.csv"
        if not path.is_file():
            continue
        table = pd.read_csv(path)
        table["success"] = table["success"].astype(str) == "True"
        fig, axes = plt.subplots(1, len(CLEARANCES_MM), figsize=(10, 3.4), sharey=True)
        for ax, c in zip(axes, CLEARANCES_MM):
            sub = table[table.clearance_mm == c]
            print(f"\n{study}, clearance {c} mm\n")
            values = sorted(sub[axis].unique())
            print("| controller | " + " | ".join(f"{v:g}" for v in values) + " |")
            print("|---" * (len(values) + 1) + "|")
            for k, ctl in enumerate(CONTROLLERS):
                rows = sub[sub.controller == ctl].set_index(axis)
                print(f"| {ctl} | " + " | ".join(_cell(rows.loc[v]) for v in values) + " |")
                ax.plot(rows.index, rows["success"].astype(float) + 0.03 * (k - 1.5), "o-",
                        label=ctl)
            ax.set_title(f"clearance {c} mm")
            ax.set_xlabel(label)
            ax.set_yticks([0, 1], ["fail", "success"])
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(Path(figures) / f"assembly_{study}_success.png", dpi=110)
        plt.close(fig)
        # Insertion time and peak lateral force of the successful runs.
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
        for ctl in CONTROLLERS:
            for c, style in zip(CLEARANCES_MM, ("o-", "s--")):
                rows = table[(table.controller == ctl) & (table.clearance_mm == c)]
                ok = rows[rows.success]
                axes[0].plot(ok[axis], ok["insertion_time_s"], style, label=f"{ctl} {c} mm")
                axes[1].plot(rows[axis], rows["peak_lateral_force_N"], style,
                             label=f"{ctl} {c} mm")
        axes[0].set_ylabel("insertion time (s), successful runs")
        axes[1].set_ylabel("peak lateral force, sensor (N)")
        for ax in axes:
            ax.set_xlabel(label)
            ax.grid(True, alpha=0.3)
        axes[1].legend(fontsize=7, ncol=2)
        fig.tight_layout()
        fig.savefig(Path(figures) / f"assembly_{study}_time_force.png", dpi=110)
        plt.close(fig)
    path = out / "guided.csv"
    if path.is_file():
        table = pd.read_csv(path)
        print("\nguided spring\n")
        print("| run | designed gain (N s/m) | peak contact force (N) | contact phases | "
              "rebound | force settling (s) | max x/y deviation (mm) |")
        print("|---|---|---|---|---|---|---|")
        for _, r in table.iterrows():
            print(f"| {r['scenario']} | {r['designed'] if isinstance(r['designed'], str) else '-'}"
                  f" | {r['peak_contact_force_N']:.3f} | {int(r['contact_onsets'])} | "
                  f"{100 * r['force_rebound_fraction']:.0f} % | {r['force_settling_time_s']:.3f} | "
                  f"{1e3 * r['max_xy_deviation_m']:.3f} |")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("studies", nargs="+", choices=["offset", "tilt", "tilt_rot", "guided", "hydro", "report"])
    parser.add_argument("--figures", default=str(ROOT / "docs" / "figures"))
    parser.add_argument("--out", required=True)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for study in args.studies:
        if study == "report":
            report(out, args.figures)
            continue
        points = [(p, str(out)) for p in _points(study)]
        with ProcessPoolExecutor(args.workers) as pool:
            rows = list(pool.map(run_point, points))
        table = pd.DataFrame(rows)
        table.to_csv(out / f"{study}.csv", index=False)
        print(f"{study}: {len(rows)} runs -> {out / f'{study}.csv'}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
