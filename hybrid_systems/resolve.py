"""One resolved scenario: everything derived from a Scenario, filled in once.

``resolve_scenario(scenario, scenario_dir)`` is the one step between the typed
YAML and the systems. It works on a copy (the caller's scenario is never
modified) and, in this order:

1. fills the defaults that depend on the robot (initial posture: the YuMi's
   or a SerialArm's ``home_q``; a planar or non-7-joint arm's loop sizes and
   a planar arm's task directions);
2. validates the whole scenario once (``validation.validate_scenario``: one rule
   per field, every problem at once, dotted paths) and raises ScenarioError;
3. asks the environment and the robot kinds what they derive from their own
   config (``kind.resolve``: the FMU path made absolute, a SerialArm's
   ``model_file`` when it was found relative to the scenario's folder);
3a. with ``initial_posture_optimization`` set, replaces the initial posture by
   the best one on the self-motion through its TCP pose (and clears the
   option: the resolved scenario holds the posture itself);
4. fills K_P (``controller.position_gain_per_s``: T_VR^-1 / 4 of the time
   constants the controller assumes when the scenario leaves it None);
5. takes the environment's stiffness estimate (the native model's config, the
   FMU's declared ``stiffness_parameters``, or ``gain_design``'s estimate);
6. runs the controller kind's gain design (when ``gain_design`` is set; the
   hybrid kinds on the robot's own plant at the initial posture) and writes
   the designed D into ``controller.damping_N_s_per_m``.

Every part-specific answer comes from the part's kind (``parts.kind_of``).

The result's ``scenario`` is what ``scenario_resolved.yaml`` holds; the station
consumes a ResolvedScenario and validates nothing again.
"""

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from hybrid_systems import config as cfg
from hybrid_systems.control.defaults import default_position_gain_per_s
from hybrid_systems.errors import ConfigError, ScenarioError
from hybrid_systems.force_rows import force_directions
from hybrid_systems.parts import kind_of
from hybrid_systems.validation import validate_scenario
from hybrid_systems.robots import apply_robot_defaults, num_joints, robot_kinematics

__all__ = [
    "ResolvedScenario",
    "resolve_scenario",
    "controller_variant",
    "time_constants_assumed_s",
    "position_gain_per_s",
    "is_compliant",
    "stiffness_estimate",
    "optimize_initial_posture",
    "posture_search_damping",
]


def controller_variant(controller: cfg.ControllerConfig) -> str:
    """'modified' (the paper's scheme), 'classical', 'decoupled', 'admittance' or 'impedance'."""
    return kind_of(controller).variant


def is_compliant(controller: cfg.ControllerConfig) -> bool:
    """True for the admittance and impedance controllers (docs/compliance_controllers.md)."""
    return kind_of(controller).compliant


def time_constants_assumed_s(scenario: cfg.Scenario) -> np.ndarray:
    """T_VR per joint the controller and the design assume, s: the gain design's
    ``time_constants_estimate_s`` when set, else the velocity loop's own."""
    gd = scenario.gain_design
    return np.asarray(gd.time_constants_estimate_s if gd is not None and
                      gd.time_constants_estimate_s else scenario.velocity_loop.time_constants_s,
                      dtype=float)


def position_gain_per_s(scenario: cfg.Scenario) -> Optional[np.ndarray]:
    """K_P per joint, 1/s: the controller's, else T_VR^-1 / 4 of the assumed time
    constants (critically damped joint loops, the paper's 4.2). None for a
    controller without K_P (the impedance law: its target stiffness closes the
    position loop). The one derivation of K_P: resolution writes it into the
    resolved scenario, which every later reader reads."""
    ctl = scenario.controller
    if not hasattr(ctl, "position_gain_per_s"):
        return None
    if ctl.position_gain_per_s is not None:
        return np.asarray(ctl.position_gain_per_s, dtype=float)
    return np.asarray(default_position_gain_per_s(time_constants_assumed_s(scenario)),
                      dtype=float)


@dataclass
class ResolvedScenario:
    """A scenario with everything derived filled in, ready for the station.

    ``scenario`` is a complete Scenario (loadable again from
    ``scenario_resolved.yaml``); the other fields are the derived values the
    station and the runner read, so that nothing is computed twice.
    """

    # The complete scenario: robot defaults, K_P, the designed D and the
    # absolute FMU path written in.
    scenario: cfg.Scenario
    # Folder relative paths of the scenario file were taken from.
    scenario_dir: Optional[Path]
    # Number of joints of the robot.
    num_joints: int
    # Initial joint positions, rad (n,).
    q0: np.ndarray
    # "modified", "classical", "admittance" or "impedance".
    variant: str
    # K_P per joint, 1/s (n,).
    position_gain_per_s: np.ndarray
    # T_VR per joint the controller and the design assume, s (n,) (the velocity
    # loop's own unless gain_design.time_constants_estimate_s is set).
    time_constants_assumed_s: np.ndarray
    # D per direction name (x, y, z in N s/m; rx, ry, rz in N m s/rad).
    damping_per_direction: dict = field(default_factory=dict)
    # P per direction name (modified scheme; 0 for the classical one).
    velocity_feedback_per_direction: dict = field(default_factory=dict)
    # Stiffness estimate per force-controlled direction, N/m (None: none
    # known and none needed).
    stiffness_estimate_N_per_m: Optional[list] = None
    # Where the stiffness estimate came from (for reports).
    stiffness_source: Optional[str] = None
    # The environment's own stiffness along its contact normal, N/m, and where it
    # came from (the kind's ``stiffness_estimate``; None and why when it has
    # none). Unlike the two fields above, a gain design's
    # ``gain_design.stiffness_estimate_N_per_m`` does not replace it: it is the
    # plant's true value the robustness predictions use.
    environment_stiffness_N_per_m: Optional[float] = None
    environment_stiffness_source: Optional[str] = None
    # Result of the gain design (analysis.design.DesignResult for the hybrid
    # schemes, parts.controllers._compliant.CompliantDesign for admittance /
    # impedance), or None.
    design: object = None
    # Absolute path of the environment FMU, or None.
    fmu_path: Optional[Path] = None
    # The self-motion search of ``initial_posture_optimization``
    # (analysis.redundancy.RedundancyResult), or None.
    posture_optimization: object = None
    # The initial posture as given, before ``initial_posture_optimization``
    # replaced it, rad (n,); None without the option.
    q0_requested: Optional[np.ndarray] = None


def stiffness_estimate(scenario: cfg.Scenario, fmu_path: Optional[Path] = None):
    """(stiffness along the contact normal in N/m, where it came from), or (None, reason).

    The environment kind's own estimate (``kind.stiffness_estimate``): the
    guided spring in series with its (much stiffer) contact; a wall's contact
    stiffness; an FMU's declared ``stiffness_parameters`` in series (each
    from the mapping's ``parameters`` when set there, else the FMU's model
    description start value). Never a guess: an FMU that declares none gives None.
    """
    env = scenario.environment
    return kind_of(env).stiffness_estimate(env, fmu_path=fmu_path)


def _per_direction(values_angular, values_linear):
    return dict(zip(cfg.DIRECTION_NAMES, [float(v) for v in values_angular]
                    + [float(v) for v in values_linear]))


def _design_stiffness(resolved: ResolvedScenario, directions):
    gd = resolved.scenario.gain_design
    if gd.stiffness_estimate_N_per_m:
        resolved.stiffness_source = "gain_design.stiffness_estimate_N_per_m"
        return [float(v) for v in gd.stiffness_estimate_N_per_m]
    if resolved.stiffness_estimate_N_per_m is None:
        raise ConfigError(
            f"a gain design needs the environment's stiffness, and {resolved.stiffness_source}",
            field="gain_design.stiffness_estimate_N_per_m", value=None,
            allowed="a list of stiffnesses > 0 (N/m), one per force direction, or "
                    "environment.stiffness_parameters naming the FMU's stiffness")
    return list(resolved.stiffness_estimate_N_per_m)


def _broadcast_damping_ratio(scenario: cfg.Scenario):
    """One damping ratio stands for every force direction (validation allows it):
    written out, in place, one per direction."""
    directions = force_directions(scenario)
    gd = scenario.gain_design
    if len(gd.damping_ratio) == 1 and len(directions) > 1:
        gd.damping_ratio = list(gd.damping_ratio) * len(directions)


def _design(resolved: ResolvedScenario):
    """The controller kind's gain design against the stiffness estimate; writes the
    designed damping into the resolved scenario's controller."""
    scenario = resolved.scenario
    directions = force_directions(scenario)
    stiffness = _design_stiffness(resolved, directions)
    resolved.stiffness_estimate_N_per_m = stiffness
    return kind_of(scenario.controller).design(resolved, directions=directions,
                                               stiffness=stiffness)


def posture_search_damping(scenario: cfg.Scenario) -> list:
    """D of the force rows (spatial order) the self-motion search uses: the controller's
    as written, before any gain design (the design runs at the posture found)."""
    ctl = scenario.controller
    damping = _per_direction(ctl.damping_N_m_s_per_rad, ctl.damping_N_s_per_m)
    return [damping[d] for d in cfg.DIRECTION_NAMES if d in scenario.contact_switch.directions]


def optimize_initial_posture(scenario: cfg.Scenario, *, stiffness_N_per_m=None):
    """The self-motion search of ``scenario.initial_posture_optimization`` (not applied).

    Traces the self-motion through the TCP pose of the scenario's initial
    posture (``analysis.redundancy.optimize_self_motion``) for the contact
    loop of ``contact_switch.directions`` with the controller's task rows,
    K_P (T_VR^-1 / 4 when None), the controller's D and P, and the
    stiffness; returns the RedundancyResult (``q_best`` is the posture).
    """
    # lazy: analysis.redundancy loads scipy; not at import of resolve
    from hybrid_systems.analysis.redundancy import optimize_self_motion

    opt = scenario.initial_posture_optimization
    ctl = scenario.controller
    T = time_constants_assumed_s(scenario)
    K = position_gain_per_s(scenario)
    force = [d for d in cfg.DIRECTION_NAMES if d in scenario.contact_switch.directions]
    damping = posture_search_damping(scenario)
    feedback = _per_direction(*kind_of(ctl).velocity_feedback(ctl))
    if stiffness_N_per_m is None:
        stiffness_N_per_m = 1000.0  # only the "slow_pole" objective depends on it
    task = [d for d in cfg.DIRECTION_NAMES if d in ctl.task_directions]
    return optimize_self_motion(
        robot_kinematics(scenario.robot), np.asarray(scenario.initial_joint_positions_rad, float),
        time_constants_s=T, force_directions=force, task_directions=task,
        damping=damping, stiffness_N_per_m=stiffness_N_per_m,
        position_gain_per_s=K, period_s=ctl.period_s,
        velocity_feedback=[feedback[d] for d in force], objective=opt.objective,
        step_rad=opt.step_rad, margin_rad=opt.margin_rad)


def resolve_scenario(scenario: cfg.Scenario, scenario_dir=None, *,
                     validate: bool = True) -> ResolvedScenario:
    """Everything derived from ``scenario``, filled in once (see the module docstring).

    ``scenario_dir``: the folder a relative ``environment.fmu_path`` is taken
    from (the scenario file's folder). A ResolvedScenario passes through
    unchanged. Raises ScenarioError (every validation problem at once) or
    ConfigError (the gain design cannot run); never modifies ``scenario``.
    """
    if isinstance(scenario, ResolvedScenario):
        return scenario
    if not isinstance(scenario, cfg.Scenario):
        raise ConfigError("expected a Scenario", field="scenario",
                          value=type(scenario).__name__, allowed=["Scenario", "ResolvedScenario"])
    scenario = apply_robot_defaults(copy.deepcopy(scenario))
    scenario_dir = Path(scenario_dir).resolve() if scenario_dir is not None else None
    if validate:
        problems = validate_scenario(scenario, scenario_dir=scenario_dir)
        if problems:
            raise ScenarioError(filename=None, problems=problems)

    # What the environment derives from its own config (an FMU: its absolute path).
    # (ResolvedScenario fields by name, filled in below.)
    derived = kind_of(scenario.environment).resolve(scenario.environment, scenario_dir)
    # The robot's own (a SerialArm's model file found beside the scenario, absolute).
    derived.update(kind_of(scenario.robot).resolve(scenario.robot, scenario_dir))

    k, source = stiffness_estimate(scenario)
    posture_result, q_requested = None, None
    if scenario.initial_posture_optimization is not None:
        q_requested = np.asarray(scenario.initial_joint_positions_rad, dtype=float)
        gd = scenario.gain_design
        estimate = (gd.stiffness_estimate_N_per_m[0] if gd is not None
                    and gd.stiffness_estimate_N_per_m else k)
        posture_result = optimize_initial_posture(scenario, stiffness_N_per_m=estimate)
        scenario.initial_joint_positions_rad = [float(v) for v in posture_result.q_best]
        scenario.initial_posture_optimization = None

    n = num_joints(scenario)
    ctl = scenario.controller
    gd = scenario.gain_design
    assumed = time_constants_assumed_s(scenario)
    # K_P written in (None: the impedance law has none; its array is then the
    # default of the assumed T_VR, as before, for the readers that size by it).
    kp = position_gain_per_s(scenario)
    if kp is None:
        kp = default_position_gain_per_s(assumed)
    else:
        ctl.position_gain_per_s = [float(v) for v in kp]
    feedback = kind_of(ctl).velocity_feedback(ctl)

    resolved = ResolvedScenario(
        scenario=scenario, scenario_dir=scenario_dir, num_joints=n,
        q0=np.asarray(scenario.initial_joint_positions_rad, dtype=float),
        variant=controller_variant(ctl),
        position_gain_per_s=np.asarray(kp, dtype=float),
        time_constants_assumed_s=assumed,
        velocity_feedback_per_direction=_per_direction(*feedback),
        posture_optimization=posture_result, q0_requested=q_requested, **derived)
    resolved.stiffness_source = source
    resolved.environment_stiffness_N_per_m = None if k is None else float(k)
    resolved.environment_stiffness_source = source
    if k is not None:
        resolved.stiffness_estimate_N_per_m = [float(k)] * len(force_directions(scenario))
    if gd is not None:
        _broadcast_damping_ratio(scenario)
        resolved.design = _design(resolved)
    resolved.damping_per_direction = _per_direction(ctl.damping_N_m_s_per_rad,
                                                    ctl.damping_N_s_per_m)
    return resolved
