"""The scenario: one dataclass tree, loaded from YAML and validated.

Loading follows Drake's hardware_sim: ``yaml_load_typed(schema=Scenario,
filename=..., child_name=name)``, then ``--scenario_text`` overrides applied on
top (``defaults=result``). Before that, the raw YAML is checked against the
schema so that an unknown key, a bad scalar or an unknown tag is reported with
its dotted path (``controller.damping_N_s_per_m[2]``) and every problem at
once; after it, a semantic pass checks ranges and lengths, again with dotted
paths. Errors are ``ScenarioError`` (a ``ConfigError``, so a ``ValueError``)
naming the file and the scenario.
"""

import dataclasses
import difflib
import math
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Union

import numpy as np
import yaml

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from hybrid_systems import config as cfg
from hybrid_systems.errors import ConfigError
from hybrid_systems.resolve import (apply_robot_defaults, force_directions, num_joints,
                                    task_direction_names)

__all__ = [
    "YumiRightArm",
    "PlanarArm",
    "RobotConfig",
    "Scenario",
    "ScenarioError",
    "Problem",
    "load_scenario",
    "list_scenarios",
    "validate_scenario",
    "dump_scenario",
    "num_joints",
    "task_direction_names",
]

# The schema lives in config.py; these names are re-exported for callers that
# import them from here.
YumiRightArm = cfg.YumiRightArm
PlanarArm = cfg.PlanarArm
SerialArm = cfg.SerialArm
RobotConfig = cfg.RobotConfig
Scenario = cfg.Scenario


# ---------------------------------------------------------------------------
# Problems and errors


@dataclass
class Problem:
    """One thing wrong with a scenario, at a dotted field path."""

    path: str
    message: str

    def __str__(self):
        return f"{self.path or '<scenario>'}: {self.message}"


class ScenarioError(ConfigError):
    """A scenario file could not be loaded or is invalid.

    ``problems`` lists every problem found, each with its dotted path.
    """

    def __init__(self, *, filename=None, scenario_name=None, problems):
        self.filename = str(filename) if filename is not None else None
        self.scenario_name = scenario_name
        self.problems = list(problems)
        where = self.filename or "<text>"
        if scenario_name:
            where += f" [scenario {scenario_name}]"
        count = len(self.problems)
        head = f"{where}: {count} problem{'s' if count != 1 else ''}"
        body = "\n".join(f"  {p}" for p in self.problems)
        first = self.problems[0] if self.problems else None
        ValueError.__init__(self, f"{head}\n{body}")
        self.field = first.path if first else None
        self.value = None
        self.allowed = None


# ---------------------------------------------------------------------------
# Raw-YAML check against the schema (dotted paths for what yaml_load_typed
# reports without them)


class _Tagged(dict):
    """A YAML mapping that carried a ``!Tag``."""

    def __init__(self, tag, mapping):
        super().__init__(mapping)
        self.tag = tag


class _TagLoader(yaml.SafeLoader):
    pass


def _construct_tagged(loader, tag_suffix, node):
    if isinstance(node, yaml.MappingNode):
        return _Tagged(tag_suffix, loader.construct_mapping(node, deep=True))
    if isinstance(node, yaml.ScalarNode) and loader.construct_scalar(node) in ("", None):
        return _Tagged(tag_suffix, {})
    return _Tagged(tag_suffix, {"__non_mapping__": loader.construct_object(node, deep=True)})


_TagLoader.add_multi_constructor("!", _construct_tagged)

# YAML 1.2 (and Drake's loader) read 1e5, 1.0e5, 1e-3 and .inf as numbers;
# PyYAML's YAML 1.1 resolver reads the first three as strings. The pre-check
# must not be stricter than the loader it guards.
_FLOAT_1_2 = re.compile(r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
                        |[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""", re.X)
_TagLoader.yaml_implicit_resolvers = {
    key: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:float"]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_TagLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_1_2,
                                 list("-+0123456789."))


def _schema_fields(schema):
    """Maps field name -> type for dataclasses and pydrake's serializable configs."""
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dataclasses.fields(schema)}
    fields = getattr(schema, "__fields__", None)
    if fields is not None:
        return {f.name: f.type for f in fields}
    return None


def _type_name(t):
    return getattr(t, "__name__", str(t))


def _check_raw(schema, node, path, problems):
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin is Union:
        non_none = [a for a in args if a is not type(None)]
        if node is None:
            if len(non_none) < len(args):
                return
            problems.append(Problem(path, "must not be empty (null)"))
            return
        if len(non_none) == 1:
            _check_raw(non_none[0], node, path, problems)
            return
        names = [_type_name(a) for a in non_none]
        if isinstance(node, _Tagged):
            matches = [a for a in non_none if _type_name(a) == node.tag]
            if not matches:
                hint = difflib.get_close_matches(node.tag, names, n=1)
                extra = f" (did you mean !{hint[0]}?)" if hint else ""
                problems.append(Problem(
                    path, f"unknown tag !{node.tag}{extra}; allowed: "
                    + ", ".join(f"!{n}" for n in names)))
                return
            _check_raw(matches[0], dict(node), path, problems)
            return
        # Untagged: yaml_load_typed takes the first alternative.
        _check_raw(non_none[0], node, path, problems)
        return
    if isinstance(node, _Tagged):
        if _schema_fields(schema) is None or _type_name(schema) != node.tag:
            problems.append(Problem(path, f"tag !{node.tag} is not allowed here "
                                          f"(expected a {_type_name(schema)})"))
            return
        node = dict(node)
    if origin in (list, typing.List):
        if not isinstance(node, list):
            problems.append(Problem(path, f"expected a list, got {node!r}"))
            return
        for i, item in enumerate(node):
            _check_raw(args[0], item, f"{path}[{i}]", problems)
        return
    if origin in (dict, typing.Dict):
        if not isinstance(node, dict):
            problems.append(Problem(path, f"expected a mapping, got {node!r}"))
            return
        for key, item in node.items():
            _check_raw(args[1], item, f"{path}.{key}", problems)
        return
    fields = _schema_fields(schema)
    if fields is not None:
        if node is None:
            return
        if not isinstance(node, dict):
            problems.append(Problem(path, f"expected a mapping of {_type_name(schema)} "
                                          f"fields, got {node!r}"))
            return
        for key, item in node.items():
            sub = f"{path}.{key}" if path else str(key)
            if key not in fields:
                hint = difflib.get_close_matches(str(key), list(fields), n=1)
                extra = f" (did you mean '{hint[0]}'?)" if hint else ""
                problems.append(Problem(
                    sub, f"unknown key '{key}'{extra}; valid keys of "
                    f"{_type_name(schema)}: {sorted(fields)}"))
                continue
            _check_raw(fields[key], item, sub, problems)
        return
    if schema is float:
        if isinstance(node, bool) or not isinstance(node, (int, float)):
            problems.append(Problem(path, f"expected a number, got {node!r}"))
        return
    if schema is int:
        if isinstance(node, bool) or not isinstance(node, int):
            problems.append(Problem(path, f"expected an integer, got {node!r}"))
        return
    if schema is bool:
        if not isinstance(node, bool):
            problems.append(Problem(path, f"expected true or false, got {node!r}"))
        return
    if schema is str:
        if not isinstance(node, str):
            problems.append(Problem(path, f"expected a string, got {node!r}"))
        return


# ---------------------------------------------------------------------------
# Semantic validation


class _Checker:
    def __init__(self):
        self.problems = []

    def add(self, path, message):
        self.problems.append(Problem(path, message))

    def number(self, path, value, *, low=None, high=None, low_open=False, high_open=False,
               allow_none=False):
        if value is None:
            if not allow_none:
                self.add(path, "must be given")
            return
        if not math.isfinite(value):
            self.add(path, f"must be finite (got {value!r})")
            return
        if low is not None and (value < low or (low_open and value == low)):
            self.add(path, f"must be {'>' if low_open else '>='} {low:g} (got {value!r})")
        if high is not None and (value > high or (high_open and value == high)):
            self.add(path, f"must be {'<' if high_open else '<='} {high:g} (got {value!r})")

    def vector(self, path, values, *, length=None, allow_none=False, **kw):
        if values is None:
            if not allow_none:
                self.add(path, "must be given")
            return
        if length is not None and len(values) != length:
            self.add(path, f"must have {length} entries (got {len(values)}: {list(values)!r})")
        for i, v in enumerate(values):
            self.number(f"{path}[{i}]", v, **kw)

    def choice(self, path, value, allowed):
        if value not in allowed:
            hint = difflib.get_close_matches(str(value), list(allowed), n=1)
            extra = f" (did you mean '{hint[0]}'?)" if hint else ""
            self.add(path, f"unknown value {value!r}{extra}; allowed: {list(allowed)}")

    def unit_vector(self, path, values):
        self.vector(path, values, length=3)
        if len(values) == 3 and all(math.isfinite(v) for v in values):
            if np.linalg.norm(values) < 1e-9:
                self.add(path, f"must be a non-zero direction (got {list(values)!r})")


def _check_contact(c, env):
    """The contact fields shared by the native environments."""
    c.number("environment.contact_stiffness_N_per_m", env.contact_stiffness_N_per_m,
             low=0.0, low_open=True)
    c.number("environment.contact_damping_N_s_per_m", env.contact_damping_N_s_per_m, low=0.0)
    c.number("environment.friction_coefficient", env.friction_coefficient, low=0.0)


def _fmu_declares_stiffness(env, scenario_dir):
    if env.stiffness_parameters:
        return True
    if env.stiffness_parameters is not None:
        return False
    from hybrid_systems.environments.fmi_description import (FmuError,
                                                             default_stiffness_parameters)
    from hybrid_systems.paths import resolve_fmu_path
    try:
        return bool(default_stiffness_parameters(resolve_fmu_path(env.fmu_path, scenario_dir)))
    except (ConfigError, FmuError):
        return True  # the file itself is reported at environment.fmu_path


def _check_serial_arm(c, scenario, scenario_dir):
    """The SerialArm robot: model file, frames, weld, chain, home_q (``robot.<field>``)."""
    from hybrid_systems.resolve import resolve_model_file
    from hybrid_systems.serial_arm import MODELS_DIR, SerialArmError, add_serial_arm

    robot = scenario.robot
    c.vector("robot.home_q", robot.home_q)
    if not robot.home_q:
        c.add("robot.home_q", "must give one angle (rad) per chain joint (got none)")
    path = resolve_model_file(robot.model_file, scenario_dir)
    if path is None:
        where = ([str(Path(scenario_dir) / robot.model_file)] if scenario_dir is not None
                 else []) + [str(MODELS_DIR / robot.model_file)]
        c.add("robot.model_file", f"model file {robot.model_file!r} not found (looked for "
              f"{', '.join(where)}); the package's models: "
              f"{sorted(p.name for p in MODELS_DIR.glob('*.urdf'))}")
    if scenario.controller.tcp_frame != robot.tcp_frame:
        c.add("controller.tcp_frame", f"must be the robot's TCP frame robot.tcp_frame = "
              f"{robot.tcp_frame!r} (got {scenario.controller.tcp_frame!r})")
    if path is None or not robot.home_q:
        return
    from pydrake.geometry import SceneGraph
    from pydrake.multibody.plant import MultibodyPlant
    plant, scene_graph = MultibodyPlant(0.0), SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    try:
        info = add_serial_arm(plant, dataclasses.replace(robot, model_file=str(path)))
    except SerialArmError as exc:
        c.add(f"robot.{exc.field}", str(exc))
        return
    if isinstance(scenario.environment, (cfg.GuidedSpring, cfg.Wall)):
        # The native environments touch the TCP body's collision geometry "tool_tip".
        from hybrid_systems.arm import TOOL_TIP_GEOMETRY_NAME as tip
        inspector = scene_graph.model_inspector()
        body = plant.GetBodyByName(info.tool_body_name, info.model_instance)
        names = [inspector.GetName(g) for g in plant.GetCollisionGeometriesForBody(body)]
        if not any(n == tip or n.endswith("::" + tip) for n in names):
            c.add("robot.model_file", f"arm model {path}: the TCP body {info.tool_body_name!r} "
                  f"has no collision geometry named {tip!r}, which the "
                  f"{type(scenario.environment).__name__} environment touches; its collision "
                  f"geometries: {names}")


def _check_posture_optimization(c, scenario):
    """``initial_posture_optimization``: a 7-joint spatial arm with all six task rows."""
    opt = scenario.initial_posture_optimization
    if opt is None:
        return
    path = "initial_posture_optimization"
    c.choice(f"{path}.objective", opt.objective, cfg.SELF_MOTION_OBJECTIVES)
    c.number(f"{path}.margin_rad", opt.margin_rad, low=0.0)
    c.number(f"{path}.step_rad", opt.step_rad, low=0.0, low_open=True)
    if isinstance(scenario.robot, PlanarArm):
        c.add(path, "needs a spatial arm (YumiRightArm or SerialArm), not a PlanarArm")
    elif num_joints(scenario) != 7 or sorted(scenario.controller.task_directions) != sorted(
            cfg.DIRECTION_NAMES):
        c.add(path, "needs one redundant degree of freedom: 7 joints and all six task "
              f"directions (got {num_joints(scenario)} joints, task "
              f"{list(scenario.controller.task_directions)})")


def validate_scenario(scenario: "Scenario", *,
                      scenario_dir: "Optional[PathLike]" = None) -> "list[Problem]":
    """Returns every semantic problem of a loaded scenario (empty list: valid)."""
    c = _Checker()
    n = num_joints(scenario)
    c.number("duration_s", scenario.duration_s, low=0.0, low_open=True)
    if isinstance(scenario.robot, PlanarArm):
        c.vector("robot.link_lengths_m", scenario.robot.link_lengths_m, low=0.0, low_open=True)
        c.vector("robot.link_masses_kg", scenario.robot.link_masses_kg,
                 length=len(scenario.robot.link_lengths_m), low=0.0, low_open=True)
        if len(scenario.robot.link_lengths_m) < 2:
            c.add("robot.link_lengths_m", "a planar arm needs at least 2 links "
                  f"(got {len(scenario.robot.link_lengths_m)})")
    if isinstance(scenario.robot, SerialArm):
        _check_serial_arm(c, scenario, scenario_dir)
    _check_posture_optimization(c, scenario)
    c.vector("initial_joint_positions_rad", scenario.initial_joint_positions_rad,
             length=n, allow_none=True)
    c.vector("initial_joint_velocities_rad_per_s", scenario.initial_joint_velocities_rad_per_s,
             length=n, allow_none=True)
    c.number("plant.time_step", scenario.plant.time_step, low=0.0, low_open=True)
    c.choice("plant.discrete_contact_approximation",
             scenario.plant.discrete_contact_approximation, ["sap", "lagged", "similar"])
    c.choice("plant.contact_model", scenario.plant.contact_model,
             ["point", "hydroelastic", "hydroelastic_with_fallback"])

    vl = scenario.velocity_loop
    c.vector("velocity_loop.time_constants_s", vl.time_constants_s, length=n,
             low=0.0, low_open=True)
    if isinstance(vl, cfg.IdealVelocityLoop):
        c.vector("velocity_loop.servo_stiffness_N_m_per_rad", vl.servo_stiffness_N_m_per_rad,
                 length=n, low=0.0, low_open=True, allow_none=True)
        c.vector("velocity_loop.servo_damping_N_m_s_per_rad", vl.servo_damping_N_m_s_per_rad,
                 length=n, low=0.0, low_open=True, allow_none=True)
    else:
        c.number("velocity_loop.integral_ratio", vl.integral_ratio, low=0.0, high=0.25,
                 low_open=True)
        c.number("velocity_loop.setpoint_weight", vl.setpoint_weight, low=0.0, high=1.0)

    ctl = scenario.controller
    valid_dirs = task_direction_names(scenario)
    c.number("controller.period_s", ctl.period_s, low=0.0, low_open=True)
    if (ctl.period_s and scenario.plant.time_step and ctl.period_s > 0
            and scenario.plant.time_step > 0):
        ratio = ctl.period_s / scenario.plant.time_step
        if abs(ratio - round(ratio)) > 1e-6:
            c.add("controller.period_s", f"must be a whole multiple of plant.time_step "
                  f"= {scenario.plant.time_step:g} s (got {ctl.period_s!r})")
    if not ctl.task_directions:
        c.add("controller.task_directions", "must name at least one direction")
    for i, d in enumerate(ctl.task_directions):
        c.choice(f"controller.task_directions[{i}]", d, valid_dirs)
    if len(set(ctl.task_directions)) != len(ctl.task_directions):
        c.add("controller.task_directions", f"has repeated entries: {ctl.task_directions!r}")
    c.choice("controller.task_frame", ctl.task_frame, ["world"])
    c.vector("controller.position_gain_per_s", getattr(ctl, "position_gain_per_s", None),
             length=n, low=0.0, low_open=True, allow_none=True)
    # The admittance's virtual damping may be 0 (an undamped compliant row);
    # the hybrid D and the impedance's target B divide or must damp: > 0.
    b_open = not isinstance(ctl, cfg.AdmittanceController)
    c.vector("controller.damping_N_s_per_m", ctl.damping_N_s_per_m, length=3,
             low=0.0, low_open=b_open)
    c.vector("controller.damping_N_m_s_per_rad", ctl.damping_N_m_s_per_rad, length=3,
             low=0.0, low_open=b_open)
    if isinstance(ctl, (cfg.AdmittanceController, cfg.ImpedanceController)):
        c.vector("controller.mass_kg", ctl.mass_kg, length=3, low=0.0, low_open=True)
        c.vector("controller.inertia_kg_m2", ctl.inertia_kg_m2, length=3, low=0.0, low_open=True)
        c.vector("controller.stiffness_N_per_m", ctl.stiffness_N_per_m, length=3, low=0.0)
        c.vector("controller.stiffness_N_m_per_rad", ctl.stiffness_N_m_per_rad, length=3,
                 low=0.0)
    if isinstance(ctl, cfg.AdmittanceController):
        for i, d in enumerate(ctl.selected_axes):
            c.choice(f"controller.selected_axes[{i}]", d, list(ctl.task_directions))
    c.number("controller.force_deadband_N", ctl.force_deadband_N, low=0.0)
    c.number("controller.torque_deadband_N_m", ctl.torque_deadband_N_m, low=0.0)
    c.number("controller.pseudo_inverse.damping", ctl.pseudo_inverse.damping, low=0.0)
    c.number("controller.pseudo_inverse.manipulability_threshold",
             ctl.pseudo_inverse.manipulability_threshold, low=0.0)
    ns = ctl.null_space
    if isinstance(ns, cfg.PostureNullSpace):
        c.vector("controller.null_space.q_rest_rad", ns.q_rest_rad, length=n, allow_none=True)
        c.number("controller.null_space.gain_per_s", ns.gain_per_s, low=0.0, low_open=True)
    elif isinstance(ns, cfg.JointLimitNullSpace):
        c.number("controller.null_space.margin_rad", ns.margin_rad, low=0.0, low_open=True)
        c.number("controller.null_space.gain_per_s", ns.gain_per_s, low=0.0, low_open=True)
    if isinstance(ctl, cfg.ModifiedHybridController):
        c.vector("controller.velocity_feedback_linear", ctl.velocity_feedback_linear,
                 length=3, low=0.0)
        c.vector("controller.velocity_feedback_angular", ctl.velocity_feedback_angular,
                 length=3, low=0.0)

    sw = scenario.contact_switch
    for i, d in enumerate(sw.directions):
        c.choice(f"contact_switch.directions[{i}]", d, list(ctl.task_directions) or valid_dirs)
    c.number("contact_switch.threshold_N", sw.threshold_N, low=0.0, low_open=True)
    c.number("contact_switch.threshold_N_m", sw.threshold_N_m, low=0.0, low_open=True)
    c.number("contact_switch.release_threshold_N", sw.release_threshold_N, low=0.0,
             low_open=True, high=sw.threshold_N, allow_none=True)
    c.number("contact_switch.return_to_position_after_s", sw.return_to_position_after_s,
             low=0.0, low_open=True, allow_none=True)
    c.vector("contact_switch.desired_force", sw.desired_force, length=len(sw.directions))
    c.number("contact_switch.period_s", sw.period_s, low=0.0, low_open=True, allow_none=True)

    s = scenario.sensor
    c.vector("sensor.bias_N", s.bias_N, length=3)
    c.vector("sensor.bias_N_m", s.bias_N_m, length=3)
    c.number("sensor.noise_std_N", s.noise_std_N, low=0.0)
    c.number("sensor.noise_std_N_m", s.noise_std_N_m, low=0.0)
    c.number("sensor.filter_time_constant_s", s.filter_time_constant_s, low=0.0)
    c.number("sensor.sample_period_s", s.sample_period_s, low=0.0, low_open=True)

    r = scenario.reference
    c.unit_vector("reference.direction", r.direction)
    c.number("reference.speed_m_per_s", r.speed_m_per_s, low=0.0)
    c.number("reference.distance_m", r.distance_m, low=0.0)
    c.number("reference.start_delay_s", r.start_delay_s, low=0.0)
    c.vector("reference.start_offset_m", r.start_offset_m, length=3)

    env = scenario.environment
    if isinstance(env, cfg.GuidedSpring):
        c.number("environment.stiffness_N_per_m", env.stiffness_N_per_m, low=0.0, low_open=True)
        c.number("environment.plate_mass_kg", env.plate_mass_kg, low=0.0, low_open=True)
        c.number("environment.guide_damping_N_s_per_m", env.guide_damping_N_s_per_m, low=0.0)
        c.number("environment.travel_m", env.travel_m, low=0.0, low_open=True)
        c.vector("environment.surface_position_m", env.surface_position_m, length=3,
                 allow_none=True)
        c.number("environment.gap_m", env.gap_m, low=0.0, low_open=True)
        c.vector("environment.plate_size_m", env.plate_size_m, length=3, low=0.0, low_open=True)
        _check_contact(c, env)
    elif isinstance(env, cfg.Wall):
        c.vector("environment.surface_position_m", env.surface_position_m, length=3,
                 allow_none=True)
        c.number("environment.gap_m", env.gap_m, low=0.0, low_open=True)
        c.unit_vector("environment.normal", env.normal)
        c.vector("environment.size_m", env.size_m, length=3, low=0.0, low_open=True)
        _check_contact(c, env)
    elif isinstance(env, cfg.FmuEnvironment):
        # The same checks as a run (file, archive, model description,
        # platform binary, variables, parameters, units), nothing instantiated.
        from hybrid_systems.environments.fmi_description import check_fmu_environment
        for path, message in check_fmu_environment(env, scenario_dir):
            c.add(path, message)
        c.unit_vector("environment.axis", env.axis)
        if env.sign not in (1.0, -1.0):
            c.add("environment.sign", f"must be +1 or -1 (got {env.sign!r})")
        c.number("environment.offset_m", env.offset_m, allow_none=True)
        c.number("environment.gap_m", env.gap_m, low=0.0, low_open=True)
        if not env.position_input:
            c.add("environment.position_input", "must name an FMU input")
        if not env.force_output:
            c.add("environment.force_output", "must name an FMU output")
        for i, p in enumerate(env.parameters):
            if not p.name:
                c.add(f"environment.parameters[{i}].name", "must name an FMU parameter")
            c.number(f"environment.parameters[{i}].value", p.value)
        c.choice("environment.coupling_check", env.coupling_check, cfg.COUPLING_CHECKS)
        c.number("environment.communication_step_s", env.communication_step_s,
                 low=0.0, low_open=True, allow_none=True)
    elif isinstance(env, cfg.PegInHole):
        _check_peg_in_hole(c, scenario)
    _check_task(c, scenario)
    if isinstance(scenario.robot, PlanarArm) and not isinstance(env, cfg.NoEnvironment):
        c.add("environment", "a planar arm runs in free motion only: use !NoEnvironment "
              f"(got !{type(env).__name__})")

    gd = scenario.gain_design
    if gd is not None:
        # With a task the design sizes its force rows (compliant x / y, then z).
        design_dirs = force_directions(scenario)
        length_note = ("task.compliant_directions' x / y plus z" if scenario.task is not None
                       else "contact_switch.directions")
        for name, values in (("damping_ratio", gd.damping_ratio),
                             ("stiffness_estimate_N_per_m", gd.stiffness_estimate_N_per_m)):
            if values is not None and len(values) != len(design_dirs):
                c.add(f"gain_design.{name}", f"needs {len(design_dirs)} values, one per force "
                      f"direction {design_dirs} ({length_note}); got {len(values)}")
        c.vector("gain_design.damping_ratio", gd.damping_ratio, low=0.0, low_open=True)
        c.vector("gain_design.stiffness_estimate_N_per_m", gd.stiffness_estimate_N_per_m,
                 low=0.0, low_open=True, allow_none=True)
        if isinstance(ctl, (cfg.AdmittanceController, cfg.ImpedanceController)):
            assumed = gd.time_constants_estimate_s or vl.time_constants_s
            if len(set(float(v) for v in assumed)) > 1:
                c.add("gain_design.time_constants_estimate_s" if gd.time_constants_estimate_s
                      else "velocity_loop.time_constants_s",
                      "the admittance / impedance design needs equal time constants on all "
                      "joints (then J J^+ = I decouples the rows and the 1-D design is exact, "
                      f"docs/compliance_controllers.md); got {list(assumed)!r}")
        c.choice("gain_design.domain", gd.domain, ["continuous", "discrete"])
        c.vector("gain_design.time_constants_estimate_s", gd.time_constants_estimate_s,
                 length=n, low=0.0, low_open=True, allow_none=True)
        if gd.stiffness_estimate_N_per_m is None:
            if isinstance(env, cfg.FmuEnvironment) and not _fmu_declares_stiffness(env,
                                                                                    scenario_dir):
                c.add("gain_design.stiffness_estimate_N_per_m",
                      "must be given: the FMU environment declares no stiffness "
                      "(set environment.stiffness_parameters to the FMU parameter(s) that "
                      "make up its stiffness, or give the estimate here, N/m); the design "
                      "never assumes one")
            elif not isinstance(env, (cfg.GuidedSpring, cfg.Wall, cfg.FmuEnvironment,
                                      cfg.PegInHole)):
                c.add("gain_design.stiffness_estimate_N_per_m",
                      f"must be given: a {type(env).__name__} environment has no stiffness")
        for i, d in enumerate(sw.directions if scenario.task is None else []):
            if d not in ("x", "y", "z"):
                c.add(f"contact_switch.directions[{i}]",
                      f"gain design supports translational directions only (got {d!r})")
    c.number("logging.period_s", scenario.logging.period_s, low=0.0, low_open=True)
    c.choice("logging.measured_force", scenario.logging.measured_force, cfg.MEASURED_FORCE_LOGGING)
    from hybrid_systems.health import validate_health_config
    for path, message in validate_health_config(scenario.health):
        c.add(path, message)
    if isinstance(env, cfg.FmuEnvironment) and not c.problems:
        _check_coupling(c, scenario, scenario_dir)
    return c.problems


def _check_peg_in_hole(c, scenario):
    """The PegInHole fields (the rules AddPegInHole enforces, with dotted paths)."""
    env = scenario.environment
    before = len(c.problems)
    if not isinstance(scenario.robot, cfg.YumiRightArm):
        c.add("environment", "a !PegInHole environment welds its peg to the YuMi gripper "
              f"body (gripper_r); got robot !{type(scenario.robot).__name__}")
    c.choice("environment.contact_model", env.contact_model, list(cfg.PEG_CONTACT_MODELS))
    for name in ("peg_side_m", "peg_length_m", "peg_mass_kg", "clearance_m", "hole_depth_m",
                 "wall_thickness_m", "bottom_thickness_m", "gap_m"):
        c.number(f"environment.{name}", getattr(env, name), low=0.0, low_open=True)
    c.number("environment.peg_tip_offset_m", env.peg_tip_offset_m)
    c.number("environment.chamfer_width_m", env.chamfer_width_m, low=0.0)
    c.number("environment.chamfer_angle_deg", env.chamfer_angle_deg, low=0.0, high=90.0,
             low_open=True, high_open=True)
    c.number("environment.friction_coefficient", env.friction_coefficient, low=0.0)
    c.vector("environment.hole_position_m", env.hole_position_m, length=3, allow_none=True)
    c.vector("environment.lateral_offset_m", env.lateral_offset_m, length=2)
    c.vector("environment.tilt_rad", env.tilt_rad, length=2, low=-0.5, high=0.5)
    c.number("environment.contact_stiffness_N_per_m", env.contact_stiffness_N_per_m, low=0.0,
             low_open=True)
    c.number("environment.contact_damping_N_s_per_m", env.contact_damping_N_s_per_m, low=0.0)
    c.number("environment.peg_hydroelastic_modulus_Pa", env.peg_hydroelastic_modulus_Pa,
             low=0.0, low_open=True)
    c.number("environment.hunt_crossley_dissipation_s_per_m",
             env.hunt_crossley_dissipation_s_per_m, low=0.0)
    margin_limit = 0.25 * env.clearance_m if env.clearance_m and env.clearance_m > 0 else None
    c.number("environment.hydroelastic_margin_m", env.hydroelastic_margin_m, low=0.0,
             high=margin_limit, high_open=True)
    if len(c.problems) == before:
        # The fixture's sizes against each other (chamfer inside the wall, the
        # funnel shorter than the hole): the layout's own rules.
        from hybrid_systems.environments.peg_in_hole import hole_box_layout
        try:
            hole_box_layout(env)
        except ConfigError as exc:
            c.add(exc.field or "environment", str(exc))


def _check_task(c, scenario):
    """The assembly task and its metrics (both need the PegInHole environment)."""
    task, am = scenario.task, scenario.assembly_metrics
    if task is None:
        if am is not None:
            c.add("assembly_metrics", "needs a task (the depth is measured by the "
                  "AssemblyTask below the PegInHole's nominal entrance)")
        return
    if not isinstance(scenario.environment, cfg.PegInHole):
        c.add("task", "an assembly task needs a !PegInHole environment (got "
              f"!{type(scenario.environment).__name__})")
    for name in ("period_s", "approach_height_m", "approach_speed_m_per_s",
                 "descent_speed_m_per_s", "contact_threshold_N", "insertion_force_N",
                 "entry_depth_m", "target_depth_m", "jam_progress_m", "jam_window_s",
                 "contact_timeout_s", "max_force_N", "time_limit_s", "spiral_pitch_m",
                 "spiral_speed_m_per_s", "spiral_max_radius_m", "spiral_drop_m"):
        c.number(f"task.{name}", getattr(task, name), low=0.0, low_open=True)
    c.number("task.spiral_after_s", task.spiral_after_s, low=0.0, low_open=True,
             allow_none=True)
    if (isinstance(task.target_depth_m, (int, float)) and isinstance(task.entry_depth_m, (int, float))
            and task.target_depth_m <= task.entry_depth_m):
        c.add("task.target_depth_m", f"must exceed task.entry_depth_m = {task.entry_depth_m:g} m "
              f"(got {task.target_depth_m!r})")
    env = scenario.environment
    if isinstance(env, cfg.PegInHole) and task.target_depth_m > env.hole_depth_m:
        c.add("task.target_depth_m", f"must not exceed environment.hole_depth_m = "
              f"{env.hole_depth_m:g} m (got {task.target_depth_m!r})")
    allowed = [d for d in scenario.controller.task_directions if d != "z"]
    for i, d in enumerate(task.compliant_directions):
        c.choice(f"task.compliant_directions[{i}]", d, allowed)
    if task.period_s != scenario.controller.period_s:
        c.add("task.period_s", "must equal controller.period_s = "
              f"{scenario.controller.period_s!r} s (the sequencer latches at the controller's "
              f"samples); got {task.period_s!r}")
    if am is not None:
        for name in ("target_depth_m", "time_limit_s", "max_force_N", "contact_threshold_N",
                     "impact_window_s", "jam_window_s", "jam_progress_m", "jam_force_N"):
            c.number(f"assembly_metrics.{name}", getattr(am, name), low=0.0, low_open=True)


class CouplingWarning(UserWarning):
    """An FMU coupling predicted unstable, run anyway (``coupling_check: warn``)."""


def _check_coupling(c, scenario, scenario_dir):
    """The explicit FMU coupling's stability (docs/environments.md), before any run."""
    import warnings
    from hybrid_systems.environments.coupling import coupling_problem, fmu_coupling_verdict

    if fmu_coupling_verdict(scenario, scenario_dir=scenario_dir) is None:
        warnings.warn(CouplingWarning(
            "the explicit FMU coupling was not checked: the FMU is not one of ours and "
            "declares no environment.stiffness_parameters / damping_parameters"))
        return
    message = coupling_problem(scenario, scenario_dir=scenario_dir)
    if message is None:
        return
    if scenario.environment.coupling_check == "warn":
        warnings.warn(CouplingWarning(message + " (running anyway: coupling_check is 'warn'; "
                                                "the health checks judge the run)"))
        return
    c.add("environment", message + "; to run it anyway set environment.coupling_check: warn "
                                   "or pass --allow-unstable-coupling")


# ---------------------------------------------------------------------------
# Loading


#: Largest scenario file (or --scenario_text) read, bytes. Scenario files are
#: a few kB; a larger one is a mistake (a data file, a generated list) and
#: would make the YAML parser hold gigabytes before any check could run.
MAX_SCENARIO_BYTES = 1 << 20


def _read_raw(filename=None, data=None):
    if filename is not None:
        path = Path(filename)
        if path.is_dir():
            raise ScenarioError(filename=filename, problems=[Problem(
                "", "is a directory, not a scenario file")])
        size = path.stat().st_size
        if size > MAX_SCENARIO_BYTES:
            raise ScenarioError(filename=filename, problems=[Problem(
                "", f"is {size / 1e6:.1f} MB; a scenario file may hold at most "
                    f"{MAX_SCENARIO_BYTES // 1024} KiB (is it a scenario file?)")])
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(filename=filename, problems=[Problem(
                "", f"cannot be read: {exc}")]) from exc
    else:
        text = data
        if len(text.encode()) > MAX_SCENARIO_BYTES:
            raise ScenarioError(filename=None, problems=[Problem(
                "", f"--scenario_text holds {len(text.encode())} bytes; at most "
                    f"{MAX_SCENARIO_BYTES} are read")])
    try:
        return yaml.load(text, Loader=_TagLoader) or {}
    except yaml.YAMLError as exc:
        raise ScenarioError(filename=filename, problems=[Problem("", f"not valid YAML: {exc}")])


def list_scenarios(filename: "PathLike") -> "list[tuple[str, str]]":
    """Names and descriptions of the scenarios in a file, in file order."""
    path = Path(filename)
    if not path.exists():
        raise ScenarioError(filename=filename, problems=[Problem("", "file not found")])
    raw = _read_raw(filename=path)
    if not isinstance(raw, dict):
        raise ScenarioError(filename=filename, problems=[Problem(
            "", "a scenario file is a mapping from scenario names to scenarios")])
    out = []
    for name, body in raw.items():
        desc = body.get("description", "") if isinstance(body, dict) else ""
        out.append((str(name), desc))
    return out


def _keep_union_classes(schema, node, base):
    """``node`` (raw YAML) with the base's class tag on every untagged union mapping.

    ``{controller: {damping_N_s_per_m: [...]}}`` over a
    ``!ClassicalHybridController`` stays classical; an explicit tag still
    switches the class.
    """
    origin = typing.get_origin(schema)
    if origin is Union:
        alternatives = [a for a in typing.get_args(schema) if a is not type(None)]
        if len(alternatives) == 1:
            return _keep_union_classes(alternatives[0], node, base)
        if isinstance(node, _Tagged):
            chosen = [a for a in alternatives if _type_name(a) == node.tag]
            same = chosen and base is not None and type(base) is chosen[0]
            inner = _keep_union_classes(chosen[0], dict(node), base if same else None) \
                if chosen else dict(node)
            return _Tagged(node.tag, inner)
        if isinstance(node, dict) and base is not None and type(base) in alternatives:
            return _Tagged(type(base).__name__,
                           _keep_union_classes(type(base), node, base))
        return node
    fields = _schema_fields(schema)
    if fields is not None and isinstance(node, dict) and not isinstance(node, _Tagged):
        return {key: (_keep_union_classes(fields[key], value, getattr(base, key, None))
                      if key in fields else value) for key, value in node.items()}
    return node


class _TaggedDumper(yaml.SafeDumper):
    pass


_TaggedDumper.add_representer(
    _Tagged, lambda dumper, data: dumper.represent_mapping(f"!{data.tag}", dict(data)))


def _dump_tagged(node):
    return yaml.dump(node, Dumper=_TaggedDumper, default_flow_style=True, sort_keys=False)


def load_scenario(filename: "PathLike", scenario_name: "Optional[str]" = None, *,
                  scenario_text: "Optional[str]" = None, validate: "bool" = True,
                  allow_unstable_coupling: "bool" = False) -> "tuple[Scenario, str, Path]":
    """Loads one scenario of a YAML file (and applies ``scenario_text`` overrides).

    ``scenario_name`` may be omitted when the file holds exactly one scenario.
    ``allow_unstable_coupling``: an FMU environment's ``coupling_check`` is
    set to "warn" (the CLI's --allow-unstable-coupling). Raises ScenarioError
    listing every problem with its dotted path.
    """
    path = Path(filename)
    if not path.exists():
        raise ScenarioError(filename=filename, problems=[Problem("", "file not found")])
    raw = _read_raw(filename=path)
    if not isinstance(raw, dict) or not raw:
        raise ScenarioError(filename=filename, problems=[Problem(
            "", "a scenario file is a mapping from scenario names to scenarios; found none")])
    names = [str(k) for k in raw]
    if scenario_name is None:
        if len(names) != 1:
            raise ScenarioError(filename=filename, problems=[Problem(
                "", f"holds {len(names)} scenarios; choose one with --scenario: {names}")])
        scenario_name = names[0]
    if scenario_name not in raw:
        hint = difflib.get_close_matches(scenario_name, names, n=1)
        extra = f" (did you mean '{hint[0]}'?)" if hint else ""
        raise ScenarioError(filename=filename, problems=[Problem(
            "", f"no scenario named '{scenario_name}'{extra}; the file holds: {names}")])
    problems = []
    _check_raw(Scenario, raw[scenario_name], "", problems)
    if scenario_text:
        override = _read_raw(data=scenario_text)
        _check_raw(Scenario, override, "", problems)
    if problems:
        raise ScenarioError(filename=filename, scenario_name=scenario_name, problems=problems)
    try:
        scenario = yaml_load_typed(schema=Scenario, filename=str(path), child_name=scenario_name)
        if scenario_text:
            # An untagged mapping for a swappable part keeps the base
            # scenario's class (Drake's loader would take the union's first).
            tagged = _keep_union_classes(Scenario, _read_raw(data=scenario_text), scenario)
            scenario = yaml_load_typed(schema=Scenario, data=_dump_tagged(tagged),
                                       defaults=scenario)
    except (RuntimeError, ValueError) as exc:
        raise ScenarioError(filename=filename, scenario_name=scenario_name,
                            problems=[Problem("", str(exc))]) from exc
    apply_robot_defaults(scenario)
    if allow_unstable_coupling and isinstance(scenario.environment, cfg.FmuEnvironment):
        scenario.environment.coupling_check = "warn"
    if validate:
        problems = validate_scenario(scenario, scenario_dir=path.parent)
        if problems:
            raise ScenarioError(filename=filename, scenario_name=scenario_name,
                                problems=problems)
    scenario_dir = path.parent.resolve()
    return scenario, scenario_name, scenario_dir


def dump_scenario(scenario: "Scenario", name: "str") -> "str":
    """YAML text of a whole scenario (defaults filled in) under ``name``; loadable again."""
    return yaml_dump_typed(data=scenario, child_name=name)
