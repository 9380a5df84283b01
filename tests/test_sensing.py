"""Tests of the wrist F/T sensor (hybrid_systems.sensing).

The arm is held still by joint torques that exactly balance gravity and the
applied external wrench (tau = -tau_g - J^T F), so after one plant step the
weld's reaction is static. Signs: an environment wrench W_e applied ON the tool
at the TCP means the tool exerts -W_e on the environment.
"""

import numpy as np
import pytest

from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import AddMultibodyPlant, ExternallyAppliedSpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from hybrid_systems.arm import GRIPPER_BODY_NAME, TCP_FRAME_NAME, YUMI_HOME_Q, add_yumi_right_arm
from hybrid_systems.config import FtSensorConfig, default_plant_config
from hybrid_systems.errors import ConfigError
from hybrid_systems.sensing import AddWristForceTorqueSensor, noise_sample


def _rig(config, *, wrench_on_tool=None, point_in_gripper=None, torques=None):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(default_plant_config(), builder)
    add_yumi_right_arm(plant)
    plant.Finalize()
    sensor = AddWristForceTorqueSensor(builder=builder, plant=plant, config=config)
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    ctx = plant.GetMyMutableContextFromRoot(root)
    plant.SetPositions(ctx, YUMI_HOME_Q)
    tcp = plant.GetFrameByName(TCP_FRAME_NAME)
    gripper = plant.GetBodyByName(GRIPPER_BODY_NAME)
    W = np.zeros(6) if wrench_on_tool is None else np.asarray(wrench_on_tool, dtype=float)
    p_G = tcp.GetFixedPoseInBodyFrame().translation() if point_in_gripper is None else \
        np.asarray(point_in_gripper, dtype=float)
    if torques is None:
        # Static balance: M v' = tau + tau_g + J_q^T W = 0 with J_q the Jacobian of the point q.
        Jq = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, gripper.body_frame(),
                                               p_G, plant.world_frame(), plant.world_frame())
        torques = -plant.CalcGravityGeneralizedForces(ctx) - Jq.T @ W
    plant.get_actuation_input_port().FixValue(ctx, torques)
    force = ExternallyAppliedSpatialForce()
    force.body_index = gripper.index()
    force.p_BoBq_B = p_G
    force.F_Bq_W = SpatialForce(W[:3], W[3:])
    plant.get_applied_spatial_force_input_port().FixValue(ctx, [force])
    return diagram, root, plant, sensor


def _reading(sensor, root):
    return sensor.GetOutputPort("F_TCP_W_measured").Eval(sensor.GetMyContextFromRoot(root))


def test_static_push_up_reads_tool_pressing_down():
    diagram, root, plant, sensor = _rig(FtSensorConfig(), wrench_on_tool=[0, 0, 0, 0, 0, 10.0])
    # Before the first step the sampled reaction is empty: the reading is 0, not -weight.
    np.testing.assert_array_equal(_reading(sensor, root), np.zeros(6))
    Simulator(diagram, root).AdvanceTo(0.001)
    ctx = plant.GetMyContextFromRoot(root)
    assert np.max(np.abs(plant.GetVelocities(ctx))) < 1e-12  # held still
    reading = _reading(sensor, root)
    expected = np.array([0, 0, 0, 0, 0, -10.0])
    assert np.linalg.norm(reading - expected) <= 1e-6 * 10.0


def test_static_general_wrench_off_tcp():
    """A wrench applied at a point 3 cm off the TCP: torque about the TCP is r x f."""
    W_on_tool = np.array([0.2, -0.1, 0.05, 3.0, -2.0, 8.0])
    p_G = np.array([0.03, -0.01, 0.05])  # in the gripper frame
    diagram, root, plant, sensor = _rig(FtSensorConfig(), wrench_on_tool=W_on_tool,
                                        point_in_gripper=p_G)
    Simulator(diagram, root).AdvanceTo(0.001)
    ctx = plant.GetMyContextFromRoot(root)
    X_WG = plant.GetBodyByName(GRIPPER_BODY_NAME).EvalPoseInWorld(ctx)
    p_WT = plant.GetFrameByName(TCP_FRAME_NAME).CalcPoseInWorld(ctx).translation()
    r = X_WG.multiply(p_G) - p_WT
    on_tool_about_T = np.r_[W_on_tool[:3] + np.cross(r, W_on_tool[3:]), W_on_tool[3:]]
    np.testing.assert_allclose(_reading(sensor, root), -on_tool_about_T, atol=1e-6 * 8.0)


def test_gravity_compensation_off_adds_weight():
    diagram, root, plant, sensor = _rig(FtSensorConfig(compensate_gravity=False),
                                        wrench_on_tool=[0, 0, 0, 0, 0, 10.0])
    Simulator(diagram, root).AdvanceTo(0.001)
    ctx = plant.GetMyContextFromRoot(root)
    gripper = plant.GetBodyByName(GRIPPER_BODY_NAME)
    mass = gripper.default_mass()
    assert sensor.tool_mass_kg == pytest.approx(mass)
    g = plant.gravity_field().gravity_vector()
    reading = _reading(sensor, root)
    # Untared: the sensor also carries the tool's weight m g, read as -m g (m|g| up).
    np.testing.assert_allclose(reading[3:], np.array([0, 0, -10.0]) - mass * g, atol=1e-6)
    p_cm = gripper.EvalPoseInWorld(ctx).multiply(gripper.default_com())
    p_WT = plant.GetFrameByName(TCP_FRAME_NAME).CalcPoseInWorld(ctx).translation()
    np.testing.assert_allclose(reading[:3], -np.cross(p_cm - p_WT, mass * g), atol=1e-6)


def test_inertia_compensation_in_free_air():
    """Unbalanced torques accelerate the arm in free air: the compensated reading is ~0,
    the uncompensated one is the tool's m a_cm (Drake's acceleration of the gripper's COM)."""
    torques = np.array([3.0, -2.0, 1.5, 1.0, 0.5, -0.4, 0.3])
    readings = {}
    for compensate in (True, False):
        diagram, root, plant, sensor = _rig(
            FtSensorConfig(compensate_inertia=compensate), torques=None)
        ctx = plant.GetMyMutableContextFromRoot(root)
        plant.get_actuation_input_port().FixValue(
            ctx, -plant.CalcGravityGeneralizedForces(ctx) + torques)
        sim = Simulator(diagram, root)
        sim.AdvanceTo(0.05)  # moving: centripetal terms are present
        readings[compensate] = _reading(sensor, root)
        gripper = plant.GetBodyByName(GRIPPER_BODY_NAME)
        A = plant.get_body_spatial_accelerations_output_port().Eval(ctx)[int(gripper.index())]
        V = gripper.EvalSpatialVelocityInWorld(ctx)
        X_WG = gripper.EvalPoseInWorld(ctx)
        r = X_WG.rotation().multiply(gripper.default_com())
        a_cm = A.Shift(r, V.rotational()).translational()
        assert np.linalg.norm(V.rotational()) > 0.1
    m_a = gripper.default_mass() * a_cm
    assert np.linalg.norm(m_a) > 0.5
    # The discrete plant's sampled reaction and acceleration belong to its last step while
    # poses and velocities are those after it: they agree to a few 1e-3 (measured 0.3 %).
    assert np.linalg.norm(readings[True]) < 1e-2 * np.linalg.norm(m_a)
    np.testing.assert_allclose(readings[False][3:], m_a, rtol=1e-2, atol=1e-2 * np.linalg.norm(m_a))


def test_noise_is_seeded_with_set_std():
    config = FtSensorConfig(noise_std_N=0.5, noise_std_N_m=0.02, seed=11)

    def signal(cfg, steps=400):
        diagram, root, plant, sensor = _rig(cfg)
        sim = Simulator(diagram, root)
        out = []
        for k in range(1, steps + 1):
            sim.AdvanceTo(k * cfg.sample_period_s)
            out.append(_reading(sensor, root))
        return np.array(out)

    a, b = signal(config), signal(config)
    np.testing.assert_array_equal(a, b)
    other = signal(FtSensorConfig(noise_std_N=0.5, noise_std_N_m=0.02, seed=12))
    assert np.max(np.abs(a - other)) > 0.1
    # The arm is at rest: the signal is the noise alone; compare with the pure sample function.
    # After AdvanceTo((i + 1) h) the held sample is the one taken at i h (counter i).
    np.testing.assert_allclose(a[5:], [noise_sample(11, k, np.r_[[0.02] * 3, [0.5] * 3])
                                       for k in range(5, 400)], atol=1e-6)
    # Std over 3 x 400 samples per group: within ~4 standard errors (7 %).
    assert np.std(a[:, 3:]) == pytest.approx(0.5, rel=0.07)
    assert np.std(a[:, :3]) == pytest.approx(0.02, rel=0.07)


def test_filter_time_constant():
    tau, h = 0.01, 0.001
    diagram, root, plant, sensor = _rig(FtSensorConfig(filter_time_constant_s=tau,
                                                       sample_period_s=h),
                                        wrench_on_tool=[0, 0, 0, 0, 0, 4.0])
    sim = Simulator(diagram, root)
    sim.AdvanceTo(0.002)
    # After AdvanceTo(k h) the samples at 0, h, ..., (k - 1) h have been taken and all saw
    # the static wrench: y(k h) = F (1 - (1 - alpha)^k), alpha = 1 - e^(-h/tau),
    # i.e. F (1 - e^(-k h / tau)) exactly.
    times = np.arange(3, 40) * h
    values = []
    for t in times:
        sim.AdvanceTo(t)
        values.append(_reading(sensor, root)[5])
    k = np.round(times / h).astype(int)
    expected = -4.0 * (1.0 - np.exp(-k * h / tau))
    np.testing.assert_allclose(values, expected, atol=1e-6)


def test_bad_sensor_config():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(default_plant_config(), builder)
    add_yumi_right_arm(plant)
    plant.Finalize()
    with pytest.raises(ConfigError, match="weld joint 'no_such_joint' not found.*ft_sensor_weld"):
        AddWristForceTorqueSensor(builder=builder, plant=plant, config=FtSensorConfig(),
                                  weld_joint_name="no_such_joint")
    with pytest.raises(ConfigError, match="yumi_joint_1_r.*not a WeldJoint"):
        AddWristForceTorqueSensor(builder=builder, plant=plant, config=FtSensorConfig(),
                                  weld_joint_name="yumi_joint_1_r")
    with pytest.raises(ConfigError, match="ft_sensor.noise_std_N.*-1"):
        AddWristForceTorqueSensor(builder=builder, plant=plant, config=FtSensorConfig(noise_std_N=-1))
