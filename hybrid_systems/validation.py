"""Semantic validation of a scenario: one rule per field, dotted paths, every problem at once.

``validate_scenario`` is the one place with the field rules; loading
(``scenario.load_scenario``) and resolution (``resolve.resolve_scenario``)
call it, nothing else re-checks a field. Before a run it also checks an FMU
environment against its FMU (``fmi_description.check_fmu_environment``) and the
explicit coupling's stability (``environments.coupling``).
"""

from hybrid_systems import config as cfg
from hybrid_systems.errors import ConfigError, Problem
from hybrid_systems.force_rows import force_directions
from hybrid_systems.robots import num_joints, task_direction_names, robot_kinematics
from hybrid_systems.health import validate_health_config
from hybrid_systems.parts import FieldChecker, kind_of
from hybrid_systems.parts.environments.fmu_environment import CouplingWarning

__all__ = ["validate_scenario", "validate_gain_design", "CouplingWarning"]


def _check_posture_optimization(c, scenario):
    """``initial_posture_optimization``: a 7-joint spatial arm with all six task rows."""
    opt = scenario.initial_posture_optimization
    if opt is None:
        return
    path = "initial_posture_optimization"
    c.choice(f"{path}.objective", opt.objective, cfg.SELF_MOTION_OBJECTIVES)
    c.number(f"{path}.margin_rad", opt.margin_rad, low=0.0)
    c.number(f"{path}.step_rad", opt.step_rad, low=0.0, low_open=True)
    if not kind_of(scenario.robot).spatial:
        c.add(path, "needs a spatial arm (YumiRightArm or SerialArm), not a "
              f"{type(scenario.robot).__name__}")
    elif num_joints(scenario) != 7 or sorted(scenario.controller.task_directions) != sorted(
            cfg.DIRECTION_NAMES):
        c.add(path, "needs one redundant degree of freedom: 7 joints and all six task "
              f"directions (got {num_joints(scenario)} joints, task "
              f"{list(scenario.controller.task_directions)})")


def validate_scenario(scenario: "Scenario", *,
                      scenario_dir: "Optional[PathLike]" = None) -> "list[Problem]":
    """Returns every semantic problem of a loaded scenario (empty list: valid).

    The scenario-wide rules are here, each part's own are its kind's
    ``validate``; the checks across fields run once every field is valid
    (the parts' ``check_before_run`` last: an FMU's coupling needs them all).
    """
    c = FieldChecker()
    n = num_joints(scenario)
    c.number("duration_s", scenario.duration_s, low=0.0, low_open=True)
    _check_robot_and_plant(c, scenario, n, scenario_dir)
    _check_controller(c, scenario, n, scenario_dir)
    _check_contact_switch(c, scenario)
    _check_sensor_and_reference(c, scenario)
    _check_environment(c, scenario, scenario_dir)
    if scenario.gain_design is not None:
        _check_gain_design(c, scenario, n, scenario_dir)
    c.number("logging.period_s", scenario.logging.period_s, low=0.0, low_open=True)
    c.choice("logging.measured_force", scenario.logging.measured_force, cfg.MEASURED_FORCE_LOGGING)
    for path, message in validate_health_config(scenario.health):
        c.add(path, message)
    _check_repeated_directions(c, scenario)
    if not c.problems:
        # Checks across fields, on fields that are valid by themselves.
        _check_joint_limits(c, scenario)
        _check_force_reachable(c, scenario)
        # The controller's own (a compliant law's rows, stable in free space).
        kind_of(scenario.controller).check_before_run(scenario.controller, scenario, c,
                                                      scenario_dir)
    if not c.problems:
        # The checks that need a whole valid scenario (an FMU's coupling).
        kind_of(scenario.environment).check_before_run(scenario.environment, scenario, c,
                                                       scenario_dir)
    return c.problems


def _check_robot_and_plant(c, scenario, n, scenario_dir):
    """The robot (its kind's rules), the initial state, the plant, the velocity loop."""
    kind_of(scenario.robot).validate(scenario.robot, scenario, c.at("robot"), scenario_dir)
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
    kind_of(vl).validate(vl, scenario, c.at("velocity_loop"), scenario_dir)


def _check_controller(c, scenario, n, scenario_dir):
    """The fields every controller kind has, its null-space input, then the kind's own."""
    ctl = scenario.controller
    c.number("controller.period_s", ctl.period_s, low=0.0, low_open=True)
    h = scenario.plant.time_step
    if ctl.period_s and h and ctl.period_s > 0 and h > 0:
        ratio = ctl.period_s / h
        if abs(ratio - round(ratio)) > 1e-6:
            c.add("controller.period_s", f"must be a whole multiple of plant.time_step "
                  f"= {h:g} s (got {ctl.period_s!r})")
    if not ctl.task_directions:
        c.add("controller.task_directions", "must name at least one direction")
    valid_dirs = task_direction_names(scenario)
    for i, d in enumerate(ctl.task_directions):
        c.choice(f"controller.task_directions[{i}]", d, valid_dirs)
    if len(set(ctl.task_directions)) != len(ctl.task_directions):
        c.add("controller.task_directions", f"has repeated entries: {ctl.task_directions!r}")
    c.choice("controller.task_frame", ctl.task_frame, ["world"])
    c.vector("controller.position_gain_per_s", getattr(ctl, "position_gain_per_s", None),
             length=n, low=0.0, low_open=True, allow_none=True)
    # The admittance's virtual damping may be 0 (an undamped compliant row);
    # the hybrid D and the impedance's target B divide or must damp: > 0.
    ctl_kind = kind_of(ctl)
    b_open = not ctl_kind.zero_damping_allowed
    c.vector("controller.damping_N_s_per_m", ctl.damping_N_s_per_m, length=3,
             low=0.0, low_open=b_open)
    c.vector("controller.damping_N_m_s_per_rad", ctl.damping_N_m_s_per_rad, length=3,
             low=0.0, low_open=b_open)
    c.number("controller.force_deadband_N", ctl.force_deadband_N, low=0.0)
    c.number("controller.torque_deadband_N_m", ctl.torque_deadband_N_m, low=0.0)
    c.number("controller.pseudo_inverse.damping", ctl.pseudo_inverse.damping, low=0.0)
    c.number("controller.pseudo_inverse.manipulability_threshold",
             ctl.pseudo_inverse.manipulability_threshold, low=0.0)
    kind_of(ctl.null_space).validate(ctl.null_space, scenario, c.at("controller.null_space"),
                                     scenario_dir)
    ctl_kind.validate(ctl, scenario, c.at("controller"), scenario_dir)


def _check_contact_switch(c, scenario):
    sw, ctl = scenario.contact_switch, scenario.controller
    valid_dirs = list(ctl.task_directions) or task_direction_names(scenario)
    for i, d in enumerate(sw.directions):
        c.choice(f"contact_switch.directions[{i}]", d, valid_dirs)
    c.number("contact_switch.threshold_N", sw.threshold_N, low=0.0, low_open=True)
    c.number("contact_switch.threshold_N_m", sw.threshold_N_m, low=0.0, low_open=True)
    c.number("contact_switch.release_threshold_N", sw.release_threshold_N, low=0.0,
             low_open=True, high=sw.threshold_N, allow_none=True)
    c.number("contact_switch.return_to_position_after_s", sw.return_to_position_after_s,
             low=0.0, low_open=True, allow_none=True)
    c.vector("contact_switch.desired_force", sw.desired_force, length=len(sw.directions))
    c.number("contact_switch.period_s", sw.period_s, low=0.0, low_open=True, allow_none=True)


def _check_sensor_and_reference(c, scenario):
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


def _check_environment(c, scenario, scenario_dir):
    """The environment (its kind's rules), the task, and what a planar arm may touch."""
    env = scenario.environment
    env_kind = kind_of(env)
    env_kind.validate(env, scenario, c.at("environment"), scenario_dir)
    _check_task(c, scenario)
    if not kind_of(scenario.robot).spatial and not env_kind.free_motion:
        c.add("environment", "a planar arm runs in free motion only: use !NoEnvironment "
              f"(got !{type(env).__name__})")


def validate_gain_design(scenario: "Scenario", *,
                         scenario_dir: "Optional[PathLike]" = None) -> "list[Problem]":
    """The ``gain_design`` rules alone (empty list: valid), for a caller that adds a
    gain design to a scenario it has validated without one (``hybrid-sim design``)."""
    c = FieldChecker()
    if scenario.gain_design is not None:
        _check_gain_design(c, scenario, num_joints(scenario), scenario_dir)
    return c.problems


def _check_gain_design(c, scenario, n, scenario_dir):
    """``gain_design``: one value per force row, the controller kind's rules, a stiffness."""
    gd = scenario.gain_design
    # With a task the design sizes its force rows (compliant x / y, then z).
    design_dirs = force_directions(scenario)
    length_note = ("task.compliant_directions' x / y plus z" if scenario.task is not None
                   else "contact_switch.directions")
    for name, values in (("damping_ratio", gd.damping_ratio),
                         ("stiffness_estimate_N_per_m", gd.stiffness_estimate_N_per_m)):
        # One damping ratio stands for every force direction.
        if values is not None and len(values) != len(design_dirs) and not (
                name == "damping_ratio" and len(values) == 1):
            alternative = " (or 1 for all of them)" if name == "damping_ratio" else ""
            c.add(f"gain_design.{name}", f"needs {len(design_dirs)} values{alternative}, "
                  f"one per force direction {design_dirs} ({length_note}); got {len(values)}")
    c.vector("gain_design.damping_ratio", gd.damping_ratio, low=0.0, low_open=True)
    c.vector("gain_design.stiffness_estimate_N_per_m", gd.stiffness_estimate_N_per_m,
             low=0.0, low_open=True, allow_none=True)
    kind_of(scenario.controller).validate_gain_design(scenario.controller, scenario, c)
    c.choice("gain_design.domain", gd.domain, ["continuous", "discrete"])
    c.vector("gain_design.time_constants_estimate_s", gd.time_constants_estimate_s,
             length=n, low=0.0, low_open=True, allow_none=True)
    if gd.stiffness_estimate_N_per_m is None:
        env = scenario.environment
        problem = kind_of(env).stiffness_problem(env, scenario_dir)
        if problem is not None:
            c.add("gain_design.stiffness_estimate_N_per_m", problem)
    for i, d in enumerate(scenario.contact_switch.directions if scenario.task is None else []):
        if d not in ("x", "y", "z"):
            c.add(f"contact_switch.directions[{i}]",
                  f"gain design supports translational directions only (got {d!r})")


# --------------------------------------------------------------------------
# Pre-run checks across fields (docs/health.md "Before the run"): each names
# the cause, not the symptom the run would show.


def _check_repeated_directions(c, scenario):
    """A direction named twice in a list of directions."""
    lists = [("contact_switch.directions", scenario.contact_switch.directions)]
    if scenario.task is not None:
        lists += [(f"task.{name}", values)
                  for name, values in kind_of(scenario.task).direction_lists(scenario.task)]
    ctl = scenario.controller
    lists += [(f"controller.{name}", values)
              for name, values in kind_of(ctl).direction_lists(ctl)]
    for path, values in lists:
        seen = set()
        for i, d in enumerate(values):
            if d in seen:
                c.add(f"{path}[{i}]", f"repeats {d!r} (each direction at most once; got "
                      f"{list(values)!r})")
            seen.add(d)


def _scenario_postures(scenario):
    """(dotted path, posture) of every joint posture the scenario gives."""
    postures = [(f"robot.{name}", q)
                for name, q in kind_of(scenario.robot).postures(scenario.robot)]
    if scenario.initial_joint_positions_rad is not None:
        postures.append(("initial_joint_positions_rad", scenario.initial_joint_positions_rad))
    ns = scenario.controller.null_space
    postures += [(f"controller.null_space.{name}", q) for name, q in kind_of(ns).postures(ns)]
    return postures


def _check_joint_limits(c, scenario):
    """Every posture against the arm model's position limits (a start outside a limit
    is pushed back by the joint-limit constraint at the first step)."""
    if not kind_of(scenario.robot).spatial:
        return          # the planar arm's revolute joints have no limits
    try:
        kin = robot_kinematics(scenario.robot)
    except (ConfigError, RuntimeError, ValueError):
        return          # the model's own problems are reported at robot.*
    lower, upper = kin.position_lower_rad, kin.position_upper_rad
    for path, q in _scenario_postures(scenario):
        if len(q) != len(lower):
            continue    # the length is reported by its own check
        for i, value in enumerate(q):
            if not (lower[i] <= value <= upper[i]):
                c.add(f"{path}[{i}]", f"{value!r} rad is outside the position limits of "
                      f"joint {kin.joint_names[i]!r}, [{lower[i]:.6g}, {upper[i]:.6g}] rad "
                      f"(the arm model's limits)")


def _check_force_reachable(c, scenario):
    """f_d against what a native environment can give: a contact pushes, never pulls,
    and the guided spring gives at most K_e x travel before its plate is on the end
    stop (beyond, the force is the stiff contact's and the loop designed for K_e is
    not the loop that runs)."""
    env, sw = scenario.environment, scenario.contact_switch
    kind = kind_of(env)
    normal = kind.contact_normal_W(env)
    if scenario.task is not None or normal is None:
        return
    for i, (d, f_d) in enumerate(zip(sw.directions, sw.desired_force)):
        if d not in ("x", "y", "z"):
            continue
        n_d = normal["xyz".index(d)]
        if abs(n_d) < 1.0 - 1e-9 or f_d == 0.0:
            continue    # only along an axis-aligned contact normal
        path = f"contact_switch.desired_force[{i}]"
        if f_d * n_d > 0.0:
            c.add(path, f"{f_d!r} N pulls the tool away from the {type(env).__name__} "
                  f"(f_d is the force of the tool ON the environment, and a contact can only "
                  f"push: give a sign pressing into it, along {-n_d:+g} {d})")
            continue
        problem = kind.desired_force_problem(env, f_d)
        if problem is not None:
            c.add(path, problem)


def _check_task(c, scenario):
    """The task (its kind's rules), or without one: no assembly metrics."""
    task = scenario.task
    if task is None:
        if scenario.assembly_metrics is not None:
            c.add("assembly_metrics", "needs a task (the depth is measured by the "
                  "AssemblyTask below the PegInHole's nominal entrance)")
        return
    kind_of(task).validate(task, scenario, c.at("task"), None)
