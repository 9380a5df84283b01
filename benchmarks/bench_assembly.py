"""Benchmark: realtime rate of the peg-in-hole scenario, point and hydroelastic
contact, against a C++-only floor of the same physics measured in the same run.

Run alone: ``python benchmarks/bench_assembly.py [--duration S] [--repeats R] [--out F]``.

Scenario: ``assembly_admittance_offset_1mm`` of scenarios/assembly_peg_in_hole.yaml
(YuMi, ideal velocity loop, F/T sensor, admittance controller at 4 ms, the
AssemblyTaskSequencer, the chamfered hole 1 mm off; one logger every 4 ms),
once as shipped (point contact) and once with ``environment.contact_model:
hydroelastic``. For each contact model:

- ``closed_loop_<model>``: the station as ``hybrid_systems.runner`` builds it;
- ``floor_<model>``: the open-loop station of the same scenario
  (``MakeHybridStation(..., include_controller=False, add_loggers=False)``:
  the arm, the velocity loop, the peg and the fixture, the 1 ms SAP plant, no
  Python system: checked) driven by a C++ TrajectorySource that replays,
  zero-order hold, the joint velocity commands of one closed-loop run logged
  at every plant step before timing (the breaks half a step before each plant
  step, as ``bench_realtime.build_floor_replay``). The floor therefore has the
  same trajectory and contact history (the chamfer landing, the slide in, the
  bore), checked after the timed runs as ``replay_final_state_error``.

Bracketing as benchmarks/bench_realtime.py (docs/benchmarks.md): each round
runs floor, closed loop, floor per contact model; a closed-loop run's ratio
is its rate over the mean of the two floor runs around it; medians over the
rounds; the floor's repeatability is its self-ratio.
"""

import argparse
import copy
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_realtime import Case, floor_self_ratios, time_advance, time_advance_wall_cpu  # noqa: E402
from breakdown import breakdown_run, format_breakdown, timed_python_callbacks  # noqa: E402
from common import (ROOT, BenchmarkError, median, python_leaf_systems,  # noqa: E402
                    python_systems, require_no_python_systems, write_json)

from pydrake.systems.framework import DiagramBuilder  # noqa: E402
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource  # noqa: E402
from pydrake.trajectories import PiecewisePolynomial  # noqa: E402

from hybrid_systems.scenario import load_scenario  # noqa: E402
from hybrid_systems.station import MakeHybridStation  # noqa: E402

__all__ = ["SCENARIO", "SCENARIO_NAME", "CONTACT_MODELS", "build_pair", "run_assembly_realtime"]

SCENARIO = ROOT / "scenarios" / "assembly_peg_in_hole.yaml"
SCENARIO_NAME = "assembly_admittance_offset_1mm"
CONTACT_MODELS = ("point", "hydroelastic")


def _scenario(contact_model, duration_s):
    scenario, _, scenario_dir = load_scenario(SCENARIO, SCENARIO_NAME)
    scenario.environment.contact_model = contact_model
    if duration_s is not None:
        scenario.duration_s = duration_s
    return scenario, scenario_dir


def build_closed_loop(contact_model, *, duration_s=None):
    """The closed-loop Case of the scenario with ``contact_model``, as the runner builds it."""
    scenario, scenario_dir = _scenario(contact_model, duration_s)
    closed = MakeHybridStation(scenario, scenario_dir=scenario_dir)
    return Case(name=f"closed_loop_{contact_model}", diagram=closed.diagram, station=closed,
                simulator_config=closed.scenario.simulator, duration_s=scenario.duration_s,
                python_systems=python_systems(closed.diagram))


def build_pair(contact_model, *, duration_s=None):
    """(closed-loop Case, floor Case) of the scenario with ``contact_model``."""
    scenario, scenario_dir = _scenario(contact_model, duration_s)
    h = scenario.plant.time_step
    logs = {}

    def log_every_step(builder):
        logs["command"] = LogVectorOutput(
            builder.GetSubsystemByName("controller").GetOutputPort("velocity_command"),
            builder, h)

    # The run whose commands the floor replays (not timed).
    recorder = MakeHybridStation(copy.deepcopy(scenario), scenario_dir=scenario_dir,
                                 add_loggers=False, prebuild_callback=log_every_step)
    record = Case(name="record", diagram=recorder.diagram, station=recorder,
                  simulator_config=recorder.scenario.simulator, duration_s=scenario.duration_s)
    _, simulator = time_advance(record)
    log = logs["command"].FindLog(simulator.get_context())
    times, commands = log.sample_times().copy(), log.data().copy()
    plant = recorder.plant
    final_state = plant.GetPositionsAndVelocities(
        plant.GetMyContextFromRoot(simulator.get_context())).copy()
    task = recorder.systems["task"].task_state(simulator.get_context())
    record.close()

    closed_case = build_closed_loop(contact_model, duration_s=duration_s)

    station = MakeHybridStation(copy.deepcopy(scenario), scenario_dir=scenario_dir,
                                include_controller=False, add_loggers=False)
    breaks = times - 0.5 * h
    breaks[0] = min(0.0, breaks[0])
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    source = builder.AddNamedSystem("velocity_command_replay", TrajectorySource(
        PiecewisePolynomial.ZeroOrderHold(breaks, commands)))
    builder.Connect(source.get_output_port(),
                    station.diagram.GetInputPort("robot.velocity_command"))
    diagram = builder.Build()
    diagram.set_name(f"floor_{contact_model}")
    systems = require_no_python_systems(diagram, f"the {contact_model} floor")
    floor = Case(name=f"floor_{contact_model}", diagram=diagram, station=station,
                 simulator_config=station.scenario.simulator, duration_s=scenario.duration_s,
                 extra={"closed_loop_final_state": final_state, "systems": systems,
                        "replayed_samples": int(times.size),
                        "recorded_task_phase": int(task.phase)})
    return closed_case, floor


def run_assembly_realtime(*, repeats=3, duration_s=None, contact_models=CONTACT_MODELS,
                          progress=None, breakdown=True):
    """The interleaved measurement; returns the report dict (per contact model:
    closed-loop and floor rates, the bracketed ratios, the floor's self-ratios, and
    with ``breakdown`` the per-period cost breakdown of one more, instrumented,
    bracketed run: benchmarks/breakdown.py)."""
    from hybrid_systems.control.assembly_task import PHASE_NAMES

    if repeats < 1:
        raise BenchmarkError(f"repeats must be >= 1; got {repeats}")
    report = {"scenario": f"{SCENARIO.relative_to(ROOT)}:{SCENARIO_NAME}", "repeats": repeats,
              "bracketing": "floor, closed loop, floor per round", "contact_models": {}}
    for model in contact_models:
        closed, floor = build_pair(model, duration_s=duration_s)
        rates, floor_rates, ratios, cpu_ratios, self_ratios = [], [], [], [], []
        try:
            for k in range(repeats):
                before = time_advance_wall_cpu(floor)
                rate, cpu, _ = time_advance_wall_cpu(closed)
                after = time_advance_wall_cpu(floor)
                rates.append(rate)
                floor_rates += [before[0], after[0]]
                ratios.append(rate / (0.5 * (before[0] + after[0])))
                cpu_ratios.append(cpu / (0.5 * (before[1] + after[1])))
                self_ratios += floor_self_ratios([before[0], after[0]])
                if progress is not None:
                    progress(f"{model} round {k + 1}/{repeats}: closed {rate:.3f}, floor "
                             f"{before[0]:.3f} / {after[0]:.3f}")
            simulator = after[2]
            plant = floor.station.plant
            x = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(simulator.get_context()))
            replay_error = float(np.max(np.abs(x - floor.extra["closed_loop_final_state"])))
            if breakdown:
                cost = _breakdown(model, floor, duration_s)
        finally:
            closed.close()
            floor.close()
        report["contact_models"][model] = {
            "closed_loop_realtime_rate": median(rates),
            "floor_realtime_rate": median(floor_rates),
            "ratio_to_floor": median(ratios),
            "cpu_ratio_to_floor": median(cpu_ratios),
            "floor_self_ratios": self_ratios,
            "ratio_samples": ratios,
            "duration_s": closed.duration_s,
            "python_systems": closed.python_systems,
            "python_leaf_systems": python_leaf_systems(closed.diagram),
            "replayed_samples": floor.extra["replayed_samples"],
            "replay_final_state_error": replay_error,
            "recorded_task_phase": PHASE_NAMES[floor.extra["recorded_task_phase"]],
        }
        if breakdown:
            report["contact_models"][model]["breakdown"] = cost
    return report


def _breakdown(contact_model, floor, duration_s):
    """The per-period cost breakdown of an instrumented closed loop against ``floor``."""
    with timed_python_callbacks() as times:
        instrumented = build_closed_loop(contact_model, duration_s=duration_s)
    try:
        return breakdown_run(timed_case=instrumented, times=times, floor_case=floor,
                             time_advance_wall_cpu=time_advance_wall_cpu)
    finally:
        instrumented.close()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time per run, s (default: the scenario's 6 s)")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved rounds (median)")
    parser.add_argument("--out", type=Path, default=None, help="also write the report as JSON")
    parser.add_argument("--no-breakdown", action="store_true",
                        help="skip the per-period cost breakdown (one instrumented run)")
    args = parser.parse_args(argv)
    report = run_assembly_realtime(repeats=args.repeats, duration_s=args.duration,
                                   progress=print, breakdown=not args.no_breakdown)
    for model, row in report["contact_models"].items():
        print(f"{model:13s} closed loop {row['closed_loop_realtime_rate']:6.3f}x realtime, "
              f"floor {row['floor_realtime_rate']:6.3f}x, ratio to floor "
              f"{row['ratio_to_floor']:5.3f} (cpu {row['cpu_ratio_to_floor']:5.3f}; floor "
              f"self-ratios {', '.join(f'{r:.3f}' for r in row['floor_self_ratios'])}; "
              f"replay error {row['replay_final_state_error']:.2e}; task "
              f"{row['recorded_task_phase']}; {len(row['python_leaf_systems'])} Python leaf "
              f"systems)")
    for model, row in report["contact_models"].items():
        if "breakdown" in row:
            print("\n".join(format_breakdown(f"peg-in-hole, {model} contact", row["breakdown"])))
    if args.out is not None:
        print(f"wrote {write_json(args.out, report)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
