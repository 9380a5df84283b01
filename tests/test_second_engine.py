"""A second engine for every shipped FMU: each runs in fmpy and in DNV's libcosim with the same
parameters and input sequence, and their outputs agree (docs/fmus.md, "Two engines").

libcosim (libcosimpy 0.0.6) loads FMI 1.0 and 2.0 FMUs only, so the FMI 2.0 archives run in
both engines; the FMI 3.0 archives, built from the same sources, are tied to them in fmpy.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from hybrid_systems import config as cfg
from hybrid_systems.fmu_build import ensure_controller_fmu, ensure_fmu

pytest.importorskip("libcosimpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402

H = 1e-3
STEPS = 400
#: Outputs equal to this (absolute): both engines call the same binary with the same doubles,
#: so anything but round-off in the transfer would show.
TOLERANCE = 1e-12


def _wiggle(k):
    t = k * H
    w = 2 * math.pi * 5.0
    return {"tool_position": 0.004 + 0.01 * math.sin(w * t), "tool_velocity": 0.01 * w * math.cos(w * t)}


def _arm_commands(k):
    t = k * H
    values = {f"qdot_cmd_{i}": 0.3 * math.sin(2 * math.pi * (1.0 + 0.4 * i) * t + i)
              for i in range(1, 8)}
    values["contact_force"] = max(0.0, 3.0 * math.sin(2 * math.pi * 3.0 * t))
    return values


@pytest.fixture(scope="module")
def controller_case():
    return make_controller_case()


def make_controller_case():
    """The Fig. 5 controller's parameters (its switch on); inputs that touch and release."""
    from hybrid_systems.control.fmu_controller import controller_parameters
    from hybrid_systems.control.systems import HybridForceMotionController
    from hybrid_systems.robots import robot_plant

    plant, instance, _ = robot_plant(cfg.Scenario())
    controller = HybridForceMotionController(plant, cfg.ModifiedHybridController(),
                                             model_instance=instance, time_constants_s=[0.03] * 7,
                                             q_rest=np.zeros(7))
    switch = cfg.ContactSwitchConfig(directions=["z"], threshold_N=0.3, release_threshold_N=0.1,
                                     return_to_position_after_s=0.05, desired_force=[0.0])
    parameters = controller_parameters(controller, switch_config=switch)
    from hybrid_systems.arm import YUMI_HOME_Q, yumi_tcp_pose
    from hybrid_systems.control.switch_reference import pose_vector_from_transform

    q0 = np.asarray(YUMI_HOME_Q, float)
    pose = pose_vector_from_transform(yumi_tcp_pose(q0))

    def inputs(k):
        t = k * H
        values = {f"q_{i}": q0[i - 1] + 0.05 * math.sin(3 * t + i) for i in range(1, 8)}
        values.update({f"qd_{i}": 0.15 * math.cos(3 * t + i) for i in range(1, 8)})
        values.update({f"pose_desired_{a}": v for a, v in
                       zip(("qw", "qx", "qy", "qz", "x", "y", "z"), pose)})
        values["pose_desired_z"] = pose[6] - 0.03 * t
        values["wrench_measured_fz"] = -max(0.0, 2.0 * math.sin(2 * math.pi * 4.0 * t))
        return values

    return ensure_controller_fmu(7, 2), parameters, inputs


def _cases(controller_case):
    return {
        "GuidedSpring": (ensure_fmu("GuidedSpring", 2), {"spring_stiffness": 1000.0}, _wiggle),
        "SpringDamperWall": (ensure_fmu("SpringDamperWall", 2), {"stiffness": 2e4}, _wiggle),
        "VelocityControlledArm": (ensure_fmu("VelocityControlledArm", 2), {"output_lead": 1.0},
                                  _arm_commands),
        "CartesianApproach": (ensure_fmu("CartesianApproach", 2), {"start_delay": 0.05},
                              lambda k: {}),
        "HybridController7": controller_case,
    }


def run_fmpy(path, parameters, inputs, steps=STEPS, version=2):
    """Outputs (steps, n_outputs) after each doStep, and their names."""
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    unzipped = extract(str(path))
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu = cls(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="fmpy")
    fmu.instantiate()
    set_, get = ((fmu.setReal, fmu.getReal) if version == 2 else (fmu.setFloat64, fmu.getFloat64))
    if version == 2:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=0.0)
    set_([vr[k] for k in parameters], list(parameters.values()))
    fmu.exitInitializationMode()
    rows = []
    for k in range(steps):
        values = inputs(k)
        if values:
            set_([vr[n] for n in values], list(values.values()))
        fmu.doStep(k * H, H)
        rows.append(get([vr[n] for n in outputs]))
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return np.array(rows), outputs


def run_libcosim(path, parameters, inputs, outputs, steps=STEPS):
    """The same in libcosim: parameters as initial values, the inputs through an override
    manipulator before each step, the outputs through a last-value observer."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))  # integer ns
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="cosim"))
    vr = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    for name, value in parameters.items():
        assert execution.real_initial_value(index, vr[name], float(value)), name
    manipulator = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    execution.add_manipulator(manipulator)
    execution.add_observer(observer)
    rows = []
    for k in range(steps):
        values = inputs(k)
        if values:
            manipulator.slave_real_values(index, [vr[n] for n in values], list(values.values()))
        assert execution.step(), f"libcosim step {k} failed"
        rows.append(observer.last_real_values(index, [vr[n] for n in outputs]))
    return np.array(rows)


@pytest.mark.parametrize("model", ["GuidedSpring", "SpringDamperWall", "VelocityControlledArm",
                                   "CartesianApproach", "HybridController7"])
def test_fmpy_and_libcosim_give_the_same_outputs(model, controller_case):
    path, parameters, inputs = _cases(controller_case)[model]
    expected, names = run_fmpy(path, parameters, inputs)
    got = run_libcosim(path, parameters, inputs, names)
    assert got.shape == expected.shape
    assert np.ptp(expected, axis=0).max() > 1e-3, "the outputs must move for the test to mean"
    worst = np.abs(got - expected).max(axis=0)
    assert worst.max() <= TOLERANCE, dict(zip(names, worst))
    if model == "HybridController7":  # the switch went to force control and back
        switched = expected[:, names.index("selection_active_z")]
        assert set(switched.tolist()) == {0.0, 1.0} and np.count_nonzero(np.diff(switched)) >= 2


@pytest.mark.parametrize("model", ["GuidedSpring", "SpringDamperWall", "VelocityControlledArm",
                                   "CartesianApproach", "HybridController7"])
def test_the_fmi3_archive_gives_the_fmi2_outputs(model, controller_case):
    """libcosim cannot load FMI 3.0: the FMI 3.0 build of the same sources is tied to the
    FMI 2.0 build (which both engines ran) in fmpy, exactly."""
    path, parameters, inputs = _cases(controller_case)[model]
    path3 = (ensure_controller_fmu(7, 3) if model == "HybridController7"
             else ensure_fmu(model, 3))
    two, names = run_fmpy(path, parameters, inputs)
    three, names3 = run_fmpy(path3, parameters, inputs, version=3)
    assert names3 == names
    assert np.array_equal(two, three)
