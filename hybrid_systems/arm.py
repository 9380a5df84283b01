"""The ABB YuMi right arm: its model file, its figures, and loading it into Drake.

The kinematic table below is transcribed from the public figures of the arm
(chain order j1, j2, j7, j3, j4, j5, j6; each joint turns about its own frame's
z axis; origins in the parent link frame, URDF fixed-axis roll-pitch-yaw). The
URDF in ``models/`` was written from the same table; a test checks Drake's
poses of the parsed model against an independent product of these transforms.
"""

from dataclasses import dataclass
from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint

from hybrid_systems.errors import ModelFileError, ModelFileNotFoundError, DimensionError

__all__ = [
    "JointRow",
    "YUMI_RIGHT_ARM_TABLE",
    "YUMI_JOINT_NAMES",
    "YUMI_HOME_Q",
    "YUMI_MODEL_PATH",
    "TCP_FRAME_NAME",
    "GRIPPER_BODY_NAME",
    "FT_SENSOR_JOINT_NAME",
    "TOOL_TIP_GEOMETRY_NAME",
    "BASE_BODY_NAME",
    "add_yumi_right_arm",
    "yumi_tcp_pose",
]


@dataclass(frozen=True)
class JointRow:
    """One row of the arm's kinematic table."""

    name: str
    parent: str
    child: str
    xyz_m: tuple
    rpy_rad: tuple
    lower_rad: float
    upper_rad: float
    max_speed_rad_per_s: float


YUMI_RIGHT_ARM_TABLE = (
    JointRow("yumi_joint_1_r", "yumi_body", "yumi_link_1_r",
             (0.05355, -0.0725, 0.41492), (-0.9795, -0.5682, -2.3155), -2.94088, 2.94088, 3.1416),
    JointRow("yumi_joint_2_r", "yumi_link_1_r", "yumi_link_2_r",
             (0.03, 0.0, 0.1), (1.5708, 0.0, 0.0), -2.50455, 0.75922, 3.1416),
    JointRow("yumi_joint_7_r", "yumi_link_2_r", "yumi_link_3_r",
             (-0.03, 0.17283, 0.0), (-1.5708, 0.0, 0.0), -2.94088, 2.94088, 3.1416),
    JointRow("yumi_joint_3_r", "yumi_link_3_r", "yumi_link_4_r",
             (-0.04188, 0.0, 0.07873), (1.5708, -1.5708, 0.0), -2.15548, 1.39626, 3.1416),
    JointRow("yumi_joint_4_r", "yumi_link_4_r", "yumi_link_5_r",
             (0.0405, 0.16461, 0.0), (-1.5708, 0.0, 0.0), -5.06145, 5.06145, 6.9813),
    JointRow("yumi_joint_5_r", "yumi_link_5_r", "yumi_link_6_r",
             (-0.027, 0.0, 0.10039), (1.5708, 0.0, 0.0), -1.53589, 2.40855, 6.9813),
    JointRow("yumi_joint_6_r", "yumi_link_6_r", "yumi_link_7_r",
             (0.027, 0.029, 0.0), (-1.5708, 0.0, 0.0), -3.99680, 3.99680, 6.9813),
)

#: Joint names in chain order (the plant's position order for this model).
YUMI_JOINT_NAMES = tuple(row.name for row in YUMI_RIGHT_ARM_TABLE)

#: Wrist and tool: flange -> sensor (xyz 0 0 0.0274, rpy 0 0 pi), sensor ->
#: gripper (xyz 0 0 0.006, rpy 0 0 pi), gripper -> TCP (xyz 0 0 0.0966).
FLANGE_TO_SENSOR = ((0.0, 0.0, 0.0274), (0.0, 0.0, np.pi))
SENSOR_TO_GRIPPER = ((0.0, 0.0, 0.006), (0.0, 0.0, np.pi))
GRIPPER_TO_TCP = ((0.0, 0.0, 0.0966), (0.0, 0.0, 0.0))

#: A posture in front of the robot with the tool pointing straight down
#: (TCP at about (0.38, -0.20, 0.18) m in the body frame, tool x along body x,
#: smallest Jacobian singular value 0.086, every joint at least 0.55 rad from
#: its limits). Found by a least-squares IK on the model.
YUMI_HOME_Q = np.array([0.3269, -0.5762, -0.9205, 0.7825, -1.7087, 0.552, 1.0802])

YUMI_MODEL_PATH = Path(__file__).resolve().parent / "models" / "yumi_right_arm.urdf"
BASE_BODY_NAME = "yumi_body"
FLANGE_BODY_NAME = "yumi_link_7_r"
GRIPPER_BODY_NAME = "gripper_r"
FT_SENSOR_JOINT_NAME = "ft_sensor_weld"
TCP_FRAME_NAME = "tcp"
TOOL_TIP_GEOMETRY_NAME = "tool_tip"


def _check_model_file(path: Path):
    if not path.is_file():
        raise ModelFileNotFoundError(f"arm model file not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelFileError(f"arm model file {path} is not well-formed XML: {exc}") from exc
    if root.tag not in ("robot", "sdf"):
        raise ModelFileError(
            f"arm model file {path}: root element <{root.tag}>; expected <robot> (URDF) or <sdf>")


def add_yumi_right_arm(plant: "MultibodyPlant", *, model_path: "Optional[PathLike]" = None,
                       weld_to_world: "bool" = True, X_WB: "Optional[RigidTransform]" = None,
                       model_name: "Optional[str]" = None) -> "ModelInstanceIndex":
    """Parses the YuMi right arm into ``plant`` (not yet finalized).

    Returns the arm's ModelInstanceIndex. The body frame is welded to the world
    at ``X_WB`` (identity by default). Raises ModelFileError for a missing or
    malformed file, or one that does not have the 7 revolute joints of the
    table in chain order.
    """
    path = Path(model_path) if model_path is not None else YUMI_MODEL_PATH
    _check_model_file(path)
    parser = Parser(plant)
    if model_name is not None:
        parser.SetAutoRenaming(True)
    try:
        (instance,) = parser.AddModels(str(path))
    except (RuntimeError, ValueError) as exc:
        raise ModelFileError(f"Drake could not parse the arm model {path}: {exc}") from exc
    if model_name is not None:
        plant.RenameModelInstance(instance, model_name)
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    revolute = [j for j in joints if isinstance(j, RevoluteJoint)]
    names = tuple(j.name() for j in revolute)
    if len(revolute) != len(YUMI_JOINT_NAMES):
        raise ModelFileError(
            f"arm model {path} has {len(revolute)} revolute joints {list(names)}; "
            f"expected 7: {list(YUMI_JOINT_NAMES)}")
    if names != YUMI_JOINT_NAMES:
        raise ModelFileError(
            f"arm model {path} has revolute joints {list(names)}; expected, in chain order, "
            f"{list(YUMI_JOINT_NAMES)}")
    for name in (TCP_FRAME_NAME, GRIPPER_BODY_NAME, FT_SENSOR_JOINT_NAME):
        if not (plant.HasFrameNamed(name, instance) or plant.HasJointNamed(name, instance)):
            raise ModelFileError(f"arm model {path} lacks the required element '{name}'")
    if weld_to_world:
        plant.WeldFrames(plant.world_frame(),
                         plant.GetFrameByName(BASE_BODY_NAME, instance),
                         X_WB if X_WB is not None else RigidTransform())
    return instance


def yumi_tcp_pose(q: "ArrayLike", *, X_WB: "Optional[RigidTransform]" = None,
                  model_path: "Optional[PathLike]" = None,
                  frame_name: str = TCP_FRAME_NAME) -> "RigidTransform":
    """X_WT of the YuMi right arm at joint positions ``q`` (7), for use BEFORE Finalize().

    Environments are placed relative to the initial TCP pose before the
    plant is finalized (``AddGuidedSpring(..., X_WT0=...)``), when the plant
    cannot make a context yet. This evaluates the same model file on a
    scratch plant holding only the arm, welded at ``X_WB`` (identity by
    default), so the result equals the pose in your plant for the same base
    weld. ``frame_name``: any frame of the arm's model ("tcp" by default).
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (len(YUMI_JOINT_NAMES),):
        raise DimensionError(f"q must have shape ({len(YUMI_JOINT_NAMES)},); got {q.shape}")
    plant = MultibodyPlant(0.0)
    instance = add_yumi_right_arm(plant, model_path=model_path,
                                  X_WB=X_WB if X_WB is not None else RigidTransform())
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, instance, q)
    if not plant.HasFrameNamed(frame_name, instance):
        raise ModelFileError(f"the arm model has no frame named {frame_name!r}")
    return plant.CalcRelativeTransform(context, plant.world_frame(),
                                       plant.GetFrameByName(frame_name, instance))
