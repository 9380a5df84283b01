"""The velocity-controlled manipulator of eq. (6): T_VR q'' + q' = q'_r.

Two kinds, chosen by the config class (see docs/velocity_loop.md):

``IdealVelocityLoop``
    The paper's model, exactly. A discrete LinearSystem integrates the lag at
    the plant step (exact zero-order hold of the velocity); its next state
    [q_ref; q'_ref] is the desired state of the plant's implicit joint PD,
    whose gains are stiff (servo bandwidth ``SERVO_BANDWIDTH_FACTOR / T_VR``),
    so the joints follow the lag up to a tiny tracking error, also under load.

``PiVelocityLoop``
    A decentralized PI velocity controller per joint on the geared arm,
    realised by the same implicit PD: desired state [q0 + integral of q'_r;
    q'_r], Kd = proportional velocity gain, Kp = integral gain, designed from
    the joint inertia (reflected rotor inertia included) at the nominal posture
    so that each loop approximates the lag of time constant T_VR,i.

Both kinds add the gravity torque -tau_g(q) as feed-forward (Drake's C++
``InverseDynamics`` in gravity-compensation mode), so a freshly created
context with the plant at q0 is at rest. Everything that runs at the plant
rate is a Drake C++ system; no Python LeafSystem is evaluated per step.

Integration order::

    instance = add_yumi_right_arm(plant)
    ConfigureArmServos(plant=plant, model_instance=instance, config=cfg, q0=q0)
    plant.Finalize()
    plant.SetDefaultPositions(instance, q0)
    arm = AddVelocityControlledArm(builder=builder, plant=plant,
                                   model_instance=instance, config=cfg)
    builder.ExportInput(arm.velocity_command, "velocity_command")
"""

from dataclasses import dataclass, field
import math
import time

import numpy as np

from hybrid_systems.arm import YUMI_HOME_Q, YUMI_JOINT_NAMES, add_yumi_right_arm
from hybrid_systems.config import IdealVelocityLoop, PiVelocityLoop, default_plant_config
from hybrid_systems.errors import ConfigError, DimensionError, SimulationError

__all__ = [
    "SERVO_BANDWIDTH_FACTOR",
    "SERVO_DAMPING_RATIO",
    "ServoDesign",
    "VelocityControlledArm",
    "validate_velocity_loop_config",
    "ideal_lag_discretization",
    "pi_reference_discretization",
    "design_ideal_servo_gains",
    "design_pi_gains",
    "pi_closed_loop_poles",
    "pi_pole_time_constant_factor",
    "FIT_WINDOW_IN_TIME_CONSTANTS",
    "pi_step_response",
    "arm_joint_inertia",
    "ConfigureArmServos",
    "AddVelocityControlledArm",
    "ArmRig",
    "make_arm_rig",
    "fit_first_order_time_constant",
    "JointIdentification",
    "IdentificationResult",
    "identify_velocity_loop",
    "format_identification",
    "simulate_free_motion",
]

#: Default bandwidth of the ideal kind's joint servo, in units of 1/T_VR,i:
#: omega_s,i = SERVO_BANDWIDTH_FACTOR / T_VR,i (3333 rad/s for 30 ms). Chosen
#: so that the servo's velocity error while it accelerates the joint along the
#: lag, J a / (Kp h + Kd), stays near 0.2 % of a step (docs/velocity_loop.md).
SERVO_BANDWIDTH_FACTOR = 100.0

#: Damping ratio of the ideal kind's joint servo (critically damped).
SERVO_DAMPING_RATIO = 1.0

_KINDS = (IdealVelocityLoop, PiVelocityLoop)


# --------------------------------------------------------------------------
# Validation


def _check_joint_list(values, *, field_name, n, allow_none=False):
    """Returns ``values`` as a float array of length n, each finite and > 0."""
    if values is None and allow_none:
        return None
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise ConfigError(f"expected a list of {n} positive numbers", field=field_name,
                          value=values)
    if len(values) != n:
        raise ConfigError(
            f"expected {n} values (one per actuated joint of the arm), got {len(values)}",
            field=field_name, value=list(values))
    out = np.empty(n)
    for i, value in enumerate(values):
        name = f"{field_name}[{i}]"
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ConfigError("expected a finite number > 0", field=name, value=value) from None
        if not math.isfinite(number) or number <= 0.0:
            raise ConfigError("expected a finite number > 0", field=name, value=value)
        out[i] = number
    return out


def validate_velocity_loop_config(config, *, num_joints=7, field_prefix="velocity_loop"):
    """Checks a velocity-loop config; raises ConfigError naming the bad field.

    Parameters
    ----------
    config : IdealVelocityLoop or PiVelocityLoop
    num_joints : int
        Number of actuated joints of the arm (the lists' required length).
    field_prefix : str
        Dotted path of ``config`` in the scenario, used in the messages.

    Returns
    -------
    numpy.ndarray
        The time constants T_VR,i, s, shape (num_joints,).
    """
    if not isinstance(config, _KINDS):
        raise ConfigError("unknown velocity-loop kind", field=field_prefix,
                          value=type(config).__name__,
                          allowed=[kind.__name__ for kind in _KINDS])
    time_constants = _check_joint_list(config.time_constants_s, n=num_joints,
                                       field_name=f"{field_prefix}.time_constants_s")
    if isinstance(config, IdealVelocityLoop):
        for name in ("servo_stiffness_N_m_per_rad", "servo_damping_N_m_s_per_rad"):
            _check_joint_list(getattr(config, name), n=num_joints, allow_none=True,
                              field_name=f"{field_prefix}.{name}")
    else:
        ratio = config.integral_ratio
        if (isinstance(ratio, bool) or not isinstance(ratio, (int, float))
                or not math.isfinite(ratio) or not 0.0 < ratio <= 0.25):
            raise ConfigError("expected a number in (0, 0.25] (real closed-loop poles)",
                              field=f"{field_prefix}.integral_ratio", value=ratio)
        weight = config.setpoint_weight
        if (isinstance(weight, bool) or not isinstance(weight, (int, float))
                or not math.isfinite(weight) or not 0.0 <= weight <= 1.0):
            raise ConfigError("expected a number in [0, 1]",
                              field=f"{field_prefix}.setpoint_weight", value=weight)
        if not isinstance(config.torque_limits, bool):
            raise ConfigError("expected true or false", field=f"{field_prefix}.torque_limits",
                              value=config.torque_limits)
    return time_constants


def _as_vector(values, *, name, n):
    array = np.asarray(values, dtype=float).reshape(-1) if values is not None else None
    if array is None or array.shape != (n,):
        shape = None if array is None else np.asarray(values).shape
        raise DimensionError(f"{name} must have shape ({n},); got {shape}")
    if not np.all(np.isfinite(array)):
        raise ConfigError("expected finite values", field=name, value=array.tolist())
    return array


# --------------------------------------------------------------------------
# Pure NumPy design functions


def ideal_lag_discretization(time_constants_s, time_step_s):
    """Discrete lag T q'' + q' = u at step h, state x = [q - q0; q'] (2n).

    The velocity row is the exact zero-order hold of the lag,
    ``v[k+1] = a v[k] + (1 - a) u[k]`` with ``a = exp(-h / T)``; the position
    row integrates it the way the discrete plant does (``q[k+1] = q[k] +
    h v[k+1]``), so [q; q'] is a state the plant can reach exactly and its
    velocity equals the exact lag at every sample.

    Returns
    -------
    (A, B) : numpy.ndarray, shapes (2n, 2n) and (2n, n), with x[k+1] = A x[k] + B u[k].
    """
    t = np.asarray(time_constants_s, dtype=float)
    n = t.size
    a = np.exp(-time_step_s / t)
    h = time_step_s
    A = np.block([[np.eye(n), np.diag(h * a)], [np.zeros((n, n)), np.diag(a)]])
    B = np.vstack([np.diag(h * (1.0 - a)), np.diag(1.0 - a)])
    return A, B


def pi_reference_discretization(num_joints, time_step_s, setpoint_weight=0.0):
    """Reference of the PI kind: z[k+1] = z[k] + h u[k] (z = integral of q'_r).

    Returns (A, B, C, D) of the LinearSystem whose output is the desired state
    at the end of the step, [z[k+1]; beta u[k]] = C z[k] + D u[k]. With the
    plant's PD, Kp (z - q) + Kd (beta u - q') is the PI law (integral gain Kp,
    proportional gain Kd, the reference weighted by beta in the P term).
    """
    n, h = num_joints, time_step_s
    eye, zero = np.eye(n), np.zeros((n, n))
    return eye, h * eye, np.vstack([eye, zero]), np.vstack([h * eye, setpoint_weight * eye])


def design_ideal_servo_gains(joint_inertia, time_constants_s, *,
                             bandwidth_factor=SERVO_BANDWIDTH_FACTOR,
                             damping_ratio=SERVO_DAMPING_RATIO):
    """Stiff joint servo of the ideal kind: Kp = J w^2, Kd = 2 zeta J w, w = factor / T.

    Returns (stiffness N m/rad, damping N m s/rad), each shape (n,).
    """
    inertia = np.asarray(joint_inertia, dtype=float)
    omega = bandwidth_factor / np.asarray(time_constants_s, dtype=float)
    return inertia * omega ** 2, 2.0 * damping_ratio * inertia * omega


#: Window of the least-squares fit that defines the "equivalent" time
#: constant of a loop, in units of T_VR,i (identification default and the PI
#: design's calibration use the same window).
FIT_WINDOW_IN_TIME_CONSTANTS = 10.0


def pi_step_response(t_s, pole_time_constant_s, integral_ratio, setpoint_weight=0.0):
    """Unit-step velocity response of the continuous PI loop on a pure inertia.

    Law: tau = Kv (beta q'_r - q') + Ki integral(q'_r - q'), with Kv = J / T'
    and Ki = r Kv / T' (T' = ``pole_time_constant_s``, r = ``integral_ratio``,
    beta = ``setpoint_weight``). Closed loop, independent of J:
    G(s) = q' / q'_r = (beta Kv s + Ki) / (J s^2 + Kv s + Ki)
         = (b1 s + b0) / ((s + p_f)(s + p_s)),   b1 = beta / T', b0 = r / T'^2,
    p_f,s = (1 +- sqrt(1 - 4 r)) / (2 T'). By partial fractions,
    y(t) = 1 + c_f exp(-p_f t) + c_s exp(-p_s t), c_x = (b0 - b1 p_x) /
    (-p_x (p_y - p_x)); for the double pole p (r = 1/4):
    y = 1 - exp(-p t) + c t exp(-p t), c = (b0 - b1 p) / (-p).
    """
    t = np.asarray(t_s, dtype=float)
    tp, r = float(pole_time_constant_s), float(integral_ratio)
    b1, b0 = float(setpoint_weight) / tp, r / tp ** 2
    discriminant = 1.0 - 4.0 * r
    if discriminant < 1e-10:
        p = 0.5 / tp
        c = (b0 - b1 * p) / -p
        return 1.0 - np.exp(-p * t) + c * t * np.exp(-p * t)
    root = math.sqrt(discriminant)
    p_fast, p_slow = (1.0 + root) / (2.0 * tp), (1.0 - root) / (2.0 * tp)
    c_fast = (b0 - b1 * p_fast) / (-p_fast * (p_slow - p_fast))
    c_slow = (b0 - b1 * p_slow) / (-p_slow * (p_fast - p_slow))
    return 1.0 + c_fast * np.exp(-p_fast * t) + c_slow * np.exp(-p_slow * t)


def pi_pole_time_constant_factor(integral_ratio, setpoint_weight=0.0, *,
                                 window=FIT_WINDOW_IN_TIME_CONSTANTS):
    """kappa(r, beta) = T' / T_VR such that the PI loop's equivalent lag is T_VR.

    The "equivalent" time constant of a loop is the least-squares fit of
    1 - exp(-t / T) to its step response over [0, window T]; the
    identification uses the same definition. This solves fit(T') = T_VR in
    normalized time (T_VR = 1) with a 1-D root finder. Examples (window 10):
    kappa(0.1, 0) = 0.0994 (I-P: the slow pole ~ r / T' dominates),
    kappa(0.1, 1) = 1.172 (P on the error: the zero makes the loop overshoot).
    """
    from scipy.optimize import brentq

    u = np.linspace(window / 4000.0, window, 4000)

    def equivalent_minus_one(kappa):
        fitted, _ = fit_first_order_time_constant(
            u, pi_step_response(u, kappa, integral_ratio, setpoint_weight), 1.0,
            initial_guess_s=1.0)
        return fitted - 1.0

    # The equivalent time constant grows with T' from about T' (fast pole
    # only) to T' / p_s T' (slow pole only), so the root lies in this bracket.
    return brentq(equivalent_minus_one, 0.3 * integral_ratio, 3.0, xtol=1e-12)


def design_pi_gains(joint_inertia, time_constants_s, integral_ratio, setpoint_weight=0.0):
    """PI velocity gains per joint, tau = Kv (beta q'_r - q') + Ki integral(q'_r - q').

    Kv = J / T', Ki = r Kv / T' (the integral corner Ki / Kv at r times the
    loop pole 1 / T'); closed-loop poles (1 +- sqrt(1 - 4 r)) / (2 T'), real
    for r <= 1/4; T' = kappa(r, beta) T_VR (``pi_pole_time_constant_factor``)
    so that the equivalent first-order time constant is T_VR. The load
    stiffness (torque per rad of steady deflection) is Ki = r J / (kappa T)^2:
    10.1 J / T^2 for (r, beta) = (0.1, 0), 0.073 J / T^2 for (0.1, 1).

    Returns (Ki as the PD's Kp in N m/rad, Kv as the PD's Kd in N m s/rad,
    T' in s), each shape (n,).
    """
    inertia = np.asarray(joint_inertia, dtype=float)
    pole_time_constant = pi_pole_time_constant_factor(integral_ratio, setpoint_weight) * \
        np.asarray(time_constants_s, dtype=float)
    kv = inertia / pole_time_constant
    return integral_ratio * kv / pole_time_constant, kv, pole_time_constant


def pi_closed_loop_poles(pole_time_constants_s, integral_ratio):
    """The two real negative closed-loop poles of each PI joint loop, 1/s, shape (n, 2)."""
    t = np.asarray(pole_time_constants_s, dtype=float)
    root = math.sqrt(max(0.0, 1.0 - 4.0 * integral_ratio))
    return np.stack([-(1.0 + root) / (2.0 * t), -(1.0 - root) / (2.0 * t)], axis=-1)


def fit_first_order_time_constant(t_s, velocity, step, *, initial_guess_s):
    """Least-squares fit of velocity(t) = step (1 - exp(-t / T)).

    Returns (T in s, RMS of the residual in the units of ``velocity``).
    """
    from scipy.optimize import least_squares

    t = np.asarray(t_s, dtype=float)
    v = np.asarray(velocity, dtype=float)

    def residual(x):
        return step * (1.0 - np.exp(-t / x[0])) - v

    upper = 10.0 * max(float(t[-1]), initial_guess_s)
    solution = least_squares(residual, x0=[initial_guess_s], bounds=([1e-6], [upper]),
                             x_scale=[initial_guess_s], xtol=1e-12, ftol=1e-12)
    rms = float(np.sqrt(np.mean(solution.fun ** 2)))
    return float(solution.x[0]), rms


# --------------------------------------------------------------------------
# Drake wiring


@dataclass
class ServoDesign:
    """What ConfigureArmServos set on the arm's actuators (actuator order = chain order)."""

    kind: str
    q0: np.ndarray
    joint_inertia_kg_m2: np.ndarray
    time_constants_s: np.ndarray
    # PD stiffness (PI kind: integral gain Ki), N m/rad.
    kp: np.ndarray
    # PD damping (PI kind: proportional velocity gain Kv), N m s/rad.
    kd: np.ndarray
    effort_limits_N_m: np.ndarray
    # PI kind: pole time constants T' = kappa(r) T_VR, s; None for the ideal kind.
    pi_pole_time_constants_s: np.ndarray = None


@dataclass
class VelocityControlledArm:
    """Handles of the velocity-controlled arm inside the integrator's builder."""

    # The "velocity_loop" Diagram.
    system: object
    # Its input port: q'_r, n rad/s, in the arm's velocity (chain) order.
    velocity_command: object
    # The plant's state output of the arm, [q; q'] (2n).
    state: object
    # The posture the reference states are offset from, rad.
    q0: np.ndarray
    kind: str


def _arm_actuators(plant, model_instance):
    """The instance's joint actuators in increasing JointActuatorIndex (also pre-finalize)."""
    from pydrake.multibody.tree import JointActuatorIndex

    actuators = [plant.get_joint_actuator(JointActuatorIndex(i)) for i in range(plant.num_actuators())]
    return [a for a in actuators if a.model_instance() == model_instance]


def _actuator_permutation(plant, model_instance, actuators):
    """P with (x in actuator order) = P (x in the instance's velocity order)."""
    n_v = plant.num_velocities(model_instance)
    joint_indices = plant.GetJointIndices(model_instance)
    # velocity_start() is plant-wide; the instance's velocities are contiguous
    # in joint order, so rank the joints' starts within the instance.
    starts = sorted(plant.get_joint(j).velocity_start() for j in joint_indices
                    if plant.get_joint(j).num_velocities() > 0)
    local = {start: i for i, start in enumerate(starts)}
    P = np.zeros((len(actuators), n_v))
    for row, actuator in enumerate(actuators):
        P[row, local[actuator.joint().velocity_start()]] = 1.0
    return P


def arm_joint_inertia(q0=None, *, model_path=None):
    """Diagonal of the arm's mass matrix at q0 (reflected rotor inertia included), kg m^2.

    Built on a scratch plant parsed from ``model_path`` (the project's YuMi
    model by default), because the integrator's plant is not finalized yet
    when the servo gains must be set.
    """
    from pydrake.multibody.plant import MultibodyPlant

    scratch = MultibodyPlant(time_step=0.0)
    instance = add_yumi_right_arm(scratch, model_path=model_path)
    scratch.Finalize()
    context = scratch.CreateDefaultContext()
    n = scratch.num_positions(instance)
    q = scratch.GetPositions(context, instance) if q0 is None else _as_vector(q0, name="q0", n=n)
    scratch.SetPositions(context, instance, q)
    mass_matrix = scratch.CalcMassMatrix(context)
    starts = [scratch.get_joint(j).velocity_start() for j in scratch.GetJointIndices(instance)
              if scratch.get_joint(j).num_velocities() > 0]
    return np.array([mass_matrix[s, s] for s in sorted(starts)])


def ConfigureArmServos(*, plant, model_instance, config, q0=None, model_path=None,
                       joint_inertia=None, field_prefix="velocity_loop"):
    """Sets the implicit PD gains (and effort limits) of the arm's actuators.

    Call BEFORE ``plant.Finalize()``. The gains come from the config kind:

    - ideal: Kp = J w^2, Kd = 2 J w with w = SERVO_BANDWIDTH_FACTOR / T_VR,i,
      unless ``servo_stiffness_N_m_per_rad`` / ``servo_damping_N_m_s_per_rad``
      are given; effort limits are lifted (+inf): the paper's model has no
      torque saturation.
    - PI: Kp = Ki = r J / T^2 (integral gain), Kd = Kv = J / T (proportional
      velocity gain); effort limits kept from the model file unless
      ``torque_limits`` is false (then lifted).

    J is the diagonal of the mass matrix at ``q0`` (default: the joints'
    default angles in ``plant``) of the model in ``model_path`` (default: the
    project's YuMi URDF), reflected rotor inertia included; pass
    ``joint_inertia`` (kg m^2, one per joint) for a robot of another model.

    Returns
    -------
    ServoDesign
    """
    if plant.is_finalized():
        raise ConfigError("ConfigureArmServos must be called before plant.Finalize()",
                          field="plant", value="finalized")
    if plant.time_step() <= 0.0:
        raise ConfigError("the joint PD servos need a discrete plant", field="plant.time_step",
                          value=plant.time_step(), allowed="> 0")
    actuators = _arm_actuators(plant, model_instance)
    n = len(actuators)
    time_constants = validate_velocity_loop_config(config, num_joints=n, field_prefix=field_prefix)
    if q0 is None:
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(model_instance)]
        q0 = np.concatenate([j.default_positions() for j in joints if j.num_positions() > 0])
    q0 = _as_vector(q0, name="q0", n=n)
    inertia = (arm_joint_inertia(q0, model_path=model_path) if joint_inertia is None
               else _as_vector(joint_inertia, name="joint_inertia", n=n))
    if inertia.shape != (n,):
        raise DimensionError(f"model {model_path} has {inertia.size} joints; the plant's arm has {n}")

    if isinstance(config, IdealVelocityLoop):
        kp, kd = design_ideal_servo_gains(inertia, time_constants)
        pole_time_constants = None
        if config.servo_stiffness_N_m_per_rad is not None:
            kp = np.asarray(config.servo_stiffness_N_m_per_rad, dtype=float)
        if config.servo_damping_N_m_s_per_rad is not None:
            kd = np.asarray(config.servo_damping_N_m_s_per_rad, dtype=float)
        lift_limits = True
    else:
        kp, kd, pole_time_constants = design_pi_gains(inertia, time_constants,
                                                      config.integral_ratio,
                                                      config.setpoint_weight)
        lift_limits = not config.torque_limits

    from pydrake.multibody.tree import PdControllerGains

    for actuator, p, d in zip(actuators, kp, kd):
        actuator.set_controller_gains(PdControllerGains(p=float(p), d=float(d)))
        if lift_limits:
            actuator.set_effort_limit(math.inf)
    return ServoDesign(kind=type(config).__name__, q0=q0.copy(), joint_inertia_kg_m2=inertia,
                       time_constants_s=time_constants, kp=np.array(kp), kd=np.array(kd),
                       pi_pole_time_constants_s=pole_time_constants,
                       effort_limits_N_m=np.array([a.effort_limit() for a in actuators]))


def AddVelocityControlledArm(*, builder, plant, model_instance, config, q0=None,
                             field_prefix="velocity_loop"):
    """Adds the "velocity_loop" Diagram and wires it to the plant's arm.

    Call AFTER ``plant.Finalize()`` (and after ConfigureArmServos before it).

    Structure (Drake C++ systems only; h = plant step; n = 7)::

        velocity_command (n) -> reference (discrete LinearSystem, step h)
            ideal: x = [q - q0; q'], next state of the ZOH lag T q'' + q' = u
            PI:    x = integral of u, output [x + h u; u]
        reference + [q0; 0] (ConstantVectorSource, Adder) -> desired_state
            -> plant.get_desired_state_input_port(model_instance)
        plant state -> InverseDynamics (gravity compensation) -> rows of the
            arm (MatrixGain) -> plant.get_actuation_input_port(model_instance)

    The reference outputs the state at the END of the current plant step
    (direct feedthrough from velocity_command), which the implicit PD reaches
    at that step: no one-step delay. This is free of algebraic loops because
    the discrete plant's outputs are sampled (``use_sampled_output_ports``,
    Drake's default), i.e. have no direct feedthrough.

    The reference states are deviations from ``q0`` (default: the plant's
    default positions of the instance), so a default context with the arm at
    q0 is at rest.

    Returns
    -------
    VelocityControlledArm
    """
    from pydrake.systems.controllers import InverseDynamics
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Adder, ConstantVectorSource, LinearSystem, MatrixGain

    if not plant.is_finalized():
        raise ConfigError("AddVelocityControlledArm needs a finalized plant", field="plant",
                          value="not finalized")
    actuators = _arm_actuators(plant, model_instance)
    n = len(actuators)
    time_constants = validate_velocity_loop_config(config, num_joints=n, field_prefix=field_prefix)
    missing = [a.name() for a in actuators if not a.has_controller()]
    if missing:
        raise ConfigError("actuators have no PD gains; call ConfigureArmServos before Finalize",
                          field="plant", value=missing)
    if plant.num_positions(model_instance) != n or plant.num_velocities(model_instance) != n:
        raise DimensionError(
            f"the arm instance has {plant.num_positions(model_instance)} positions and "
            f"{n} actuators; every joint must be a 1-DoF actuated joint")
    q0 = plant.GetDefaultPositions(model_instance) if q0 is None else q0
    q0 = _as_vector(q0, name="q0", n=n)
    h = plant.time_step()
    P = _actuator_permutation(plant, model_instance, actuators)

    if isinstance(config, IdealVelocityLoop):
        A, B = ideal_lag_discretization(P @ time_constants, h)
        C, D = A, B  # output the next state x[k+1] = A x[k] + B u[k]
        kind = "ideal"
    else:
        A, B, C, D = pi_reference_discretization(n, h, config.setpoint_weight)
        kind = "pi"
    loop = DiagramBuilder()
    reference = loop.AddNamedSystem("reference", LinearSystem(A, B @ P, C, D @ P, h))
    offset = loop.AddNamedSystem("reference_offset",
                                 ConstantVectorSource(np.concatenate([P @ q0, np.zeros(n)])))
    desired = loop.AddNamedSystem("desired_state", Adder(2, 2 * n))
    loop.Connect(reference.get_output_port(), desired.get_input_port(0))
    loop.Connect(offset.get_output_port(), desired.get_input_port(1))
    loop.ExportInput(reference.get_input_port(), "velocity_command")
    loop.ExportOutput(desired.get_output_port(), "desired_state")

    gravity = loop.AddNamedSystem(
        "gravity_compensation",
        InverseDynamics(plant=plant, mode=InverseDynamics.InverseDynamicsMode.kGravityCompensation))
    select = np.zeros((n, plant.num_velocities()))
    for row, actuator in enumerate(actuators):
        select[row, actuator.joint().velocity_start()] = 1.0
    rows = loop.AddNamedSystem("actuated_rows", MatrixGain(select))
    loop.Connect(gravity.get_output_port(), rows.get_input_port())
    loop.ExportInput(gravity.get_input_port_estimated_state(), "plant_state")
    loop.ExportOutput(rows.get_output_port(), "gravity_feedforward")

    diagram = loop.Build()
    # Unique name in the builder when several arms get a loop.
    name = "velocity_loop"
    if _has_system_named(builder, name):
        name = f"{plant.GetModelInstanceName(model_instance)}_velocity_loop"
    diagram.set_name(name)
    builder.AddSystem(diagram)
    builder.Connect(diagram.GetOutputPort("desired_state"),
                    plant.get_desired_state_input_port(model_instance))
    builder.Connect(diagram.GetOutputPort("gravity_feedforward"),
                    plant.get_actuation_input_port(model_instance))
    builder.Connect(plant.get_state_output_port(), diagram.GetInputPort("plant_state"))
    return VelocityControlledArm(system=diagram, velocity_command=diagram.GetInputPort("velocity_command"),
                                 state=plant.get_state_output_port(model_instance), q0=q0.copy(),
                                 kind=kind)


def _has_system_named(builder, name):
    return any(system.get_name() == name for system in builder.GetSystems())


# --------------------------------------------------------------------------
# A stand-alone rig: the arm, its loop, a logger


@dataclass
class ArmRig:
    """The arm with its velocity loop in a builder, before ``build()``.

    Tests and studies may add systems to ``builder`` (e.g. an applied force)
    before calling ``build()``.
    """

    builder: object
    plant: object
    instance: object
    arm: VelocityControlledArm
    servo: ServoDesign
    logger: object = None
    diagram: object = None

    def build(self):
        """Exports ``velocity_command`` and builds the diagram (once)."""
        if self.diagram is None:
            self.builder.ExportInput(self.arm.velocity_command, "velocity_command")
            self.diagram = self.builder.Build()
        return self.diagram

    def arm_context(self, root_context):
        return self.plant.GetMyContextFromRoot(root_context)


def make_arm_rig(*, config, q0=None, plant_config=None, log_state=True, model_path=None):
    """Builder with the plant, the arm at ``q0`` (default YUMI_HOME_Q), its
    velocity loop and (``log_state``) a VectorLogSink of the arm state at every
    plant step. Call ``rig.build()`` to get the Diagram."""
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput

    q0 = YUMI_HOME_Q if q0 is None else q0
    q0 = _as_vector(q0, name="q0", n=len(YUMI_JOINT_NAMES))
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(plant_config or default_plant_config(), builder)
    instance = add_yumi_right_arm(plant, model_path=model_path)
    servo = ConfigureArmServos(plant=plant, model_instance=instance, config=config, q0=q0,
                               model_path=model_path)
    plant.Finalize()
    plant.SetDefaultPositions(instance, q0)
    arm = AddVelocityControlledArm(builder=builder, plant=plant, model_instance=instance,
                                   config=config)
    logger = LogVectorOutput(arm.state, builder, publish_period=plant.time_step()) if log_state else None
    return ArmRig(builder=builder, plant=plant, instance=instance, arm=arm, servo=servo,
                  logger=logger)


# --------------------------------------------------------------------------
# Identification


@dataclass
class JointIdentification:
    """Fit of one joint's velocity step response."""

    joint: str
    design_time_constant_s: float
    fitted_time_constant_s: float
    rms_fit_error_rad_per_s: float
    step_rad_per_s: float

    @property
    def relative_deviation(self):
        """(fitted - design) / design."""
        return (self.fitted_time_constant_s - self.design_time_constant_s) / self.design_time_constant_s

    @property
    def relative_rms_fit_error(self):
        """RMS fit error / |step|."""
        return self.rms_fit_error_rad_per_s / abs(self.step_rad_per_s)


@dataclass
class IdentificationResult:
    """Per-joint equivalent time constants of a velocity loop."""

    kind: str
    time_step_s: float
    duration_s: list
    joints: list = field(default_factory=list)

    def to_dict(self):
        return {
            "kind": self.kind,
            "time_step_s": self.time_step_s,
            "joints": [{
                "joint": j.joint,
                "design_time_constant_s": j.design_time_constant_s,
                "fitted_time_constant_s": j.fitted_time_constant_s,
                "relative_deviation": j.relative_deviation,
                "rms_fit_error_rad_per_s": j.rms_fit_error_rad_per_s,
                "relative_rms_fit_error": j.relative_rms_fit_error,
                "step_rad_per_s": j.step_rad_per_s,
                "duration_s": d,
            } for j, d in zip(self.joints, self.duration_s)],
        }

    def to_table(self):
        return format_identification(self)


def format_identification(result):
    """Plain-text table of an IdentificationResult."""
    lines = [f"velocity loop {result.kind}, plant step {result.time_step_s * 1e3:g} ms",
             f"{'joint':<16}{'T design ms':>12}{'T fit ms':>10}{'dev %':>8}"
             f"{'RMS rad/s':>12}{'RMS/step %':>12}{'window s':>10}"]
    for j, d in zip(result.joints, result.duration_s):
        lines.append(f"{j.joint:<16}{j.design_time_constant_s * 1e3:>12.2f}"
                     f"{j.fitted_time_constant_s * 1e3:>10.2f}{j.relative_deviation * 100:>8.2f}"
                     f"{j.rms_fit_error_rad_per_s:>12.2e}{j.relative_rms_fit_error * 100:>12.3f}"
                     f"{d:>10.3f}")
    return "\n".join(lines)


def identify_velocity_loop(*, config=None, q0=YUMI_HOME_Q, step_rad_per_s=0.2, duration_s=None,
                           joints=None, plant_config=None):
    """Identifies each joint's equivalent T_VR,i from a simulated velocity step.

    For each joint i (all by default; ``joints`` = names or indices), starting
    at rest at ``q0``, commands q'_r,i = ``step_rad_per_s`` from t = 0 (the
    other joints zero), records the plant's joint velocity at every plant
    step over ``duration_s`` (default 10 T_VR,i), and fits
    q'_i(t) = step (1 - exp(-t / T)) by least squares.

    Returns
    -------
    IdentificationResult
    """
    from pydrake.systems.analysis import Simulator

    config = PiVelocityLoop() if config is None else config
    if not math.isfinite(step_rad_per_s) or step_rad_per_s == 0.0:
        raise ConfigError("expected a finite non-zero step", field="step_rad_per_s",
                          value=step_rad_per_s)
    rig = make_arm_rig(config=config, q0=q0, plant_config=plant_config)
    diagram = rig.build()
    n = len(YUMI_JOINT_NAMES)
    time_constants = rig.servo.time_constants_s
    indices = _joint_indices(joints, n)
    h = rig.plant.time_step()
    result = IdentificationResult(kind=type(config).__name__, time_step_s=h, duration_s=[])
    for i in indices:
        window = (FIT_WINDOW_IN_TIME_CONSTANTS * time_constants[i] if duration_s is None
                  else float(duration_s))
        if not math.isfinite(window) or window < 5 * h:
            raise ConfigError("expected a duration of at least 5 plant steps", field="duration_s",
                              value=duration_s)
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        command = np.zeros(n)
        command[i] = step_rad_per_s
        diagram.GetInputPort("velocity_command").FixValue(context, command)
        simulator.Initialize()
        simulator.AdvanceTo(window + 0.5 * h)
        log = rig.logger.FindLog(context)
        t = log.sample_times()
        v = log.data()[n + i]
        keep = t > 0.5 * h
        fitted, rms = fit_first_order_time_constant(t[keep], v[keep], step_rad_per_s,
                                                    initial_guess_s=time_constants[i])
        result.joints.append(JointIdentification(
            joint=YUMI_JOINT_NAMES[i], design_time_constant_s=float(time_constants[i]),
            fitted_time_constant_s=fitted, rms_fit_error_rad_per_s=rms,
            step_rad_per_s=float(step_rad_per_s)))
        result.duration_s.append(window)
    return result


def _joint_indices(joints, n):
    if joints is None:
        return list(range(n))
    out = []
    for joint in joints:
        if isinstance(joint, str):
            if joint not in YUMI_JOINT_NAMES:
                raise ConfigError("unknown joint", field="joints", value=joint,
                                  allowed=list(YUMI_JOINT_NAMES))
            out.append(YUMI_JOINT_NAMES.index(joint))
        elif isinstance(joint, (int, np.integer)) and 0 <= joint < n:
            out.append(int(joint))
        else:
            raise ConfigError(f"expected a joint name or an index in [0, {n})", field="joints",
                              value=joint)
    return out


# --------------------------------------------------------------------------
# Free-motion timing


#: Free-motion command: q'_r,i = A_i sin(w_i t), starting smoothly from rest.
FREE_MOTION_AMPLITUDES_RAD_PER_S = np.array([0.2, 0.2, 0.25, 0.2, 0.3, 0.3, 0.3])
FREE_MOTION_FREQUENCIES_HZ = np.array([0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55])


def _lag_response_to_sine(t, amplitude, omega, time_constant):
    """Exact solution of T v' + v = A sin(w t), v(0) = 0."""
    wt = omega * time_constant
    return amplitude / (1.0 + wt ** 2) * (np.sin(omega * t) - wt * np.cos(omega * t)
                                          + wt * np.exp(-t / time_constant))


def simulate_free_motion(*, config, duration_s=10.0, q0=None, plant_config=None):
    """Runs the arm alone under a smooth sinusoidal joint-velocity command.

    q'_r,i(t) = A_i sin(2 pi f_i t) (``FREE_MOTION_*``; joint excursions
    below 2 A_i / (2 pi f_i) <= 0.26 rad, inside the limits from YUMI_HOME_Q),
    from a Drake C++ ``Sine`` source, at the plant step. No logger: only the
    simulation is timed.

    Returns
    -------
    dict
        ``realtime_rate`` (simulated / wall time), ``sim_time_s``,
        ``wall_time_s``, ``time_step_s``, ``kind``,
        ``final_velocity_error_vs_lag_rad_per_s`` (max over joints, at the end,
        of |q' - q'_lag|, q'_lag the exact response of eq. (6) to the command) and ``final_joint_excursion_rad`` (max |q - q0| at the end).
    """
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.primitives import Sine

    if not math.isfinite(duration_s) or duration_s <= 0.0:
        raise ConfigError("expected a duration > 0", field="duration_s", value=duration_s)
    rig = make_arm_rig(config=config, q0=q0, plant_config=plant_config, log_state=False)
    omega = 2.0 * np.pi * FREE_MOTION_FREQUENCIES_HZ
    source = rig.builder.AddNamedSystem(
        "free_motion_command", Sine(FREE_MOTION_AMPLITUDES_RAD_PER_S, omega, np.zeros(7)))
    rig.builder.Connect(source.get_output_port(0), rig.arm.velocity_command)
    diagram = rig.builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    start = time.perf_counter()
    try:
        simulator.AdvanceTo(duration_s)
    except RuntimeError as exc:
        raise SimulationError(f"free-motion simulation failed: {exc}",
                              time_s=simulator.get_context().get_time()) from exc
    wall = time.perf_counter() - start
    plant_context = rig.plant.GetMyContextFromRoot(simulator.get_context())
    q = rig.plant.GetPositions(plant_context, rig.instance)
    v = rig.plant.GetVelocities(plant_context, rig.instance)
    lag = _lag_response_to_sine(duration_s, FREE_MOTION_AMPLITUDES_RAD_PER_S, omega,
                                rig.servo.time_constants_s)
    return {
        "kind": type(config).__name__,
        "sim_time_s": float(duration_s),
        "wall_time_s": wall,
        "realtime_rate": duration_s / wall,
        "time_step_s": rig.plant.time_step(),
        "final_velocity_error_vs_lag_rad_per_s": float(np.max(np.abs(v - lag))),
        "final_joint_excursion_rad": float(np.max(np.abs(q - rig.arm.q0))),
    }


# PROVISIONAL: replaced by the velocity-loop package split.
def joint_inertia_diagonal(plant, context, model_instance):
    M = plant.CalcMassMatrix(context)
    starts = sorted(plant.get_joint(j).velocity_start() for j in plant.GetJointIndices(model_instance)
                    if plant.get_joint(j).num_velocities() == 1)
    return np.array([M[i, i] for i in starts])


def set_consistent_arm_state(*, plant, model_instance, velocity_loop, root_context, q, v, q0):
    from hybrid_systems.errors import DimensionError
    n = plant.num_positions(model_instance)
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    plant.SetPositions(plant_context, model_instance, q)
    plant.SetVelocities(plant_context, model_instance, v)
    lag = velocity_loop.GetSubsystemByName("reference")
    P = _actuator_permutation(plant, model_instance, _arm_actuators(plant, model_instance))
    lag_context = lag.GetMyMutableContextFromRoot(root_context)
    size = lag_context.get_discrete_state(0).size()
    q0 = np.asarray(q0, dtype=float)
    if size == 2 * n:
        lag_context.SetDiscreteState(0, np.concatenate([P @ (q - q0), P @ v]))
    elif size == n:
        lag_context.SetDiscreteState(0, P @ (q - q0))
    else:
        raise DimensionError(f"unexpected velocity-loop state size {size} for {n} joints")
