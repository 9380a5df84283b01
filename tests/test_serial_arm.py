"""add_serial_arm: both shipped arms load; every typed check fires with a useful message."""

import re
from pathlib import Path

import numpy as np
import pytest

from pydrake.multibody.plant import MultibodyPlant

from hybrid_systems.arm import (FT_SENSOR_JOINT_NAME, GRIPPER_BODY_NAME, YUMI_HOME_Q,
                                YUMI_JOINT_NAMES, YUMI_RIGHT_ARM_TABLE, add_yumi_right_arm)
from hybrid_systems.errors import ModelFileError
# SerialArmConfig() was the YuMi right arm's parts; the schema's SerialArm is the one class now.
from hybrid_systems.serial_arm import yumi_right_arm_config as SerialArmConfig
from hybrid_systems.serial_arm import (ChainBranchError, JointOrderError, MissingFrameError,
                                       MissingWeldJointError, SerialArmError,
                                       SerialArmFileError, UnsupportedJointError, add_serial_arm,
                                       mass_matrices,
                                       franka_panda_config, load_serial_arm, MODELS_DIR,
                                       yumi_right_arm_config)

YUMI_URDF = (MODELS_DIR / "yumi_right_arm.urdf").read_text()


def _variant(tmp_path, text, name="arm.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _config(path, **kw):
    base = yumi_right_arm_config()
    base.model_file = str(path)
    for k, v in kw.items():
        setattr(base, k, v)
    return base


def _add(config):
    return add_serial_arm(MultibodyPlant(0.0), config)


def test_yumi_loads_with_the_names_and_limits_of_arm_py():
    plant, info = load_serial_arm(yumi_right_arm_config())
    assert info.joint_names == YUMI_JOINT_NAMES
    np.testing.assert_array_equal(info.position_lower_rad, [r.lower_rad for r in YUMI_RIGHT_ARM_TABLE])
    np.testing.assert_array_equal(info.position_upper_rad, [r.upper_rad for r in YUMI_RIGHT_ARM_TABLE])
    np.testing.assert_array_equal(info.velocity_limit_rad_per_s,
                                  [r.max_speed_rad_per_s for r in YUMI_RIGHT_ARM_TABLE])
    np.testing.assert_array_equal(info.effort_limit_N_m, [42, 42, 24, 24, 12, 8, 8])
    assert info.sensor_weld.name() == FT_SENSOR_JOINT_NAME
    assert info.tool_bodies == (GRIPPER_BODY_NAME,) and info.tool_body_name == GRIPPER_BODY_NAME
    np.testing.assert_array_equal(info.home_q, YUMI_HOME_Q)
    assert info.base_frame.body().name() == "yumi_body"
    # The same TCP pose as the project's own loader.
    other = MultibodyPlant(0.0)
    add_yumi_right_arm(other)
    other.Finalize()
    c1, c2 = plant.CreateDefaultContext(), other.CreateDefaultContext()
    plant.SetPositions(c1, YUMI_HOME_Q)
    other.SetPositions(c2, YUMI_HOME_Q)
    X1 = plant.CalcRelativeTransform(c1, plant.world_frame(), info.tcp_frame).GetAsMatrix4()
    X2 = other.CalcRelativeTransform(c2, other.world_frame(),
                                     other.GetFrameByName("tcp")).GetAsMatrix4()
    np.testing.assert_allclose(X1, X2, atol=1e-15)


def test_panda_loads_with_table_limits():
    _, info = load_serial_arm(franka_panda_config())
    assert info.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_array_equal(info.position_lower_rad,
                                  [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
    np.testing.assert_array_equal(info.position_upper_rad,
                                  [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    np.testing.assert_array_equal(info.velocity_limit_rad_per_s, [2.175] * 4 + [2.61] * 3)
    np.testing.assert_array_equal(info.effort_limit_N_m, [87] * 4 + [12] * 3)
    assert info.tool_bodies == ("panda_hand",)
    assert np.all(info.home_q > info.position_lower_rad) and np.all(info.home_q < info.position_upper_rad)


def test_errors_are_value_errors_and_the_file_error_is_also_a_model_file_error():
    for cls in (MissingFrameError, MissingWeldJointError, ChainBranchError, UnsupportedJointError,
                JointOrderError, SerialArmFileError):
        assert issubclass(cls, SerialArmError) and issubclass(cls, ValueError)
    assert issubclass(SerialArmFileError, ModelFileError)


def test_missing_file(tmp_path):
    with pytest.raises(SerialArmFileError, match="not found"):
        _add(_config(tmp_path / "nope.urdf"))


def test_unparsable_file(tmp_path):
    path = _variant(tmp_path, "<robot name='x'><link name='a'></robot>")
    with pytest.raises(SerialArmFileError, match="could not parse"):
        _add(_config(path))


@pytest.mark.parametrize("field,value,what", [
    ("base_frame", "no_body", "base"), ("flange_frame", "link_7", "flange"),
    ("tcp_frame", "tool_center", "TCP")])
def test_missing_frame_names_the_file_and_lists_the_frames(tmp_path, field, value, what):
    path = _variant(tmp_path, YUMI_URDF)
    with pytest.raises(MissingFrameError) as err:
        _add(_config(path, **{field: value}))
    msg = str(err.value)
    assert str(path) in msg and repr(value) in msg and f"no {what} frame" in msg
    assert "'yumi_link_7_r'" in msg and "'tcp'" in msg          # the valid names


def test_missing_sensor_weld_lists_the_welds(tmp_path):
    path = _variant(tmp_path, YUMI_URDF.replace('name="ft_sensor_weld"', 'name="wrist_fix"'))
    with pytest.raises(MissingWeldJointError) as err:
        _add(_config(path))
    msg = str(err.value)
    assert str(path) in msg and "'ft_sensor_weld'" in msg
    assert "ft_sensor_mount" in msg and "wrist_fix" in msg


def test_sensor_weld_not_between_flange_and_tcp(tmp_path):
    # The TCP on the sensor body, upstream of the weld.
    path = _variant(tmp_path, YUMI_URDF.replace('<frame name="tcp" link="gripper_r"',
                                                '<frame name="tcp" link="ft_sensor_r"'))
    with pytest.raises(MissingWeldJointError, match="not between the flange"):
        _add(_config(path))


def test_branch_in_the_chain(tmp_path):
    extra = """  <link name="side_branch"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <joint name="side_joint" type="revolute"><parent link="yumi_link_3_r"/><child link="side_branch"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
</robot>"""
    path = _variant(tmp_path, YUMI_URDF.replace("</robot>", extra))
    with pytest.raises(ChainBranchError) as err:
        _add(_config(path, joint_order=None))
    msg = str(err.value)
    assert str(path) in msg and "'side_joint'" in msg and "yumi_link_3_r" in msg
    assert "yumi_joint_6_r" in msg                                # the chain's joints


def test_flange_not_downstream_of_the_base(tmp_path):
    path = _variant(tmp_path, YUMI_URDF)
    with pytest.raises(ChainBranchError, match="not downstream"):
        _add(_config(path, base_frame="yumi_link_3_r", flange_frame="yumi_link_2_r"))


def test_non_revolute_chain_joint(tmp_path):
    text = re.sub(r'<joint name="yumi_joint_5_r" type="revolute">',
                  '<joint name="yumi_joint_5_r" type="prismatic">', YUMI_URDF)
    path = _variant(tmp_path, text)
    with pytest.raises(UnsupportedJointError) as err:
        _add(_config(path, joint_order=None))
    msg = str(err.value)
    assert "'yumi_joint_5_r'" in msg and "prismatic" in msg and str(path) in msg


def test_joint_order_and_home_length(tmp_path):
    path = _variant(tmp_path, YUMI_URDF)
    wrong = list(YUMI_JOINT_NAMES)
    wrong[2], wrong[3] = wrong[3], wrong[2]
    with pytest.raises(JointOrderError, match="yumi_joint_7_r"):
        _add(_config(path, joint_order=wrong))
    with pytest.raises(JointOrderError, match="home_q has 6 values"):
        _add(_config(path, home_q=[0.0] * 6))


def test_relative_model_file_is_found_in_the_models_folder():
    config = SerialArmConfig()          # defaults: the YuMi by file name
    assert not Path(config.model_file).is_absolute()
    info = _add(config)
    assert info.joint_names == YUMI_JOINT_NAMES


def test_mass_matrices_equal_the_yumi_helper():
    from hybrid_systems.analysis.bounds import yumi_mass_matrix
    q = np.vstack([YUMI_HOME_Q, YUMI_HOME_Q + 0.2])
    np.testing.assert_allclose(mass_matrices(yumi_right_arm_config(), q), yumi_mass_matrix(q),
                               rtol=1e-12, atol=1e-14)
    M = mass_matrices(franka_panda_config(), np.zeros((2, 3, 7)))
    assert M.shape == (2, 3, 7, 7)
    with pytest.raises(JointOrderError):
        mass_matrices(franka_panda_config(), np.zeros(6))
