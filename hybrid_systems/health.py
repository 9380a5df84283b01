"""Every run judges its own physics: health checks on the logged signals.

The runner advances in 0.05 s chunks; after each chunk :class:`HealthMonitor`
reads the samples logged so far (only the new ones are processed), and a
violated check stops the run with :class:`HealthCheckFailed` (a
``SimulationError``), so the run ends ``status: failed`` with a reason naming
the check, keeping everything written so far. ``metrics.json`` records every
check as ``health: {name: {value, limit, passed}}``. Limits and reasons:
docs/health.md. The checks themselves are pure NumPy functions of arrays
(``check_*``), usable on a signals.csv after the fact.

Checks
------
finite_signals
    NaN or Inf in any logged column.
velocity_tracking
    Measured joint velocity against eq. (6), T_VR q'' + q' = q'_r, integrated
    exactly from the logged command (the command reaches the velocity loop one
    plant step after the controller's sample); bound = margin x (the loop's
    own deviation from eq. (6) after the command's recent steps) + floor.
penetration
    How far the TCP is inside the environment beyond what its contact force
    explains statically, against a fraction of the environment's travel.
contact_force_limit
    |contact force| against k_env x (the arm's reach) + c_env x (max TCP speed).
tcp_speed
    TCP speed (finite differences of the logged posture) against the arm's
    maximum TCP speed.
adhesion
    The contact force pulling the tool into the environment.
environment_passivity
    The work the tool has done on the environment, W(t) = integral F . dp,
    must stay >= 0 (a passive environment never returns more energy than it
    received); an unstable explicit coupling feeds energy into the tool.
"""

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from hybrid_systems.config import HealthConfig
from hybrid_systems.errors import SimulationError
from hybrid_systems.parts import kind_of
from hybrid_systems.robots import robot_joint_inertia
from pydrake.multibody.tree import JacobianWrtVariable

__all__ = [
    "HealthConfig",
    "validate_health_config",
    "CheckResult",
    "HealthCheckFailed",
    "environment_geometry",
    "HealthMonitor",
    "health_config_for",
    "check_finite",
    "predict_lag_velocity",
    "velocity_tracking_bound",
    "unresolved_command_bound",
    "check_velocity_tracking",
    "static_depth_m",
    "check_penetration",
    "check_clearance_penetration",
    "check_contact_force_limit",
    "check_tcp_speed",
    "check_adhesion",
    "environment_work_J",
    "check_passivity",
    "CHECK_NAMES",
]

#: Every check, in the order they are reported.
CHECK_NAMES = ("finite_signals", "velocity_tracking", "penetration", "contact_force_limit",
               "tcp_speed", "adhesion", "environment_passivity", "clearance_penetration")


def validate_health_config(config, *, field_prefix="health"):
    """Problems of a HealthConfig as (dotted path, message) pairs (empty: valid)."""
    problems = []
    for name, value in asdict(config).items():
        path = f"{field_prefix}.{name}"
        if isinstance(value, bool):
            continue
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
            problems.append((path, f"must be a finite number >= 0 (got {value!r})"))
    if config.velocity_tracking_margin < 1.0:
        problems.append((f"{field_prefix}.velocity_tracking_margin",
                         f"must be >= 1 (got {config.velocity_tracking_margin!r})"))
    for name in ("max_tcp_speed_m_per_s", "default_travel_m"):
        if getattr(config, name) == 0:
            problems.append((f"{field_prefix}.{name}", "must be > 0"))
    return problems


@dataclass
class CheckResult:
    """One check's verdict: the worst value seen, its limit, pass or fail."""

    name: str
    value: float
    limit: float
    passed: bool
    # Where and what (time, joint, ...), for the reason.
    detail: str = ""

    def to_dict(self):
        clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                 for k, v in asdict(self).items() if k != "name"}
        return clean

    def describe(self):
        return (f"{self.name}: {self.value:.6g} > limit {self.limit:.6g}"
                + (f" ({self.detail})" if self.detail else ""))


class HealthCheckFailed(SimulationError):
    """A health check failed during a run; ``results`` lists the failed checks."""

    def __init__(self, results, *, time_s=None):
        self.results = list(results)
        super().__init__("health check failed: " + "; ".join(r.describe() for r in self.results),
                         time_s=time_s)


# --------------------------------------------------------------------------
# Pure checks on arrays


def check_finite(columns):
    """``columns``: {name: array}. Fails on any NaN/Inf; value = their count."""
    bad = {name: int(np.count_nonzero(~np.isfinite(np.asarray(v, float))))
           for name, v in columns.items()}
    count = sum(bad.values())
    names = [n for n, c in bad.items() if c]
    return CheckResult("finite_signals", float(count), 0.0, count == 0,
                       f"non-finite in {names[:5]}" if names else "")


def predict_lag_velocity(time_s, command, initial_velocity, time_constants_s, plant_step_s,
                         *, state=None):
    """q'(t) of eq. (6) at the log samples, from the logged command.

    The controller's command is held between its samples and logged (every
    sample shows the value held BEFORE that instant's update); the velocity
    loop reads it one plant step later (both update at the sample instant
    from the same context). Over the log interval [t_j, t_{j+1}) of N plant
    steps the lag therefore sees ``command[j]`` for one step and
    ``command[j+1]`` for N - 1, integrated exactly (zero-order hold):
    ``v <- a v + (1 - a) u``, ``a = exp(-dt / T)``.

    ``state`` continues a previous call (the last predicted velocity);
    returns the predictions, shape (len(time_s), n), the first row being
    ``initial_velocity`` (or ``state``).
    """
    t = np.asarray(time_s, float)
    u = np.asarray(command, float)
    T = np.asarray(time_constants_s, float)
    v = np.empty_like(u)
    v[0] = initial_velocity if state is None else state
    h = float(plant_step_s)
    a1 = np.exp(-h / T)
    for j in range(t.size - 1):
        dt = t[j + 1] - t[j]
        rest = max(dt - h, 0.0)
        x = a1 * v[j] + (1.0 - a1) * u[j] if dt >= h - 1e-12 else v[j]
        a = np.exp(-rest / T)
        v[j + 1] = a * x + (1.0 - a) * u[j + 1]
    return v


def load_envelope(joint_inertia, servo_stiffness, servo_damping):
    """Envelope of a joint's velocity response to a unit load-torque step, (rad/s)/(N m).

    Under the plant's PD (stiffness K, damping B; for the PI loop K = Ki,
    B = Kv) a joint of inertia J answers a load torque step with the velocity
    v(t) = g(t), g the impulse response of 1 / (J s^2 + B s + K):
    (exp(p1 t) - exp(p2 t)) / (J (p1 - p2)) for distinct roots p1,2 of
    J s^2 + B s + K, t exp(p t) / J for a double root (and the damped sine
    for complex roots). Made monotone (as ``parts.velocity_loops.pi``'s envelope). The
    ideal loop's stiff servo gives about 1 / (J omega_s e), the PI loop's
    about T' / J: a contact load is rejected there only by the integral action.
    Returns a function of tau (s) -> envelope, shape tau.shape + (n,).
    """
    J = np.asarray(joint_inertia, float)
    K = np.asarray(servo_stiffness, float)
    B = np.asarray(servo_damping, float)
    # Time grid per joint, normalized by its slowest time scale.
    disc = B * B - 4.0 * J * K
    roots = np.stack([(-B + np.sqrt(disc + 0j)) / (2 * J), (-B - np.sqrt(disc + 0j)) / (2 * J)])
    slow = np.min(np.abs(roots.real), axis=0)
    span = 40.0 / slow
    grids, envs = [], []
    for i in range(J.size):
        t = np.linspace(0.0, span[i], 8001)
        p1, p2 = roots[0, i], roots[1, i]
        if abs(p1 - p2) < 1e-9 * abs(p1):
            g = t * np.exp(p1.real * t) / J[i]
        else:
            g = ((np.exp(p1 * t) - np.exp(p2 * t)) / (J[i] * (p1 - p2))).real
        grids.append(t)
        envs.append(np.maximum.accumulate(np.abs(g)[::-1])[::-1])

    def envelope(tau):
        tau = np.maximum(np.asarray(tau, float), 0.0)
        return np.stack([np.interp(tau, grids[i], envs[i], right=0.0) for i in range(J.size)],
                        axis=-1)
    return envelope


def velocity_tracking_bound(time_s, step_times_s, step_sizes, envelope, *, margin, floor):
    """Bound on |q' - q'_eq6| at the samples, shape (len(time_s), n).

    A linear loop's deviation from eq. (6) is the sum over the command's
    steps du_k (at t_k) of du_k delta(t - t_k), so |e(t)| <= sum_k |du_k|
    env(t - t_k); times ``margin``, plus ``floor``.
    """
    t = np.asarray(time_s, float)
    sizes = np.abs(np.asarray(step_sizes, float))
    if sizes.size == 0:
        return np.full((t.size, 1), floor)
    tau = t[:, None] - np.asarray(step_times_s, float)[None, :]      # (samples, steps)
    weights = envelope(tau) * (tau >= 0.0)[..., None]                # (samples, steps, n)
    total = np.einsum("skn,kn->sn", weights, sizes)
    return margin * total + floor


def unresolved_command_bound(time_s, command, time_constants_s, *, state=None):
    """Extra bound when the controller samples faster than the log.

    Between two log samples the command then takes values the log does not
    show. If it moves monotonically from u_j to u_{j+1} (a sampled smooth
    signal), the lag's velocity at t_{j+1} differs from the prediction with
    u_{j+1} held by at most (1 - a) |u_{j+1} - u_j|, a = exp(-dt / T), and
    that error decays like the lag: r_{j+1} = a r_j + (1 - a) |u_{j+1} - u_j|.
    Returns r at the samples (first row ``state`` or 0).
    """
    t = np.asarray(time_s, float)
    u = np.asarray(command, float)
    T = np.asarray(time_constants_s, float)
    r = np.zeros_like(u)
    if state is not None:
        r[0] = state
    for j in range(t.size - 1):
        a = np.exp(-(t[j + 1] - t[j]) / T)
        r[j + 1] = a * r[j] + (1.0 - a) * np.abs(u[j + 1] - u[j])
    return r


def check_velocity_tracking(time_s, velocity, predicted, bound):
    """Fails where |velocity - predicted| > bound; value/limit at the worst ratio."""
    err = np.abs(np.asarray(velocity, float) - np.asarray(predicted, float))
    if err.size == 0:
        return CheckResult("velocity_tracking", 0.0, 0.0, True)
    ratio = err / bound
    k, i = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    return CheckResult("velocity_tracking", float(err[k, i]), float(bound[k, i]),
                       bool(ratio[k, i] <= 1.0),
                       f"joint {i} at t = {float(np.asarray(time_s)[k]):.3f} s, rad/s")


def static_depth_m(pushing_force_N, *, contact_stiffness_N_per_m, spring_stiffness_N_per_m=None,
                   travel_m=None):
    """Depth of the TCP below the rest surface that a static force F explains.

    Contact alone (a wall): F / k_c. Contact in series with a guided spring
    K_e that stops after ``travel``: F / k_c + min(F / K_e, travel).
    """
    f = np.maximum(np.asarray(pushing_force_N, float), 0.0)
    depth = f / contact_stiffness_N_per_m
    if spring_stiffness_N_per_m:
        spring = f / spring_stiffness_N_per_m
        depth = depth + (np.minimum(spring, travel_m) if travel_m else spring)
    return depth


def check_penetration(time_s, depth_m, explained_depth_m, allowance_m):
    """Fails where depth - explained depth > allowance (the tool is inside the
    environment further than its force says: it went through)."""
    excess = np.asarray(depth_m, float) - np.asarray(explained_depth_m, float)
    if excess.size == 0:
        return CheckResult("penetration", 0.0, allowance_m, True)
    k = int(np.argmax(excess))
    return CheckResult("penetration", float(max(excess[k], 0.0)), float(allowance_m),
                       bool(excess[k] <= allowance_m),
                       f"m beyond the static depth, at t = {float(np.asarray(time_s)[k]):.3f} s")


def check_clearance_penetration(time_s, wall_depth_m, limit_m):
    """Fails where the peg is deeper inside a bore wall than ``limit_m`` (a
    fraction of the clearance): the simulated clearance no longer exists. NaN
    samples (hydroelastic contact: no depth) are skipped."""
    depth = np.asarray(wall_depth_m, float)
    known = np.isfinite(depth)
    if not np.any(known):
        return CheckResult("clearance_penetration", 0.0, float(limit_m), True,
                           "m into a bore wall (no point contact measured)")
    k = int(np.nanargmax(np.where(known, depth, -np.inf)))
    return CheckResult("clearance_penetration", float(depth[k]), float(limit_m),
                       bool(depth[k] <= limit_m),
                       f"m into a bore wall, at t = {float(np.asarray(time_s)[k]):.3f} s")


def check_contact_force_limit(time_s, force_W, limit_N):
    """Fails where |F| exceeds ``limit_N``."""
    mag = np.linalg.norm(np.asarray(force_W, float).reshape(-1, 3), axis=1)
    if mag.size == 0:
        return CheckResult("contact_force_limit", 0.0, limit_N, True)
    k = int(np.argmax(mag))
    return CheckResult("contact_force_limit", float(mag[k]), float(limit_N),
                       bool(mag[k] <= limit_N), f"N at t = {float(np.asarray(time_s)[k]):.3f} s")


def check_tcp_speed(time_s, tcp_position_m, limit_m_per_s):
    """Fails where |dp/dt| (finite differences of the samples) exceeds the limit."""
    t = np.asarray(time_s, float)
    p = np.asarray(tcp_position_m, float).reshape(-1, 3)
    if t.size < 2:
        return CheckResult("tcp_speed", 0.0, limit_m_per_s, True)
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
    k = int(np.argmax(speed))
    return CheckResult("tcp_speed", float(speed[k]), float(limit_m_per_s),
                       bool(speed[k] <= limit_m_per_s), f"m/s at t = {t[k + 1]:.3f} s")


def check_adhesion(time_s, force_W, into_W, tolerance_N):
    """Fails where the tool-on-environment force points out of the environment
    (it pulls the tool in) by more than ``tolerance_N``."""
    pull = -np.asarray(force_W, float).reshape(-1, 3) @ np.asarray(into_W, float)
    if pull.size == 0:
        return CheckResult("adhesion", 0.0, tolerance_N, True)
    k = int(np.argmax(pull))
    return CheckResult("adhesion", float(max(pull[k], 0.0)), float(tolerance_N),
                       bool(pull[k] <= tolerance_N),
                       f"N pulling at t = {float(np.asarray(time_s)[k]):.3f} s")


def environment_work_J(force_W, tcp_position_m, initial_work_J=0.0):
    """W_k = work done by the tool on the environment up to sample k (trapezoid
    over the logged path), J. ``force_W`` is the force the tool exerts."""
    F = np.asarray(force_W, float).reshape(-1, 3)
    p = np.asarray(tcp_position_m, float).reshape(-1, 3)
    if F.shape[0] < 2:
        return np.full(F.shape[0], float(initial_work_J))
    dW = 0.5 * np.sum((F[1:] + F[:-1]) * np.diff(p, axis=0), axis=1)
    return initial_work_J + np.concatenate([[0.0], np.cumsum(dW)])


def work_quadrature_error_J(force_W, tcp_position_m, initial_error_J=0.0):
    """Bound on the trapezoid's error in :func:`environment_work_J`, J (cumulative).

    On each logged step the true work lies between the left and the right
    sums (force held at either end), which differ by dF . dp; the trapezoid
    is their mean, so it is off by at most |dF . dp| / 2. An impact of a few
    milliseconds between two 4 ms samples makes this the dominant term, which
    a relative tolerance alone does not cover.
    """
    F = np.asarray(force_W, float).reshape(-1, 3)
    p = np.asarray(tcp_position_m, float).reshape(-1, 3)
    if F.shape[0] < 2:
        return np.full(F.shape[0], float(initial_error_J))
    e = 0.5 * np.abs(np.sum(np.diff(F, axis=0) * np.diff(p, axis=0), axis=1))
    return initial_error_J + np.concatenate([[0.0], np.cumsum(e)])


def check_passivity(time_s, work_J, *, tolerance_J, relative_tolerance, prior_max_J=0.0,
                    quadrature_error_J=None):
    """Fails where W(t) < -(tolerance + relative x max W so far + the quadrature
    error bound so far); ``prior_max_J`` is the largest W before the first
    sample (a continued check)."""
    W = np.asarray(work_J, float)
    if W.size == 0:
        return CheckResult("environment_passivity", 0.0, tolerance_J, True)
    allowed = tolerance_J + relative_tolerance * np.maximum(
        prior_max_J, np.maximum.accumulate(np.maximum(W, 0.0)))
    if quadrature_error_J is not None:
        allowed = allowed + np.asarray(quadrature_error_J, float)
    margin = -W - allowed
    k = int(np.argmax(margin))
    return CheckResult("environment_passivity", float(max(-W[k], 0.0)), float(allowed[k]),
                       bool(margin[k] <= 0.0),
                       f"J returned by the environment at t = {float(np.asarray(time_s)[k]):.3f} s")


# --------------------------------------------------------------------------
# The environment as the checks see it


def environment_geometry(station, *, scenario_dir=None, default_travel_m=0.03):
    """The geometry of the station's environment (its kind's ``health_geometry``);
    None when the contact checks do not apply (free motion, the peg-in-hole)."""
    env = station.scenario.environment
    return kind_of(env).health_geometry(env, station, scenario_dir=scenario_dir,
                                        default_travel_m=default_travel_m)


def arm_reach_m(plant, context, model_instance, tcp_frame):
    """Upper bound of the arm's reach: the length of its kinematic chain, the
    sum of the distances between successive joint frames and on to the TCP."""
    points = []
    for index in plant.GetJointIndices(model_instance):
        joint = plant.get_joint(index)
        if joint.num_velocities() > 0:
            points.append(joint.frame_on_child().CalcPoseInWorld(context).translation())
    points.append(tcp_frame.CalcPoseInWorld(context).translation())
    points = np.asarray(points)
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


# --------------------------------------------------------------------------
# The in-run monitor


def health_config_for(scenario):
    """The scenario's HealthConfig (its ``health`` field; the defaults for an
    object without one)."""
    config = getattr(scenario, "health", None)
    return config if isinstance(config, HealthConfig) else HealthConfig()


class HealthMonitor:
    """Runs the checks on a station's log as the simulation advances.

    ``update(context)`` after each chunk processes the samples logged since
    the last call and raises :class:`HealthCheckFailed` when a check fails
    (``config.stop_on_violation``); ``results()`` is the record for
    metrics.json. Column names are the station's (``q_i``, ``qdot_i``,
    ``qdot_cmd_i``, ``contact_force_<axis>_N``).
    """

    def __init__(self, station, *, config=None, scenario_dir=None):
        self.config = config or health_config_for(station.scenario)
        self.station = station
        scenario = station.scenario
        sink, names = station.loggers["signals"]
        self._sink = sink
        self._names = list(names)
        self._index = {name: i for i, name in enumerate(self._names)}
        plant, instance = station.plant, station.robot_instance
        self._plant, self._instance = plant, instance
        self._n = plant.num_positions(instance)
        self._plant_context = plant.CreateDefaultContext()
        self._tcp = plant.GetFrameByName(scenario.controller.tcp_frame, instance)
        self._h = float(scenario.plant.time_step)
        loop = scenario.velocity_loop
        self._T = np.asarray(loop.time_constants_s, float)
        q0 = np.asarray(scenario.initial_joint_positions_rad, float)
        inertia = robot_joint_inertia(scenario, q0)
        loop_kind = kind_of(loop)
        self._envelope = loop_kind.tracking_envelope(loop, joint_inertia=inertia,
                                                     plant_step_s=self._h)
        self._load_envelope = load_envelope(inertia, *loop_kind.servo_gains(loop, inertia))
        self._arm_velocities = sorted(
            plant.get_joint(j).velocity_start() for j in plant.GetJointIndices(instance)
            if plant.get_joint(j).num_velocities() == 1)
        self._load_t, self._load_dtau = [], []
        self._tau_last = None
        # Drake's own (implicit SAP) contact is passive by construction: there
        # an energy "returned" can only be the 4 ms log's quadrature error, so
        # the check allows its bound. An FMU's explicit coupling can inject
        # energy: there the check stays strict (its reason to exist).
        self._allow_quadrature_error = kind_of(scenario.environment).passive_by_construction
        self.geometry = environment_geometry(
            station, scenario_dir=scenario_dir, default_travel_m=self.config.default_travel_m)
        plant.SetPositions(self._plant_context, instance,
                           np.asarray(scenario.initial_joint_positions_rad, float))
        self.reach_m = arm_reach_m(plant, self._plant_context, instance, self._tcp)
        # The log resolves the command when the controller's period is a
        # multiple of the logging period (docs/health.md).
        log_period = float(scenario.logging.period_s)
        ratio = float(scenario.controller.period_s) / log_period
        self._command_resolved = ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) < 1e-6
        self._r = None
        self._contact_cols = [self._index.get(f"contact_force_{a}_N") for a in "xyz"]
        self._has_contact = all(c is not None for c in self._contact_cols)
        # Running state.
        self._done = 0            # samples processed
        self._v_hat = None        # last predicted velocity
        self._u_last = None
        self._v_last = None
        self._steps_t, self._steps_du = [], []
        self._p_last = None
        self._F_last = None
        self._W_last = 0.0
        self._W_max = 0.0
        self._W_err = 0.0
        self._t_last = None
        self._worst = {}
        # Wall-clock time spent in the checks, s.
        self.wall_time_s = 0.0

    # limits derived from the environment and the arm
    def contact_force_limit_N(self):
        g = self.geometry
        if g is None:
            return math.inf
        return (g.contact_stiffness_N_per_m * self.reach_m
                + g.contact_damping_N_s_per_m * self.config.max_tcp_speed_m_per_s)

    def _keep(self, result):
        """Keeps the worst result of each check (failed beats passed, then the
        larger value/limit ratio)."""
        old = self._worst.get(result.name)

        def score(r):
            ratio = r.value / r.limit if r.limit > 0 else (math.inf if r.value > 0 else 0.0)
            return (not r.passed, ratio)
        if old is None or score(result) > score(old):
            self._worst[result.name] = result

    def _kinematics(self, q, *, jacobian):
        """TCP positions (samples, 3) and, with ``jacobian``, the arm's
        translational TCP Jacobians (samples, 3, n), one posture update each."""
        plant, ctx, world = self._plant, self._plant_context, self._plant.world_frame()
        p = np.empty((q.shape[0], 3))
        J = np.empty((q.shape[0], 3, self._n)) if jacobian else None
        for k in range(q.shape[0]):
            plant.SetPositions(ctx, self._instance, q[k])
            p[k] = self._tcp.CalcPoseInWorld(ctx).translation()
            if jacobian:
                J[k] = plant.CalcJacobianTranslationalVelocity(
                    ctx, JacobianWrtVariable.kV, self._tcp, np.zeros(3), world,
                    world)[:, self._arm_velocities]
        return p, J

    def update(self, context):
        """Checks the samples logged since the last call; returns the new failures
        (and raises HealthCheckFailed with them when stopping on violations)."""
        if not self.config.enabled:
            return []
        start_clock = time.perf_counter()
        try:
            return self._update(context)
        finally:
            self.wall_time_s += time.perf_counter() - start_clock

    def _update(self, context):
        log = self._sink.FindLog(context)
        t_all = log.sample_times()
        if t_all.size <= self._done:
            return []
        start = max(self._done - 1, 0)   # one sample of overlap for differences
        t = np.asarray(t_all[start:], float)
        data = np.asarray(log.data()[:, start:], float)
        new = slice(self._done - start, None)
        failures = []

        def col(prefix):
            return data[[self._index[f"{prefix}_{i}"] for i in range(self._n)]].T

        finite = check_finite({name: data[i, new] for name, i in self._index.items()})
        self._keep(finite)
        if not finite.passed:
            failures.append(finite)
        else:
            failures += self._physics(t, col("q"), col("qdot"), col("qdot_cmd"), data, new)
        self._done = t_all.size
        failed = [r for r in failures if not r.passed]
        if failed and self.config.stop_on_violation:
            raise HealthCheckFailed(failed, time_s=float(t_all[-1]))
        return failed

    def _physics(self, t, q, v, u, data, new):
        cfg = self.config
        out = []
        # velocity tracking
        first = self._v_hat is None
        if first:
            self._v_hat = v[0].copy()
            self._u_last = u[0].copy()
            # The initial velocity's own transient counts as a step.
            self._steps_t.append(float(t[0]))
            self._steps_du.append(np.abs(v[0] - u[0]))
        v_hat = predict_lag_velocity(t, u, None, self._T, self._h, state=self._v_hat)
        du = np.diff(u, axis=0)
        for j in np.nonzero(np.any(du != 0.0, axis=1))[0]:
            self._steps_t.append(float(t[j]) + self._h)
            self._steps_du.append(np.abs(du[j]))
        # Steps older than 40 time constants no longer count (the ideal
        # envelope is down to e^-40, the PI one is 0 beyond 30 T).
        horizon = float(t[0]) - 40.0 * float(np.max(self._T))
        while self._steps_t and self._steps_t[0] < horizon:
            self._steps_t.pop(0)
            self._steps_du.pop(0)
        sel = slice(0, None) if first else slice(1, None)
        bound = velocity_tracking_bound(
            t[sel], self._steps_t, self._steps_du, self._envelope,
            margin=cfg.velocity_tracking_margin, floor=cfg.velocity_tracking_floor_rad_per_s)
        p_all, J_all = self._kinematics(q, jacobian=self._has_contact)
        if self._has_contact:
            # Contact loads: the joint torques J_v^T F of the logged contact force.
            tau = np.einsum("sjn,sj->sn", J_all, data[self._contact_cols].T)
            if self._tau_last is None:
                self._tau_last = np.zeros(self._n)
            previous = np.vstack([self._tau_last[None, :], tau[:-1]]) if first else tau[:-1]
            current = tau if first else tau[1:]
            times = t if first else t[1:]
            for tk, d in zip(times, np.abs(current - previous)):
                if np.any(d > 0.0):
                    self._load_t.append(float(tk))
                    self._load_dtau.append(d)
            self._tau_last = tau[-1].copy()
            while self._load_t and self._load_t[0] < horizon:
                self._load_t.pop(0)
                self._load_dtau.pop(0)
            if self._load_t:
                bound = bound + velocity_tracking_bound(
                    t[sel], self._load_t, self._load_dtau, self._load_envelope,
                    margin=cfg.velocity_tracking_margin, floor=0.0)
        if not self._command_resolved:
            r = unresolved_command_bound(t, u, self._T, state=self._r)
            self._r = r[-1].copy()
            bound = bound + cfg.velocity_tracking_margin * r[sel]
        out.append(check_velocity_tracking(t[sel], v[sel], v_hat[sel], bound))
        self._v_hat = v_hat[-1].copy()
        # TCP motion
        p = p_all if first else np.vstack([self._p_last[None, :], p_all[1:]])
        out.append(check_tcp_speed(t, p, cfg.max_tcp_speed_m_per_s))
        self._p_last = p[-1].copy()
        if self.geometry is not None and self._has_contact:
            out.extend(self._contact_checks(t, p, data[self._contact_cols].T))
        wall = self._index.get("peg_wall_penetration_m")
        if wall is not None:
            env = self.station.scenario.environment
            limit = cfg.penetration_fraction_of_clearance * float(env.clearance_m)
            out.append(check_clearance_penetration(t[new], data[wall, new], limit))
        for r in out:
            self._keep(r)
        return out

    def _contact_checks(self, t, p, F):
        """Penetration, contact force limit, adhesion and passivity of one chunk
        (TCP positions ``p``, contact forces ``F``, both (samples, 3) in W)."""
        cfg, g = self.config, self.geometry
        depth = (p - g.surface_W) @ g.into_W
        pushing = F @ g.into_W
        explained = static_depth_m(pushing, contact_stiffness_N_per_m=g.contact_stiffness_N_per_m,
                                   spring_stiffness_N_per_m=g.spring_stiffness_N_per_m,
                                   travel_m=g.travel_m)
        out = [check_penetration(t, depth, explained,
                                 cfg.penetration_fraction_of_travel * g.travel_m),
               check_contact_force_limit(t, F, self.contact_force_limit_N()),
               check_adhesion(t, F, g.into_W, cfg.adhesion_tolerance_N)]
        W = environment_work_J(F, p, self._W_last)
        W_err = work_quadrature_error_J(F, p, self._W_err)
        out.append(check_passivity(t, W, tolerance_J=cfg.passivity_tolerance_J,
                                   relative_tolerance=cfg.passivity_relative_tolerance,
                                   prior_max_J=self._W_max,
                                   quadrature_error_J=W_err
                                   if self._allow_quadrature_error else None))
        self._W_last = float(W[-1])
        self._W_err = float(W_err[-1])
        self._W_max = max(self._W_max, float(np.max(W)))
        return out

    def results(self):
        """{check name: {value, limit, passed}} in CHECK_NAMES order (checks that
        never ran, e.g. contact checks in free motion, are left out)."""
        return {name: self._worst[name].to_dict() for name in CHECK_NAMES if name in self._worst}

    def failed(self):
        return [r for r in self._worst.values() if not r.passed]
