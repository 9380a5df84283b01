"""The VelocityControlledArm FMU's parameters from a scenario: the chain read from Drake's plant.

The arm FMU (fmus/src/models/velocity_controlled_arm.c, docs/fmus.md) is a
serial chain of fixed transforms and revolute axes. :func:`chain_parameters`
reads that chain from the robot's own finalized plant, so the FMU and the
Drake model have one kinematic source: for each revolute joint, the pose of
its frame on the parent body in the previous joint's frame on the child body
(the first one in the world, which folds the base weld in) and its axis;
then the F/T weld's child frame (the sensor frame, where
``sensing.WristForceTorqueSensor`` reads the reaction) in the last joint's
child frame, and the TCP in the sensor frame. Poses become URDF xyz and
fixed-axis roll-pitch-yaw (Drake's ``RollPitchYaw``).

:func:`arm_fmu_parameters` adds the scenario's velocity loop (T_VR, the
ideal loop only), initial posture, the environment axis and offset (the same
mapping as ``environments.fmu.FmuEnvironment``) and the plant step.
"""

from __future__ import annotations

import copy

import numpy as np

from hybrid_systems import config as cfg
from hybrid_systems.errors import ConfigError
from hybrid_systems.fmu_build import POSE_SUFFIXES

__all__ = ["chain_parameters", "arm_fmu_parameters", "environment_axis_offset",
           "robot_frame_names"]


def _pose_values(prefix: str, X) -> dict[str, float]:
    from pydrake.math import RollPitchYaw  # Drake only where a plant is read

    values = list(X.translation()) + list(RollPitchYaw(X.rotation()).vector())
    return {f"{prefix}_{s}": float(v) for s, v in zip(POSE_SUFFIXES, values)}


def _revolute_chain(plant, instance):
    """The instance's one-dof joints in velocity order; each must be revolute."""
    joints = sorted((plant.get_joint(j) for j in plant.GetJointIndices(instance)
                     if plant.get_joint(j).num_velocities() == 1),
                    key=lambda joint: joint.velocity_start())
    for joint in joints:
        if joint.type_name() != "revolute":
            raise ConfigError(f"the arm FMU has revolute joints only; joint {joint.name()!r} is "
                              f"{joint.type_name()}", field="robot", value=joint.name())
    return joints


def chain_parameters(plant, instance, *, sensor_weld_name: str,
                     tcp_frame_name: str) -> dict[str, float]:
    """The arm FMU's chain parameters (``joint_<i>_origin_*``, ``joint_<i>_axis_*``,
    ``sensor_origin_*``, ``tcp_origin_*``) of a finalized plant's serial arm."""
    context = plant.CreateDefaultContext()
    values: dict[str, float] = {}
    previous_frame, previous_body = plant.world_frame(), plant.world_body()
    for i, joint in enumerate(_revolute_chain(plant, instance), start=1):
        if joint.parent_body().index() != previous_body.index() and i > 1:
            raise ConfigError(f"joint {joint.name()!r} is not the child of the previous joint's "
                              "body: not a serial chain", field="robot", value=joint.name())
        X = plant.CalcRelativeTransform(context, previous_frame, joint.frame_on_parent())
        values.update(_pose_values(f"joint_{i}_origin", X))
        values.update({f"joint_{i}_axis_{c}": float(a)
                       for c, a in zip("xyz", joint.revolute_axis())})
        previous_frame, previous_body = joint.frame_on_child(), joint.child_body()
    weld = plant.GetJointByName(sensor_weld_name)
    sensor_frame = weld.frame_on_child()
    values.update(_pose_values("sensor_origin", plant.CalcRelativeTransform(
        context, previous_frame, sensor_frame)))
    values.update(_pose_values("tcp_origin", plant.CalcRelativeTransform(
        context, sensor_frame, plant.GetFrameByName(tcp_frame_name))))
    return values


def robot_frame_names(robot) -> tuple[str, str]:
    """(sensor weld, TCP frame) names of a YuMi or SerialArm robot config."""
    if isinstance(robot, cfg.SerialArm):
        return robot.sensor_weld, robot.tcp_frame
    if isinstance(robot, cfg.YumiRightArm):
        from hybrid_systems.arm import FT_SENSOR_JOINT_NAME, TCP_FRAME_NAME
        return FT_SENSOR_JOINT_NAME, TCP_FRAME_NAME
    raise ConfigError("the arm FMU is for spatial serial arms", field="robot",
                      value=type(robot).__name__, allowed=["YumiRightArm", "SerialArm"])


def environment_axis_offset(environment, p_WT0) -> tuple[np.ndarray, float]:
    """(a, offset) of the arm FMU for a GuidedSpring, Wall or FmuEnvironment config, so
    that its tool_position = a . p_WT - offset is the environment's tool coordinate.

    FmuEnvironment: a = sign * axis (unit), offset = sign * o, o = offset_m or
    axis . p_WT0 + gap_m (environments.fmu.FmuEnvironment's mapping). The
    native GuidedSpring: a = -z, the plate surface gap_m below the TCP (its
    default placement; a surface_position_m is honoured along z).
    """
    p_WT0 = np.asarray(p_WT0, float)
    if isinstance(environment, cfg.FmuEnvironment):
        axis = np.asarray(environment.axis, float)
        axis = axis / np.linalg.norm(axis)
        o = (environment.offset_m if environment.offset_m is not None
             else float(axis @ p_WT0) + environment.gap_m)
        return environment.sign * axis, environment.sign * float(o)
    if isinstance(environment, cfg.GuidedSpring):
        a = np.array([0.0, 0.0, -1.0])
        if environment.surface_position_m is not None:
            return a, float(a @ np.asarray(environment.surface_position_m, float))
        return a, float(a @ p_WT0) + environment.gap_m
    raise ConfigError("the SSP export maps a GuidedSpring or an FmuEnvironment",
                      field="environment", value=type(environment).__name__,
                      allowed=["GuidedSpring", "FmuEnvironment"])


def arm_fmu_parameters(scenario: cfg.Scenario) -> dict[str, float]:
    """Every chain, loop and environment-axis parameter of the arm FMU for a scenario."""
    from hybrid_systems.resolve import apply_robot_defaults, robot_plant

    scenario = apply_robot_defaults(copy.deepcopy(scenario))
    loop = scenario.velocity_loop
    if not isinstance(loop, cfg.IdealVelocityLoop):
        raise ConfigError("the arm FMU is eq. (6) exactly: an IdealVelocityLoop",
                          field="velocity_loop", value=type(loop).__name__,
                          allowed=["IdealVelocityLoop"])
    sensor_weld, tcp_frame = robot_frame_names(scenario.robot)
    plant, instance, context = robot_plant(scenario)
    values = chain_parameters(plant, instance, sensor_weld_name=sensor_weld,
                              tcp_frame_name=tcp_frame)
    q0 = np.asarray(scenario.initial_joint_positions_rad, float)
    for i, (t, q) in enumerate(zip(loop.time_constants_s, q0), start=1):
        values[f"joint_{i}_time_constant"] = float(t)
        values[f"joint_{i}_initial_position"] = float(q)
    p_WT0 = plant.GetFrameByName(tcp_frame).CalcPoseInWorld(context).translation()
    axis, offset = environment_axis_offset(scenario.environment, p_WT0)
    values.update({f"environment_axis_{c}": float(a) for c, a in zip("xyz", axis)})
    values["environment_offset"] = offset
    values["internal_step"] = float(scenario.plant.time_step)
    return values
