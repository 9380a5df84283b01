"""Benchmark: per-call cost of the project's Python systems, in microseconds.

Run alone: ``python benchmarks/bench_per_call.py [--calls N]``
(``python benchmarks/run_all.py`` runs it with the realtime benchmark).

All inputs come from a real mid-contact context: scenarios/fig5_designed.yaml
is simulated until the contact switch has held force control in z for a
while (:func:`mid_contact_context`); every system is then timed in a context
of its own whose input ports are fixed to the values they had there.

- Controller (``HybridForceMotionController``): its periodic discrete update
  through Drake, ``EvalUniquePeriodicDiscreteUpdate(context)``, with the
  context time nudged by 1 ns before each call so the cached result is
  invalidated (checked: the update body runs once per call), for the
  selection of that instant (``mixed``: z force-controlled, the other five
  rows position-controlled) and for ``position`` (selection 0); also the
  same with a posture null space (``PostureNullSpace``, zeta = q0 - q), and
  the law alone (``compute_command`` called directly, no port evaluation).
- F/T sensor (``WristForceTorqueSensor``): ``CalcOutput`` into a
  preallocated output (always recomputes: no cache), and
  ``ideal_reading`` called directly.
- Contact switch and reference: ``CalcOutput`` of all their outputs (what
  the loggers and the controller pull from them).
- FmuEnvironment: per communication step (= plant step) on
  benchmarks/bench_fmu_environment.py's tool rig (SpringDamperWall FMU, FMI
  2.0): the rig's wall time per step with the FmuEnvironment minus the rig
  alone (= what the system costs per step), the FMU's own ``doStep`` called
  through its raw function pointer, and the difference (= our wrapper's
  overhead: Drake's event dispatch, port evaluation, the kinematics, the
  set/get of the FMU variables, the output state).

Each figure is the median over ``batches`` batches of the mean time of
``calls`` calls (timer resolution and call overhead amortised); the batches
of all figures are interleaved (one batch of each per round) so that load
changes on the machine affect all alike; ``*_best_us`` is the fastest batch.
"""

import argparse
import copy
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import BenchmarkError, median, write_json  # noqa: E402

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator  # noqa: E402

from hybrid_systems.config import PostureNullSpace  # noqa: E402
from hybrid_systems.control.systems import HybridForceMotionController  # noqa: E402
from hybrid_systems.scenario import load_scenario  # noqa: E402
from hybrid_systems.station import MakeHybridStation  # noqa: E402

from bench_realtime import NATIVE_SCENARIO  # noqa: E402

__all__ = [
    "MidContact",
    "mid_contact_context",
    "fixed_input_context",
    "time_interleaved",
    "controller_timers",
    "output_timer",
    "time_fmu_environment_step",
    "run_per_call",
]


class MidContact:
    """A simulated Fig. 5 station paused in force control (see :func:`mid_contact_context`)."""

    def __init__(self, station, simulator, time_s, selection, force_z_N):
        self.station = station
        self.simulator = simulator
        self.time_s = time_s
        self.selection = selection
        self.force_z_N = force_z_N

    @property
    def root_context(self):
        return self.simulator.get_context()

    def close(self):
        self.station.close()


def mid_contact_context(scenario_path=NATIVE_SCENARIO, *, hold_s=0.2, step_s=0.04,
                        max_time_s=None):
    """Simulates the scenario until force control in z has been held ``hold_s``.

    Advances in controller periods from t = 0 and stops ``hold_s`` after the
    first sample at which the switch's latched selection has z force-controlled
    and the sensor reads a force beyond the switch's release threshold.
    Raises BenchmarkError when that does not happen before ``max_time_s``
    (default: the scenario's duration).
    """
    scenario, _, scenario_dir = load_scenario(scenario_path)
    station = MakeHybridStation(scenario, scenario_dir=scenario_dir)
    resolved = station.scenario
    simulator = Simulator(station.diagram)
    ApplySimulatorConfig(resolved.simulator, simulator)
    simulator.Initialize()
    switch = station.systems["contact_switch"]
    sensor = station.systems["sensor"]
    release = resolved.contact_switch.release_threshold_N or resolved.contact_switch.threshold_N
    limit = resolved.duration_s if max_time_s is None else max_time_s
    root = simulator.get_context()
    t, since = 0.0, None
    while t < limit - 1e-12:
        t = min(t + step_s, limit)
        simulator.AdvanceTo(t)
        force_z = float(sensor.GetOutputPort("F_TCP_W_measured").Eval(
            sensor.GetMyContextFromRoot(root))[5])
        in_force = switch.latched_selection(root)[5] > 0.5 and abs(force_z) > release
        if in_force and since is None:
            since = t
        if since is not None and t - since >= hold_s - 1e-12:
            return MidContact(station, simulator, t, switch.latched_selection(root), force_z)
    station.close()
    raise BenchmarkError(f"{scenario_path}: no sustained force control in z before "
                         f"t = {limit} s (hold {hold_s} s)")


def fixed_input_context(system, source_context):
    """A new context of ``system`` with its time, state and parameters copied from
    ``source_context`` (its context inside a diagram) and every input port fixed
    to the value it has there."""
    context = system.CreateDefaultContext()
    context.SetTimeStateAndParametersFrom(source_context)
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        port.FixValue(context, port.EvalAbstract(source_context).Clone())
    return context


def _count_update_runs(controller, context, calls):
    """How many times the update body runs over ``calls`` nudged evaluations."""
    runs = [0]
    original = controller.compute_command

    def counted(*args, **kwargs):
        runs[0] += 1
        return original(*args, **kwargs)

    controller.compute_command = counted
    try:
        t0 = context.get_time()
        for k in range(1, calls + 1):
            context.SetTime(t0 + k * 1e-9)
            controller.EvalUniquePeriodicDiscreteUpdate(context)
    finally:
        del controller.compute_command
        context.SetTime(t0)
    return runs[0]


def time_interleaved(timers, *, calls, batches):
    """{name: (median_us, best_us)} of several callables fn(k), batches interleaved.

    Each round runs one batch of ``calls`` calls of every timer in turn, so a
    change of the machine's load during the measurement affects all alike;
    per timer the median and the fastest of the ``batches`` batch means.
    """
    if calls < 1 or batches < 1:
        raise BenchmarkError(f"calls and batches must be >= 1; got {calls}, {batches}")
    samples = {name: [] for name in timers}
    for fn in timers.values():
        fn(0)  # warm-up
    k = 1
    for _ in range(batches):
        for name, fn in timers.items():
            start = time.perf_counter()
            for _ in range(calls):
                fn(k)
                k += 1
            samples[name].append((time.perf_counter() - start) / calls * 1e6)
    return {name: (median(values), min(values)) for name, values in samples.items()}


def controller_timers(controller, context):
    """(update timer, law timer, command) of a controller in a fixed-input context.

    The update timer calls ``EvalUniquePeriodicDiscreteUpdate`` with the
    context time nudged by 1 ns per call; the law timer calls
    ``compute_command`` on the same, pre-evaluated inputs. Raises
    BenchmarkError when the nudge does not defeat the cache or when the two
    disagree.
    """
    runs = _count_update_runs(controller, context, 5)
    if runs != 5:
        raise BenchmarkError(f"the controller update ran {runs} times in 5 nudged evaluations; "
                             "the timing would measure the cache")
    t0 = context.get_time()

    def update(k):
        context.SetTime(t0 + k * 1e-9)
        controller.EvalUniquePeriodicDiscreteUpdate(context)

    n = controller.position_gain.size
    x = controller.GetInputPort("estimated_state").Eval(context)
    args = (x[:n], x[n:]) + tuple(controller.GetInputPort(name).Eval(context) for name in (
        "X_WT_desired", "V_WT_desired", "F_TCP_W_measured", "selection", "F_TCP_W_desired"))
    command = np.asarray(controller.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0)
                         .get_value()).copy()
    direct = controller.compute_command(*args)
    if not np.allclose(command, direct, rtol=1e-12, atol=1e-15):
        raise BenchmarkError("the update and compute_command disagree: "
                             f"{command.tolist()} vs {direct.tolist()}")
    return update, (lambda k: controller.compute_command(*args)), command


def output_timer(system, context, *, nudge_time=False):
    """A timer of ``CalcOutput`` of all of a system's outputs into a preallocated output.

    ``nudge_time``: move the context time by 1 ns per call, so that a system
    that caches a time-dependent computation (the contact switch's
    transition) computes it every call.
    """
    output = system.AllocateOutput()
    if not nudge_time:
        return lambda k: system.CalcOutput(context, output)
    t0 = context.get_time()

    def timer(k):
        context.SetTime(t0 + k * 1e-9)
        system.CalcOutput(context, output)
    return timer


def _controller_variant(station, null_space):
    scenario = station.scenario
    config = copy.deepcopy(scenario.controller)
    config.null_space = null_space
    return HybridForceMotionController(
        station.plant, config, model_instance=station.robot_instance,
        time_constants_s=scenario.velocity_loop.time_constants_s,
        q_rest=list(scenario.initial_joint_positions_rad))


def _copy_inputs(source_system, source_context, system, context):
    for i in range(source_system.num_input_ports()):
        name = source_system.get_input_port(i).get_name()
        system.GetInputPort(name).FixValue(
            context, source_system.GetInputPort(name).EvalAbstract(source_context).Clone())


def _controller_timers(mid):
    """Timers of the four controller cases, and their commands."""
    station, root = mid.station, mid.root_context
    controller = station.systems["controller"]
    live = controller.GetMyContextFromRoot(root)
    mixed = np.asarray(controller.GetInputPort("selection").Eval(live)).copy()
    if not (mixed[5] > 0.5 and mixed.sum() == 1.0):
        raise BenchmarkError(f"expected z force-controlled at mid contact; selection {mixed}")
    posture = _controller_variant(station, PostureNullSpace(gain_per_s=1.0))
    timers, commands = {}, {}
    for label, system in (("", controller), ("_posture_null_space", posture)):
        for selection_name, selection in (("position", np.zeros(6)), ("mixed", mixed)):
            context = system.CreateDefaultContext()
            context.SetTime(live.get_time())
            _copy_inputs(controller, live, system, context)
            system.GetInputPort("selection").FixValue(context, selection)
            update, law, command = controller_timers(system, context)
            timers[f"controller_update_{selection_name}{label}"] = update
            timers[f"controller_law_{selection_name}{label}"] = law
            commands[f"controller_command_{selection_name}{label}_rad_per_s"] = command.tolist()
    return timers, commands


def time_fmu_environment_step(*, steps, repeats):
    """Per-step costs of FmuEnvironment from bench_fmu_environment.py's rig, us."""
    import bench_fmu_environment as fmu_bench
    from hybrid_systems.fmu_build import ensure_fmus

    ensure_fmus()
    levels = list(fmu_bench.PRICE_LIST_LEVELS)
    times, forces = fmu_bench.time_diagrams(
        ["plant", "python", "fmi2"] + [f"price_{level}" for level in levels], steps, repeats)
    calls = fmu_bench.time_fmu_calls(2, steps, repeats)
    step_cost = times["fmi2"] - times["plant"]
    price_list, previous = [], 0.0
    for level in levels:
        cumulative = times[f"price_{level}"] - times["plant"]
        price_list.append({"level": level, "piece": fmu_bench.PRICE_LIST_LEVELS[level],
                           "cumulative_us": cumulative, "increment_us": cumulative - previous})
        previous = cumulative
    return {
        "fmu_step_price_list": price_list,
        "fmu_rig_plant_alone_step_us": times["plant"],
        "fmu_environment_step_us": step_cost,
        "python_law_system_step_us": times["python"] - times["plant"],
        "fmu_do_step_us": calls["raw_do_step_us"],
        "fmu_set_step_get_us": calls["raw_set_step_get_us"],
        "fmu_wrapper_overhead_us": step_cost - calls["raw_do_step_us"],
        "fmu_rig_final_force_z_N": forces["fmi2"],
    }


def run_per_call(*, calls=2000, batches=7, fmu_steps=2000, fmu_repeats=5):
    """All per-call figures (dict of us, plus the mid-contact operating point)."""
    mid = mid_contact_context()
    try:
        station, root = mid.station, mid.root_context
        report = {"operating_point": {"time_s": mid.time_s, "selection": mid.selection.tolist(),
                                      "F_TCP_W_measured_z_N": mid.force_z_N},
                  "calls": calls, "batches": batches}
        timers, commands = _controller_timers(mid)
        sensor = station.systems["sensor"]
        sensor_context = fixed_input_context(sensor, sensor.GetMyContextFromRoot(root))
        timers["sensor_output"] = output_timer(sensor, sensor_context)
        timers["sensor_ideal_reading"] = lambda k: sensor.ideal_reading(sensor_context)
        for name in ("contact_switch", "reference"):
            system = station.systems[name]
            timers[f"{name}_outputs"] = output_timer(
                system, fixed_input_context(system, system.GetMyContextFromRoot(root)),
                nudge_time=True)
        figures = {}
        for name, (med, best) in time_interleaved(timers, calls=calls, batches=batches).items():
            figures[f"{name}_us"] = med
            figures[f"{name}_best_us"] = best
        figures.update(commands)
        figures.update(time_fmu_environment_step(steps=fmu_steps, repeats=fmu_repeats))
        report["figures"] = figures
        return report
    finally:
        mid.close()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000, help="calls per batch")
    parser.add_argument("--batches", type=int, default=7, help="batches (median)")
    parser.add_argument("--out", type=Path, default=None, help="also write the report as JSON")
    args = parser.parse_args(argv)
    report = run_per_call(calls=args.calls, batches=args.batches)
    for key, value in report["figures"].items():
        if key.endswith("_us"):
            print(f"{key:45s} {value:9.2f} us")
    if args.out is not None:
        print(f"wrote {write_json(args.out, report)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
