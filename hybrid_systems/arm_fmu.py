"""The VelocityControlledArm FMU's parameters from a scenario: the chain read from Drake's plant.

The arm FMU (fmus/src/models/velocity_controlled_arm.c, docs/fmus.md) takes
the controller FMU's chain parameters (``chain_T<i>_*``, ``chain_axis<i>_*``:
``X_WT(q) = A_0 Rz(q_1) A_1 ... Rz(q_n) A_n``), read from the robot's own
finalized plant by :func:`hybrid_systems.control.fmu_controller.chain_parameters`,
so the arm, the controller and the Drake model have one kinematic source.
:func:`chain_parameters` adds the wrist sensor frame S, the F/T weld's child
frame (where ``sensing.WristForceTorqueSensor`` reads the reaction), as its
pose X_TS in the TCP frame (``sensor_frame_*``).

:func:`arm_fmu_parameters` adds the scenario's velocity loop (T_VR, the
ideal loop only), initial posture, the environment axis and offset (the same
mapping as ``environments.fmu.FmuEnvironment``) and the plant step.
"""

from __future__ import annotations

import copy

import numpy as np

from hybrid_systems import config as cfg
from hybrid_systems.control import fmu_controller
from hybrid_systems.errors import ConfigError
from hybrid_systems.fmu_models import transform_values
from hybrid_systems.parts.kinds import EnvironmentKind, RobotKind
from hybrid_systems.parts import kind_of, registered_kinds
from hybrid_systems.robots import apply_robot_defaults, robot_plant

__all__ = ["chain_parameters", "arm_fmu_parameters", "environment_axis_offset",
           "robot_frame_names"]


def chain_parameters(plant, instance, *, sensor_weld_name: str,
                     tcp_frame_name: str) -> dict[str, float]:
    """The arm FMU's chain parameters (``chain_T<i>_*``, ``chain_axis<i>_*``,
    ``sensor_frame_*``) of a finalized plant's serial arm."""
    tcp = plant.GetFrameByName(tcp_frame_name, instance)
    values = fmu_controller.chain_parameters(plant, instance, tcp)
    sensor = plant.GetJointByName(sensor_weld_name, instance).frame_on_child()
    X_TS = plant.CalcRelativeTransform(plant.CreateDefaultContext(), tcp, sensor)
    values.update(transform_values("sensor_frame", X_TS.GetAsMatrix4()))
    return values


def robot_frame_names(robot) -> tuple[str, str]:
    """(sensor weld, TCP frame) names of a spatial serial arm's config (its kind's)."""
    names = kind_of(robot).sensor_and_tcp_frames(robot)
    if names is None:
        raise ConfigError("the arm FMU is for spatial serial arms", field="robot",
                          value=type(robot).__name__, allowed=_kinds_with(
                              "robot", lambda k: type(k).sensor_and_tcp_frames
                              is not RobotKind.sensor_and_tcp_frames))
    return names


def environment_axis_offset(environment, p_WT0) -> tuple[np.ndarray, float]:
    """(a, offset) of the arm FMU for a one-dimensional environment (a GuidedSpring
    or an FmuEnvironment: its kind's ``tool_coordinate``), so that its tool_position =
    a . p_WT - offset is the environment's tool coordinate."""
    mapping = kind_of(environment).tool_coordinate(environment, p_WT0)
    if mapping is None:
        raise ConfigError("the SSP export maps a one-dimensional environment",
                          field="environment", value=type(environment).__name__,
                          allowed=_kinds_with("environment", lambda k: type(k).tool_coordinate
                                              is not EnvironmentKind.tool_coordinate))
    return mapping


def _kinds_with(slot, has_it) -> list:
    """The names of the registered kinds of ``slot`` that implement a hook."""
    return [k.name for k in registered_kinds(slot) if has_it(k)]


def arm_fmu_parameters(scenario: cfg.Scenario, *, drake_timing: bool = True) -> dict[str, float]:
    """Every chain, loop and environment-axis parameter of the arm FMU for a scenario.

    ``drake_timing``: output_lead = 1, the outputs one plant step ahead under the held
    command, so that a Jacobi master's loop has the Drake loop's timing (False: the
    outputs at the end of each step).
    """

    scenario = apply_robot_defaults(copy.deepcopy(scenario))
    loop = scenario.velocity_loop
    if not kind_of(loop).exact_lag:
        raise ConfigError("the arm FMU is eq. (6) exactly: a loop whose kind is the exact lag",
                          field="velocity_loop", value=type(loop).__name__,
                          allowed=[k.name for k in registered_kinds("velocity_loop")
                                   if k.exact_lag])
    sensor_weld, tcp_frame = robot_frame_names(scenario.robot)
    plant, instance, context = robot_plant(scenario)
    values = chain_parameters(plant, instance, sensor_weld_name=sensor_weld,
                              tcp_frame_name=tcp_frame)
    q0 = np.asarray(scenario.initial_joint_positions_rad, float)
    for i, (t, q) in enumerate(zip(loop.time_constants_s, q0), start=1):
        values[f"time_constant_{i}"] = float(t)
        values[f"q_initial_{i}"] = float(q)
    p_WT0 = plant.GetFrameByName(tcp_frame).CalcPoseInWorld(context).translation()
    axis, offset = environment_axis_offset(scenario.environment, p_WT0)
    values.update({f"environment_axis_{c}": float(a) for c, a in zip("xyz", axis)})
    values["environment_offset"] = offset
    values["internal_step"] = float(scenario.plant.time_step)
    # A one-step predictor cancels the Jacobi master's coupling step (docs/fmus.md).
    values["output_lead"] = 1.0 if drake_timing else 0.0
    return values
