"""Benchmark: realtime rate of the Fig. 5 experiment against a C++-only floor.

Run alone: ``python benchmarks/bench_realtime.py [--duration S] [--repeats R]``
(``python benchmarks/run_all.py`` runs it with the per-call benchmark).

Cases (all built once; building is not timed):

- ``floor``: the open-loop station of scenarios/fig5_designed.yaml
  (``MakeHybridStation(..., include_controller=False, add_loggers=False)``:
  the arm, the velocity loop, the native guided spring, contact, the 1 ms SAP
  plant) with a ConstantVectorSource on ``robot.velocity_command``, in an
  outer DiagramBuilder. The constant joint velocity is the minimum-norm
  solution of ``J(q0) q' = V`` for a TCP velocity ``V`` of -5 mm/s along W z,
  so the tool reaches the plate (5 mm below) after 1 s and then presses the
  spring: the floor has contact like the real run. The diagram is checked
  to hold no Python system (:func:`common.require_no_python_systems`); this
  is the fastest the same physics runs in Drake.
- ``native`` / ``fmu``: scenarios/fig5_designed.yaml and
  scenarios/fig5_designed_fmu.yaml as ``hybrid_systems.runner`` builds them
  (controller, switch, reference, F/T sensor, one logger every 4 ms).
- ``fmu_communication_2ms``: the FMU scenario with a 2 ms communication step
  (the FMU coupling at half the plant rate: a speed/accuracy option).
- ``native_no_loggers`` / ``fmu_no_loggers``: the same without loggers, to
  separate what the logging costs (the logger publishes every 4 ms and
  evaluates C++ ports only: the measured force is the controller's held
  sample).

Diagnostic cases (C++ physics, to explain the gap to the floor):

- ``floor_replay``: the open-loop station driven by a C++ TrajectorySource
  that replays, zero-order hold, the joint velocity commands of one native
  run (logged before timing): the closed loop's exact trajectory and contact
  history without its Python systems. Equal to the floor within noise
  means the gap is the Python systems, not a costlier trajectory.
- ``floor_python_noops``: the floor plus as many do-nothing Python
  LeafSystems (no ports, no events) as the native diagram has Python
  LeafSystems (3; before 2026-12-18 part 2: 4, its Python systems with the
  reference, a Diagram of C++ parts), decorated like the project's systems
  (``per_step_dispatch.no_python_witness_functions``): the fixed per-step
  price of having those systems at all.
- ``floor_python_noops_uncached``: the same without the decorator. pydrake
  asks every Python LeafSystem for its witness functions after every plant
  step, and without the decorator each ask is a failed Python attribute
  lookup (``hybrid_systems/per_step_dispatch.py``): what the decorator saves.

Realtime rate = simulated time / wall time of ``Simulator.AdvanceTo(duration)``
(a new Simulator per repetition, configured by the scenario's
``simulator`` config; ``Initialize()`` not timed); the process CPU time of
the same call is recorded too (less sensitive to other processes on a
shared machine). Each round runs every case between two floor runs (floor,
native, floor, fmu, floor, ...); a run's ratio is its rate over the mean of
the two floor runs around it, so a change of the machine's speed affects
both alike. The floor's own ratio is each floor run over the mean of the
floor runs next to it (``floor_self_ratios``): its repeatability, which
bounds how far apart two cases must be to differ. The figures are medians
over the rounds (wall time;
``cpu_ratio_to_floor`` from CPU times; ``best_ratio_to_floor`` = best run of
the case / best floor run).
"""

import argparse
import cProfile
import pstats
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import (  # noqa: E402
    ROOT,
    BenchmarkError,
    median,
    python_leaf_systems,
    python_systems,
    require_no_python_systems,
    write_json,
)

from pydrake.multibody.tree import JacobianWrtVariable  # noqa: E402
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator  # noqa: E402
from pydrake.systems.framework import DiagramBuilder, LeafSystem  # noqa: E402
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource  # noqa: E402
from pydrake.trajectories import PiecewisePolynomial  # noqa: E402

from hybrid_systems.scenario import load_scenario  # noqa: E402
from hybrid_systems.per_step_dispatch import no_python_witness_functions  # noqa: E402
from hybrid_systems.station import MakeHybridStation  # noqa: E402

__all__ = [
    "NATIVE_SCENARIO",
    "FMU_SCENARIO",
    "FLOOR_TCP_VELOCITY_W",
    "CASES",
    "Case",
    "floor_joint_velocity",
    "build_floor",
    "build_floor_replay",
    "build_floor_python_noops",
    "build_scenario_case",
    "build_cases",
    "time_advance",
    "run_realtime",
    "profile_case",
    "run_breakdown",
    "BREAKDOWN_CASES",
]

NATIVE_SCENARIO = ROOT / "scenarios" / "fig5_designed.yaml"
FMU_SCENARIO = ROOT / "scenarios" / "fig5_designed_fmu.yaml"
#: TCP spatial velocity of the floor, [w; v] in W: 5 mm/s down onto the plate.
FLOOR_TCP_VELOCITY_W = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -0.005])
#: Case names in the order of one round (the first three are the headline).
CASES = ("floor", "native", "fmu", "native_no_loggers", "fmu_no_loggers", "floor_replay",
         "floor_python_noops", "floor_python_noops_uncached", "fmu_communication_2ms")


def _communication_step(seconds):
    def edit(scenario):
        scenario.environment.communication_step_s = seconds
    return edit


@dataclass
class Case:
    """One built diagram to time."""

    name: str
    diagram: object
    station: object
    simulator_config: object
    duration_s: float
    initial_velocities: object = None
    python_systems: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)

    def close(self):
        self.station.close()


def floor_joint_velocity(station, tcp_velocity_W=FLOOR_TCP_VELOCITY_W):
    """Constant joint velocity (n,) giving the TCP spatial velocity ``tcp_velocity_W``
    at the station's initial posture: the minimum-norm solution of J q' = V,

        q' = J^T y,   (J J^T) y = V,

    with J (6 x n) the TCP's spatial velocity Jacobian in W at q0 (a solve,
    no pseudo-inverse; J has full row rank away from singularities).
    Returns (q', J q') so the caller can check the second against V.
    """
    plant, instance = station.plant, station.robot_instance
    context = plant.CreateDefaultContext()
    q0 = np.asarray(station.scenario.initial_joint_positions_rad, dtype=float)
    plant.SetPositions(context, instance, q0)
    tcp = plant.GetFrameByName(station.scenario.controller.tcp_frame, instance)
    J_all = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, tcp, np.zeros(3),
                                              plant.world_frame(), plant.world_frame())
    columns = plant.GetVelocitiesFromArray(
        instance, np.arange(plant.num_velocities(), dtype=float)).astype(int)
    J = J_all[:, columns]
    V = np.asarray(tcp_velocity_W, dtype=float)
    qdot = J.T @ np.linalg.solve(J @ J.T, V)
    return qdot, J @ qdot


def build_floor(scenario_path=NATIVE_SCENARIO, *, tcp_velocity_W=FLOOR_TCP_VELOCITY_W,
                duration_s=None):
    """The floor Case: open-loop station + ConstantVectorSource (no Python system).

    Raises BenchmarkError when the diagram holds a Python system or the
    constant command does not give ``tcp_velocity_W`` at q0.
    """
    scenario, _, scenario_dir = load_scenario(scenario_path)
    station = MakeHybridStation(scenario, scenario_dir=scenario_dir, include_controller=False,
                                add_loggers=False)
    qdot, V = floor_joint_velocity(station, tcp_velocity_W)
    if not np.allclose(V, tcp_velocity_W, atol=1e-12):
        raise BenchmarkError(f"floor command gives TCP velocity {V.tolist()}, "
                             f"expected {list(tcp_velocity_W)}")
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    command = builder.AddNamedSystem("constant_velocity_command", ConstantVectorSource(qdot))
    builder.Connect(command.get_output_port(),
                    station.diagram.GetInputPort("robot.velocity_command"))
    diagram = builder.Build()
    diagram.set_name("floor")
    systems = require_no_python_systems(diagram, "the floor diagram")
    return Case(name="floor", diagram=diagram, station=station,
                simulator_config=station.scenario.simulator,
                duration_s=station.scenario.duration_s if duration_s is None else duration_s,
                extra={"joint_velocity_rad_per_s": qdot.tolist(),
                       "tcp_velocity_W": V.tolist(), "systems": systems})


def _open_loop_with_source(source_factory, name, scenario_path=NATIVE_SCENARIO,
                           duration_s=None, extra_systems=()):
    """Open-loop station + a C++ source on robot.velocity_command (+ extras)."""
    scenario, _, scenario_dir = load_scenario(scenario_path)
    station = MakeHybridStation(scenario, scenario_dir=scenario_dir, include_controller=False,
                                add_loggers=False)
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    source = builder.AddNamedSystem("velocity_command_source", source_factory(station))
    builder.Connect(source.get_output_port(),
                    station.diagram.GetInputPort("robot.velocity_command"))
    for index, system in enumerate(extra_systems):
        builder.AddNamedSystem(f"extra_{index}", system)
    diagram = builder.Build()
    diagram.set_name(name)
    return Case(name=name, diagram=diagram, station=station,
                simulator_config=station.scenario.simulator,
                duration_s=station.scenario.duration_s if duration_s is None else duration_s,
                python_systems=python_systems(diagram))


def build_floor_replay(*, duration_s=None):
    """The ``floor_replay`` Case: the native run's commands replayed (C++ only).

    Runs scenarios/fig5_designed.yaml once (not timed) with the controller's
    ``velocity_command`` logged at every plant step, and feeds it back as a
    zero-order-hold TrajectorySource whose breaks sit half a step before each
    plant step: the step at ``s`` then reads the value the closed loop's step
    at ``s`` read (the controller's state before its update at ``s``). The
    open loop reproduces the closed loop's trajectory and contact history
    (checked after the timed runs: ``replay_final_state_error``). Raises
    BenchmarkError if a Python system is in it.
    """
    scenario, _, scenario_dir = load_scenario(NATIVE_SCENARIO)
    h = scenario.plant.time_step
    step_logs = {}

    def log_every_step(builder):
        step_logs["command"] = LogVectorOutput(
            builder.GetSubsystemByName("controller").GetOutputPort("velocity_command"),
            builder, h)

    station = MakeHybridStation(scenario, scenario_dir=scenario_dir, add_loggers=False,
                                prebuild_callback=log_every_step)
    resolved = station.scenario
    native = Case(name="native_for_replay", diagram=station.diagram, station=station,
                  simulator_config=resolved.simulator,
                  duration_s=resolved.duration_s if duration_s is None else duration_s,
                  initial_velocities=resolved.initial_joint_velocities_rad_per_s)
    try:
        _, simulator = time_advance(native)
        log = step_logs["command"].FindLog(simulator.get_context())
        times, commands = log.sample_times().copy(), log.data().copy()
        plant = station.plant
        final_state = plant.GetPositionsAndVelocities(
            plant.GetMyContextFromRoot(simulator.get_context())).copy()
    finally:
        native.close()
    if times.size < 2:  # a ZOH needs two breaks; hold the single sample
        times = np.array([0.0, max(native.duration_s, 1e-3)])
        commands = np.repeat(commands[:, :1], 2, axis=1)
    breaks = times - 0.5 * h
    breaks[0] = min(0.0, breaks[0])
    trajectory = PiecewisePolynomial.ZeroOrderHold(breaks, commands)
    case = _open_loop_with_source(lambda station: TrajectorySource(trajectory), "floor_replay",
                                  duration_s=duration_s)
    require_no_python_systems(case.diagram, "the replay floor")
    case.extra["replayed_samples"] = int(times.size)
    case.extra["closed_loop_final_state"] = final_state
    return case


class _UncachedNoOpPythonSystem(LeafSystem):
    """
    .. pydrake_system::

        name: _UncachedNoOpPythonSystem
        input_ports: []
        output_ports: []

    A Python LeafSystem that declares nothing: what remains is pydrake's
    per-step call into every Python system, here with the failed attribute
    lookup of ``DoGetWitnessFunctions`` (``floor_python_noops_uncached``).
    """

    def __init__(self):
        LeafSystem.__init__(self)


@no_python_witness_functions
class _NoOpPythonSystem(_UncachedNoOpPythonSystem):
    """
    .. pydrake_system::

        name: _NoOpPythonSystem
        input_ports: []
        output_ports: []

    The same, decorated like the project's systems (``floor_python_noops``).
    """


def build_floor_python_noops(count, *, duration_s=None, cached=True):
    """The ``floor_python_noops`` Case (``cached=False``:
    ``floor_python_noops_uncached``): the floor plus ``count`` do-nothing Python systems."""
    name = "floor_python_noops" if cached else "floor_python_noops_uncached"
    system = _NoOpPythonSystem if cached else _UncachedNoOpPythonSystem
    case = _open_loop_with_source(
        lambda station: ConstantVectorSource(floor_joint_velocity(station)[0]),
        name, duration_s=duration_s, extra_systems=[system() for _ in range(count)])
    case.extra["python_noop_systems"] = count
    return case


def build_scenario_case(name, scenario_path, *, add_loggers=True, duration_s=None, edit=None):
    """A Case of the closed-loop scenario as the runner builds it (``edit(scenario)``
    may change the loaded scenario first)."""
    scenario, _, scenario_dir = load_scenario(scenario_path)
    if edit is not None:
        edit(scenario)
    station = MakeHybridStation(scenario, scenario_dir=scenario_dir, add_loggers=add_loggers)
    resolved = station.scenario
    return Case(name=name, diagram=station.diagram, station=station,
                simulator_config=resolved.simulator,
                duration_s=resolved.duration_s if duration_s is None else duration_s,
                initial_velocities=resolved.initial_joint_velocities_rad_per_s,
                python_systems=python_systems(station.diagram))


def build_cases(names=CASES, *, duration_s=None):
    """Builds the named cases (see :data:`CASES`); returns {name: Case}."""
    builders = {
        "floor": lambda: build_floor(duration_s=duration_s),
        "floor_replay": lambda: build_floor_replay(duration_s=duration_s),
        "floor_python_noops": lambda: build_floor_python_noops(
            len(python_leaf_systems(built["native"].diagram)), duration_s=duration_s),
        "floor_python_noops_uncached": lambda: build_floor_python_noops(
            len(python_leaf_systems(built["native"].diagram)), duration_s=duration_s, cached=False),
        "native": lambda: build_scenario_case("native", NATIVE_SCENARIO, duration_s=duration_s),
        "fmu": lambda: build_scenario_case("fmu", FMU_SCENARIO, duration_s=duration_s),
        "native_no_loggers": lambda: build_scenario_case(
            "native_no_loggers", NATIVE_SCENARIO, add_loggers=False, duration_s=duration_s),
        "fmu_no_loggers": lambda: build_scenario_case(
            "fmu_no_loggers", FMU_SCENARIO, add_loggers=False, duration_s=duration_s),
        "fmu_communication_2ms": lambda: build_scenario_case(
            "fmu_communication_2ms", FMU_SCENARIO, duration_s=duration_s,
            edit=_communication_step(0.002)),
    }
    unknown = [n for n in names if n not in builders]
    if unknown:
        raise BenchmarkError(f"unknown cases {unknown}; known: {list(builders)}")
    names = list(names)
    for noops in ("floor_python_noops", "floor_python_noops_uncached"):
        if noops in names and ("native" not in names or names.index("native") > names.index(noops)):
            raise BenchmarkError(f"{noops} takes its system count from the native case: "
                                 f"list 'native' before it; got {names}")
    built = {}
    for name in names:
        built[name] = builders[name]()
    return built


def _new_simulator(case):
    simulator = Simulator(case.diagram)
    ApplySimulatorConfig(case.simulator_config, simulator)
    if case.initial_velocities is not None:
        plant = case.station.plant
        plant.SetVelocities(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()),
                            case.station.robot_instance, np.asarray(case.initial_velocities))
    simulator.Initialize()
    return simulator


def time_advance(case):
    """(realtime rate, simulator) of one ``AdvanceTo(case.duration_s)`` from a new Simulator."""
    rate, _, simulator = time_advance_wall_cpu(case)
    return rate, simulator


def time_advance_wall_cpu(case):
    """(wall realtime rate, CPU realtime rate, simulator) of one timed AdvanceTo."""
    simulator = _new_simulator(case)
    cpu_start = time.process_time()
    start = time.perf_counter()
    simulator.AdvanceTo(case.duration_s)
    wall = time.perf_counter() - start
    cpu = time.process_time() - cpu_start
    sim_time = simulator.get_context().get_time()
    return sim_time / wall, sim_time / max(cpu, 1e-9), simulator


def _floor_contact(case, simulator):
    """Contact state of the floor at the end of a run: pairs and spring force."""
    station = case.station
    plant = station.plant
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    env = station.systems["environment"]
    compression = env.compression_m(plant, plant_context)
    pairs = plant.get_contact_results_output_port().Eval(plant_context).num_point_pair_contacts()
    return {"point_contacts_at_end": int(pairs),
            "spring_compression_at_end_m": float(compression),
            "spring_force_at_end_N": float(compression * env.spring_stiffness_N_per_m)}


def floor_self_ratios(floor_rates):
    """Each floor run of a round over the mean of the floor runs next to it.

    ``floor_rates``: the round's floor runs in the order they ran (one more
    than the cases they bracket). Run k's ratio is f_k / mean(f_{k-1},
    f_{k+1}), with only the neighbour that exists at either end; a round of
    a single floor run has no neighbour and gives no ratio.
    """
    out = []
    for k, rate in enumerate(floor_rates):
        neighbours = floor_rates[max(0, k - 1):k] + floor_rates[k + 1:k + 2]
        if neighbours:
            out.append(rate / (sum(neighbours) / len(neighbours)))
    return out


def run_realtime(*, repeats=3, duration_s=None, cases=CASES, progress=None):
    """Interleaved realtime-rate measurement of ``cases``; returns the report dict.

    ``duration_s`` None: each scenario's own duration (3 s for Fig. 5).
    ``progress``: optional callable(str) told about each repetition.
    """
    if repeats < 1:
        raise BenchmarkError(f"repeats must be >= 1; got {repeats}")
    if "floor" not in cases:
        raise BenchmarkError("the floor case is needed for the ratios")
    built = build_cases(cases, duration_s=duration_s)
    rates = {name: [] for name in cases}
    cpu_rates = {name: [] for name in cases}
    # Each case's run is bracketed by floor runs (floor, a, floor, b, floor,
    # ...): its ratio is to the mean of the two floor runs around it, so a
    # change of the machine's speed within a round moves both alike.
    ratios = {name: [] for name in cases}
    cpu_ratios = {name: [] for name in cases}
    extra = {}

    def timed(name, round_index):
        case = built[name]
        rate, cpu_rate, simulator = time_advance_wall_cpu(case)
        if name == "floor":
            extra["floor_contact"] = _floor_contact(case, simulator)
        if name == "floor_replay":
            plant = case.station.plant
            x = plant.GetPositionsAndVelocities(
                plant.GetMyContextFromRoot(simulator.get_context()))
            case.extra["replay_final_state_error"] = float(np.max(np.abs(
                x - case.extra["closed_loop_final_state"])))
        if progress is not None:
            progress(f"round {round_index + 1}/{repeats} {name}: realtime rate {rate:.3f}")
        return rate, cpu_rate

    others = [name for name in cases if name != "floor"]
    try:
        for round_index in range(repeats):
            before = timed("floor", round_index)
            floor_runs = [before]
            for name in others:
                rate, cpu_rate = timed(name, round_index)
                after = timed("floor", round_index)
                floor_runs.append(after)
                rates[name].append(rate)
                cpu_rates[name].append(cpu_rate)
                ratios[name].append(rate / (0.5 * (before[0] + after[0])))
                cpu_ratios[name].append(cpu_rate / (0.5 * (before[1] + after[1])))
                before = after
            rates["floor"].extend(r for r, _ in floor_runs)
            cpu_rates["floor"].extend(c for _, c in floor_runs)
            # The floor against its own bracketing floor runs: its
            # repeatability within a round (1 only for a perfectly steady machine).
            ratios["floor"].extend(floor_self_ratios([r for r, _ in floor_runs]))
            cpu_ratios["floor"].extend(floor_self_ratios([c for _, c in floor_runs]))
    finally:
        for case in built.values():
            case.close()
    report = {"repeats": repeats, "bracketing": "each case run between two floor runs",
              "cases": {}}
    for name, case in built.items():
        report["cases"][name] = {
            "realtime_rate": median(rates[name]),
            # NaN for the floor when it ran alone (no neighbour to compare with).
            "ratio_to_floor": median(ratios[name]) if ratios[name] else float("nan"),
            "cpu_realtime_rate": median(cpu_rates[name]),
            "cpu_ratio_to_floor": (median(cpu_ratios[name]) if cpu_ratios[name]
                                   else float("nan")),
            # Best run of each (least disturbed by other load on the machine).
            "best_realtime_rate": max(rates[name]),
            "best_ratio_to_floor": max(rates[name]) / max(rates["floor"]),
            # Wall time per simulated second, and its excess over the floor
            # per 1 ms plant step (us): the extra cost of the case per step.
            "wall_s_per_simulated_s": 1.0 / median(rates[name]),
            "excess_over_floor_per_step_us": (1.0 / median(rates[name])
                                              - 1.0 / median(rates["floor"]))
            * case.station.plant.time_step() * 1e6,
            "samples": rates[name],
            "ratio_samples": ratios[name],
            "duration_s": case.duration_s,
            "python_systems": case.python_systems,
            "python_leaf_systems": python_leaf_systems(case.diagram),
            **{k: v for k, v in case.extra.items() if k in (
                "replayed_samples", "python_noop_systems", "replay_final_state_error")},
        }
        if "floor_replay" in rates:
            # Against the closed loop's own physics (its replay, no Python):
            # what the Python systems cost, without the contact regime.
            report["cases"][name]["ratio_to_replay"] = (
                median(ratios[name]) / median(ratios["floor_replay"]))
    floor = built["floor"]
    report["floor"] = {
        "scenario": str(NATIVE_SCENARIO.relative_to(ROOT)),
        "tcp_velocity_W": floor.extra["tcp_velocity_W"],
        "joint_velocity_rad_per_s": floor.extra["joint_velocity_rad_per_s"],
        "python_systems": [],
        "systems": floor.extra["systems"],
        **extra.get("floor_contact", {}),
    }
    return report


#: The cases the per-period cost breakdown instruments (run_all.py).
BREAKDOWN_CASES = ("native", "fmu")


def run_breakdown(*, cases=BREAKDOWN_CASES, duration_s=None):
    """{case: per-period cost breakdown} (benchmarks/breakdown.py): each case built with
    its Python systems' callbacks timed, run once between two runs of the floor."""
    from breakdown import breakdown_run, timed_python_callbacks

    floor = build_floor(duration_s=duration_s)
    out = {}
    try:
        for name in cases:
            with timed_python_callbacks() as times:
                case = build_cases([name], duration_s=duration_s)[name]
            try:
                out[name] = breakdown_run(timed_case=case, times=times, floor_case=floor,
                                          time_advance_wall_cpu=time_advance_wall_cpu)
            finally:
                case.close()
    finally:
        floor.close()
    return out


def profile_case(name, *, duration_s=None, top=15):
    """cProfile of one run of a case: top functions by own time, and how often
    each project function is called per simulated second (1000/s would be the
    plant rate, 250/s the logging rate, 25/s the controller rate)."""
    case = build_cases([name], duration_s=duration_s)[name]
    try:
        simulator = _new_simulator(case)
        profiler = cProfile.Profile()
        start = time.perf_counter()
        profiler.enable()
        simulator.AdvanceTo(case.duration_s)
        profiler.disable()
        wall = time.perf_counter() - start
        sim_time = simulator.get_context().get_time()
    finally:
        case.close()
    stats = pstats.Stats(profiler)
    rows = []
    for (file_name, line, function), (_, calls, own, total, _) in stats.stats.items():
        rows.append({"function": f"{Path(file_name).name}:{line}({function})"
                     if line else function, "file": file_name, "calls": calls,
                     "own_time_s": own, "total_time_s": total})
    rows.sort(key=lambda r: r["own_time_s"], reverse=True)
    project = sorted((r for r in rows if str(ROOT / "hybrid_systems") in r["file"]),
                     key=lambda r: r["total_time_s"], reverse=True)
    return {
        "case": name, "simulated_time_s": sim_time, "profiled_wall_time_s": wall,
        "top_own_time": [{k: r[k] for k in ("function", "calls", "own_time_s", "total_time_s")}
                         for r in rows[:top]],
        "project_calls_per_simulated_s": {
            r["function"]: r["calls"] / sim_time for r in project[:top]},
        "project_total_time_fraction": {
            r["function"]: r["total_time_s"] / wall for r in project[:top]},
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time per run, s (default: the scenario's)")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved rounds (median)")
    parser.add_argument("--out", type=Path, default=None, help="also write the report as JSON")
    args = parser.parse_args(argv)
    report = run_realtime(repeats=args.repeats, duration_s=args.duration, progress=print)
    for name, row in report["cases"].items():
        print(f"{name:20s} realtime rate {row['realtime_rate']:6.3f}  "
              f"ratio to floor {row['ratio_to_floor']:5.3f}")
    if args.out is not None:
        print(f"wrote {write_json(args.out, report)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
