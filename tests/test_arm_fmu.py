"""The VelocityControlledArm FMU (fmus/src/models/velocity_controlled_arm.c, docs/fmus.md).

Checked against independent computations: the joint lag against the Drake
plant's own discretization (velocity_loop.design.ideal_lag_discretization),
the TCP pose and velocity against Drake's kinematics of the same arm at the
FMU's joint positions, the wrench against the sensor frame Drake reads, and
the chain parameters read from the plant against the generator's defaults.
"""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from hybrid_systems.arm_fmu import arm_fmu_parameters, chain_parameters, environment_axis_offset
from hybrid_systems.fmu_build import ensure_fmu
from hybrid_systems.fmu_models import MODELS
from hybrid_systems.scenario import load_scenario

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

ARM = "VelocityControlledArm"
N = 7
ROOT = Path(__file__).resolve().parents[1]


class Arm:
    """fmpy driver of the arm FMU (FMI 2 or 3)."""

    def __init__(self, version, path=None):
        path = str(path or ensure_fmu(ARM, version))
        self.version = version
        self.md = read_model_description(path)
        self.dir = extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=self.dir, instanceName="arm",
                       modelIdentifier=self.md.coSimulation.modelIdentifier)
        self.fmu.instantiate()
        self.t = 0.0

    def set(self, values):
        if values:
            setter = self.fmu.setReal if self.version == 2 else self.fmu.setFloat64
            setter([self.vr[k] for k in values], [float(v) for v in values.values()])

    def get(self, names):
        getter = self.fmu.getReal if self.version == 2 else self.fmu.getFloat64
        return np.array(getter([self.vr[n] for n in names]))

    def init(self, parameters=None):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.set(parameters or {})
        self.fmu.exitInitializationMode()
        return self

    def step(self, h):
        self.fmu.doStep(self.t, h)
        self.t += h

    def close(self):
        self.fmu.freeInstance()  # any mode (terminate is for step mode only)
        shutil.rmtree(self.dir, ignore_errors=True)


Q = [f"q_{i}" for i in range(1, N + 1)]
QD = [f"qd_{i}" for i in range(1, N + 1)]
CMD = [f"qdot_cmd_{i}" for i in range(1, N + 1)]
P_TCP = [f"tcp_{c}" for c in "xyz"]
QUAT = [f"tcp_q{c}" for c in "wxyz"]
V_TCP = [f"tcp_{k}{c}" for k in "wv" for c in "xyz"]
W_TCP = [f"wrench_tcp_{k}{c}" for k in "tf" for c in "xyz"]
W_SENSOR = [f"wrench_sensor_{k}{c}" for k in "tf" for c in "xyz"]


@pytest.fixture
def arm_factory():
    arms = []

    def make(version, path=None):
        arms.append(Arm(version, path))
        return arms[-1]

    yield make
    for a in arms:
        a.close()


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(ROOT / "scenarios" / "fig5_designed_fmu.yaml", "fig5_designed_fmu")[0]


@pytest.fixture(scope="module")
def drake_arm(scenario):
    from hybrid_systems.robots import robot_plant
    plant, instance, context = robot_plant(scenario)
    return plant, instance


def _commands(t):
    """A joint velocity profile that exercises every joint, rad/s."""
    return 0.2 * np.sin(2 * np.pi * (0.7 + 0.3 * np.arange(N)) * t + np.arange(N))


@pytest.mark.parametrize("version", (2, 3))
def test_validation_and_fmutool_have_no_problems(version):
    path = ensure_fmu(ARM, version)
    assert validate_fmu(str(path)) == []
    exe = shutil.which("fmutool")
    if exe is None:
        pytest.skip("fmutool (package fmu-manipulation-toolbox) is not installed")
    proc = subprocess.run([exe, "-input", str(path), "-check"], capture_output=True, text=True,
                          timeout=120)
    text = proc.stdout + proc.stderr
    assert "Generic Conformity Checks" in text and proc.returncode == 0, text
    assert not [line for line in text.splitlines() if line.startswith(("ERROR", "WARNING"))]
    names = set(zipfile.ZipFile(path).namelist())
    assert {"sources/serial_chain.c", "sources/serial_chain.h"} <= names


@pytest.mark.parametrize("version", (2, 3))
def test_start_values_of_binary_equal_the_xml(version, arm_factory):
    arm = arm_factory(version)
    if version == 2:
        arm.fmu.setupExperiment(startTime=0.0)
        arm.fmu.enterInitializationMode()
    else:
        arm.fmu.enterInitializationMode(startTime=0.0)
    for v in arm.md.modelVariables:
        if v.causality in ("parameter", "input"):
            assert arm.get([v.name])[0] == float(v.start), v.name


@pytest.mark.parametrize("version", (2, 3))
def test_joint_lag_is_the_drake_plant_discretization(version, arm_factory):
    """q, q' after commands held over 5 ms communication steps equal x[k+1] = A x[k] + B u[k]
    of the ideal loop at the 1 ms plant step, T_VR different per joint."""
    from hybrid_systems.velocity_loop.design import ideal_lag_discretization

    T = 0.01 + 0.01 * np.arange(N)
    q0 = np.linspace(-0.5, 0.5, N)
    params = {f"time_constant_{i + 1}": T[i] for i in range(N)}
    params.update({f"q_initial_{i + 1}": q0[i] for i in range(N)})
    arm = arm_factory(version).init(params)
    A, B = ideal_lag_discretization(T, 1e-3)
    x = np.concatenate([np.zeros(N), np.zeros(N)])  # [q - q0; q']
    for k in range(60):
        u = _commands(arm.t)
        arm.set(dict(zip(CMD, u)))
        arm.step(5e-3)
        for _ in range(5):
            x = A @ x + B @ u
        np.testing.assert_allclose(arm.get(Q), q0 + x[:N], rtol=0, atol=1e-13)
        np.testing.assert_allclose(arm.get(QD), x[N:], rtol=0, atol=1e-14)
    assert np.ptp(arm.get(QD)) > 0.05  # it moved


def test_a_shortened_last_substep_is_the_exact_lag(arm_factory):
    """h = 2.5 dt: two full sub-steps and an exact half one (a = exp(-h_s/T))."""
    arm = arm_factory(2).init({"time_constant_1": 0.02})
    arm.set({"qdot_cmd_1": 1.0})
    arm.step(2.5e-3)
    v, q = 0.0, 0.0
    for hs in (1e-3, 1e-3, 0.5e-3):
        a = np.exp(-hs / 0.02)
        v = a * v + (1 - a)
        q += hs * v
    assert arm.get(["qd_1"])[0] == pytest.approx(v, abs=1e-15)
    assert arm.get(["q_1"])[0] - 0.3269 == pytest.approx(q, abs=1e-15)


@pytest.mark.parametrize("version", (2, 3))
def test_tcp_pose_and_velocity_equal_drakes_kinematics(version, arm_factory, drake_arm):
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, instance = drake_arm
    tcp = plant.GetFrameByName("tcp")
    context = plant.CreateDefaultContext()
    arm = arm_factory(version).init()
    for k in range(40):
        arm.set(dict(zip(CMD, 5 * _commands(arm.t))))
        arm.step(0.01)
        q, qd = arm.get(Q), arm.get(QD)
        plant.SetPositions(context, instance, q)
        X_WT = tcp.CalcPoseInWorld(context)
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, tcp,
                                              np.zeros(3), plant.world_frame(),
                                              plant.world_frame())
        np.testing.assert_allclose(arm.get(P_TCP), X_WT.translation(), rtol=0, atol=1e-12)
        R = Quaternion(arm.get(QUAT)).rotation()
        np.testing.assert_allclose(R, X_WT.rotation().matrix(), rtol=0, atol=1e-12)
        assert arm.get(QUAT)[0] >= 0
        np.testing.assert_allclose(arm.get(V_TCP), J @ qd, rtol=0, atol=1e-12)
    assert np.linalg.norm(arm.get(V_TCP)) > 0.05


def test_tool_coordinates_and_wrench_mapping(arm_factory, drake_arm, scenario):
    """tool_position = a . p_WT - offset, tool_velocity = a . v_WT; the wrench of +F a at the
    TCP about the TCP in W and about the F/T weld's child frame (Drake's sensor frame) in it."""
    plant, instance = drake_arm
    params = arm_fmu_parameters(scenario)
    # A slanted axis (normalized by the FMU), so that the force has a lever about S.
    params.update(environment_axis_x=1.0, environment_axis_y=0.5, environment_axis_z=-2.0)
    axis = np.array([params[f"environment_axis_{c}"] for c in "xyz"])
    axis /= np.linalg.norm(axis)
    arm = arm_factory(2).init(params)
    arm.set(dict(zip(CMD, _commands(0.0))))
    arm.step(0.02)
    force = 2.5
    arm.set({"contact_force": force})
    arm.step(0.01)
    p, v = arm.get(P_TCP), arm.get(V_TCP)[3:]
    x, xd = arm.get(["tool_position", "tool_velocity"])
    assert x == pytest.approx(axis @ p - params["environment_offset"], abs=1e-15)
    assert xd == pytest.approx(axis @ v, abs=1e-15)
    np.testing.assert_allclose(arm.get(W_TCP), np.r_[np.zeros(3), force * axis], atol=1e-15)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, instance, arm.get(Q))
    S = plant.GetJointByName("ft_sensor_weld").frame_on_child()
    X_WS = S.CalcPoseInWorld(context)
    f_S = X_WS.rotation().inverse() @ (force * axis)
    p_ST_S = X_WS.inverse() @ p
    np.testing.assert_allclose(arm.get(W_SENSOR), np.r_[np.cross(p_ST_S, f_S), f_S],
                               rtol=0, atol=1e-12)
    assert abs(arm.get(W_SENSOR)[:3]).max() > 0.1  # the 0.0966 m lever shows


def test_at_the_start_the_tool_is_gap_above_the_environment(arm_factory, scenario):
    params = arm_fmu_parameters(scenario)
    arm = arm_factory(3).init(params)
    assert arm.get(["tool_position"])[0] == pytest.approx(-scenario.environment.gap_m, abs=1e-12)


def test_chain_read_from_the_plant_gives_the_defaults_kinematics(arm_factory, drake_arm):
    """The generator's defaults (arm.py's table) and the chain read from Drake's plant are
    the same arm, to round-off (arm.py's table is what the URDF was written from)."""
    plant, instance = drake_arm
    params = chain_parameters(plant, instance, sensor_weld_name="ft_sensor_weld",
                              tcp_frame_name="tcp")
    starts = {v.name: v.start for v in MODELS[ARM].variables}
    assert set(params) <= set(starts)
    assert max(abs(params[k] - starts[k]) for k in params) < 1e-12
    q = {f"q_initial_{i}": 0.3 * i - 1.0 for i in range(1, N + 1)}
    a = arm_factory(2).init(q)
    b = arm_factory(2).init({**q, **params})
    for arm in (a, b):
        arm.set(dict(zip(CMD, _commands(0.1))))
        arm.step(0.05)
    np.testing.assert_allclose(a.get(P_TCP + QUAT + V_TCP), b.get(P_TCP + QUAT + V_TCP),
                               rtol=0, atol=1e-12)


def test_bad_parameters_are_rejected_with_a_reason(arm_factory):
    from fmpy.fmi1 import FMICallException

    arm = arm_factory(2)
    arm.fmu.setupExperiment(startTime=0.0)
    arm.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):  # min: T_VR > 0
        arm.set({"time_constant_3": 0.0})
    arm.set({f"chain_axis2_{c}": 0.0 for c in "xyz"})
    with pytest.raises(FMICallException):
        arm.fmu.exitInitializationMode()


def test_export_refuses_what_the_arm_fmu_is_not(scenario):
    import copy

    from hybrid_systems import config as cfg
    from hybrid_systems.errors import ConfigError

    pi = copy.deepcopy(scenario)
    pi.velocity_loop = cfg.PiVelocityLoop()
    with pytest.raises(ConfigError, match="IdealVelocityLoop"):
        arm_fmu_parameters(pi)
    with pytest.raises(ConfigError, match="GuidedSpring"):
        environment_axis_offset(cfg.NoEnvironment(), np.zeros(3))


@pytest.mark.parametrize("version", (2, 3))
def test_the_reference_fmu_is_straight_approach(version):
    """CartesianApproach's outputs at the end of each step equal the Drake reference's
    Python law (switch_reference.straight_approach) at that time, with a delay and a hold."""
    from hybrid_systems.control.switch_reference import straight_approach

    path = str(ensure_fmu("CartesianApproach", version))
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(path)
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu = cls(guid=md.guid, unzipDirectory=unzipped, instanceName="ref",
              modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate()
    set_, get = (fmu.setReal, fmu.getReal) if version == 2 else (fmu.setFloat64, fmu.getFloat64)
    params = dict(start_x=0.4, start_y=-0.2, start_z=0.18, direction_x=1.0, direction_y=0.0,
                  direction_z=-1.0, speed=0.05, distance=0.01, start_delay=0.02)
    if version == 2:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=0.0)
    set_([vr[k] for k in params], list(params.values()))
    fmu.exitInitializationMode()
    u = np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0)
    start = np.array([0.4, -0.2, 0.18])
    names = [f"pose_desired_{c}" for c in "xyz"] + [f"twist_desired_v{c}" for c in "xyz"]
    try:
        for k in range(400):
            fmu.doStep(k * 1e-3, 1e-3)
            p, v = straight_approach((k + 1) * 1e-3, start, u, 0.05, 0.01, 0.02)
            np.testing.assert_allclose(get([vr[n] for n in names]), np.r_[p, v], atol=1e-15)
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)


@pytest.mark.parametrize("model,version", [(ARM, 3), ("CartesianApproach", 2)])
def test_rebuilt_from_the_archive_sources_it_gives_the_same_outputs(model, version, tmp_path):
    """The archive carries everything to rebuild it (fmpy's CMake build, warnings as errors)."""
    from fmpy.build import build_platform_binary
    from fmpy.util import create_zip_archive

    shipped = ensure_fmu(model, version)
    unzipped = tmp_path / "unzipped"
    with zipfile.ZipFile(shipped) as zf:
        zf.extractall(unzipped)
    shutil.rmtree(unzipped / "binaries")
    build_platform_binary(unzipped.resolve(), build_dir=None, all_warnings=True,
                          cmake_options={"CMAKE_COMPILE_WARNING_AS_ERROR:BOOL": "ON"})
    rebuilt = tmp_path / f"{model}_rebuilt.fmu"
    create_zip_archive(rebuilt, unzipped)
    assert validate_fmu(str(rebuilt)) == []
    outputs = {}
    for label, path in (("ours", shipped), ("rebuilt", rebuilt)):
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        names = [v.name for v in md.modelVariables if v.causality == "output"]
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        d = extract(str(path))
        cls = FMU2Slave if version == 2 else FMU3Slave
        fmu = cls(guid=md.guid, unzipDirectory=d, instanceName=label,
                  modelIdentifier=md.coSimulation.modelIdentifier)
        fmu.instantiate()
        set_, get = ((fmu.setReal, fmu.getReal) if version == 2
                     else (fmu.setFloat64, fmu.getFloat64))
        if version == 2:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
        else:
            fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        rows = []
        for k in range(100):
            if inputs:
                set_([vr[n] for n in inputs],
                     [0.2 * np.sin(0.05 * k + i) for i in range(len(inputs))])
            fmu.doStep(k * 1e-2, 1e-2)
            rows.append(get([vr[n] for n in names]))
        fmu.freeInstance()
        shutil.rmtree(d, ignore_errors=True)
        outputs[label] = np.array(rows)
    assert np.ptp(outputs["ours"], axis=0).max() > 1e-3
    np.testing.assert_allclose(outputs["rebuilt"], outputs["ours"], rtol=1e-12, atol=1e-14)
