"""The robot model a scenario names, before (and beside) the station's plant.

Each robot kind (``parts/robots/``) knows its own model; these helpers ask it
and keep what is costly to build once: the finalized scratch plant of the
robot alone (``robot_plant``: kinematics, Jacobian and mass matrix before the
station's plant exists), its joint inertia, and the plant kinematics
(``robot_kinematics``) of a spatial arm. ``apply_robot_defaults`` fills the
scenario fields whose defaults depend on the robot.
"""

import numpy as np

from hybrid_systems import config as cfg
from hybrid_systems.analysis.plant_kinematics import plant_kinematics
from hybrid_systems.parts import kind_of
from hybrid_systems.velocity_loop import joint_inertia_diagonal

__all__ = [
    "num_joints",
    "task_direction_names",
    "apply_robot_defaults",
    "add_robot_arm",
    "add_robot",
    "robot_kinematics",
    "robot_mass_matrices",
    "robot_plant",
    "robot_joint_inertia",
]


def num_joints(scenario: cfg.Scenario) -> int:
    """Number of joints of the scenario's robot."""
    return kind_of(scenario.robot).num_joints(scenario.robot)


def task_direction_names(scenario: cfg.Scenario) -> tuple:
    """The task directions the robot can have (planar arms: x and y)."""
    return kind_of(scenario.robot).task_direction_names(scenario.robot)


def apply_robot_defaults(scenario: cfg.Scenario) -> cfg.Scenario:
    """Fills, in place, the defaults that depend on the robot; returns the scenario.

    The initial posture (the kind's ``default_posture``: the YuMi's home
    posture, tool down; a SerialArm's ``home_q``; a planar arm's 0 at the base
    and 0.5 rad bends), the loop sizes of an arm that does not have 7 joints
    (the schema's 7 default time constants trimmed or extended to its joints)
    and a planar arm's task directions (its own names). Idempotent.
    """
    kind = kind_of(scenario.robot)
    if scenario.initial_joint_positions_rad is None:
        scenario.initial_joint_positions_rad = kind.default_posture(scenario.robot)
    n = kind.num_joints(scenario.robot)
    vl = scenario.velocity_loop
    if (len(vl.time_constants_s) == 7 and n != 7 and n > 0
            and (not kind.spatial or len(set(vl.time_constants_s)) == 1)):
        # The schema's default (7 equal values) sized to the robot.
        vl.time_constants_s = vl.time_constants_s[:1] * n
    names = kind.task_direction_names(scenario.robot)
    if not kind.spatial and list(scenario.controller.task_directions) == list(cfg.DIRECTION_NAMES):
        scenario.controller.task_directions = list(names)
    return scenario


def add_robot_arm(plant: "MultibodyPlant", scenario: cfg.Scenario):
    """Adds the scenario's robot to an unfinalized plant: (model instance, ArmInfo or None).

    A SerialArm gives its ``serial_arm.ArmInfo`` (chain, limits, sensor weld,
    tool body, home posture, all read from the plant); the YuMi and the
    planar arm are added by their own builders (unchanged) and give None.
    Raises ``serial_arm.SerialArmError`` when the model lacks what is needed.
    """
    return kind_of(scenario.robot).add_to_plant(scenario.robot, plant)


def add_robot(plant: "MultibodyPlant", scenario: cfg.Scenario):
    """Adds the scenario's robot to an unfinalized plant; returns its model instance."""
    return add_robot_arm(plant, scenario)[0]


_KINEMATICS_CACHE = {}


def robot_kinematics(robot: cfg.RobotConfig):
    """``analysis.plant_kinematics.PlantKinematics`` of a spatial robot config.

    Read once from the robot's own finalized plant and cached per
    configuration (the kinematics are constant). A planar arm has its own
    closed form (``analysis.kinematics.planar_jacobian``): ConfigError.
    """
    config, key = kind_of(robot).kinematics_model(robot)
    if key not in _KINEMATICS_CACHE:
        _KINEMATICS_CACHE[key] = plant_kinematics(config)[0]
    return _KINEMATICS_CACHE[key]


def robot_mass_matrices(robot: cfg.RobotConfig, q):
    """M(q) (reflected rotor inertia included), (..., n, n), of a spatial robot config.

    The YuMi: ``analysis.bounds.yumi_mass_matrix`` (its cached plant); a
    SerialArm: ``serial_arm.mass_matrices`` on its own plant.
    """
    return kind_of(robot).mass_matrices(robot, q)


def robot_plant(scenario: cfg.Scenario, q=None):
    """A finalized continuous plant of the robot alone, and a context at ``q``.

    Returns (plant, instance, context); ``q`` defaults to the initial posture
    (the robot's default when the scenario gives none). For kinematics before
    the station's plant exists (or before it is finalized): the TCP pose, the
    Jacobian, the mass matrix. The plant is the kind's cached ``scratch_plant``.
    """
    kind = kind_of(scenario.robot)
    if q is None:
        q = scenario.initial_joint_positions_rad
        if q is None:
            q = kind.default_posture(scenario.robot)
    return kind.plant_at(scenario.robot, q)


def robot_joint_inertia(scenario: cfg.Scenario, q=None) -> np.ndarray:
    """Diagonal of the robot's mass matrix at ``q`` (default: the initial posture),
    reflected rotor inertia included, kg m^2 (the servo and health models use it)."""

    plant, instance, context = robot_plant(scenario, q)
    return joint_inertia_diagonal(plant, context, instance)
