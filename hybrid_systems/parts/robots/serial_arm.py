"""The ``!SerialArm`` kind: any serial arm of revolute joints from a URDF/SDF file.

The model is ``serial_arm.add_serial_arm`` (chain, limits, sensor weld, tool
body, all read from the plant it builds); docs/arms.md. This module holds its
field rules (the file, its frames, the weld, the tool tip an environment
touches), the model file made absolute on resolution when found beside the
scenario, and its kinematics' and mass matrices' source.
"""

import dataclasses
from pathlib import Path
from typing import Optional

from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import MultibodyPlant

from hybrid_systems.arm import TOOL_TIP_GEOMETRY_NAME
from hybrid_systems.config import SerialArm
from hybrid_systems.parts.kinds import RobotKind
from hybrid_systems.part_registry import kind_of, register
from hybrid_systems.serial_arm import MODELS_DIR, SerialArmError, add_serial_arm, mass_matrices

__all__ = ["SerialArmKind", "KIND", "resolve_model_file"]


def resolve_model_file(model_file: str, scenario_dir=None) -> Optional[Path]:
    """The SerialArm model file: absolute, else relative to ``scenario_dir``, else to
    ``hybrid_systems/models/``; None when none of those is a file."""
    path = Path(model_file)
    candidates = [path] if path.is_absolute() else (
        ([Path(scenario_dir) / path] if scenario_dir is not None else []) + [MODELS_DIR / path])
    return next((c.resolve() for c in candidates if c.is_file()), None)


class SerialArmKind(RobotKind):
    config = SerialArm

    def validate(self, robot, scenario, c, scenario_dir):
        """Model file, frames, weld, chain, home_q (``robot.<field>``)."""
        c.vector("home_q", robot.home_q)
        if not robot.home_q:
            c.add("home_q", "must give one angle (rad) per chain joint (got none)")
        path = resolve_model_file(robot.model_file, scenario_dir)
        if path is None:
            where = ([str(Path(scenario_dir) / robot.model_file)] if scenario_dir is not None
                     else []) + [str(MODELS_DIR / robot.model_file)]
            c.add("model_file", f"model file {robot.model_file!r} not found (looked for "
                  f"{', '.join(where)}); the package's models: "
                  f"{sorted(p.name for p in MODELS_DIR.glob('*.urdf'))}")
        if scenario.controller.tcp_frame != robot.tcp_frame:
            c.root().add("controller.tcp_frame", f"must be the robot's TCP frame "
                         f"robot.tcp_frame = {robot.tcp_frame!r} (got "
                         f"{scenario.controller.tcp_frame!r})")
        if path is None or not robot.home_q:
            return
        plant, scene_graph = MultibodyPlant(0.0), SceneGraph()
        plant.RegisterAsSourceForSceneGraph(scene_graph)
        try:
            info = add_serial_arm(plant, dataclasses.replace(robot, model_file=str(path)))
        except SerialArmError as exc:
            c.add(exc.field, str(exc))
            return
        if kind_of(scenario.environment).touches_tool_tip:
            # The native environments touch the TCP body's collision geometry "tool_tip".
            inspector = scene_graph.model_inspector()
            body = plant.GetBodyByName(info.tool_body_name, info.model_instance)
            names = [inspector.GetName(g) for g in plant.GetCollisionGeometriesForBody(body)]
            tip = TOOL_TIP_GEOMETRY_NAME
            if not any(n == tip or n.endswith("::" + tip) for n in names):
                c.add("model_file", f"arm model {path}: the TCP body {info.tool_body_name!r} "
                      f"has no collision geometry named {tip!r}, which the "
                      f"{type(scenario.environment).__name__} environment touches; its "
                      f"collision geometries: {names}")

    def resolve(self, robot, scenario_dir):
        if scenario_dir is not None and not Path(robot.model_file).is_absolute() \
                and (Path(scenario_dir) / robot.model_file).is_file():
            # Found beside the scenario: absolute, so the resolved scenario loads anywhere.
            # (Names of the package's models stay relative: they resolve everywhere.)
            robot.model_file = str((Path(scenario_dir) / robot.model_file).resolve())
        return {}

    def num_joints(self, robot):
        return len(robot.home_q)

    def default_posture(self, robot):
        return [float(v) for v in robot.home_q]

    def add_to_plant(self, robot, plant):
        info = add_serial_arm(plant, robot)
        return info.model_instance, info

    def kinematics_model(self, robot):
        key = ("SerialArm", str(robot.model_file), robot.base_frame, robot.flange_frame,
               robot.sensor_weld, robot.tcp_frame, tuple(float(v) for v in robot.home_q),
               None if robot.joint_order is None else tuple(robot.joint_order))
        return robot, key

    def mass_matrices(self, robot, q):
        return mass_matrices(robot, q)

    def postures(self, robot):
        return [("home_q", robot.home_q)]

    def report_name(self, robot):
        return f"SerialArm {Path(robot.model_file).name}"

    def sensor_and_tcp_frames(self, robot):
        return robot.sensor_weld, robot.tcp_frame

    def same_model(self, a, b):
        return Path(a.model_file).name == Path(b.model_file).name and a.tcp_frame == b.tcp_frame


KIND = register(SerialArmKind())
