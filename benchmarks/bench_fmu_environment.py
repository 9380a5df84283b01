"""Benchmark: cost of the FmuEnvironment per communication step.

Run: ``python benchmarks/bench_fmu_environment.py [--steps N] [--repeats R]``.

In one run, on the same tool rig (a tool pressed 0.2 mm into a penalty wall,
plant step = communication step = 1 ms), it measures the wall time per step of

- the plant alone (no environment),
- a native Python LeafSystem computing the same spring-damper law
  ``F = max(0, k d + c v)`` from the same input ports, with the same state
  and update structure as FmuEnvironment (so the Drake/Python costs are equal),
- FmuEnvironment on the SpringDamperWall FMU (FMI 2.0 and FMI 3.0),

and, outside Drake, the FMU calls alone: fmpy's high-level
setReal/doStep/getReal, our raw-pointer set+step+get, and the raw doStep.
Wrapper overhead = FmuEnvironment - native Python system, per step (target
<= 25 us). Medians of ``repeats`` runs. Writes
benchmarks/results/bench_fmu_environment.json.
"""

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from pydrake.common.value import AbstractValue  # noqa: E402
from pydrake.multibody.math import SpatialForce  # noqa: E402
from pydrake.multibody.plant import ExternallyAppliedSpatialForce  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.framework import LeafSystem  # noqa: E402

from hybrid_systems.config import FmuEnvironment as FmuConfig  # noqa: E402
from hybrid_systems.config import FmuParameter  # noqa: E402
from hybrid_systems.environments.fmi_instance import FmuInstance  # noqa: E402
from hybrid_systems.environments.fmu import AddFmuEnvironment, TcpPointKinematics  # noqa: E402
from hybrid_systems.fmu_build import ensure_fmus, fmu_path  # noqa: E402
from hybrid_systems.per_step_dispatch import no_python_witness_functions  # noqa: E402

from rigs import build_tool_rig  # noqa: E402  (tests/rigs.py)

# The wall the FMU and the Python stand-in both model (set explicitly on the
# FMU: its defaults follow config.Wall, which may change).
STIFFNESS, DAMPING = 1.0e4, 20.0
DEPTH_M = 0.2e-3


# Decorated as FmuEnvironment is, so the rig prices what it pays.
@no_python_witness_functions
class _CouplingStructure(LeafSystem):
    """
    .. pydrake_system::

        name: _CouplingStructure
        input_ports:
        - plant_state
        output_ports:
        - applied_spatial_force

    FmuEnvironment's ports, states and update structure without an FMU:
    the ``plant_state`` input and its kinematics, the ``applied_spatial_force``
    abstract state and output, three discrete states (outputs, force, serial),
    a periodic unrestricted update ``self._update`` at ``period_s``."""

    def __init__(self, plant, period_s):
        super().__init__()
        tcp = plant.GetFrameByName("tcp")
        self._kinematics = TcpPointKinematics(plant, tcp)
        self._applied = ExternallyAppliedSpatialForce()
        self._applied.body_index = tcp.body().index()
        self._applied.p_BoBq_B = np.asarray(tcp.GetFixedPoseInBodyFrame().translation(), float)
        self._F = np.zeros(6)
        self._state_port = self.DeclareVectorInputPort("plant_state",
                                                       plant.num_multibody_states())
        self._outputs = self.DeclareDiscreteState(2)
        self._force = self.DeclareDiscreteState(3)
        self._serial = self.DeclareDiscreteState(1)
        self._state = self.DeclareAbstractState(AbstractValue.Make([self._applied]))
        self.DeclareStateOutputPort("applied_spatial_force", self._state)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._update)


class PythonSpringDamperWall(_CouplingStructure):
    """Same law as the SpringDamperWall FMU, in Python.

    .. pydrake_system::

        name: PythonSpringDamperWall
        input_ports:
        - plant_state
        output_ports:
        - applied_spatial_force
        - F_contact_W

    ``F = max(0, k d + c v)`` for penetration ``d = -z_TCP > 0`` (wall at
    z = 0), applied along +z at the TCP; same ports, kinematics
    (:class:`TcpPointKinematics`), states and periodic unrestricted update as
    FmuEnvironment (the reference of the benchmark).
    """

    def __init__(self, plant, period_s):
        super().__init__(plant, period_s)
        self.DeclareStateOutputPort("F_contact_W", self._force)

    def _update(self, context, state):
        int(context.get_discrete_state(self._serial).GetAtIndex(0))
        p_WT, v_WT = self._kinematics.position_velocity(self._state_port.Eval(context))
        d = -float(p_WT[2])
        v = -float(v_WT[2])
        force = max(0.0, STIFFNESS * d + DAMPING * v) if d > 0 else 0.0
        outputs = np.array([force, max(d, 0.0)])
        previous = context.get_discrete_state(self._outputs).GetAtIndex(0)
        state.get_mutable_discrete_state(self._outputs).set_value(outputs)
        state.get_mutable_discrete_state(self._force).set_value(np.array([0.0, 0.0, -force]))
        if force != previous:
            self._F[5] = force
            self._applied.F_Bq_W = SpatialForce(self._F)
            state.get_mutable_abstract_state(self._state).set_value([self._applied])
        state.get_mutable_discrete_state(self._serial).SetAtIndex(0, 1.0)


#: The in-loop price list: each level adds one piece of what a Python system
#: stepping at 1 ms with FmuEnvironment's structure does (level: description).
PRICE_LIST_LEVELS = {
    1: "Python system, empty periodic unrestricted update (pydrake's dispatch)",
    2: "+ read the plant's state vector port",
    3: "+ TCP position and velocity (TcpPointKinematics)",
    4: "+ one discrete-state write",
    5: "+ two more discrete-state writes",
    6: "+ build the SpatialForce",
    7: "+ write it to the abstract state (list -> C++ vector)",
}


class InLoopPriceSystem(_CouplingStructure):
    """
    .. pydrake_system::

        name: InLoopPriceSystem
        input_ports:
        - plant_state
        output_ports:
        - applied_spatial_force

    Does the first ``level`` pieces of :data:`PRICE_LIST_LEVELS` in a periodic
    unrestricted update at the plant step, and nothing else. The applied force
    it writes is of order 1e-3 N (it varies every step, as a contact force
    does, so the write is never skipped), on the tool at the TCP.
    """

    def __init__(self, plant, level):
        super().__init__(plant, plant.time_step())
        self._level = int(level)
        self._count = 0

    def _update(self, context, state):
        level = self._level
        if level < 2:
            return
        x = self._state_port.Eval(context)
        if level < 3:
            return
        self._kinematics.position_velocity(x)
        if level < 4:
            return
        state.get_mutable_discrete_state(self._outputs).set_value(np.array([1.0, 0.0]))
        if level < 5:
            return
        state.get_mutable_discrete_state(self._force).set_value(np.array([0.0, 0.0, 1.0]))
        state.get_mutable_discrete_state(self._serial).SetAtIndex(0, float(self._count))
        if level < 6:
            return
        self._count += 1
        self._F[5] = 1e-3 * (self._count % 7)
        self._applied.F_Bq_W = SpatialForce(self._F)
        if level < 7:
            return
        state.get_mutable_abstract_state(self._state).set_value([self._applied])


def _rig(kind):
    rig = build_tool_rig([0.0, 0.02, 0.1], [0.001, 0.001, -DEPTH_M])
    builder, plant = rig["builder"], rig["plant"]
    closer = None
    if kind == "python":
        system = builder.AddSystem(PythonSpringDamperWall(plant, plant.time_step()))
        builder.Connect(plant.get_state_output_port(), system.GetInputPort("plant_state"))
        builder.Connect(system.GetOutputPort("applied_spatial_force"),
                        plant.GetInputPort("applied_spatial_force"))
    elif kind.startswith("price_"):
        system = builder.AddSystem(InLoopPriceSystem(plant, int(kind.split("_")[1])))
        builder.Connect(plant.get_state_output_port(), system.GetInputPort("plant_state"))
        builder.Connect(system.GetOutputPort("applied_spatial_force"),
                        plant.GetInputPort("applied_spatial_force"))
    elif kind.startswith("fmi"):
        version = int(kind[3])
        config = FmuConfig(fmu_path=str(fmu_path("SpringDamperWall", version)), offset_m=0.0,
                           parameters=[FmuParameter("wall_position", 0.0, "m"),
                                       FmuParameter("stiffness", STIFFNESS, "N/m"),
                                       FmuParameter("damping", DAMPING, "N.s/m")])
        closer = AddFmuEnvironment(builder=builder, plant=plant, config=config, X_WT0=None)
    return builder.Build(), closer


def time_diagrams(kinds, steps, repeats):
    """Median wall time per plant step (= communication step), us, per kind.

    The repetitions are interleaved across the kinds so that a change of the
    machine's load during the run affects all of them alike.
    """
    built = {kind: _rig(kind) for kind in kinds}
    samples = {kind: [] for kind in kinds}
    forces = {}
    try:
        for _ in range(repeats):
            for kind, (diagram, closer) in built.items():
                simulator = Simulator(diagram)
                simulator.AdvanceTo(0.1)  # in contact from ~0.03 s
                t0 = simulator.get_context().get_time()
                start = time.perf_counter()
                simulator.AdvanceTo(t0 + steps * 1e-3)
                samples[kind].append((time.perf_counter() - start) / steps * 1e6)
                if closer is not None:
                    forces[kind] = float(closer.GetOutputPort("F_contact_W").Eval(
                        closer.GetMyContextFromRoot(simulator.get_context()))[2])
    finally:
        for _, closer in built.values():
            if closer is not None:
                closer.close()
    return {kind: float(np.median(v)) for kind, v in samples.items()}, forces


def time_fmu_calls(version, steps, repeats):
    """Median us per call outside Drake: fmpy high level set+step+get, our
    raw set+step+get, raw doStep only."""
    path = fmu_path("SpringDamperWall", version)
    results = {}
    with FmuInstance(path, inputs=["tool_position", "tool_velocity"]) as fmu:
        fmu.input_values[0] = DEPTH_M
        md_vars = {v.name: v.valueReference for v in fmu.model_description.modelVariables}
        vr_in = [md_vars["tool_position"], md_vars["tool_velocity"]]
        vr_out = [md_vars["contact_force"], md_vars["penetration"]]
        high = fmu._fmu
        setter = high.setReal if version == 2 else high.setFloat64
        getter = high.getReal if version == 2 else high.getFloat64

        def fmpy_calls():
            t = fmu.time
            for _ in range(steps):
                setter(vr_in, [DEPTH_M, 0.0])
                high.doStep(t, 1e-3)
                getter(vr_out)
                t += 1e-3
            fmu.time = t

        def raw_calls():
            for _ in range(steps):
                fmu.step(1e-3)

        c = fmu._component
        do_step = fmu._raw_do_step

        def raw_do_step():
            t = fmu.time
            if version == 2:
                for _ in range(steps):
                    do_step(c, t, 1e-3, 0)
                    t += 1e-3
            else:
                refs = fmu._do_step_refs
                for _ in range(steps):
                    do_step(c, t, 1e-3, False, *refs)
                    t += 1e-3
            fmu.time = t

        for name, fn in (("fmpy_set_step_get_us", fmpy_calls), ("raw_set_step_get_us", raw_calls),
                         ("raw_do_step_us", raw_do_step)):
            samples = []
            for _ in range(repeats):
                start = time.perf_counter()
                fn()
                samples.append((time.perf_counter() - start) / steps * 1e6)
            results[name] = float(np.median(samples))
    return results


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="plant steps per repetition")
    parser.add_argument("--repeats", type=int, default=7, help="repetitions (median)")
    parser.add_argument("--out", type=Path,
                        default=ROOT / "benchmarks" / "results" / "bench_fmu_environment.json")
    args = parser.parse_args(argv)
    ensure_fmus()
    times, forces = time_diagrams(["plant", "python", "fmi2", "fmi3"], args.steps, args.repeats)
    plant_only, python_law = times["plant"], times["python"]
    report = {
        "description": "wall time per 1 ms communication step (median of repeats), us",
        "steps": args.steps, "repeats": args.repeats,
        "machine": {"python": platform.python_version(), "processor": platform.processor(),
                    "machine": platform.machine()},
        "plant_only_us": plant_only,
        "python_law_system_us": python_law,
        "python_law_system_cost_us": python_law - plant_only,
        "target_wrapper_overhead_us": 25.0,
    }
    for version in (2, 3):
        fmu_time, force = times[f"fmi{version}"], forces[f"fmi{version}"]
        calls = time_fmu_calls(version, args.steps, args.repeats)
        key = f"fmi{version}"
        report[key] = {
            "fmu_environment_us": fmu_time,
            "fmu_environment_cost_us": fmu_time - plant_only,
            "wrapper_overhead_vs_python_law_us": fmu_time - python_law,
            "ratio_fmu_environment_to_python_law": (fmu_time - plant_only)
            / (python_law - plant_only),
            "final_force_z_N": force,
            **calls,
        }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"plant alone:                 {plant_only:8.1f} us/step")
    print(f"+ Python law system:         {python_law:8.1f} us/step "
          f"(system cost {python_law - plant_only:.1f} us)")
    for version in (2, 3):
        r = report[f"fmi{version}"]
        print(f"+ FmuEnvironment FMI {version}:      {r['fmu_environment_us']:8.1f} us/step "
              f"(system cost {r['fmu_environment_cost_us']:.1f} us, "
              f"{r['ratio_fmu_environment_to_python_law']:.2f} x the Python law; "
              f"overhead vs Python law {r['wrapper_overhead_vs_python_law_us']:+.1f} us, "
              "target <= 25 us)")
        print(f"  FMU calls alone: fmpy set+step+get {r['fmpy_set_step_get_us']:.2f} us, "
              f"raw set+step+get {r['raw_set_step_get_us']:.2f} us, "
              f"raw doStep {r['raw_do_step_us']:.2f} us")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
