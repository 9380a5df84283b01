"""Any serial arm from its model file: load it into a plant and read its chain from the plant.

A serial arm here is a model file (URDF or SDF) that holds a chain of
revolute joints from a base frame to a flange frame, a wrist force/torque
sensor as a weld joint downstream of the flange, the tool bodies beyond that
weld, and a TCP frame on the tool. :class:`hybrid_systems.config.SerialArm` names those parts;
:func:`add_serial_arm` parses the file with Drake's ``Parser``, welds the base
to the world, walks the joint tree and checks it, and returns an
:class:`ArmInfo` with the chain in order and the limits read from the plant.

Nothing about a particular robot is coded here: the YuMi right arm and the
Franka Panda are two configurations (:func:`yumi_right_arm_config`,
:func:`franka_panda_config`); docs/arms.md describes both models.

Checks (each a :class:`SerialArmError`, a ``ValueError``; the message names
the model file, what is missing and the valid names found):

* :class:`MissingFrameError`: base, flange or TCP frame not in the model;
* :class:`MissingWeldJointError`: no weld joint of the sensor's name, or it is
  not between the flange and the TCP;
* :class:`ChainBranchError`: a movable joint that is not on the base-flange
  chain (a branch, e.g. fingers or a second arm), or a flange not downstream
  of the base;
* :class:`UnsupportedJointError`: a movable joint on the chain that is not a
  one-degree-of-freedom revolute joint;
* :class:`JointOrderError`: ``joint_order`` given and not the chain's order,
  or ``home_q`` of the wrong length.

A model file that does not exist or that Drake cannot parse raises
:class:`SerialArmFileError` (a ``ModelFileError``, i.e. ``FileNotFoundError``,
and a ``SerialArmError``).
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from hybrid_systems.config import SerialArm
from hybrid_systems.errors import HybridSystemsError, ModelFileError
from hybrid_systems.arm import YUMI_HOME_Q, YUMI_JOINT_NAMES
from pydrake.multibody.parsing import Parser
from pydrake.multibody.tree import RevoluteJoint, WeldJoint, JointActuatorIndex
from pydrake.multibody.plant import MultibodyPlant
from pydrake.math import RigidTransform

__all__ = [
    "ArmInfo",
    "SerialArmError",
    "SerialArmFileError",
    "MissingFrameError",
    "MissingWeldJointError",
    "ChainBranchError",
    "UnsupportedJointError",
    "JointOrderError",
    "add_serial_arm",
    "load_serial_arm",
    "mass_matrices",
    "yumi_right_arm_config",
    "franka_panda_config",
    "MODELS_DIR",
    "PANDA_MODEL_PATH",
    "PANDA_HOME_Q",
    "PANDA_READY_Q",
]

MODELS_DIR = Path(__file__).resolve().parent / "models"
PANDA_MODEL_PATH = MODELS_DIR / "franka_panda.urdf"

#: The "ready" posture of the shared figures (tool about 5.7 deg off vertical).
PANDA_READY_Q = (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, np.pi / 4)
#: Panda home: the ready posture with q6 = q2 - q4 = 1.9 rad (with q1 = q3 = q5 = 0
#: the arm is planar and that q6 points the tool straight down, -z of the world): TCP at
#: (0.4635, 0, 0.3678) m, tool x axis along world x (tests/test_panda_model.py).
PANDA_HOME_Q = (0.0, -0.3, 0.0, -2.2, 0.0, 1.9, np.pi / 4)


# --------------------------------------------------------------------------
# Errors


class SerialArmError(HybridSystemsError, ValueError):
    """The model file does not describe the serial arm the configuration names.

    ``field`` names the configuration field the problem is about
    (``model_file``, ``base_frame``, ``flange_frame``, ``sensor_weld``,
    ``tcp_frame``, ``home_q`` or ``joint_order``): scenario validation
    reports it at ``robot.<field>``.
    """

    #: The field a problem of this kind is reported at, unless the raise names one.
    default_field = "model_file"

    def __init__(self, message, *, field=None):
        self.field = field or self.default_field
        super().__init__(message)


class SerialArmFileError(ModelFileError, SerialArmError):
    """The model file is missing or Drake cannot parse it."""


class MissingFrameError(SerialArmError):
    """A frame named in the configuration is not in the model."""


class MissingWeldJointError(SerialArmError):
    """No weld joint of the sensor's name, or it is not between flange and TCP."""

    default_field = "sensor_weld"


class ChainBranchError(SerialArmError):
    """A movable joint off the base-flange chain, or no chain from base to flange."""

    default_field = "flange_frame"


class UnsupportedJointError(SerialArmError):
    """A movable joint of the chain that is not a 1-DoF revolute joint."""


class JointOrderError(SerialArmError):
    """``joint_order`` is not the chain's order, or ``home_q`` has the wrong length."""

    default_field = "joint_order"


# --------------------------------------------------------------------------
# Configuration and result


@dataclass(frozen=True)
class ArmInfo:
    """What :func:`add_serial_arm` found. Frames and joints are the plant's objects."""

    model_instance: object
    model_file: str
    # Chain joint names, base to flange; the plant's position order for the instance.
    joint_names: tuple
    # Joint objects in the same order.
    joints: tuple
    # Position limits, rad; velocity limits, rad/s; effort limits, N m (inf if none), (n,).
    position_lower_rad: np.ndarray
    position_upper_rad: np.ndarray
    velocity_limit_rad_per_s: np.ndarray
    effort_limit_N_m: np.ndarray
    base_frame: object
    flange_frame: object
    tcp_frame: object
    # The sensor's weld joint.
    sensor_weld: object
    # Names of the bodies downstream of the sensor weld (the tool), child of the weld first.
    tool_bodies: tuple
    # The body that carries the TCP frame (the tool body the environments touch).
    tool_body_name: str
    home_q: np.ndarray

    @property
    def num_joints(self):
        return len(self.joint_names)

    @property
    def position_limits_rad(self):
        """(lower, upper), each (n,)."""
        return self.position_lower_rad, self.position_upper_rad


def yumi_right_arm_config():
    """The YuMi right arm of the package (models/yumi_right_arm.urdf, hybrid_systems/arm.py)."""
    return SerialArm(model_file="yumi_right_arm.urdf", base_frame="yumi_body",
                     flange_frame="yumi_link_7_r", sensor_weld="ft_sensor_weld",
                     tcp_frame="tcp", home_q=[float(v) for v in YUMI_HOME_Q],
                     joint_order=list(YUMI_JOINT_NAMES))


def franka_panda_config():
    """The Franka Panda of the package (models/franka_panda.urdf, docs/arms.md)."""
    return SerialArm(model_file="franka_panda.urdf", base_frame="panda_link0",
                     flange_frame="panda_link8", sensor_weld="ft_sensor_weld",
                     tcp_frame="tcp", home_q=[float(v) for v in PANDA_HOME_Q],
                     joint_order=[f"panda_joint{i}" for i in range(1, 8)])


# --------------------------------------------------------------------------
# Loading


def _resolve_path(model_file):
    path = Path(model_file)
    if not path.is_absolute() and not path.is_file():
        path = MODELS_DIR / path
    return path


def _frame(plant, instance, name, what, path):
    if plant.HasFrameNamed(name, instance):
        return plant.GetFrameByName(name, instance)
    valid = sorted(plant.get_frame(i).name() for i in plant.GetFrameIndices(instance))
    raise MissingFrameError(f"arm model {path}: no {what} frame {name!r}; frames in the model: "
                            f"{valid}", field=f"{what.lower()}_frame")


def _joints_of(plant, instance):
    return [plant.get_joint(j) for j in plant.GetJointIndices(instance)]


def _inboard_map(plant, joints):
    """child body index -> the joint whose child it is (a tree has at most one)."""
    inboard = {}
    for j in joints:
        inboard[j.child_body().index()] = j
    return inboard


def _path_joints(plant, inboard, from_body, to_body):
    """Joints from from_body down to to_body (outboard order), or None if not downstream."""
    chain, body = [], to_body
    while body.index() != from_body.index():
        joint = inboard.get(body.index())
        if joint is None:
            return None
        chain.append(joint)
        body = joint.parent_body()
    return chain[::-1]


def _downstream_bodies(plant, joints, root_body):
    """Bodies outboard of root_body (root excluded), breadth first."""
    children = {}
    for j in joints:
        children.setdefault(j.parent_body().index(), []).append(j.child_body())
    out, frontier = [], [root_body]
    while frontier:
        nxt = []
        for b in frontier:
            for c in children.get(b.index(), []):
                out.append(c)
                nxt.append(c)
        frontier = nxt
    return out


def add_serial_arm(plant: "MultibodyPlant", config: "SerialArm", *,
                   X_WB: "Optional[RigidTransform]" = None, model_name: "Optional[str]" = None):
    """Parses the arm of ``config`` into ``plant`` (not yet finalized) and checks its chain.

    Parameters
    ----------
    plant : MultibodyPlant, not finalized.
    config : hybrid_systems.config.SerialArm
    X_WB : RigidTransform, optional. Pose of the base frame in the world (identity).
    model_name : str, optional. Renames the model instance (auto-renaming on).

    Returns
    -------
    ArmInfo

    Raises
    ------
    SerialArmFileError, MissingFrameError, MissingWeldJointError,
    ChainBranchError, UnsupportedJointError, JointOrderError (module docstring).
    """
    path, instance = _parse_one_model(plant, config, model_name)
    base = _frame(plant, instance, config.base_frame, "base", path)
    flange = _frame(plant, instance, config.flange_frame, "flange", path)
    tcp = _frame(plant, instance, config.tcp_frame, "TCP", path)
    joints = _joints_of(plant, instance)
    inboard = _inboard_map(plant, joints)
    movable_chain = _movable_chain(plant, config, path, joints, inboard, base, flange)
    sensor, tool_bodies = _sensor_weld_and_tool(plant, config, path, joints, inboard, flange,
                                                tcp)

    names = tuple(j.name() for j in movable_chain)
    if config.joint_order is not None and tuple(config.joint_order) != names:
        raise JointOrderError(
            f"arm model {path}: joint_order {list(config.joint_order)} is not the chain's "
            f"order from base to flange: {list(names)}")
    home = np.asarray(config.home_q, dtype=float)
    if home.shape != (len(names),):
        raise JointOrderError(f"arm model {path}: home_q has {home.size} values; the chain has "
                              f"{len(names)} joints {list(names)}", field="home_q")

    actuator_limit = {}
    # (GetJointActuatorIndices(instance) is empty before Finalize; walk them all.)
    for a in range(plant.num_actuators()):
        act = plant.get_joint_actuator(JointActuatorIndex(a))
        if act.model_instance() == instance:
            actuator_limit[act.joint().index()] = act.effort_limit()
    plant.WeldFrames(plant.world_frame(), base, X_WB if X_WB is not None else RigidTransform())
    return ArmInfo(
        model_instance=instance, model_file=str(path), joint_names=names,
        joints=tuple(movable_chain),
        position_lower_rad=np.array([j.position_lower_limits()[0] for j in movable_chain]),
        position_upper_rad=np.array([j.position_upper_limits()[0] for j in movable_chain]),
        velocity_limit_rad_per_s=np.array([j.velocity_upper_limits()[0] for j in movable_chain]),
        effort_limit_N_m=np.array([actuator_limit.get(j.index(), np.inf) for j in movable_chain]),
        base_frame=base, flange_frame=flange, tcp_frame=tcp, sensor_weld=sensor,
        tool_bodies=tuple(b.name() for b in tool_bodies), tool_body_name=tcp.body().name(),
        home_q=home)


def _parse_one_model(plant, config, model_name):
    """The arm's model file parsed into ``plant``: (its path, its one model instance)."""
    path = _resolve_path(config.model_file)
    if not path.is_file():
        raise SerialArmFileError(f"arm model file not found: {path} (model_file="
                                 f"{config.model_file!r}; relative names are looked up in "
                                 f"{MODELS_DIR})")
    parser = Parser(plant)
    if model_name is not None:
        parser.SetAutoRenaming(True)
    try:
        instances = parser.AddModels(str(path))
    except (RuntimeError, ValueError) as exc:
        raise SerialArmFileError(f"Drake could not parse the arm model {path}: {exc}") from exc
    if len(instances) != 1:
        raise SerialArmFileError(f"arm model {path} holds {len(instances)} models; expected one")
    (instance,) = instances
    if model_name is not None:
        plant.RenameModelInstance(instance, model_name)
    return path, instance


def _movable_chain(plant, config, path, joints, inboard, base, flange):
    """The revolute joints from the base to the flange; every other movable joint of the
    model is a branch, refused."""
    chain = _path_joints(plant, inboard, base.body(), flange.body())
    if chain is None:
        raise ChainBranchError(
            f"arm model {path}: the flange frame {config.flange_frame!r} (body "
            f"{flange.body().name()!r}) is not downstream of the base frame "
            f"{config.base_frame!r} (body {base.body().name()!r})")
    movable_chain = []
    for j in chain:
        if j.num_velocities() == 0:
            continue
        if not isinstance(j, RevoluteJoint):
            raise UnsupportedJointError(
                f"arm model {path}: joint {j.name()!r} on the base-flange chain is a "
                f"{j.type_name()} joint; only revolute joints are supported (movable chain "
                f"joints: {[k.name() for k in chain if k.num_velocities()]})")
        movable_chain.append(j)
    on_chain = {j.index() for j in movable_chain}
    off_chain = [j for j in joints if j.num_velocities() > 0 and j.index() not in on_chain]
    if off_chain:
        where = [f"{j.name()!r} (on body {j.parent_body().name()!r})" for j in off_chain]
        raise ChainBranchError(
            f"arm model {path}: movable joint(s) {', '.join(where)} are not on the chain from "
            f"{config.base_frame!r} to {config.flange_frame!r}; a serial arm has no branches "
            f"(chain joints: {[j.name() for j in movable_chain]})")
    return movable_chain


def _sensor_weld_and_tool(plant, config, path, joints, inboard, flange, tcp):
    """The F/T sensor's weld joint between the flange and the TCP, and the bodies outboard
    of it (the tool the sensor carries)."""
    welds = [j for j in joints if isinstance(j, WeldJoint)]
    sensor = next((j for j in welds if j.name() == config.sensor_weld), None)
    if sensor is None:
        raise MissingWeldJointError(
            f"arm model {path}: no weld joint {config.sensor_weld!r} for the F/T sensor; weld "
            f"joints in the model: {sorted(j.name() for j in welds)}")
    tool_path = _path_joints(plant, inboard, flange.body(), tcp.body())
    if tool_path is None or sensor.index() not in {j.index() for j in tool_path}:
        raise MissingWeldJointError(
            f"arm model {path}: the sensor weld {config.sensor_weld!r} is not between the "
            f"flange {config.flange_frame!r} and the TCP frame {config.tcp_frame!r}; weld "
            f"joints from flange to TCP: "
            f"{[] if tool_path is None else [j.name() for j in tool_path]}")
    tool_bodies = [sensor.child_body()] + _downstream_bodies(plant, joints, sensor.child_body())
    return sensor, tool_bodies


def load_serial_arm(config, *, time_step=0.0):
    """A finalized MultibodyPlant holding only the arm: returns (plant, ArmInfo)."""
    plant = MultibodyPlant(time_step)
    info = add_serial_arm(plant, config)
    plant.Finalize()
    return plant, info


def mass_matrices(config, q):
    """M(q) of the arm (reflected rotor inertia included), (..., n, n), for q (..., n).

    The generic counterpart of ``analysis.bounds.yumi_mass_matrix`` (one
    Drake call per posture on a scratch plant of the arm alone).
    """
    plant, info = load_serial_arm(config)
    context = plant.CreateDefaultContext()
    q = np.asarray(q, dtype=float)
    n = info.num_joints
    if q.ndim == 0 or q.shape[-1] != n:
        raise JointOrderError(f"q must have shape (..., {n}) for {info.model_file}; got {q.shape}")
    flat = q.reshape(-1, n)
    out = np.empty((flat.shape[0], n, n))
    for i, qi in enumerate(flat):
        plant.SetPositions(context, info.model_instance, qi)
        out[i] = plant.CalcMassMatrix(context)
    return out.reshape(q.shape + (n,))
