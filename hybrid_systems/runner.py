"""Runs a scenario and writes its results: signals, metrics, resolved scenario, plot.

Output directory contents:
- ``signals.csv``: one row per logging sample (columns in docs/results.md);
- ``metrics.json``: ``status`` ('ok' or 'failed' with ``reason``) and the
  metrics of ``hybrid_systems.metrics.METRIC_DOCS``;
- ``scenario_resolved.yaml``: the whole scenario with defaults and designed
  gains filled in, loadable again with ``--scenario <name>``;
- ``plot.png``: TCP position and force over time, references dashed;
- ``replay.html`` with ``html=True``: a self-contained replay that opens from
  disk, written without any server (docs/replay.md).

A run that fails part-way still writes everything it has, with
``status: failed`` and the reason.
"""

import json
import math
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from hybrid_systems.assembly_metrics import assembly_metrics, bore_geometry, hole_tip_columns
from hybrid_systems.config import DIRECTION_NAMES, AssemblyMetricsConfig
from hybrid_systems.health import HealthCheckFailed, HealthMonitor
from hybrid_systems.metrics import compute_metrics
from hybrid_systems.parts import kind_of
from hybrid_systems.control.assembly_task import JAM_REASONS, PHASE_NAMES
from hybrid_systems.errors import ConfigError, HybridSystemsError
from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.scenario import dump_scenario
from hybrid_systems.station import MakeHybridStation, set_station_arm_state
from hybrid_systems.replay_html import station_environment_boxes, write_replay_html
from hybrid_systems.environments.peg_in_hole import PEG_TIP_FRAME_NAME

__all__ = ["RunResult", "run_scenario", "signals_frame", "assembly_run_metrics"]


@dataclass
class RunResult:
    """Where a run's results are and what they say."""

    out_dir: Path
    signals: pd.DataFrame
    metrics: dict
    station: object = None

    @property
    def ok(self):
        return self.metrics.get("status") == "ok"


def _log_table(station, context):
    """Columns of every logger, cut to the samples all loggers share."""
    columns = {}
    times = None
    for name, (sink, names) in station.loggers.items():
        log = sink.FindLog(context)
        t = log.sample_times()
        data = log.data()
        if times is None or t.size < times.size:
            times = t
        columns[name] = (t, data, names)
    if times is None:
        return pd.DataFrame({"time_s": []})
    count = times.size
    table = {"time_s": times[:count]}
    for name, (t, data, names) in columns.items():
        for row, col in enumerate(names):
            table[col] = data[row, :count]
    return pd.DataFrame(table)


def signals_frame(station, context):
    """The signals DataFrame of a run (logged data plus TCP positions from FK)."""
    raw = _log_table(station, context)
    plant = station.plant
    instance = station.robot_instance
    n = plant.num_positions(instance)
    frames = [plant.GetFrameByName(station.scenario.controller.tcp_frame, instance)]
    if station.scenario.task is not None:
        frames.append(plant.GetFrameByName(PEG_TIP_FRAME_NAME))
    q_cols = [f"q_{i}" for i in range(n)]
    # One forward-kinematics pass over the logged postures for every frame
    # the table needs (TCP; the peg tip of an assembly).
    frame_positions = np.zeros((len(frames), len(raw), 3))
    if len(raw) and all(c in raw for c in q_cols):
        plant_context = plant.CreateDefaultContext()
        world = plant.world_frame()
        q_all = raw[q_cols].to_numpy()
        for k in range(len(raw)):
            plant.SetPositions(plant_context, instance, q_all[k])
            for j, frame in enumerate(frames):
                frame_positions[j, k] = plant.CalcRelativeTransform(
                    plant_context, world, frame).translation()
    positions = frame_positions[0]
    order = ["time_s"] + q_cols + [f"qdot_{i}" for i in range(n)] + [
        f"qdot_cmd_{i}" for i in range(n)]
    out = pd.DataFrame({c: raw[c] for c in order if c in raw})
    for i, axis in enumerate("xyz"):
        out[f"tcp_{axis}_m"] = positions[:, i]
    reference = station.systems.get("reference")
    refs = np.full((len(raw), 3), np.nan)
    if reference is not None and len(raw):
        refs = np.array([reference.position_at(t)[0] for t in raw["time_s"].to_numpy()])
    elif "task_ref_x_m" in raw:
        # With a task: the sequencer's logged X_WT_desired.
        refs = raw[["task_ref_x_m", "task_ref_y_m", "task_ref_z_m"]].to_numpy()
    for i, axis in enumerate("xyz"):
        out[f"tcp_ref_{axis}_m"] = refs[:, i]
    for axis in "xyz":
        out[f"force_{axis}_N"] = raw.get(f"force_{axis}_N", 0.0)
    for axis in "xyz":
        out[f"torque_{axis}_N_m"] = raw.get(f"torque_{axis}_N_m", 0.0)
    # f_d in z while z is force-controlled (the mode held by the switch).
    switch = station.scenario.contact_switch
    task = station.scenario.task
    desired_z = (switch.desired_force[switch.directions.index("z")]
                 if "z" in switch.directions else 0.0)
    switch_system = station.systems.get("contact_switch")
    mode_col = (f"selection_{DIRECTION_NAMES[switch_system.first_switched_index]}"
                if switch_system is not None else None)
    if task is not None:
        # The sequencer presses with -insertion_force_N while z is force-controlled.
        desired_z, mode_col = -float(task.insertion_force_N), "selection_z"
    mode = raw[mode_col].to_numpy() if mode_col in raw else np.zeros(len(raw))
    out["force_ref_z_N"] = np.where(mode > 0.5, desired_z, 0.0)
    for axis in "xyz":
        col = f"contact_force_{axis}_N"
        out[col] = raw[col] if col in raw else 0.0
    out["mode"] = mode
    if task is not None:
        _add_assembly_columns(out, raw, station, frame_positions[1])
    return out


def _add_assembly_columns(out, raw, station, tip_positions):
    """Assembly scenarios only: the logged task phase, the peg tip's depth below
    the NOMINAL entrance (the task's own measure; ``tip_positions`` from the
    table's forward-kinematics pass), the tip in the REAL hole frame H (what the
    verdict is judged on: ``hole_tip_x_m``, ``hole_tip_y_m``, ``hole_tip_depth_m``)
    and the peg's penetration into the fixture."""
    env = station.systems["environment"]
    z_entrance = float(env.X_WN.translation()[2])
    out["task_state"] = raw["task_state"].to_numpy() if "task_state" in raw else np.nan
    out["insertion_depth_m"] = z_entrance - tip_positions[:, 2]
    tip_in_hole = env.X_WH.inverse().multiply(tip_positions.T).T if len(out) else np.zeros((0, 3))
    for col, values in hole_tip_columns(tip_in_hole).items():
        out[col] = values
    for col in ("peg_wall_penetration_m", "peg_max_penetration_m"):
        out[col] = raw[col].to_numpy() if col in raw else np.nan


def assembly_run_metrics(signals, station, context):
    """The assembly metrics of a run with a task (docs/assembly.md section 3),
    the task's own final phase and jam reason, and the contact model used."""
    scenario = station.scenario
    task = scenario.task
    config = scenario.assembly_metrics or AssemblyMetricsConfig(
        target_depth_m=task.target_depth_m, time_limit_s=task.time_limit_s,
        max_force_N=task.max_force_N)
    result = assembly_metrics(signals, config, bore=bore_geometry(scenario.environment))
    state = station.systems["task"].task_state(context)
    result["task_phase"] = PHASE_NAMES[state.phase]
    result["task_jam_reason"] = JAM_REASONS[state.jam_reason] or None
    result["contact_model"] = scenario.environment.contact_model
    result["peak_wall_penetration_m"] = (float(np.nanmax(signals["peg_wall_penetration_m"]))
                                         if np.any(np.isfinite(signals["peg_wall_penetration_m"]))
                                         else None)
    result["controller"] = type(scenario.controller).__name__
    return result


def _switched_axis(scenario):
    for d in scenario.contact_switch.directions:
        if d in ("x", "y", "z"):
            return d
    return "z"


def _write_json(path, data):
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, (np.floating,)):
            return clean(float(v))
        if isinstance(v, (np.integer,)):
            return int(v)
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v
    Path(path).write_text(json.dumps(clean(data), indent=2, sort_keys=False) + "\n")


def plot_run(*args, **kwargs):
    """:func:`hybrid_systems.plotting.plot_run`, imported when a run draws its plot."""
    # lazy: matplotlib costs ~0.3-1 s of import that sweep points (no plot) skip.
    from hybrid_systems import plotting
    return plotting.plot_run(*args, **kwargs)


class ScenarioBuildError(ConfigError):
    """Drake refused to build a validated scenario (a user error: exit 2)."""


def build_station(resolution, *, meshcat=None):
    """MakeHybridStation, with Drake's own build errors reported as input errors.

    Validation catches what it knows; whatever Drake still refuses while the
    diagram is built (a geometry it cannot make, a value outside what a
    system accepts) comes from the scenario's values, so it is reported as
    a ScenarioBuildError naming Drake's message, not as an internal error.
    """
    try:
        return MakeHybridStation(resolution, meshcat=meshcat)
    except HybridSystemsError:
        raise
    except (RuntimeError, ValueError) as exc:
        raise ScenarioBuildError(f"Drake could not build the scenario: {exc}",
                                 field="scenario") from exc


def run_scenario(scenario, *, name: str, out_dir, scenario_dir=None, meshcat=None,
                 html: bool = False, progress: bool = True, debug: bool = False,
                 plot: bool = True, write_signals: bool = True) -> RunResult:
    """Builds, simulates and writes the results of one scenario.

    ``scenario``: a Scenario (resolved here, relative paths from
    ``scenario_dir``) or a ResolvedScenario. Returns a RunResult; never
    raises for a failure of the simulation itself (it is recorded in
    metrics.json), but does raise for a scenario that cannot be built (a
    ConfigError / ScenarioError, reported by the CLI). ``plot=False`` and
    ``write_signals=False`` skip plot.png and signals.csv (sweeps: the
    signals stay in the returned RunResult).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    # Resolved once (defaults, K_P, designed D, FMU path); the station and
    # everything below read this, nothing is derived again.
    resolution = resolve_scenario(scenario, scenario_dir)
    (out_dir / "scenario_resolved.yaml").write_text(dump_scenario(resolution.scenario, name))
    station = build_station(resolution, meshcat=meshcat)
    resolved = resolution.scenario
    context, status, reason, wall, monitor = _simulate(station, resolved, scenario_dir,
                                                       progress=progress, debug=debug)
    sim_time = context.get_time()
    station.close()
    signals = signals_frame(station, context)
    if write_signals:
        signals.to_csv(out_dir / "signals.csv", index=False, float_format="%.9g")
    if html:
        # Our own self-contained replay: no Meshcat server (docs/replay.md).
        boxes, replay_signals = station_environment_boxes(station, signals)
        write_replay_html(out_dir / "replay.html", signals=replay_signals, plant=station.plant,
                          model_instance=station.robot_instance, environment_boxes=boxes,
                          title=f"{name}: {resolved.description}"[:110])
    metrics = _run_metrics(station, context, signals, resolved, status=status, reason=reason,
                           monitor=monitor, sim_time=sim_time, wall=wall)
    _write_json(out_dir / "metrics.json", metrics)
    if plot and len(signals) > 1:
        _plot(signals, resolved, out_dir / "plot.png", name)
    return RunResult(out_dir=out_dir, signals=signals, metrics=metrics, station=station)


def _simulate(station, resolved, scenario_dir, *, progress, debug):
    """Runs the station for the scenario's duration under its health monitor. Returns
    (root context, status "ok"/"failed", reason or None, wall time s, monitor or None);
    a failure of the simulation is recorded, not raised."""
    simulator = Simulator(station.diagram)
    ApplySimulatorConfig(resolved.simulator, simulator)
    context = simulator.get_mutable_context()
    if resolved.initial_joint_velocities_rad_per_s is not None:
        # In the plant and in the velocity loop's state, or the stiff servo
        # would remove the perturbation within milliseconds.
        set_station_arm_state(station, context, resolved.initial_joint_positions_rad,
                                 resolved.initial_joint_velocities_rad_per_s)
    status, reason = "ok", None
    # Health checks after every chunk (docs/health.md); a violation stops the run.
    monitor = (HealthMonitor(station, scenario_dir=scenario_dir)
               if "signals" in station.loggers else None)
    wall_start = time.perf_counter()
    try:
        simulator.Initialize()
        _advance(simulator, resolved.duration_s, progress, monitor=monitor)
    except Exception as exc:  # keep what was simulated, say why it stopped
        status = "failed"
        reason = f"{type(exc).__name__}: {exc}".strip()
        if debug:
            traceback.print_exc()
    wall = time.perf_counter() - wall_start
    if status == "ok" and monitor is not None and monitor.failed():
        # Checks that recorded without stopping (health.stop_on_violation: false).
        exc = HealthCheckFailed(monitor.failed(), time_s=context.get_time())
        status, reason = "failed", f"{type(exc).__name__}: {exc}"
    return context, status, reason, wall, monitor


def _run_metrics(station, context, signals, resolved, *, status, reason, monitor, sim_time,
                 wall):
    """metrics.json of a run: status, the signals' metrics, the exact switch time, health,
    timing, the designed gains and the assembly verdict."""
    position_axes = [a for a in ("x", "y", "z")
                     if a in resolved.controller.task_directions
                     and a not in resolved.contact_switch.directions]
    metrics = {"status": status}
    if reason:
        metrics["reason"] = reason
    metrics.update(compute_metrics(signals, switched_axis=_switched_axis(resolved),
                                   position_axes=position_axes,
                                   force_deadband_N=resolved.controller.force_deadband_N,
                                   failed=status != "ok"))
    switch = station.systems.get("contact_switch")
    if switch is not None and hasattr(switch, "latched_switch_time"):
        # Exact, from the switch's state (the log sees it one sample late).
        first = switch.latched_switch_time(context)
        metrics["switch_time_s"] = first if math.isfinite(first) else None
        if metrics["switch_time_s"] is not None:
            metrics["null_reasons"].pop("switch_time_s", None)
    if monitor is not None:
        metrics["health"] = monitor.results()
        metrics["health_wall_time_s"] = monitor.wall_time_s
    metrics["simulated_time_s"] = sim_time
    metrics["wall_time_s"] = wall
    metrics["realtime_rate"] = sim_time / wall if wall > 0 else None
    if station.design is not None:
        design = station.design.to_dict()
        if "B_N_s_per_m" in design:       # admittance / impedance (_compliant.CompliantDesign)
            metrics["designed_B_N_s_per_m"] = dict(zip(design["force_directions"],
                                                       design["B_N_s_per_m"]))
        else:
            metrics["designed_D_N_s_per_m"] = list(design["D_N_s_per_m"])
    if resolved.task is not None and len(signals):
        # A failed insertion is a result: success false with its reason.
        metrics["assembly"] = assembly_run_metrics(signals, station, context)
    return metrics


def _plot(signals, resolved, path, name):
    """plot.png of a run."""
    # A planar arm moves in x-y: show x, the first of its task directions.
    axis = "x" if not kind_of(resolved.robot).spatial else _switched_axis(resolved)
    measured = ("measured force (controller's samples)"
                if resolved.logging.measured_force == "controller_samples"
                else "measured force")
    plot_run(signals, path, title=f"{name}: {resolved.description}"[:110],
             axis=axis, measured_label=measured)


def _advance(simulator, duration, progress, monitor=None):
    chunk = 0.05
    t0 = simulator.get_context().get_time()
    # tqdm's delay shows the bar only for runs longer than a few seconds.
    with tqdm(total=round(duration, 6), unit="s", delay=3.0, disable=not progress,
              bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s sim [{elapsed}<{remaining}]",
              leave=False) as bar:
        t = t0
        while t < t0 + duration - 1e-12:
            t_next = min(t + chunk, t0 + duration)
            simulator.AdvanceTo(t_next)
            if monitor is not None:
                monitor.update(simulator.get_context())
            bar.update(t_next - t)
            t = t_next
