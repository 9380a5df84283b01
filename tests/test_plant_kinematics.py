"""Kinematics read from the plant equal Drake's and the hand-written YuMi kinematics."""

import numpy as np
import pytest

from pydrake.multibody.tree import JacobianWrtVariable

from hybrid_systems.analysis import kinematics as hand
from hybrid_systems.analysis.plant_kinematics import PlantKinematics, rotation_taking_z_to
from hybrid_systems.errors import DimensionError
from hybrid_systems.serial_arm import (ChainBranchError, franka_panda_config, load_serial_arm,
                                       yumi_right_arm_config)

ARMS = {"yumi": yumi_right_arm_config, "panda": franka_panda_config}


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request):
    plant, info = load_serial_arm(ARMS[request.param]())
    return request.param, plant, info, PlantKinematics(plant, info.joints, info.tcp_frame)


def test_pose_and_jacobian_equal_drake_at_random_postures(arm):
    _, plant, info, kin = arm
    q = kin.random_postures(25, margin_rad=0.0, seed=21)
    J, X = kin.tcp_jacobian(q), kin.tcp_pose(q)
    assert J.shape == (25, 6, 7) and X.shape == (25, 4, 4)
    context = plant.CreateDefaultContext()
    W = plant.world_frame()
    for i in range(q.shape[0]):
        plant.SetPositions(context, q[i])
        J_drake = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, info.tcp_frame,
                                                    [0, 0, 0], W, W)
        np.testing.assert_allclose(J[i], J_drake, atol=1e-12, rtol=0)
        np.testing.assert_allclose(X[i], plant.CalcRelativeTransform(context, W, info.tcp_frame)
                                   .GetAsMatrix4(), atol=1e-12, rtol=0)


def test_yumi_equals_the_hand_written_kinematics():
    plant, info = load_serial_arm(yumi_right_arm_config())
    kin = PlantKinematics(plant, info.joints, info.tcp_frame)
    q = kin.random_postures(500, margin_rad=0.0, seed=4)
    np.testing.assert_allclose(kin.tcp_jacobian(q), hand.tcp_jacobian(q), atol=1e-12, rtol=0)
    np.testing.assert_allclose(kin.tcp_pose(q), hand.tcp_pose(q), atol=1e-12, rtol=0)
    X_WJ, _ = kin.joint_frames(q)
    X_hand, _ = hand.yumi_joint_frames(q)
    np.testing.assert_allclose(X_WJ, X_hand, atol=1e-12, rtol=0)


def test_batch_shapes_and_errors(arm):
    _, plant, info, kin = arm
    q = kin.random_postures(6, seed=1).reshape(2, 3, 7)
    assert kin.tcp_jacobian(q).shape == (2, 3, 6, 7)
    np.testing.assert_array_equal(kin.tcp_jacobian(q)[1, 2], kin.tcp_jacobian(q[1, 2]))
    assert kin.task_jacobian(q[0], ["x", "y", "z"]).shape == (3, 3, 7)
    with pytest.raises(DimensionError, match=r"\(\.\.\., 7\)"):
        kin.tcp_jacobian(np.zeros(6))
    with pytest.raises(ChainBranchError):
        PlantKinematics(plant, list(info.joints)[::-1], info.tcp_frame)


def test_non_z_axes_are_handled():
    """A joint axis that is not +z: the rotation taking z to it, and an arm that uses it."""
    for axis in ([1, 0, 0], [0, -1, 0], [0, 0, -1], [0.3, -0.4, 0.866]):
        R = rotation_taking_z_to(axis)
        np.testing.assert_allclose(R @ [0, 0, 1], np.asarray(axis) / np.linalg.norm(axis), atol=1e-15)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) == pytest.approx(1.0)
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import RevoluteJoint, SpatialInertia, UnitInertia, FixedOffsetFrame
    from pydrake.math import RigidTransform, RollPitchYaw
    plant = MultibodyPlant(0.0)
    M = SpatialInertia(1.0, [0, 0, 0], UnitInertia(0.01, 0.01, 0.01))
    parent = plant.world_body()
    joints = []
    for k, axis in enumerate(([0, 1, 0], [1, 0, 0], [0.3, -0.4, 0.866])):
        body = plant.AddRigidBody(f"b{k}", M)
        F = plant.AddFrame(FixedOffsetFrame(f"F{k}", parent.body_frame(),
                                            RigidTransform(RollPitchYaw(0.1 * k, -0.2, 0.3),
                                                           [0.1, 0.02 * k, 0.2])))
        Mf = plant.AddFrame(FixedOffsetFrame(f"M{k}", body.body_frame(),
                                             RigidTransform(RollPitchYaw(0.2, 0.1, -0.1 * k),
                                                            [0.0, -0.05, 0.01])))
        joints.append(plant.AddJoint(RevoluteJoint(f"j{k}", F, Mf, np.asarray(axis) /
                                                   np.linalg.norm(axis))))
        parent = body
    tcp = plant.AddFrame(FixedOffsetFrame("tcp", parent.body_frame(),
                                          RigidTransform(RollPitchYaw(0.3, 0, 0), [0, 0, 0.1])))
    plant.Finalize()
    kin = PlantKinematics(plant, joints, tcp)
    context = plant.CreateDefaultContext()
    for q in np.random.default_rng(0).uniform(-2, 2, (10, 3)):
        plant.SetPositions(context, q)
        W = plant.world_frame()
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, tcp, [0, 0, 0], W, W)
        np.testing.assert_allclose(kin.tcp_jacobian(q), J, atol=1e-12)
        np.testing.assert_allclose(kin.tcp_pose(q),
                                   plant.CalcRelativeTransform(context, W, tcp).GetAsMatrix4(),
                                   atol=1e-12)
