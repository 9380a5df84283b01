"""The ``!YumiRightArm`` kind: the ABB YuMi right arm of the paper (the package's URDF).

The model is ``arm.add_yumi_right_arm``; its kinematics are read from the
same model as a SerialArm (``serial_arm.yumi_right_arm_config``), its mass
matrix from ``analysis.bounds.yumi_mass_matrix`` (cached plant).
"""

from hybrid_systems.analysis.bounds import yumi_mass_matrix
from hybrid_systems.arm import (FT_SENSOR_JOINT_NAME, TCP_FRAME_NAME, YUMI_HOME_Q,
                                 add_yumi_right_arm)
from hybrid_systems.config import YumiRightArm
from hybrid_systems.parts.kinds import RobotKind
from hybrid_systems.part_registry import register
from hybrid_systems.serial_arm import yumi_right_arm_config

__all__ = ["YumiRightArmKind", "KIND"]


class YumiRightArmKind(RobotKind):
    config = YumiRightArm
    carries_yumi_gripper = True

    def num_joints(self, config):
        return 7

    def default_posture(self, config):
        return [float(v) for v in YUMI_HOME_Q]

    def add_to_plant(self, config, plant):
        return add_yumi_right_arm(plant), None

    def kinematics_model(self, config):
        return yumi_right_arm_config(), ("YumiRightArm",)

    def mass_matrices(self, config, q):
        return yumi_mass_matrix(q)

    def sensor_and_tcp_frames(self, config):
        return FT_SENSOR_JOINT_NAME, TCP_FRAME_NAME


KIND = register(YumiRightArmKind())
