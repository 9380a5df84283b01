"""The ``!PlanarArm`` kind: a planar serial arm (joints about W z), task (x, y).

The model is ``planar_arm.add_planar_arm``; its kinematics are the closed
form ``analysis.kinematics.planar_jacobian``. It runs in free motion only (no
wrist sensor, no environment) and its revolute joints have no limits.
"""

from hybrid_systems.config import PlanarArm
from hybrid_systems.errors import ConfigError
from hybrid_systems.parts.kinds import RobotKind
from hybrid_systems.part_registry import register
from hybrid_systems.planar_arm import add_planar_arm

__all__ = ["PlanarArmKind", "KIND"]


class PlanarArmKind(RobotKind):
    config = PlanarArm
    spatial = False

    def validate(self, robot, scenario, c, scenario_dir):
        c.vector("link_lengths_m", robot.link_lengths_m, low=0.0, low_open=True)
        c.vector("link_masses_kg", robot.link_masses_kg, length=len(robot.link_lengths_m),
                 low=0.0, low_open=True)
        if len(robot.link_lengths_m) < 2:
            c.add("link_lengths_m", "a planar arm needs at least 2 links "
                  f"(got {len(robot.link_lengths_m)})")

    def num_joints(self, robot):
        return len(robot.link_lengths_m)

    def default_posture(self, robot):
        # 0 at the base, 0.5 rad bends (away from the straight singularity).
        return [0.0] + [0.5] * (len(robot.link_lengths_m) - 1)

    def task_direction_names(self, robot):
        return ("x", "y")

    def add_to_plant(self, robot, plant):
        return add_planar_arm(plant, link_lengths_m=robot.link_lengths_m,
                              link_masses_kg=robot.link_masses_kg), None

    def kinematics_model(self, robot):
        raise ConfigError("plant kinematics are for spatial serial arms",
                          field="robot", value=type(robot).__name__,
                          allowed=["YumiRightArm", "SerialArm"])

    def mass_matrices(self, robot, q):
        raise ConfigError("mass matrices from the plant are for spatial serial arms",
                          field="robot", value=type(robot).__name__,
                          allowed=["YumiRightArm", "SerialArm"])


KIND = register(PlanarArmKind())
