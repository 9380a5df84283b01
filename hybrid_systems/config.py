"""The scenario schema: one dataclass tree, one class per swappable part.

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

__all__ = [
    "DIRECTION_NAMES",
    "IdealVelocityLoop",
    "PiVelocityLoop",
    "VelocityLoopConfig",
    "PseudoInverseConfig",
    "NoNullSpace",
    "PostureNullSpace",
    "JointLimitNullSpace",
    "NullSpaceConfig",
    "ControllerBase",
    "ModifiedHybridController",
    "ClassicalHybridController",
    "CompliantControllerBase",
    "AdmittanceController",
    "ImpedanceController",
    "ControllerConfig",
    "ContactSwitchConfig",
    "FtSensorConfig",
    "CartesianApproach",
    "GuidedSpring",
    "Wall",
    "FmuParameter",
    "FmuEnvironment",
    "NoEnvironment",
    "PegInHole",
    "PEG_CONTACT_MODELS",
    "EnvironmentConfig",
    "AssemblyTask",
    "AssemblyMetricsConfig",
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
    "COUPLING_CHECKS",
]

#: Names of the 6 Cartesian directions, in Drake's spatial-vector order.
DIRECTION_NAMES = ("rx", "ry", "rz", "x", "y", "z")

#: Default equivalent time constant of every joint's velocity loop, s.
DEFAULT_T_VR_S = 0.03


def _seven(value):
    return field(default_factory=lambda: [value] * 7)


def _three_(value):
    return field(default_factory=lambda: [value] * 3)


# --------------------------------------------------------------------------
# Velocity loop (eq. 6)


@dataclass
class IdealVelocityLoop:
    """The paper's assumption: T_VR q'' + q' = q'_r exactly, also in contact.

    The lag is integrated exactly (zero-order hold, plant step) and the plant's
    implicit joint PD tracks it with stiff gains, as a stiff geared robot does.
    """

    # Equivalent time constant T_VR,i of each joint, s (> 0), chain order.
    time_constants_s: list[float] = _seven(DEFAULT_T_VR_S)
    # Stiffness of the joint servo that holds the lag's trajectory, N m/rad.
    # None: chosen per joint by the velocity-loop module (documented there).
    servo_stiffness_N_m_per_rad: Optional[list[float]] = None
    # Damping of that servo, N m s/rad. None: chosen per joint.
    servo_damping_N_m_s_per_rad: Optional[list[float]] = None


@dataclass
class PiVelocityLoop:
    """A realistic decentralized PI velocity loop per joint on the geared arm.

    Gains are designed from the joint's inertia (link plus reflected rotor
    inertia at the nominal posture) so that each loop approximates a first
    order lag of time constant ``time_constants_s``; torques are limited by
    the model's effort limits.
    """

    # Design time constant of each joint's velocity loop, s (> 0).
    time_constants_s: list[float] = _seven(DEFAULT_T_VR_S)
    # Ratio r of the integral corner Ki/Kv to the loop pole 1/T', dimensionless,
    # in (0, 0.25] (real poles for r <= 1/4); see docs/velocity_loop.md.
    integral_ratio: float = 0.1
    # Weight beta of q'_r in the proportional term, dimensionless, in [0, 1]:
    # tau = Kv (beta q'_r - q') + Ki integral(q'_r - q'). 0 (default): I-P
    # form, no overshoot and ~140x the load stiffness Ki of beta = 1 (PI on
    # the error) for the same equivalent T_VR (docs/velocity_loop.md).
    setpoint_weight: float = 0.0
    # Clamp the motor torques to the model's effort limits.
    torque_limits: bool = True


VelocityLoopConfig = Union[IdealVelocityLoop, PiVelocityLoop]


# --------------------------------------------------------------------------
# Controller (Fig. 1)


@dataclass
class PseudoInverseConfig:
    """Damped least squares near singularities."""

    # Damping lambda of (A^T A + lambda^2 I)^-1 A^T, in the units of A's
    # singular values (m for the translational rows), applied only below the
    # threshold. >= 0.
    damping: float = 0.02
    # Manipulability measure sqrt(det(A A^T)) below which damping is applied
    # (smoothly ramped in, Nakamura-Hanafusa). >= 0.
    manipulability_threshold: float = 1e-4


@dataclass
class NoNullSpace:
    """zeta = 0 (the paper's experiment)."""


@dataclass
class PostureNullSpace:
    """zeta = gain * (q_rest - q)."""

    # Rest posture, rad; None: the scenario's initial joint positions.
    q_rest_rad: Optional[list[float]] = None
    # Gain, 1/s (> 0).
    gain_per_s: float = 1.0


@dataclass
class JointLimitNullSpace:
    """zeta pushes joints away from their limits inside an activation margin."""

    # Distance from a limit at which the push starts, rad (> 0).
    margin_rad: float = 0.3
    # Gain, 1/s (> 0).
    gain_per_s: float = 1.0


NullSpaceConfig = Union[NoNullSpace, PostureNullSpace, JointLimitNullSpace]


@dataclass
class ControllerBase:
    """Fields shared by both variants of the hybrid controller."""

    # Sample period Ts of the discrete controller, s (> 0).
    period_s: float = 0.04
    # Rows of the spatial Jacobian that form the task space (m of them),
    # from DIRECTION_NAMES. The YuMi task uses all six.
    task_directions: list[str] = field(default_factory=lambda: list(DIRECTION_NAMES))
    # Frame that holds the TCP (the controlled point is its origin).
    tcp_frame: str = "tcp"
    # Frame whose axes the selection matrix and gains refer to; "world" is the
    # base frame.
    task_frame: str = "world"
    # K_P, the joint-space proportional gains of the position part, 1/s (> 0),
    # one per joint. None: K_P = T_VR^-1 / 4 (critically damped joint loops,
    # the paper's section 4.2), from the velocity loop's time constants.
    position_gain_per_s: Optional[list[float]] = None
    # D for x, y, z, N s/m (> 0): the force controller is v = D^-1 f_e.
    damping_N_s_per_m: list[float] = field(default_factory=lambda: [40.0, 40.0, 40.0])
    # D for rx, ry, rz, N m s/rad (> 0).
    damping_N_m_s_per_rad: list[float] = field(default_factory=lambda: [4.0, 4.0, 4.0])
    # Add the reference velocity as feed-forward in the position-controlled
    # directions (off in the paper).
    feedforward_reference_velocity: bool = False
    # Force deadband in the force-controlled directions, N: measured forces
    # with |f| below it count as zero (the paper's dead zone). >= 0.
    force_deadband_N: float = 0.3
    # Torque deadband in force-controlled rotational directions, N m. >= 0.
    torque_deadband_N_m: float = 0.03
    # Damped least squares near singular postures.
    pseudo_inverse: PseudoInverseConfig = field(default_factory=PseudoInverseConfig)
    # The null-space input zeta of (I - J^+ J) zeta: !NoNullSpace (default),
    # !PostureNullSpace or !JointLimitNullSpace.
    null_space: NullSpaceConfig = field(default_factory=NoNullSpace)
    # Clamp ||zeta|| <= ||q'|| (the condition after eq. 26).
    clamp_null_space_to_joint_speed: bool = False


@dataclass
class ModifiedHybridController(ControllerBase):
    """The paper's scheme (Fig. 1, bold blocks):
    q'_r = K_P (S_perp J)^+ x_e + (S J)^+ (D^-1 (f_d - f) - P J q') + (I - J^+ J) zeta.
    """

    # P for x, y, z, dimensionless (>= 0): the extra Cartesian velocity
    # feedback -P J q'.
    velocity_feedback_linear: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # P for rx, ry, rz, dimensionless (>= 0).
    velocity_feedback_angular: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class ClassicalHybridController(ControllerBase):
    """Craig-Raibert style: q'_r = K_P J^+ S_perp J q_e + J^+ S D^-1 (f_d - f)
    + (I - J^+ J) zeta, with J q_e taken as the Cartesian error x_e."""




# Admittance and impedance control at the velocity interface
# (docs/compliance_controllers.md; systems in control/compliance_systems.py).


@dataclass
class CompliantControllerBase:
    """Fields shared by the admittance and the impedance controller (as ``ControllerBase``)."""

    # Sample period Ts of the discrete controller, s (> 0).
    period_s: float = 0.04
    # Rows of the spatial Jacobian that form the task space, from DIRECTION_NAMES.
    task_directions: list[str] = field(default_factory=lambda: list(DIRECTION_NAMES))
    # Frame that holds the TCP (the controlled point is its origin).
    tcp_frame: str = "tcp"
    # Frame whose axes the gains and the selection refer to; "world" is W.
    task_frame: str = "world"
    # Feed the reference velocity x'_d forward in the rows that are not
    # force-controlled.
    feedforward_reference_velocity: bool = False
    # Deadband on the measured force in the rows that feel it, N (>= 0).
    force_deadband_N: float = 0.0
    # Deadband on the measured torque in the rows that feel it, N m (>= 0).
    torque_deadband_N_m: float = 0.0
    # Damped least squares near singular postures.
    pseudo_inverse: PseudoInverseConfig = field(default_factory=PseudoInverseConfig)
    # The null-space input zeta of (I - J^+ J) zeta.
    null_space: NullSpaceConfig = field(default_factory=NoNullSpace)
    # Clamp ||zeta|| <= ||q'|| (the condition after eq. 26).
    clamp_null_space_to_joint_speed: bool = False


@dataclass
class AdmittanceController(CompliantControllerBase):
    """Admittance at the velocity interface, the paper's Remark 3 ((S_perp J)^+ = J^+):
    per row a virtual M e'' + B e' + K e = f_d - f_ext integrated at Ts, and
    q'_r = K_P J^+ (x_e + e) + J^+ e' + (I - J^+ J) zeta (force rows: K = 0, no x_e)."""

    # Directions in which the virtual dynamics are active (compliant), from
    # DIRECTION_NAMES; the others are position-controlled (e = 0). Rows whose
    # ``selection`` input is 1 are force rows whatever this says.
    selected_axes: list[str] = field(default_factory=lambda: list(DIRECTION_NAMES))
    # K_P, joint gains of the position loop that tracks the compliant frame,
    # 1/s (> 0), one per joint. None: T_VR^-1 / 4.
    position_gain_per_s: Optional[list[float]] = None
    # Virtual mass M for x, y, z, kg (> 0).
    mass_kg: list[float] = _three_(1.0)
    # Virtual damping B for x, y, z, N s/m (>= 0). Default: the sampled
    # critical design of a force row with M = 1 kg against K_e = 1000 N/m,
    # T_VR = 0.03 s, Ts = 0.04 s (docs/compliance_controllers.md).
    damping_N_s_per_m: list[float] = _three_(165.2)
    # Virtual stiffness K for x, y, z, N/m (>= 0), toward the reference
    # (compliant rows; force rows use 0).
    stiffness_N_per_m: list[float] = _three_(500.0)
    # Virtual inertia for rx, ry, rz, kg m^2 (> 0).
    inertia_kg_m2: list[float] = _three_(0.01)
    # Virtual rotational damping for rx, ry, rz, N m s/rad (>= 0).
    damping_N_m_s_per_rad: list[float] = _three_(1.652)
    # Virtual rotational stiffness for rx, ry, rz, N m/rad (>= 0).
    stiffness_N_m_per_rad: list[float] = _three_(5.0)


@dataclass
class ImpedanceController(CompliantControllerBase):
    """Impedance at the velocity interface: the command
    u = x' + Lambda^-1 M^-1 (f_d - f_ext + B (x'_d - x') + K x_e), q'_r = J^+ u,
    makes the lag T q'' + q' = q'_r behave as M x'' + B x' + K (x - x_d) = f_d - f_ext."""

    # Target mass M for x, y, z, kg (> 0). M = T_VR B / (1 + P) is the paper's
    # force law with D = B / (1 + P) and velocity feedback P; the default
    # M = T_VR B (P = 0) for T_VR = 0.03 s.
    mass_kg: list[float] = _three_(4.95)
    # Target damping B for x, y, z, N s/m (> 0). Default: sampled critical
    # damping against K_e = 1000 N/m at Ts = 0.04 s with M = 4.95 kg.
    damping_N_s_per_m: list[float] = _three_(165.0)
    # Target stiffness K for x, y, z, N/m (>= 0) (0 in force rows).
    stiffness_N_per_m: list[float] = _three_(1375.0)
    # Target inertia for rx, ry, rz, kg m^2 (> 0).
    inertia_kg_m2: list[float] = _three_(0.0495)
    # Target rotational damping, N m s/rad (> 0).
    damping_N_m_s_per_rad: list[float] = _three_(1.65)
    # Target rotational stiffness, N m/rad (>= 0).
    stiffness_N_m_per_rad: list[float] = _three_(13.75)


ControllerConfig = Union[ModifiedHybridController, ClassicalHybridController,
                         AdmittanceController, ImpedanceController]


@dataclass
class ContactSwitchConfig:
    """Switches chosen directions from position to force control on contact."""

    # Directions switched to force control on contact, from DIRECTION_NAMES.
    directions: list[str] = field(default_factory=lambda: ["z"])
    # Switch once |f| in a switched translational direction exceeds this, N (> 0).
    threshold_N: float = 0.3
    # Switch once |torque| in a switched rotational direction exceeds this, N m (> 0).
    threshold_N_m: float = 0.05
    # Contact counts as lost while |f| stays below this, N (0 < release <= threshold;
    # equal to threshold_N: no hysteresis). None: threshold_N.
    release_threshold_N: Optional[float] = None
    # Return to position control after contact has been lost this long, s (> 0).
    # None: never return (the paper's experiment).
    return_to_position_after_s: Optional[float] = None
    # Desired force f_d in each switched direction after the switch, N (or N m),
    # same order as ``directions``, as the force the tool exerts on the
    # environment in the task frame.
    desired_force: list[float] = field(default_factory=lambda: [0.0])
    # Sample period of the switch logic, s; None: the controller's period_s.
    period_s: Optional[float] = None
    # Start with the switched directions already in force control (for
    # free-motion stability demonstrations with a fixed selection).
    initial_force_controlled: bool = False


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
# Environments


@dataclass
class GuidedSpring:
    """The paper's environment: a plate on a vertical prismatic guide, held by a spring.

    Native Drake model: plate body, PrismaticJoint along W z, PrismaticSpring
    and joint damping, compliant point contact with the tool tip.
    """

    # Spring stiffness K_e, N/m (> 0).
    stiffness_N_per_m: float = 1000.0
    # Mass of the plate, kg (> 0).
    plate_mass_kg: float = 0.1
    # Viscous damping of the guide, N s/m (>= 0).
    guide_damping_N_s_per_m: float = 0.5
    # Travel of the plate below its rest position, m (> 0).
    travel_m: float = 0.03
    # Centre of the plate's top surface at rest, W, m. None: under the TCP of
    # the initial posture, ``gap_m`` below it.
    surface_position_m: Optional[list[float]] = None
    # Gap between the TCP and the plate at the start, m (used when
    # surface_position_m is None; > 0).
    gap_m: float = 0.005
    # Plate size (x, y, thickness), m.
    plate_size_m: list[float] = field(default_factory=lambda: [0.08, 0.08, 0.01])
    # Compliant contact stiffness between tool tip and plate, N/m (> 0).
    contact_stiffness_N_per_m: float = 1.0e5
    # Linear (Kelvin-Voigt) damping of the contact, N s/m (>= 0): the same
    # law as the GuidedSpring FMU's contact_damping. SAP uses it as the
    # relaxation time c / k; other approximations get the Hunt-Crossley
    # dissipation that equals it at the spring's mid-travel force. Default:
    # a damping ratio of 0.5 for the plate on the contact stiffness (a
    # rubber-padded fingertip), 2 * 0.5 * sqrt(1e5 N/m * 0.1 kg).
    contact_damping_N_s_per_m: float = 100.0
    # Coulomb friction coefficient of the tool tip on the plate (>= 0).
    # Default 0: the environment FMUs are one-dimensional, so native and FMU
    # runs are the same physics only without friction (docs/experiment.md
    # shows what friction adds).
    friction_coefficient: float = 0.0


@dataclass
class Wall:
    """A fixed wall (box) the tool can touch: stiff or soft by its contact stiffness."""

    # Centre of the wall's contact face, W, m. None: under the TCP, gap_m below.
    surface_position_m: Optional[list[float]] = None
    # Gap between the TCP and the wall at the start, m (> 0).
    gap_m: float = 0.005
    # Outward unit normal of the contact face, W.
    normal: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Size of the wall box (along the face, along the face, thickness), m.
    size_m: list[float] = field(default_factory=lambda: [0.2, 0.2, 0.02])
    # Contact stiffness, N/m (> 0): 1e4 soft, 1e6 stiff.
    contact_stiffness_N_per_m: float = 1.0e5
    # Linear (Kelvin-Voigt) damping of the contact, N s/m (>= 0), as the
    # SpringDamperWall FMU's damping.
    contact_damping_N_s_per_m: float = 20.0
    # Coulomb friction coefficient of the tool tip on the wall (>= 0).
    friction_coefficient: float = 0.3


@dataclass
class FmuParameter:
    """A value for an FMU parameter, with the unit it is given in."""

    # Variable name in the FMU's modelDescription.
    name: str = ""
    # Value, in ``unit``.
    value: float = 0.0
    # Unit name; must equal the variable's unit in the modelDescription.
    # Empty: not checked.
    unit: str = ""


@dataclass
class FmuEnvironment:
    """An environment FMU (FMI 2.0 or 3.0 Co-Simulation), ours or a vendor's.

    The TCP's position and velocity along ``axis`` (a unit vector of W), minus
    ``offset_m``, times ``sign``, feed the FMU inputs; the FMU's force output
    is applied at the TCP along -sign * axis (the environment pushes back).
    """

    # FMU archive; a relative path is taken from the scenario file's folder,
    # then from the current folder; ``fmus/<Model>_fmi<2|3>.fmu`` names one of
    # our own FMUs, built on first use into the per-user cache (docs/fmus.md).
    fmu_path: str = "fmus/GuidedSpring_fmi2.fmu"
    # Unit axis in W along which the tool's motion is measured.
    axis: list[float] = field(default_factory=lambda: [0.0, 0.0, -1.0])
    # Sign applied to the coordinate (+1 or -1).
    sign: float = 1.0
    # Coordinate along ``axis`` that maps to FMU position 0, m. None: the
    # coordinate of the initial TCP plus gap_m (the contact surface).
    offset_m: Optional[float] = None
    # Gap between the TCP and the environment at the start, m.
    gap_m: float = 0.005
    # FMU input that receives the tool position.
    position_input: str = "tool_position"
    # FMU input that receives the tool velocity ("" for none).
    velocity_input: str = "tool_velocity"
    # FMU output that gives the contact force, N.
    force_output: str = "contact_force"
    # Parameters set before initialization.
    parameters: list[FmuParameter] = field(default_factory=list)
    # Names of the FMU parameters that make up the environment's stiffness
    # along ``axis``, combined in series (our GuidedSpring FMU:
    # [spring_stiffness, contact_stiffness]). Their values come from
    # ``parameters`` when set there, else from the FMU's model description.
    # None: our own FMUs declare theirs by model name; a vendor FMU then
    # declares none, and a gain design needs
    # ``gain_design.stiffness_estimate_N_per_m`` (the stiffness is never guessed).
    stiffness_parameters: Optional[list[str]] = None
    # Names of the FMU parameters that damp the contact facing the tool,
    # N s/m, summed (our GuidedSpring FMU: [contact_damping]); with
    # ``stiffness_parameters`` they feed the coupling check before a run
    # (docs/environments.md). None: our own FMUs declare theirs by model name.
    damping_parameters: Optional[list[str]] = None
    # Communication step, s: an integer multiple (>= 1) of the plant step.
    # None: the plant step.
    communication_step_s: Optional[float] = None
    # What validation does when the explicit coupling is predicted unstable
    # (docs/environments.md): "refuse" (exit 2, with the numbers) or "warn"
    # (run anyway; the health checks then judge the run). The CLI's
    # --allow-unstable-coupling sets "warn".
    coupling_check: str = "refuse"


@dataclass
class NoEnvironment:
    """Free motion: nothing to touch."""


#: Contact models of the PegInHole environment.
PEG_CONTACT_MODELS = ("point", "hydroelastic")


@dataclass
class PegInHole:
    """A square peg on the gripper and a square hole in a fixture (box primitives)."""

    # Side of the square peg, m (> 0).
    peg_side_m: float = 0.010
    # Length of the peg along the tool axis, m (> 0).
    peg_length_m: float = 0.040
    # Mass of the peg, kg (> 0); uniform box inertia.
    peg_mass_kg: float = 0.02
    # Distance of the peg's tip face beyond the TCP along the TCP's z axis, m
    # (0: the tip face centre is the TCP; > 0: the tip is further out).
    peg_tip_offset_m: float = 0.0
    # Diametral clearance: bore side minus peg side, m (> 0; 0.1-0.5 mm
    # typical). Per side, when centred: clearance_m / 2.
    clearance_m: float = 0.0003
    # Depth of the hole from the fixture's top face (the entrance, chamfer
    # included) to the bottom, m (> the chamfer height).
    hole_depth_m: float = 0.020
    # Thickness of the four walls, m (> 0; > chamfer_width_m).
    wall_thickness_m: float = 0.010
    # Thickness of the bottom plate, m (> 0).
    bottom_thickness_m: float = 0.005
    # Horizontal width of the chamfer at the entrance, m (>= 0; 0: none).
    chamfer_width_m: float = 0.0
    # Angle of the chamfer's faces above the horizontal, deg (in (0, 90)).
    chamfer_angle_deg: float = 45.0
    # Nominal centre of the hole's entrance, W, m. None: on the peg axis,
    # gap_m below the peg tip of the initial pose (the hole axis along W z).
    hole_position_m: Optional[list[float]] = None
    # Gap between the peg tip and the nominal entrance at the start, m (> 0;
    # used when hole_position_m is None; measured to the chamfer top if any
    # only through hole_position_m).
    gap_m: float = 0.005
    # Fixture position error: offset of the real hole from the nominal in W
    # x and y, m.
    lateral_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    # Fixture tilt error about W x and y through the nominal entrance, rad.
    tilt_rad: list[float] = field(default_factory=lambda: [0.0, 0.0])
    # "point" (compliant point contact) or "hydroelastic" (compliant peg,
    # rigid fixture).
    contact_model: str = "point"
    # Point contact: stiffness of the peg-fixture pair, N/m (> 0). Default:
    # a gripped peg (finger compliance in series with the contact), 50 um at
    # 5 N. The force controllers' gains must be designed for it
    # (docs/compliance_controllers.md, docs/assembly.md).
    contact_stiffness_N_per_m: float = 1.0e5
    # Point contact: linear damping of the pair, N s/m (>= 0). Default: a
    # damping ratio of about 0.5 for 0.3 kg (gripper and peg) on 1e5 N/m.
    contact_damping_N_s_per_m: float = 60.0
    # Coulomb friction coefficient peg on fixture (static = dynamic, >= 0).
    friction_coefficient: float = 0.2
    # Hydroelastic: modulus of the compliant peg, Pa (> 0). A face of area A
    # pressed flat sees about E A / (a / 2) (the box's pressure field rises
    # from 0 at the surface to E at its centre, a / 2 inside): the default
    # gives about 1e5 N/m on the tip face, the point contact's default.
    peg_hydroelastic_modulus_Pa: float = 5.0e6
    # Hydroelastic: margin of both geometries, m (>= 0); Drake suggests about
    # 1e-5 at a 1 ms step; keep it well below clearance_m / 2.
    hydroelastic_margin_m: float = 1.0e-5
    # Hydroelastic: Hunt-Crossley dissipation, s/m (>= 0).
    hunt_crossley_dissipation_s_per_m: float = 5.0


EnvironmentConfig = Union[GuidedSpring, Wall, FmuEnvironment, NoEnvironment, PegInHole]


# --------------------------------------------------------------------------
# Assembly task and its metrics (docs/assembly.md; the sequencer is
# control/assembly_task.py, the metrics assembly_metrics.py)


@dataclass
class AssemblyTask:
    """The peg-in-hole reference sequence (phases in the module docstring)."""

    # Period of the task's state update, s (> 0); use the controller's Ts.
    period_s: float = 0.004
    # Height of the approach point above the nominal entrance, m (> 0).
    approach_height_m: float = 0.003
    # Speed of the move to the approach point, m/s (> 0).
    approach_speed_m_per_s: float = 0.02
    # Speed of the descent along the hole axis from the approach point until
    # contact, m/s (> 0).
    descent_speed_m_per_s: float = 0.005
    # |axial force| that counts as contact, N (> 0).
    contact_threshold_N: float = 1.0
    # Desired axial force while in contact and inserting, N (> 0): the tool
    # pushes with it into the hole (f_d,z = -insertion_force_N).
    insertion_force_N: float = 5.0
    # Directions force-controlled with f_d = 0 (compliant) during contact and
    # insertion, from DIRECTION_NAMES except "z" (which carries the
    # insertion force).
    compliant_directions: list[str] = field(default_factory=lambda: ["x", "y"])
    # Depth below the nominal entrance at which the peg counts as entered, m (> 0).
    entry_depth_m: float = 0.001
    # Depth below the nominal entrance at which the task is done, m (> entry).
    target_depth_m: float = 0.015
    # Jamming: less depth progress than this over jam_window_s, m (> 0).
    jam_progress_m: float = 0.0002
    # Jamming: the window of the progress test, s (> 0).
    jam_window_s: float = 1.0
    # Time in contact without entering after which the hole counts as missed, s (> 0).
    contact_timeout_s: float = 2.0
    # Spiral search: time in contact without entering after which it starts,
    # s (> 0). None: direct insertion only (no search).
    spiral_after_s: Optional[float] = None
    # Spiral search: radial growth per turn, m (> 0); keep it below the
    # chamfer width plus half the clearance (the reach of the guidance).
    spiral_pitch_m: float = 0.001
    # Spiral search: speed along the spiral, m/s (> 0).
    spiral_speed_m_per_s: float = 0.005
    # Spiral search: radius at which the search gives up (missed), m (> 0).
    spiral_max_radius_m: float = 0.004
    # Spiral search: a drop of the tip by this much below the depth at contact
    # ends the search (the peg is over the hole): on to INSERT, m (> 0).
    spiral_drop_m: float = 0.0003
    # Largest allowed |force| (any direction) while in contact, N (> 0).
    max_force_N: float = 30.0
    # Time limit of the whole task, s (> 0).
    time_limit_s: float = 10.0


@dataclass
class AssemblyMetricsConfig:
    """Criteria of success and jamming."""

    # Depth that counts as inserted, m (> 0).
    target_depth_m: float = 0.015
    # Time limit for reaching it, s from the start of the run (> 0).
    time_limit_s: float = 10.0
    # Largest allowed ground-truth contact force magnitude, N (> 0).
    max_force_N: float = 30.0
    # Contact force magnitude that counts as contact, N (> 0).
    contact_threshold_N: float = 0.5
    # Window after first contact in which the peak is the impact force, s (> 0).
    impact_window_s: float = 0.1
    # Jamming: less depth progress than jam_progress_m over jam_window_s ...
    jam_window_s: float = 1.0
    # ... m (> 0) ...
    jam_progress_m: float = 0.0002
    # ... while the axial force at the window's end is at least this and not
    # lower than at its start ("rising with no progress"), N (> 0).
    jam_force_N: float = 2.0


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


#: Allowed values of ``environment.coupling_check`` (FMU environments).
COUPLING_CHECKS = ("refuse", "warn")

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
    # Panda home (tool straight down, docs/arms.md). (Named as in the issue
    # and serial_arm.SerialArmConfig; the unit is rad.)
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
