"""The reduced hybrid model's points: what one scenario is to the model, and its laws.

:func:`point_from_resolved` turns a resolved scenario into a :class:`ReducedPoint`
(the arm linearized at the posture the approach reaches at the surface, the
second-order TCP height there, the lags, the gains of the controller kind, the
guided spring); :func:`law_matrices` reads the controller's command off THE
pure-NumPy law its LeafSystem calls, on unit inputs (exact by linearity for a
frozen J and selection); :func:`arm_interval_matrices` is the arm's lag in
closed form over one sample interval. ``analysis.reduced_model`` simulates a
batch of these points (docs/reduced_model.md).
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from hybrid_systems import config as cfg
from hybrid_systems.control import compliance_laws as cl
from hybrid_systems.control import laws
from hybrid_systems.control.decoupled import decoupled_velocity_command
from hybrid_systems.control.switch_reference import straight_approach
from hybrid_systems.errors import ConfigError
from hybrid_systems.parts import kind_of
from hybrid_systems.robots import robot_plant

__all__ = ["ReducedPoint", "point_from_resolved", "law_matrices", "arm_interval_matrices",
           "STATEFUL_VARIANTS", "LAW_INPUTS", "ADMITTANCE_LAW_INPUTS"]

_Z = cfg.DIRECTION_NAMES.index("z")


@dataclass
class ReducedPoint:
    """Everything the reduced model needs of one scenario (SI units, plain arrays)."""

    # Spatial Jacobian of the TCP (6 x n, W, Drake order) at the contact posture.
    jacobian: np.ndarray
    # The plant's true T_VR per joint, s.
    time_constants_s: np.ndarray
    # "modified", "classical", "decoupled", "admittance" or "impedance".
    variant: str
    # Controller sample period Ts and plant step h, s.
    period_s: float
    plant_step_s: float
    log_period_s: float
    duration_s: float
    # Law inputs (task rows = all six, Drake order).
    position_gain_per_s: np.ndarray
    damping: np.ndarray
    velocity_feedback: np.ndarray
    deadband: np.ndarray
    pinv_damping: float
    manipulability_threshold: float
    feedforward: bool
    # Decoupled law only: the damped (J_f N_p)^+ and the gain-weighted position
    # part's k_bar (None: the joint-space position part).
    force_pinv_damping: float = 0.0
    force_manipulability_threshold: float = 0.0
    cartesian_gain_per_s: float = None
    # Admittance / impedance only: virtual (target) mass M, damping is
    # ``damping`` (B) and stiffness K per task row (Drake order; kg / kg m^2,
    # N/m / N m/rad); the admittance's compliant rows (its selected_axes);
    # the T_VR the impedance law assumes (its Lambda), s.
    mass: np.ndarray = None
    stiffness: np.ndarray = None
    compliant_mask: np.ndarray = None
    assumed_time_constants_s: np.ndarray = None
    # Null space: posture gain (0: none) and q_rest - q_contact, rad.
    null_space_gain_per_s: float = 0.0
    null_space_offset_rad: np.ndarray = None
    # Contact switch (z only): thresholds, N; return time, s (None: never).
    threshold_N: float = 0.3
    release_N: float = 0.3
    return_after_s: float = None
    desired_force_N: float = 0.0
    # Reference: a straight approach from the initial TCP position.
    direction: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))
    speed_m_per_s: float = 0.03
    distance_m: float = 0.008
    delay_s: float = 0.0
    # Start of the approach relative to the initial TCP position, W, m.
    start_offset_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # Guided spring. gap_m: the TCP's height above the plate at the
    # linearization posture q_h, m.
    gap_m: float = 0.005
    stiffness_N_per_m: float = 1000.0
    plate_mass_kg: float = 0.1
    guide_damping_N_s_per_m: float = 0.5
    travel_m: float = 0.03
    contact_stiffness_N_per_m: float = 1e5
    contact_damping_N_s_per_m: float = 100.0
    # The free approach, simulated with the arm's full kinematics up to the
    # handover sample k_h (the last one before contact): per sample k < k_h
    # the state dq_k = q_k - q_h, v_k and the command u_k (each (k_h, n)),
    # and the TCP pose at q_h relative to the approach's origin (6, W).
    approach_dq: np.ndarray = None
    approach_v: np.ndarray = None
    approach_u: np.ndarray = None
    handover_pose_offset: np.ndarray = field(default_factory=lambda: np.zeros(6))
    # Hessian of the TCP height z(q) at q_h (n x n, m/rad^2; None: zero): the
    # tool's height in contact is z_h + J_z dq + dq^T H dq / 2, the term that
    # decides in which plant step the tool first penetrates the plate.
    tcp_z_hessian: np.ndarray = None
    # Health limit the model checks (the one an unstable loop trips first).
    max_tcp_speed_m_per_s: float = 1.5
    # Metrics settings of the run (hybrid_systems.metrics).
    metrics_kwargs: dict = field(default_factory=dict)

    @property
    def num_joints(self):
        return int(self.jacobian.shape[1])


#: The controller kinds (their variants) the model holds (their laws read by
#: :func:`law_matrices`).
_CONTROLLERS = ("modified", "classical", "decoupled", "admittance", "impedance")
#: The kinds whose law carries a virtual state of its own, stepped at Ts.
STATEFUL_VARIANTS = ("admittance",)


def _unsupported(field_name, value, allowed):
    raise ConfigError("not covered by the reduced model", field=field_name, value=value,
                      allowed=allowed)


def _check_supported(scenario):
    if not kind_of(scenario.environment).reduced_model:
        _unsupported("environment", type(scenario.environment).__name__, ["GuidedSpring"])
    if not kind_of(scenario.velocity_loop).exact_lag:
        _unsupported("velocity_loop", type(scenario.velocity_loop).__name__,
                     ["IdealVelocityLoop"])
    if getattr(kind_of(scenario.controller), "variant", None) not in _CONTROLLERS:
        _unsupported("controller", type(scenario.controller).__name__,
                     ["ModifiedHybridController", "ClassicalHybridController",
                      "DecoupledHybridController", "AdmittanceController",
                      "ImpedanceController"])
    if list(scenario.contact_switch.directions) != ["z"]:
        _unsupported("contact_switch.directions", list(scenario.contact_switch.directions),
                     [["z"]])
    if list(scenario.controller.task_directions) != list(cfg.DIRECTION_NAMES):
        _unsupported("controller.task_directions", list(scenario.controller.task_directions),
                     [list(cfg.DIRECTION_NAMES)])
    if kind_of(scenario.controller.null_space).mode == "joint_limit":
        _unsupported("controller.null_space", "JointLimitNullSpace",
                     ["NoNullSpace", "PostureNullSpace"])
    if (kind_of(scenario.controller.null_space).mode != "none"
            and scenario.controller.clamp_null_space_to_joint_speed):
        # The clamp ||zeta|| <= ||q'|| makes the law nonlinear in its inputs.
        _unsupported("controller.clamp_null_space_to_joint_speed", True, [False])
    s = scenario.sensor
    if s.noise_std_N or s.filter_time_constant_s or any(s.bias_N) or scenario.task is not None:
        _unsupported("sensor / task", "noise, filter, bias or an assembly task",
                     "an ideal sensor and the contact-switch task")
    if scenario.initial_joint_velocities_rad_per_s is not None:
        _unsupported("initial_joint_velocities_rad_per_s", "set", [None])


_APPROACHES = {}


def _approach(scenario, resolved, plant, instance, context, frame, law_point):
    """The free approach with the arm's full kinematics, to the sample before contact.

    Until contact the loop is position control of every row: the real law
    (selection 0) at J(q) with the pose error from the true forward
    kinematics at the state the controller samples, q(t_k + h) (the plant's
    first step of the interval, still under u_{k-1}), the lag stepped as the
    station steps it. Returns (q_h, records, k_h): the posture at the handover
    sample k_h, the start of the sample interval in which the TCP reaches
    the plate's rest surface, and per sample k < k_h (q_k, v_k, u_k).
    Depends on neither the plate nor the force gains: cached per approach.
    """
    ref, env = scenario.reference, scenario.environment
    q0 = np.asarray(resolved.q0, dtype=float)
    key = (repr(scenario.robot), tuple(q0), tuple(law_point.time_constants_s),
           tuple(law_point.position_gain_per_s), law_point.period_s, law_point.plant_step_s,
           law_point.variant, law_point.feedforward, law_point.null_space_gain_per_s,
           tuple(law_point.null_space_offset_rad), tuple(ref.direction), ref.speed_m_per_s,
           ref.distance_m, ref.start_delay_s, tuple(ref.start_offset_m), env.gap_m,
           law_point.pinv_damping, law_point.manipulability_threshold, law_point.duration_s,
           _approach_law_key(law_point))
    if key in _APPROACHES:
        return _APPROACHES[key]
    world = plant.world_frame()

    def pose(q):
        plant.SetPositions(context, instance, q)
        X = frame.CalcPoseInWorld(context)
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame,
                                              np.zeros(3), world, world)
        return X, J

    X0, _ = pose(q0)
    R0, p0 = X0.rotation().matrix(), X0.translation()
    surface = p0[2] - env.gap_m
    h, Ts = law_point.plant_step_s, law_point.period_s
    ns = int(round(Ts / h))
    coef_v, coef_p, coef_u, cum_v, cum_p, cum_u = (c[0] for c in arm_interval_matrices(
        [law_point], ns))
    q, v, u_prev = q0.copy(), np.zeros(q0.size), np.zeros(q0.size)
    position = np.zeros(6)
    records = []
    for k in range(int(round(law_point.duration_s / Ts))):
        X, J = pose(q)
        # The controller samples the state after the plant's first step of the
        # interval (t_k + h, still under u_{k-1}), the reference at t_k.
        q1 = q + cum_v[0] * v + cum_p[0] * u_prev
        v1 = coef_v[0] * v + coef_p[0] * u_prev
        X1, J1 = pose(q1)
        p_d, v_d = straight_approach(k * Ts, p0 + np.asarray(ref.start_offset_m, float),
                                     law_point.direction, ref.speed_m_per_s, ref.distance_m,
                                     ref.start_delay_s)
        x_e = np.concatenate([laws.orientation_error(X1.rotation().matrix(), R0),
                              p_d - X1.translation()])
        zeta = law_point.null_space_gain_per_s * (law_point.null_space_offset_rad
                                                  - (q1 - q0))
        point = _replace_jacobian(law_point, J1)
        u = _law(point, position, x_e, np.zeros(6), np.zeros(6), v1,
                 zeta if law_point.null_space_gain_per_s else None, np.r_[np.zeros(3), v_d])
        # The interval in closed form (the lag per plant step, as in simulate);
        # the TCP height within it to first order from q_k.
        dq_steps = cum_v * v + cum_p * u_prev + cum_u * u            # (ns, n)
        if np.min(X.translation()[2] + dq_steps @ J[5]) <= surface:
            break
        records.append((q.copy(), v.copy(), u.copy()))
        q = q + dq_steps[-1]
        v = coef_v[-1] * v + coef_p[-1] * u_prev + coef_u[-1] * u
        u_prev = u
    result = (q, v, records, X, J, R0, p0, surface)
    _APPROACHES[key] = result
    return result


def _approach_law_key(point):
    """The gains besides K_P that shape the free approach: the impedance law's M, B,
    K and assumed T_VR (its position rows are the target impedance). The hybrid laws'
    D and P act only in force rows, and the admittance's virtual state stays 0
    without a force, so none of theirs."""
    if point.variant != "impedance":
        return None
    return (point.mass.tobytes(), point.damping.tobytes(), point.stiffness.tobytes(),
            point.assumed_time_constants_s.tobytes())


def _replace_jacobian(point, J):
    return dataclasses.replace(point, jacobian=J)


def point_from_resolved(resolved, *, gains=None) -> ReducedPoint:
    """The ReducedPoint of a ResolvedScenario (its plant's TRUE values, the gains in use).

    ``gains``: optional replacements of the gains in use, a mapping with any of
    ``damping_z`` (D_z, or B_z of the admittance / impedance, N s/m),
    ``position_gain_per_s`` (n), ``velocity_feedback_z``, ``mass_z`` (M_z of the
    admittance / impedance, kg) and ``null_space_gain_per_s`` (the posture gain,
    1/s; needs a PostureNullSpace) (what ``hybrid-sim tune`` varies; the approach
    is recomputed for them).
    """
    scenario = resolved.scenario
    _check_supported(scenario)
    ctl, env, ref, sw = (scenario.controller, scenario.environment, scenario.reference,
                         scenario.contact_switch)
    plant, instance, context = robot_plant(scenario)
    frame = plant.GetFrameByName(ctl.tcp_frame, instance)
    q0 = np.asarray(resolved.q0, dtype=float)
    n = q0.size
    damping = np.array([resolved.damping_per_direction[d] for d in cfg.DIRECTION_NAMES])
    feedback = np.array([resolved.velocity_feedback_per_direction.get(d, 0.0)
                         for d in cfg.DIRECTION_NAMES])
    position_gain = np.asarray(resolved.position_gain_per_s, dtype=float)
    compliant = _compliant_fields(ctl, resolved)
    null_gain, q_rest = 0.0, q0
    if kind_of(ctl.null_space).mode == "posture":
        rest = ctl.null_space.q_rest_rad if ctl.null_space.q_rest_rad is not None else q0
        null_gain, q_rest = float(ctl.null_space.gain_per_s), np.asarray(rest, dtype=float)
    position_gain, null_gain = _replace_gains(ctl, gains, damping, feedback, position_gain,
                                              compliant, null_gain)
    deadband = laws.deadband_per_direction(cfg.DIRECTION_NAMES, ctl.force_deadband_N,
                                           ctl.torque_deadband_N_m)
    release = sw.release_threshold_N if sw.release_threshold_N is not None else sw.threshold_N
    direction = np.asarray(ref.direction, dtype=float)
    metrics_kwargs = dict(switched_axis="z", position_axes=("x", "y"),
                          force_deadband_N=float(ctl.force_deadband_N))
    point = ReducedPoint(
        jacobian=np.zeros((6, n)),
        time_constants_s=np.asarray(scenario.velocity_loop.time_constants_s, dtype=float),
        variant=resolved.variant, period_s=float(ctl.period_s),
        plant_step_s=float(scenario.plant.time_step),
        log_period_s=float(scenario.logging.period_s), duration_s=float(scenario.duration_s),
        position_gain_per_s=position_gain,
        damping=damping, velocity_feedback=feedback, deadband=deadband,
        pinv_damping=float(ctl.pseudo_inverse.damping),
        manipulability_threshold=float(ctl.pseudo_inverse.manipulability_threshold),
        feedforward=bool(ctl.feedforward_reference_velocity),
        null_space_gain_per_s=null_gain, null_space_offset_rad=q_rest - q0,
        threshold_N=float(sw.threshold_N), release_N=float(release),
        return_after_s=sw.return_to_position_after_s,
        desired_force_N=float(sw.desired_force[0]),
        direction=direction / np.linalg.norm(direction), speed_m_per_s=float(ref.speed_m_per_s),
        distance_m=float(ref.distance_m), delay_s=float(ref.start_delay_s),
        start_offset_m=np.asarray(ref.start_offset_m, dtype=float),
        stiffness_N_per_m=float(env.stiffness_N_per_m),
        plate_mass_kg=float(env.plate_mass_kg),
        guide_damping_N_s_per_m=float(env.guide_damping_N_s_per_m), travel_m=float(env.travel_m),
        contact_stiffness_N_per_m=float(env.contact_stiffness_N_per_m),
        contact_damping_N_s_per_m=float(env.contact_damping_N_s_per_m),
        max_tcp_speed_m_per_s=float(scenario.health.max_tcp_speed_m_per_s),
        metrics_kwargs=metrics_kwargs, **_decoupled_options(ctl, position_gain), **compliant)
    q_h, v_h, records, X_h, J_h, R0, p0, surface = _approach(
        scenario, resolved, plant, instance, context, frame, point)
    offset = np.concatenate([-laws.orientation_error(X_h.rotation().matrix(), R0),
                             X_h.translation() - p0])
    as_array = lambda i: np.array([r[i] for r in records]).reshape(len(records), n)  # noqa: E731
    return dataclasses.replace(
        point, jacobian=J_h, null_space_offset_rad=q_rest - q_h,
        tcp_z_hessian=_tcp_z_hessian(plant, instance, context, frame, q_h),
        gap_m=float(X_h.translation()[2] - surface),
        approach_dq=as_array(0) - q_h, approach_v=as_array(1), approach_u=as_array(2),
        handover_pose_offset=offset)


def _tcp_z_hessian(plant, instance, context, frame, q, step_rad=1e-5):
    """d^2 z_TCP / dq^2 at q (n x n), by central differences of the Jacobian's z row.

    The linear model x = x(q_h) + J dq is exact at the handover and off by
    dq^T H dq / 2 after it: about 2 um of TCP height 0.8 mm into the contact
    interval on the YuMi, which moves the first penetrating plant step by one
    (the impact's timing at 0.03 m/s is 33 um per step). The central
    difference of J's z row is exact to O(step^2) (tested against the forward
    kinematics).
    """
    world = plant.world_frame()

    def jz(qq):
        plant.SetPositions(context, instance, qq)
        return plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame,
                                                 np.zeros(3), world, world)[5]

    n = q.size
    H = np.zeros((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = step_rad
        H[:, i] = (jz(q + e) - jz(q - e)) / (2.0 * step_rad)
    plant.SetPositions(context, instance, q)
    return 0.5 * (H + H.T)


def _replace_gains(ctl, gains, damping, feedback, position_gain, compliant, null_gain):
    """``point_from_resolved``'s gain replacements: D_z / B_z and P_z in place (in
    ``damping``, ``feedback``), M_z in ``compliant``; returns (K_P, posture gain)."""
    gains = dict(gains or {})
    if "damping_z" in gains:
        damping[_Z] = float(gains.pop("damping_z"))
    if "velocity_feedback_z" in gains:
        feedback[_Z] = float(gains.pop("velocity_feedback_z"))
    if "position_gain_per_s" in gains:
        position_gain = np.asarray(gains.pop("position_gain_per_s"), dtype=float)
    if "mass_z" in gains:
        if "mass" not in compliant:
            _unsupported("gains.mass_z", type(ctl).__name__,
                         ["AdmittanceController", "ImpedanceController"])
        compliant["mass"][_Z] = float(gains.pop("mass_z"))
    if "null_space_gain_per_s" in gains:
        if kind_of(ctl.null_space).mode != "posture":
            _unsupported("gains.null_space_gain_per_s", type(ctl.null_space).__name__,
                         ["PostureNullSpace"])
        null_gain = float(gains.pop("null_space_gain_per_s"))
    if gains:
        raise ConfigError("unknown gain", field="gains", value=sorted(gains),
                          allowed=["damping_z", "position_gain_per_s", "velocity_feedback_z",
                                   "mass_z", "null_space_gain_per_s"])
    return position_gain, null_gain


def _compliant_fields(ctl, resolved):
    """The admittance / impedance law's own settings as ReducedPoint fields (none for
    the hybrid laws), per task row in Drake order, as their LeafSystems read them
    (control.compliance_systems: ``_spatial_values`` of the angular and linear fields;
    the impedance law's T_VR is the resolved ``time_constants_assumed_s`` the station
    hands it)."""
    if not kind_of(ctl).compliant:
        return {}
    rows = lambda angular, linear: np.concatenate(  # noqa: E731
        [np.asarray(angular, dtype=float), np.asarray(linear, dtype=float)])
    out = dict(mass=rows(ctl.inertia_kg_m2, ctl.mass_kg),
               stiffness=rows(ctl.stiffness_N_m_per_rad, ctl.stiffness_N_per_m))
    if kind_of(ctl).variant == "admittance":
        selected = laws.direction_indices(ctl.selected_axes,
                                          parameter="controller.selected_axes")
        out["compliant_mask"] = np.isin(np.arange(6), selected)
    else:
        out["assumed_time_constants_s"] = np.asarray(resolved.time_constants_assumed_s,
                                                     dtype=float)
    return out


def _decoupled_options(ctl, position_gain):
    """The decoupled law's own settings as ReducedPoint fields (none for the others),
    read as control.decoupled.DecoupledForceMotionController reads them."""
    if kind_of(ctl).variant != "decoupled":
        return {}
    k_bar = None
    if ctl.position_inverse == "gain_weighted":
        k_bar = ctl.cartesian_position_gain_per_s
        if k_bar is None:
            k_bar = float(np.exp(np.mean(np.log(position_gain))))   # geometric mean of K_P
    return dict(force_pinv_damping=float(ctl.force_pseudo_inverse.damping),
                force_manipulability_threshold=float(
                    ctl.force_pseudo_inverse.manipulability_threshold),
                cartesian_gain_per_s=k_bar)


# --------------------------------------------------------------------------
# The law's matrices


def _law(point, selection, x_e, f, f_d, v, zeta, ff):
    """The real law of the point's variant at J (deadband applied by the caller).

    The admittance law reads its second and third input blocks as its UPDATED
    virtual state, the offset e and the rate w (:data:`ADMITTANCE_LAW_INPUTS`; the
    update itself is :func:`admittance_state_update`), and ignores q'.
    """
    if point.variant == "admittance":
        modes = cl.row_modes(point.compliant_mask, selection)
        return cl.admittance_velocity_command(
            jacobian=point.jacobian, pose_error=x_e, offset=f, rate=f_d, modes=modes,
            position_gain=point.position_gain_per_s, null_space_vector=zeta,
            reference_velocity=ff if point.feedforward else None,
            pinv_damping=point.pinv_damping,
            manipulability_threshold=point.manipulability_threshold)
    if point.variant == "impedance":
        return cl.impedance_velocity_command(
            jacobian=point.jacobian, pose_error=x_e, force_measured=f, force_desired=f_d,
            joint_velocity=v, selection=selection, mass=point.mass, damping=point.damping,
            stiffness=point.stiffness, time_constants_s=point.assumed_time_constants_s,
            null_space_vector=zeta, reference_velocity=ff if point.feedforward else None,
            pinv_damping=point.pinv_damping,
            manipulability_threshold=point.manipulability_threshold)
    common = dict(jacobian=point.jacobian, pose_error=x_e, force_measured=f, force_desired=f_d,
                  selection=selection, position_gain=point.position_gain_per_s,
                  damping=point.damping, null_space_vector=zeta,
                  reference_velocity=ff if point.feedforward else None, deadband=None,
                  pinv_damping=point.pinv_damping,
                  manipulability_threshold=point.manipulability_threshold, validate=False)
    feedback = point.velocity_feedback if np.any(point.velocity_feedback > 0) else None
    if point.variant == "modified":
        return laws.modified_velocity_command(joint_velocity=v, velocity_feedback=feedback,
                                              **common)
    if point.variant == "decoupled":
        return decoupled_velocity_command(
            joint_velocity=v, velocity_feedback=feedback,
            force_pinv_damping=point.force_pinv_damping,
            force_manipulability_threshold=point.force_manipulability_threshold,
            cartesian_gain=point.cartesian_gain_per_s, **common)
    return laws.classical_velocity_command(**common)


#: Blocks of the law's input, in the order of the columns of ``law_matrices``
#: (the admittance law: its updated virtual offset e and rate w in the second
#: and third blocks, q' unused).
LAW_INPUTS = ("pose_error", "force_measured", "force_desired", "joint_velocity",
              "null_space_vector", "reference_velocity")
ADMITTANCE_LAW_INPUTS = ("pose_error", "virtual_offset", "virtual_rate", "joint_velocity",
                         "null_space_vector", "reference_velocity")


def _law_uses_joint_velocity(point):
    if point.variant == "impedance":
        return True          # its command starts from x' = J q'
    return (point.variant in ("modified", "decoupled")
            and bool(np.any(point.velocity_feedback > 0)))


def _law_key(point):
    """What a law's matrix depends on besides J, K_P, D, P and the pseudo-inverse."""
    if point.variant not in ("admittance", "impedance"):
        return None
    return tuple(None if a is None else np.asarray(a).tobytes() for a in (
        point.mass, point.stiffness, point.compliant_mask, point.assumed_time_constants_s))


_LAW_MATRICES = {}


def law_matrices(point, selection):
    """The law at ``point`` for a fixed ``selection`` (6, 0/1) as one matrix G.

    ``q'_r = G [x_e; f; f_d; q'; zeta; x'_d]`` (n x (4 * 6 + 2 n)), read off the
    real law by calling it on unit inputs (column j = law(e_j)). Exact when
    the law is linear in its inputs at fixed J and selection, which holds for
    both hybrid laws (the deadband is applied to f before, by the caller);
    tests/test_reduced_model.py checks it on random inputs. Blocks whose
    input the law ignores or that is zero here are left zero: q' without
    velocity feedback (the classical law has none), zeta without a null-space
    task, x'_d without feed-forward. Cached per law, J and selection (points
    of a sweep share them).

    The admittance and impedance laws are linear too at fixed J and selection
    (fixed row kinds): the impedance law in the same inputs, the admittance law's
    command in [x_e; e; w; zeta; x'_d] with (e, w) its updated virtual state
    (:data:`ADMITTANCE_LAW_INPUTS`; the state update is
    :func:`admittance_state_update`, the law's own function, not a matrix).
    """
    n = point.num_joints
    uses = (True, True, True, _law_uses_joint_velocity(point),
            point.null_space_gain_per_s != 0.0, point.feedforward)
    key = (point.variant, point.jacobian.tobytes(), point.position_gain_per_s.tobytes(),
           point.damping.tobytes(), point.velocity_feedback.tobytes(), point.pinv_damping,
           point.manipulability_threshold, point.force_pinv_damping,
           point.force_manipulability_threshold, point.cartesian_gain_per_s, uses,
           np.asarray(selection, float).tobytes(), _law_key(point))
    if key in _LAW_MATRICES:
        return _LAW_MATRICES[key]
    sizes = (6, 6, 6, n, n, 6)
    blocks = [np.zeros(s) for s in sizes]
    columns = []
    for b, size in enumerate(sizes):
        for j in range(size):
            if not uses[b]:
                columns.append(np.zeros(n))
                continue
            blocks[b][j] = 1.0
            columns.append(_law(point, selection, *[
                blk if uses[k] or k not in (4,) else None for k, blk in enumerate(blocks)]))
            blocks[b][j] = 0.0
    if len(_LAW_MATRICES) > 4096:
        _LAW_MATRICES.clear()
    G = _LAW_MATRICES[key] = np.column_stack(columns)
    return G


def arm_interval_matrices(points, ns):
    """Closed form of the arm over one sample interval of ns plant steps, per point.

    With v_k, dq_k at t_k, u_prev applied in the first plant step and u_k in
    the others, the lag gives v_j = a^j v_k + a^(j-1) (1 - a) u_prev
    + (1 - a^(j-1)) u_k (j = 1..ns) and dq_j = dq_k + h sum_{i<=j} v_i.
    Returns per-joint coefficient arrays of shape (N, ns, n).
    """
    h = points[0].plant_step_s
    T = np.stack([p.time_constants_s for p in points])           # (N, n)
    a = np.exp(-h / T)
    j = np.arange(1, ns + 1)[None, :, None]
    aj = a[:, None, :] ** j
    ajm1 = a[:, None, :] ** (j - 1)
    cv, cp, cu = aj, ajm1 * (1.0 - a[:, None, :]), 1.0 - ajm1
    return cv, cp, cu, h * np.cumsum(cv, axis=1), h * np.cumsum(cp, axis=1), \
        h * np.cumsum(cu, axis=1)
