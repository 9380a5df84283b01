"""Pure design functions of the velocity loop of eq. (6): T_VR q'' + q' = q'_r.

No Drake calls here: config validation, the lag's discretization at the plant
step, the ideal kind's stiff servo gains, the PI kind's gains and its
continuous step response, and the least-squares fit of a first-order lag
that defines a loop's "equivalent" time constant (docs/velocity_loop.md).
The Drake wiring is in :mod:`hybrid_systems.velocity_loop.systems`.
"""

import math

import numpy as np

from hybrid_systems.errors import ConfigError, DimensionError

__all__ = [
    "SERVO_BANDWIDTH_FACTOR",
    "SERVO_DAMPING_RATIO",
    "FIT_WINDOW_IN_TIME_CONSTANTS",
    "validate_velocity_loop_config",
    "check_ideal_loop_fields",
    "check_pi_loop_fields",
    "ideal_lag_discretization",
    "pi_reference_discretization",
    "design_ideal_servo_gains",
    "design_pi_gains",
    "pi_closed_loop_poles",
    "pi_pole_time_constant_factor",
    "pi_step_response",
    "fit_first_order_time_constant",
]

#: Default bandwidth of the ideal kind's joint servo, in units of 1/T_VR,i:
#: omega_s,i = SERVO_BANDWIDTH_FACTOR / T_VR,i (3333 rad/s for 30 ms). Chosen
#: so that the servo's velocity error while it accelerates the joint along the
#: lag, J a / (Kp h + Kd), stays near 0.2 % of a step (docs/velocity_loop.md).
SERVO_BANDWIDTH_FACTOR = 100.0

#: Damping ratio of the ideal kind's joint servo (critically damped).
SERVO_DAMPING_RATIO = 1.0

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
    """Checks the field every velocity-loop kind has, ``time_constants_s``; raises
    ConfigError naming the bad field. The kind's own fields are its kind's
    ``check_config`` (``check_ideal_loop_fields``, ``check_pi_loop_fields``).

    Parameters
    ----------
    config : a velocity-loop config (IdealVelocityLoop, PiVelocityLoop, ...)
    num_joints : int
        Number of actuated joints of the arm (the lists' required length).
    field_prefix : str
        Dotted path of ``config`` in the scenario, used in the messages.

    Returns
    -------
    numpy.ndarray
        The time constants T_VR,i, s, shape (num_joints,).
    """
    return _check_joint_list(config.time_constants_s, n=num_joints,
                             field_name=f"{field_prefix}.time_constants_s")


def check_ideal_loop_fields(config, *, num_joints, field_prefix="velocity_loop"):
    """The IdealVelocityLoop's own fields: the servo gains, None or n values > 0."""
    for name in ("servo_stiffness_N_m_per_rad", "servo_damping_N_m_s_per_rad"):
        _check_joint_list(getattr(config, name), n=num_joints, allow_none=True,
                          field_name=f"{field_prefix}.{name}")


def check_pi_loop_fields(config, *, field_prefix="velocity_loop"):
    """The PiVelocityLoop's own fields: r in (0, 0.25], beta in [0, 1], torque_limits."""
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
    u = np.linspace(window / 4000.0, window, 4000)

    def equivalent_minus_one(kappa):
        fitted, _ = fit_first_order_time_constant(
            u, pi_step_response(u, kappa, integral_ratio, setpoint_weight), 1.0,
            initial_guess_s=1.0)
        return fitted - 1.0

    # The equivalent time constant grows with T' from about T' (fast pole
    # only) to T' / p_s T' (slow pole only), so the root lies in this bracket.
    return _optimize().brentq(equivalent_minus_one, 0.3 * integral_ratio, 3.0, xtol=1e-12)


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


def _optimize():
    """scipy.optimize (the PI design's root finder, the step-response fit)."""
    # lazy: scipy.optimize takes ~0.4 s to import; validate loads this module and needs none of it
    from scipy import optimize
    return optimize


def fit_first_order_time_constant(t_s, velocity, step, *, initial_guess_s):
    """Least-squares fit of velocity(t) = step (1 - exp(-t / T)).

    Returns (T in s, RMS of the residual in the units of ``velocity``).
    """
    t = np.asarray(t_s, dtype=float)
    v = np.asarray(velocity, dtype=float)

    def residual(x):
        return step * (1.0 - np.exp(-t / x[0])) - v

    upper = 10.0 * max(float(t[-1]), initial_guess_s)
    solution = _optimize().least_squares(residual, x0=[initial_guess_s], bounds=([1e-6], [upper]),
                             x_scale=[initial_guess_s], xtol=1e-12, ftol=1e-12)
    rms = float(np.sqrt(np.mean(solution.fun ** 2)))
    return float(solution.x[0]), rms
