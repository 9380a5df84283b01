"""The scenario schema: one dataclass tree, one class per swappable part.

This module is its one public face: the control parts live in
``schema/control.py``, the environments and the assembly task in
``schema/environments.py``; the sensor, reference, design, logging, health,
robots and the root :class:`Scenario` are here, and every name is
re-exported from here.

Every field carries its meaning, unit and default in the comment above it.
These classes are loaded from YAML with Drake's ``yaml_load_typed``; a
``Union`` field is chosen by YAML tag (``velocity_loop: !PiVelocityLoop {}``).
The root is :class:`Scenario`. Loading and validation with dotted field paths
live in ``hybrid_systems.scenario`` (the one place with a rule per field);
everything derived from a scenario (defaults that depend on the robot, K_P, the
designed D, the stiffness estimate, the absolute FMU path) is filled in once by
``hybrid_systems.resolve.resolve_scenario``.

Conventions used throughout (see docs/conventions.md):
- base frame = Drake's world frame W (the YuMi body frame is welded to it);
- Cartesian task vectors follow Drake's spatial order: index 0..2 rotational
  (``rx``, ``ry``, ``rz``), 3..5 translational (``x``, ``y``, ``z``);
- wrenches are [torque; force] at the TCP, expressed in W, and are the wrench
  the TOOL EXERTS ON THE ENVIRONMENT (pushing down on a plate gives f_z < 0).
"""

from dataclasses import dataclass, field
from typing import Optional, Union

from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

# The parts live in hybrid_systems/schema/ (one module per concern); this
# module is the schema's one public face and re-exports them.
from hybrid_systems.schema.common import DEFAULT_T_VR_S, DIRECTION_NAMES  # noqa: F401 (re-exported)
from hybrid_systems.schema import control as _control
from hybrid_systems.schema import environments as _environments
from hybrid_systems.schema.control import *  # noqa: F401,F403
from hybrid_systems.schema.environments import *  # noqa: F401,F403

# Every name of the schema: the parts' own lists, then this module's.
__all__ = (
    _control.__all__ + _environments.__all__ + [
        "DIRECTION_NAMES",
        "FtSensorConfig",
        "CartesianApproach",
        "GainDesignConfig",
        "LoggingConfig",
        "default_plant_config",
        "YumiRightArm",
        "PlanarArm",
        "SerialArm",
        "RobotConfig",
        "SelfMotionPosture",
        "Scenario",
        "HealthConfig",
    ])

# --------------------------------------------------------------------------
# Sensor


@dataclass
class FtSensorConfig:
    """Wrist F/T sensor: the reaction wrench of the weld between flange and gripper."""

    # Subtract the tool's (gripper's) weight (taring).
    compensate_gravity: bool = True
    # Subtract the tool's inertial wrench m a, from the plant's accelerations.
    compensate_inertia: bool = True
    # Constant bias added to the force reading, N (x, y, z in W).
    bias_N: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Constant bias added to the torque reading, N m.
    bias_N_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Standard deviation of white noise on each force component, N (>= 0).
    noise_std_N: float = 0.0
    # Standard deviation of white noise on each torque component, N m (>= 0).
    noise_std_N_m: float = 0.0
    # Seed of the noise generator.
    seed: int = 0
    # First-order low-pass filter time constant, s (>= 0; 0: no filter).
    filter_time_constant_s: float = 0.0
    # Sample period of the sensor's noise and filter, s (> 0). Used only when
    # noise or filtering is on (otherwise the reading is computed on demand).
    sample_period_s: float = 0.001


# --------------------------------------------------------------------------
# Reference


@dataclass
class CartesianApproach:
    """A straight TCP approach at constant speed, then hold.

    Starts at the TCP pose of the initial posture (plus ``start_offset_m``),
    keeps the initial orientation, waits ``start_delay_s``, moves
    ``distance_m`` along ``direction`` at ``speed_m_per_s``, then holds.
    """

    # Unit direction of motion in W (normalized on load; non-zero).
    direction: list[float] = field(default_factory=lambda: [0.0, 0.0, -1.0])
    # Speed of the approach, m/s (>= 0).
    speed_m_per_s: float = 0.02
    # Length of the approach, m (>= 0).
    distance_m: float = 0.03
    # Time before the motion starts, s (>= 0).
    start_delay_s: float = 0.0
    # Offset of the start from the initial TCP position, m (W).
    start_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


# --------------------------------------------------------------------------
# Design and logging


@dataclass
class GainDesignConfig:
    """Design D from a target damping ratio (generalized eigenvalue approach)."""

    # Target damping ratio delta per force-controlled direction (> 0).
    damping_ratio: list[float] = field(default_factory=lambda: [1.0])
    # Environment stiffness estimate per force-controlled direction, N/m (> 0).
    # None: from the environment (the native model's config, or the FMU's
    # ``stiffness_parameters``).
    stiffness_estimate_N_per_m: Optional[list[float]] = None
    # Velocity-loop time constants T_VR the design (and the default K_P =
    # T_VR^-1 / 4) assumes, s (> 0), one per joint. None: the velocity loop's
    # own ``time_constants_s``. Set it to study a wrong T_VR estimate: the
    # plant keeps ``velocity_loop.time_constants_s``.
    time_constants_estimate_s: Optional[list[float]] = None
    # Design in "continuous" time (the paper) or "discrete" time at Ts.
    domain: str = "discrete"


#: Allowed values of ``logging.measured_force``.
MEASURED_FORCE_LOGGING = ("controller_samples", "every_sample")


@dataclass
class LoggingConfig:
    """What goes into signals.csv."""

    # Logging period, s (> 0; rounded to a multiple of the plant step).
    # 4 ms (10 samples per controller period) resolves the contact dynamics.
    period_s: float = 0.004
    # What the force_* / torque_* columns hold (the ground truth contact_force_*
    # is logged every sample either way):
    # "controller_samples": the F/T reading the controller sampled, held until
    #   its next sample (a C++ zero-order hold at controller.period_s, so the
    #   Python sensor runs only at the controller's samples);
    # "every_sample": the sensor evaluated at every logging sample (one Python
    #   sensor call per sample: slower, docs/benchmarks.md).
    measured_force: str = "controller_samples"


def default_plant_config():
    """The plant configuration used unless a scenario says otherwise.

    Discrete plant at 1 ms with the SAP solver: SAP handles the implicit joint
    PD servos of the velocity loops and stiff compliant contact stably.
    """
    return MultibodyPlantConfig(time_step=0.001, discrete_contact_approximation="sap",
                                contact_model="point", penetration_allowance=0.0005)


# --------------------------------------------------------------------------
# Health checks

@dataclass
class HealthConfig:
    """Limits of the health checks run during every run (docs/health.md gives
    each one's reason); a run that violates one ends ``status: failed``."""

    # Run the checks at all.
    enabled: bool = True
    # Stop the run at the first chunk with a violation (else only record it).
    stop_on_violation: bool = True
    # Safety factor on the derived velocity-loop deviation from eq. (6),
    # dimensionless (>= 1).
    velocity_tracking_margin: float = 3.0
    # Absolute allowance on the joint-velocity tracking error, rad/s (>= 0):
    # contact loads and joint coupling the decoupled lag model leaves out.
    velocity_tracking_floor_rad_per_s: float = 2e-3
    # Penetration beyond the static depth its force explains, as a fraction
    # of the environment's travel (plate travel, wall thickness), dimensionless.
    penetration_fraction_of_travel: float = 0.1
    # PegInHole: largest penetration of the peg into a bore wall, as a fraction
    # of the (diametral) clearance, dimensionless. 0.25: half the gap per side
    # of a centred peg; deeper, the simulated clearance is no longer there.
    penetration_fraction_of_clearance: float = 0.25
    # Travel assumed for an FMU that declares none (no `travel` parameter), m.
    default_travel_m: float = 0.03
    # The arm's maximum TCP speed, m/s (the YuMi's is 1.5 m/s).
    max_tcp_speed_m_per_s: float = 1.5
    # Largest contact force that may pull the tool (tool-on-environment force
    # against the into-environment direction), N: contact_threshold_N of metrics.
    adhesion_tolerance_N: float = 0.05
    # Work the environment may return beyond what it received, absolute, J.
    passivity_tolerance_J: float = 1e-5
    # ... and relative to the largest work it has received so far.
    passivity_relative_tolerance: float = 0.1



# --------------------------------------------------------------------------
# Robots and the scenario root


@dataclass
class YumiRightArm:
    """The ABB YuMi right arm of the paper (the package's URDF)."""


@dataclass
class PlanarArm:
    """A planar serial arm (joints about W z, links along their x axes).

    Used for the paper's footnote (elbow up / elbow down) and for integrator
    examples; its task space is (x, y).
    """

    # Link lengths, m (> 0); the number of links is the number of joints.
    link_lengths_m: list[float] = field(default_factory=lambda: [0.4, 0.3, 0.2])
    # Link masses, kg (> 0), one per link.
    link_masses_kg: list[float] = field(default_factory=lambda: [1.0, 0.8, 0.5])


@dataclass
class SerialArm:
    """Any serial arm of revolute joints from a URDF/SDF model file (docs/arms.md).

    Kinematics, Jacobian, limits, servo inertias and the home posture are read
    from the plant the file builds (``hybrid_systems.serial_arm``). The model
    must hold a revolute chain from ``base_frame`` to ``flange_frame``, a weld
    joint ``sensor_weld`` between the flange and the TCP (the wrist F/T
    sensor), and a collision geometry named ``tool_tip`` on the body that
    carries ``tcp_frame`` (what the native environments touch).
    """

    # URDF or SDF file. A relative path is taken from the scenario file's
    # folder, then from hybrid_systems/models/ (e.g. "franka_panda.urdf").
    model_file: str = "franka_panda.urdf"
    # Frame welded to the world W at the identity (a body or named frame).
    base_frame: str = "panda_link0"
    # Frame of the last link of the revolute chain (the flange).
    flange_frame: str = "panda_link8"
    # Name of the weld joint that is the wrist force/torque sensor.
    sensor_weld: str = "ft_sensor_weld"
    # Frame whose origin is the TCP; must equal controller.tcp_frame.
    tcp_frame: str = "tcp"
    # Home posture, rad, one value per chain joint (base to flange); the
    # initial posture when initial_joint_positions_rad is None. Default: the
    # Panda home (tool straight down, docs/arms.md). (Named as in the issue;
    # the unit is rad.) hybrid_systems.serial_arm loads this same class.
    home_q: list[float] = field(default_factory=lambda: [
        0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.7853981633974483])
    # Optional check: the chain's joint names, base to flange. None: take the
    # model's chain as it is.
    joint_order: Optional[list[str]] = None


RobotConfig = Union[YumiRightArm, PlanarArm, SerialArm]


#: Allowed values of ``SelfMotionPosture.objective``.
SELF_MOTION_OBJECTIVES = ("coupling", "slow_pole")


@dataclass
class SelfMotionPosture:
    """Replace the initial posture by the best one with the same TCP pose.

    A 7-joint arm with a 6-row task moves along a one-dimensional self-motion
    without moving the TCP. Resolution (``resolve.resolve_scenario``) traces
    it through the TCP pose of ``initial_joint_positions_rad`` inside the
    joint limits and writes the best posture into
    ``initial_joint_positions_rad`` (so scenario_resolved.yaml holds it), for
    the contact loop of ``contact_switch.directions``
    (docs/full_loop_design.md, sections 6 and 9).
    """

    # "coupling": minimize c = J_f J_p^+ J_p J_f^+; "slow_pole": maximize the
    # decay rate of the sampled loop's slow coupled pole (with the
    # controller's D before any gain design, K_P, T_VR and the environment's
    # stiffness). With equal T_VR both give the same posture.
    objective: str = "coupling"
    # Distance kept from every joint limit, rad (>= 0).
    margin_rad: float = 0.1
    # Step along the self-motion curve, rad (> 0).
    step_rad: float = 0.01


def _default_simulator_config():
    # The plant is discrete; no continuous state is integrated, so the
    # integrator settings do not matter. Publishing every step is off: loggers
    # publish at their own period.
    return SimulatorConfig(target_realtime_rate=0.0, publish_every_time_step=False)


@dataclass
class Scenario:
    """One simulation: robot, velocity loop, controller, sensor, environment."""

    # Free text shown by `hybrid-sim list`.
    description: str = ""
    # Simulated time, s (> 0).
    duration_s: float = 3.0
    # The robot. Default: the YuMi right arm.
    robot: RobotConfig = field(default_factory=YumiRightArm)
    # Joint positions at t = 0, rad, one per joint. None: the YuMi home
    # posture (tool down); a SerialArm's home_q; for a planar arm 0 at the
    # base and 0.5 rad bends.
    initial_joint_positions_rad: Optional[list[float]] = None
    # When set, the initial posture is replaced (once, on resolution) by the
    # posture on the self-motion through the same TCP pose that lowers the
    # contact coupling (a SelfMotionPosture mapping, e.g. {objective: coupling};
    # 7-joint arms, 6 task rows).
    # None: the initial posture as given.
    initial_posture_optimization: Optional[SelfMotionPosture] = None
    # Drake's plant configuration (1 ms discrete SAP plant by default).
    plant: MultibodyPlantConfig = field(default_factory=default_plant_config)
    # Drake's simulator configuration.
    simulator: SimulatorConfig = field(default_factory=_default_simulator_config)
    # Inner joint velocity loop (eq. 6).
    velocity_loop: VelocityLoopConfig = field(default_factory=IdealVelocityLoop)
    # The hybrid controller of Fig. 1, modified (default) or classical.
    controller: ControllerConfig = field(default_factory=ModifiedHybridController)
    # Position-to-force switching on contact.
    contact_switch: ContactSwitchConfig = field(default_factory=ContactSwitchConfig)
    # Wrist force/torque sensor.
    sensor: FtSensorConfig = field(default_factory=FtSensorConfig)
    # The Cartesian reference trajectory.
    reference: CartesianApproach = field(default_factory=CartesianApproach)
    # What the tool touches.
    environment: EnvironmentConfig = field(default_factory=GuidedSpring)
    # When set, the force damping D is designed for a target damping ratio and
    # replaces controller.damping_N_s_per_m in the force-controlled directions.
    gain_design: Optional[GainDesignConfig] = None
    # Small initial joint-velocity perturbation, rad/s (for stability demos);
    # None: start at rest.
    initial_joint_velocities_rad_per_s: Optional[list[float]] = None
    # What is logged.
    logging: LoggingConfig = field(default_factory=LoggingConfig)
    # Limits of the checks that judge the run's physics (docs/health.md).
    health: HealthConfig = field(default_factory=HealthConfig)
    # A peg-in-hole task sequence (approach, contact, insert, done / jammed;
    # docs/assembly.md). When set, its sequencer replaces ``reference`` and
    # ``contact_switch`` (which are then unused); needs a !PegInHole
    # environment, and its period_s must equal controller.period_s.
    task: Optional[AssemblyTask] = None
    # Success and jamming criteria of the assembly metrics in metrics.json.
    # None with a task: the task's own target depth, time limit and force
    # limit (docs/assembly.md section 3).
    assembly_metrics: Optional[AssemblyMetricsConfig] = None
