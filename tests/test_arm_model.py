"""The YuMi right-arm model: parsing, table figures, kinematics, sensor weld."""

import numpy as np
import pytest

from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint
from pydrake.systems.framework import DiagramBuilder

from hybrid_systems.arm import (
    FLANGE_TO_SENSOR, FT_SENSOR_JOINT_NAME, GRIPPER_BODY_NAME, GRIPPER_TO_TCP, SENSOR_TO_GRIPPER,
    TCP_FRAME_NAME, YUMI_HOME_Q, YUMI_JOINT_NAMES, YUMI_MODEL_PATH, YUMI_RIGHT_ARM_TABLE,
    add_yumi_right_arm)
from hybrid_systems.config import default_plant_config
from hybrid_systems.errors import ModelFileError, ModelFileNotFoundError

GRIPPER_MASS_KG = 0.25
GRAVITY = 9.81


# Independent kinematics: URDF rpy is fixed-axis X, Y, Z, i.e. R = Rz(yaw) Ry(pitch) Rx(roll).
def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _homogeneous(xyz, rpy):
    roll, pitch, yaw = rpy
    T = np.eye(4)
    T[:3, :3] = _rz(yaw) @ _ry(pitch) @ _rx(roll)
    T[:3, 3] = xyz
    return T


def _rotation_about_z(angle):
    T = np.eye(4)
    T[:3, :3] = _rz(angle)
    return T


def _table_chain(q):
    """World poses of the 7 child link (joint) frames from the table alone."""
    poses, T = [], np.eye(4)
    for row, angle in zip(YUMI_RIGHT_ARM_TABLE, q):
        T = T @ _homogeneous(row.xyz_m, row.rpy_rad) @ _rotation_about_z(angle)
        poses.append(T.copy())
    return poses


@pytest.fixture(scope="module")
def arm():
    plant = MultibodyPlant(time_step=0.001)
    instance = add_yumi_right_arm(plant)
    plant.Finalize()
    return plant, instance


def test_seven_revolute_joints_in_chain_order_with_table_limits(arm):
    plant, instance = arm
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    revolute = [j for j in joints if isinstance(j, RevoluteJoint)]
    assert [j.name() for j in revolute] == list(YUMI_JOINT_NAMES)
    assert [n.split("_")[2] for n in YUMI_JOINT_NAMES] == ["1", "2", "7", "3", "4", "5", "6"]
    assert plant.num_positions(instance) == 7 and plant.num_actuated_dofs(instance) == 7
    for joint, row in zip(revolute, YUMI_RIGHT_ARM_TABLE):
        assert joint.name() == row.name
        np.testing.assert_array_equal(joint.revolute_axis(), [0.0, 0.0, 1.0])
        assert joint.position_lower_limits()[0] == row.lower_rad
        assert joint.position_upper_limits()[0] == row.upper_rad
        assert joint.velocity_upper_limits()[0] == row.max_speed_rad_per_s
        assert joint.velocity_lower_limits()[0] == -row.max_speed_rad_per_s
        assert joint.parent_body().name() == row.parent
        assert joint.child_body().name() == row.child


def _random_within_limits(seed):
    rng = np.random.default_rng(seed)
    return np.array([rng.uniform(r.lower_rad, r.upper_rad) for r in YUMI_RIGHT_ARM_TABLE])


@pytest.mark.parametrize("q", [np.zeros(7), YUMI_HOME_Q, _random_within_limits(0),
                               _random_within_limits(1), _random_within_limits(2)],
                         ids=["zeros", "home", "random0", "random1", "random2"])
def test_joint_frame_poses_equal_independent_product_of_table(arm, q):
    plant, instance = arm
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, instance, q)
    expected = _table_chain(q)
    for row, T_expected in zip(YUMI_RIGHT_ARM_TABLE, expected):
        joint = plant.GetJointByName(row.name, instance)
        X = joint.frame_on_child().CalcPoseInWorld(context)
        np.testing.assert_allclose(X.GetAsMatrix4(), T_expected, rtol=0, atol=1e-9)


def test_home_posture_points_the_tool_down(arm):
    plant, instance = arm
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, instance, YUMI_HOME_Q)
    X_WT = plant.GetFrameByName(TCP_FRAME_NAME, instance).CalcPoseInWorld(context)
    np.testing.assert_allclose(X_WT.rotation().matrix()[:, 2], [0, 0, -1], atol=2e-3)
    np.testing.assert_allclose(X_WT.translation(), [0.38, -0.20, 0.18], atol=0.01)


def test_tcp_is_0_13_m_along_flange_z(arm):
    plant, instance = arm
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, instance, YUMI_HOME_Q)
    flange = plant.GetBodyByName(YUMI_RIGHT_ARM_TABLE[-1].child, instance).body_frame()
    tcp = plant.GetFrameByName(TCP_FRAME_NAME, instance)
    X_FT = plant.CalcRelativeTransform(context, flange, tcp)
    chain = (_homogeneous(*FLANGE_TO_SENSOR) @ _homogeneous(*SENSOR_TO_GRIPPER)
             @ _homogeneous(*GRIPPER_TO_TCP))
    np.testing.assert_allclose(X_FT.GetAsMatrix4(), chain, atol=1e-12)
    np.testing.assert_allclose(chain[:3, 3], [0.0, 0.0, 0.13], atol=1e-12)
    assert np.linalg.norm(X_FT.translation()) == pytest.approx(0.13, abs=1e-12)


def test_sensor_weld_reaction_at_rest_equals_gripper_weight():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(default_plant_config(), builder)
    instance = add_yumi_right_arm(plant)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, instance, YUMI_HOME_Q)
    # Hold the arm still by locking its joints (SAP enforces it as a constraint).
    for name in YUMI_JOINT_NAMES:
        plant.GetJointByName(name, instance).Lock(plant_context)
    weld = plant.GetJointByName(FT_SENSOR_JOINT_NAME, instance)
    assert weld.type_name() == "weld"
    assert weld.child_body().name() == GRIPPER_BODY_NAME
    assert weld.parent_body().name() == "ft_sensor_r"
    gripper = plant.GetBodyByName(GRIPPER_BODY_NAME, instance)
    assert gripper.default_mass() == GRIPPER_MASS_KG
    # Step once so the sampled reaction-force port holds a solved step.
    from pydrake.systems.analysis import Simulator
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.01)
    reactions = plant.get_reaction_forces_output_port().Eval(plant_context)
    F_CJc_Jc = reactions[int(weld.index())]
    # Express in W: the joint's child frame Jc.
    R_WJc = weld.frame_on_child().CalcPoseInWorld(plant_context).rotation()
    force_W = R_WJc.multiply(F_CJc_Jc.translational())
    # The sensor holds the gripper up with its weight (and nothing sideways).
    np.testing.assert_allclose(force_W, [0.0, 0.0, GRIPPER_MASS_KG * GRAVITY], atol=1e-6)
    assert np.linalg.norm(np.asarray(plant.GetVelocities(plant_context))) < 1e-12


def test_missing_model_file_raises(tmp_path):
    plant = MultibodyPlant(time_step=0.001)
    with pytest.raises(ModelFileNotFoundError, match="not found") as info:
        add_yumi_right_arm(plant, model_path=tmp_path / "no_such_arm.urdf")
    assert isinstance(info.value, FileNotFoundError) and isinstance(info.value, ModelFileError)


def test_malformed_model_file_raises(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text('<robot name="x"><link name="a"></robot>')
    plant = MultibodyPlant(time_step=0.001)
    with pytest.raises(ModelFileError, match="well-formed") as info:
        add_yumi_right_arm(plant, model_path=path)
    # A malformed file is a bad value, not a missing file.
    assert not isinstance(info.value, FileNotFoundError) and isinstance(info.value, ValueError)


def test_six_joint_model_raises_naming_the_count(tmp_path):
    links = "".join(
        f'<link name="l{i}"><inertial><mass value="0.5"/>'
        f'<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>'
        for i in range(7))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
        f'<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>'
        f'<limit lower="-1" upper="1" effort="10" velocity="1"/></joint>'
        for i in range(1, 7))
    path = tmp_path / "six.urdf"
    path.write_text(f'<?xml version="1.0"?><robot name="six">{links}{joints}</robot>')
    plant = MultibodyPlant(time_step=0.001)
    with pytest.raises(ModelFileError, match="has 6 revolute joints"):
        add_yumi_right_arm(plant, model_path=path)


def test_model_path_is_the_packaged_urdf():
    assert YUMI_MODEL_PATH.is_file() and YUMI_MODEL_PATH.suffix == ".urdf"
