"""Schema of the control side: the velocity loop (eq. 6), the controllers
(the hybrid schemes of Fig. 1, admittance and impedance) and the contact switch.

Every field carries its meaning, unit and default in the comment above it
(re-exported by ``hybrid_systems.config``).
"""

from dataclasses import dataclass, field
from typing import Optional, Union

from hybrid_systems.schema.common import DEFAULT_T_VR_S, DIRECTION_NAMES, _seven, _three_

__all__ = [
    "IdealVelocityLoop",
    "PiVelocityLoop",
    "VelocityLoopConfig",
    "PseudoInverseConfig",
    "NoNullSpace",
    "PostureNullSpace",
    "JointLimitNullSpace",
    "NullSpaceConfig",
    "PythonImplementation",
    "FmuImplementation",
    "ControllerImplementation",
    "ControllerBase",
    "ModifiedHybridController",
    "ClassicalHybridController",
    "DecoupledHybridController",
    "CompliantControllerBase",
    "AdmittanceController",
    "ImpedanceController",
    "ControllerConfig",
    "ContactSwitchConfig",
]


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
class PythonImplementation:
    """The control law evaluated in Python (control/laws.py): the reference."""


@dataclass
class FmuImplementation:
    """The same law computed by the controller FMU (fmus/src/models/hybrid_controller.c),
    run through FMI in the Drake loop (control/fmu_controller.py, docs/fmus.md)."""

    # FMI version of the controller FMU the station builds and runs: 2 or 3.
    fmi_version: int = 2


ControllerImplementation = Union[PythonImplementation, FmuImplementation]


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
    # Who evaluates the law: !PythonImplementation (default, the reference) or
    # !FmuImplementation (the controller FMU in the loop, same law).
    implementation: ControllerImplementation = field(default_factory=PythonImplementation)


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


@dataclass
class DecoupledHybridController(ControllerBase):
    """The modified scheme's position part with the force correction confined to the
    null space of the position rows (docs/decoupled_controller.md):
    q'_r = K_P (S_perp J)^+ x_e + (S J N_p)^+ (D^-1 (f_d - f) - P J q') + (I - J^+ J) zeta,
    N_p = I - (S_perp J)^+ (S_perp J). Law and system: control/decoupled.py."""

    # P for x, y, z, dimensionless (>= 0): the extra Cartesian velocity
    # feedback -P J q' (force rows only).
    velocity_feedback_linear: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # P for rx, ry, rz, dimensionless (>= 0).
    velocity_feedback_angular: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Damped least squares of (S J N_p)^+ near a singularity of J_f N_p (the
    # force rows becoming dependent on the position rows). Its manipulability
    # is prod of the singular values of J_f N_p (for one translational row:
    # |J_f| sin(angle to the position rows' row space), m), so the threshold is
    # on that scale, not on the 6-row J's of ``pseudo_inverse``.
    force_pseudo_inverse: PseudoInverseConfig = field(
        default_factory=lambda: PseudoInverseConfig(damping=0.02,
                                                    manipulability_threshold=0.02))
    # The position part's inverse: "joint" (default, the modified scheme's
    # K_P (S_perp J)^+) or "gain_weighted": k_bar W^(1/2) (S_perp J W^(1/2))^+ with
    # W = K_P, so that S_perp J q'_r = k_bar x_e (an isotropic Cartesian position loop
    # whatever the spread of K_P; still stable at every posture,
    # docs/decoupled_controller.md section 8).
    position_inverse: str = "joint"
    # k_bar of "gain_weighted", 1/s (> 0). None: the geometric mean of K_P.
    cartesian_position_gain_per_s: Optional[float] = None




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
                         DecoupledHybridController, AdmittanceController, ImpedanceController]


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
