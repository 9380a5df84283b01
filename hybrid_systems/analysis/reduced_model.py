"""A reduced hybrid model of the closed contact loop, vectorized over many points.

What a Drake run of the guided-spring task reports (contact phases, rebound,
peak force, force settling, lift-off) predicted from the physics at about a
thousandth of the cost, with nothing fitted to the runs it is compared with
(docs/reduced_model.md derives it and gives its validation).

The model holds, per point:

- the arm's kinematics linearized at the contact posture: J (6 x n) at the
  posture the approach reaches at the surface, so TCP displacement = J dq and
  the pose error x_e = x_d(t) - x_0 - J dq (the orientation error to first
  order, ``laws.orientation_error``);
- the velocity loop of the plant exactly as the station discretizes it
  (``velocity_loop.design.ideal_lag_discretization``: per plant step h,
  v <- a v + (1 - a) u, q <- q + h v, a = exp(-h / T_VR,i)), with the
  command u reaching the lag one plant step after the controller's sample
  (Drake evaluates every simultaneous discrete update on the state before
  any of them, so the lag's step at t_k still sees u_{k-1});
- the controller sampled at Ts with zero-order hold, its command from THE
  pure-NumPy law the LeafSystem calls (``laws.modified_velocity_command`` or
  ``laws.classical_velocity_command``): with J frozen the law is linear in
  its inputs for a fixed selection, so its matrices are read off by calling
  it on unit inputs (:func:`law_matrices`; exact by linearity, tested); the
  same for the decoupled, admittance and impedance laws, and the admittance's
  virtual state (e, w) stepped at every sample by
  ``compliance_laws.admittance_update`` itself, batched over the points
  (:func:`admittance_state_update`);
- the deadband (``laws.apply_deadband``) and the contact switch with its
  hysteresis and return to position control (``laws.contact_switch_transition``,
  the real function, called wherever the state can change);
- the guided spring: plate mass m, spring K_e, guide damping, the upper end
  stop, and the unilateral compliant contact with SAP's own discrete law
  (Drake's plant runs SAP at h = 1 ms): per step
  ``gamma = k max(0, -(phi_0 + (h + tau) v_n+))``, tau = c / k, solved
  implicitly with the plate's next velocity; the spring acts explicitly, the
  guide damping implicitly (as SAP treats force elements and joint damping).

The tool is moved by the arm's stiff servos (the ideal velocity loop holds
"also in contact"), so the contact force acts on the plate only: the arm
part is linear between samples and is advanced in closed form; only the
plate and contact are stepped at h. The signals are then logged as the
runner logs them and scored by ``metrics.compute_metrics`` itself.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from hybrid_systems import config as cfg
from hybrid_systems.control import compliance_laws as cl
from hybrid_systems.control import laws
from hybrid_systems.control.decoupled import decoupled_velocity_command
from hybrid_systems.control.switch_reference import straight_approach
from hybrid_systems.errors import ConfigError
from hybrid_systems.metrics import compute_metrics
from hybrid_systems.parts import kind_of
from hybrid_systems.robots import robot_plant

__all__ = ["MODEL_NAME", "DEVELOPED_ON_SWEEPS", "ReducedPoint", "point_from_resolved", "law_matrices",
           "simulate", "predict", "PREDICTED_COLUMNS"]

#: How predictions of this model are labelled wherever they are printed.
MODEL_NAME = "reduced hybrid model (analysis.reduced_model)"

#: The sweeps (scenarios/sweeps/robustness.yaml) whose Drake signals were compared
#: with the model's to find its contact-onset, sample-timing and second-order
#: kinematics fixes (docs/reduced_model.md): nothing was fitted to them, but the
#: model's form was chosen looking at them, so its figures there are in-sample.
#: Every other sweep is out of sample.
DEVELOPED_ON_SWEEPS = ("robustness_discrete", "robustness_continuous", "robustness_d40",
                       "robustness_d5", "robustness_speed_period", "robustness_panda",
                       "robustness_unequal")

#: Metrics of ``compute_metrics`` the model predicts (its ``predicted_*`` columns).
PREDICTED_COLUMNS = ("contact_onsets", "peak_contact_force_N", "controlled_peak_force_N",
                     "force_rebound_fraction", "force_settling_time_s", "switch_time_s",
                     "final_force_N")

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
_STATEFUL = ("admittance",)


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
    from pydrake.multibody.tree import JacobianWrtVariable

    ctl, ref, env = scenario.controller, scenario.reference, scenario.environment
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
    coef_v, coef_p, coef_u, cum_v, cum_p, cum_u = (c[0] for c in _arm_interval_matrices(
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
    import dataclasses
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
    import dataclasses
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
    from pydrake.multibody.tree import JacobianWrtVariable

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


# --------------------------------------------------------------------------
# The switch


def _switch_may_change(mode, lost, force_abs, threshold, release):
    """False where ``laws.contact_switch_transition`` returns its state unchanged.

    Position mode below the threshold, or force mode at or above the release
    threshold with no loss timer running: the transition is the identity
    there (tests check this shortcut against the real function).
    """
    idle_position = (mode < 0.5) & ~(force_abs > threshold)
    idle_force = (mode > 0.5) & ~(force_abs < release) & np.isnan(lost)
    return ~(idle_position | idle_force)


def _switch_step(states, changed, force_abs, t, points):
    """``laws.contact_switch_transition`` at the points ``changed`` (indices)."""
    switched = np.zeros(6)
    switched[_Z] = 1.0
    for i in changed:
        p = points[i]
        threshold = np.array([np.inf] * 5 + [p.threshold_N])
        release = np.array([0.0] * 5 + [p.release_N])
        f6 = np.zeros(6)
        f6[_Z] = force_abs[i]
        states[i] = laws.contact_switch_transition(
            states[i], f6, t, switched=switched, threshold=threshold, release=release,
            return_after_s=p.return_after_s)


# --------------------------------------------------------------------------
# Simulation


class _Columns(dict):
    """A signals table as compute_metrics reads it (column -> .to_numpy()), without pandas."""

    class _Column:
        __slots__ = ("values",)

        def __init__(self, values):
            self.values = values

        def to_numpy(self):
            return self.values

    def __init__(self, **columns):
        super().__init__({k: self._Column(v) for k, v in columns.items()})


def _arm_interval_matrices(points, ns):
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


def _check_batch(points):
    keys = {(p.period_s, p.plant_step_s, p.log_period_s, p.duration_s, p.num_joints)
            for p in points}
    if len(keys) != 1:
        raise ConfigError("a batch needs one Ts, plant step, log period, duration and arm",
                          field="points", value=sorted(keys))
    p = points[0]
    ns = p.period_s / p.plant_step_s
    nl = p.log_period_s / p.plant_step_s
    if abs(ns - round(ns)) > 1e-9 or abs(nl - round(nl)) > 1e-9:
        raise ConfigError("Ts and the log period must be multiples of the plant step",
                          field="controller.period_s / logging.period_s",
                          value=(p.period_s, p.log_period_s, p.plant_step_s))
    return int(round(ns)), int(round(nl))


def _references(points, times):
    """x_d - x_0 (N, K, 6) and x'_d (N, K, 6) of the straight approach at the sample times."""
    N, K = len(points), len(times)
    x_d = np.zeros((N, K, 6))
    v_d = np.zeros((N, K, 6))
    cache = {}
    for i, p in enumerate(points):
        key = (tuple(p.direction), p.speed_m_per_s, p.distance_m, p.delay_s,
               tuple(p.start_offset_m))
        if key not in cache:
            pv = [straight_approach(t, p.start_offset_m, p.direction, p.speed_m_per_s,
                                    p.distance_m, p.delay_s) for t in times]
            cache[key] = (np.array([x for x, _ in pv]), np.array([v for _, v in pv]))
        x_d[i, :, 3:], v_d[i, :, 3:] = cache[key]
    return x_d, v_d


def _plate_constants(points):
    get = lambda name: np.array([getattr(p, name) for p in points], dtype=float)  # noqa: E731
    h = points[0].plant_step_s
    m, cg = get("plate_mass_kg"), get("guide_damping_N_s_per_m")
    k = get("contact_stiffness_N_per_m")
    tau = get("contact_damping_N_s_per_m") / k
    beta = h / (m + h * cg)
    return dict(m=m, Ke=get("stiffness_N_per_m"), k=k, h_tau=h + tau, beta=beta,
                denominator=1.0 + k * (h + tau) * beta, gap=get("gap_m"),
                travel=get("travel_m"), mass_over=m / (m + h * cg))


def _plate_step(y, vp, s_tool, v_tool_next, c, h):
    """One SAP step of plate and contact: returns (y+, vp+, gamma), gamma >= 0 the normal force.

    phi_0 = s_tool + gap - y (tool tip above the plate top, m); the plate's
    free next velocity v_free (spring explicit, guide damping implicit);
    gamma = k max(0, -(phi_0 + (h + tau) v_n+)), v_n+ = v_tool+ - vp+,
    vp+ = v_free - beta gamma, solved in closed form; then the upper end stop.
    The contact constraint exists only where phi_0 < 0: Drake's point contact
    comes from the penetration query at the start of the step, so a tool
    still above the plate gets no force in that step, however fast it closes
    (docs/reduced_model.md, "contact onset").
    """
    phi0 = s_tool + c["gap"] - y
    v_free = c["mass_over"] * vp - c["beta"] * c["Ke"] * y
    push = -phi0 - c["h_tau"] * (v_tool_next - v_free)
    gamma = np.where(phi0 < 0.0, c["k"] * np.maximum(push, 0.0) / c["denominator"], 0.0)
    vp = v_free - c["beta"] * gamma
    y = y + h * vp
    above = y > 0.0
    if above.any():
        # The guide's upper end stop (SAP's joint limit): the plate stops there.
        y = np.where(above, 0.0, y)
        vp = np.where(above, np.minimum(vp, 0.0), vp)
    return y, vp, gamma


def _plate_interval(y, vp, s_start, v_tool_next, c, h):
    """:func:`_plate_step` over L plant steps, (y, vp, gamma (N, L)).

    The same arithmetic with the tool's terms of every step computed at once
    (``push = a_j + y + (h + tau) v_free``, a_j = -(s_j + gap) - (h + tau) v_tool_j);
    an interval in which every plate rests and no tool penetrates its plate
    is skipped (gamma = 0). Tested equal to repeated :func:`_plate_step`.

    Why it is written with ``out=`` buffers: at the batch sizes of a sweep the
    loop costs NumPy's call overhead, not arithmetic, so every step reuses
    preallocated (N,) buffers and step-major (L, N) rows (no allocation, no
    strided column); every operation and its order are those of
    :func:`_plate_step` (bit for bit: tests/test_reduced_model_speed.py). The
    contact test ``depth + y > 0`` is done as ``y > -depth`` (the same in IEEE
    arithmetic: a rounded sum has the sign of the exact one and is 0 only for
    a = -b).
    """
    depth = -(s_start + c["gap"][:, None])          # -phi_0 of a plate at rest, m
    a = depth - c["h_tau"][:, None] * v_tool_next
    if not (y.any() or vp.any()) and depth.max() <= 0.0:
        return y, vp, np.zeros_like(a)
    rows_a, rows_height = np.ascontiguousarray(a.T), np.ascontiguousarray(-depth.T)
    gammas = np.zeros(rows_a.shape)                 # (L, N); only contact entries written
    mass_over, beta_Ke, h_tau = c["mass_over"], c["beta"] * c["Ke"], c["h_tau"]
    k_over, beta = c["k"] / c["denominator"], c["beta"]
    y, vp = y.copy(), vp.copy()
    v_free, push, term = np.empty_like(y), np.empty_like(y), np.empty_like(y)
    touching, above = np.empty(y.shape, dtype=bool), np.empty(y.shape, dtype=bool)
    multiply, add, subtract, greater = np.multiply, np.add, np.subtract, np.greater
    for j in range(rows_a.shape[0]):
        # v_free = mass_over vp - beta K_e y
        multiply(mass_over, vp, out=v_free)
        multiply(beta_Ke, y, out=term)
        subtract(v_free, term, out=v_free)
        # A contact only where the tool penetrates at the step's start (-phi_0 > 0).
        greater(y, rows_height[j], out=touching)
        add(rows_a[j], y, out=push)
        multiply(h_tau, v_free, out=term)
        add(push, term, out=push)
        # gamma = k' max(push, 0) where touching, else 0 (the row is 0 until written,
        # and k' 0 = 0 for k' > 0)
        gamma = gammas[j]
        np.maximum(push, 0.0, out=gamma, where=touching)
        multiply(k_over, gamma, out=gamma)
        # vp = v_free - beta gamma; y = y + h vp
        multiply(beta, gamma, out=term)
        subtract(v_free, term, out=vp)
        multiply(h, vp, out=term)
        add(y, term, out=y)
        greater(y, 0.0, out=above)
        if np.count_nonzero(above):     # (ndarray.any costs 4x more here)
            # The guide's upper end stop (SAP's joint limit): the plate stops there.
            y[above] = 0.0
            np.minimum(vp, 0.0, out=vp, where=above)
    return y, vp, gammas.T


def _batch(points, ns):
    """The batch's constant arrays: references, Jacobians, interval and law matrices, ..."""
    from types import SimpleNamespace

    p0, N, n = points[0], len(points), points[0].num_joints
    K = int(round(p0.duration_s / p0.period_s))
    b = SimpleNamespace(N=N, n=n, K=K, ns=ns, h=p0.plant_step_s,
                        sample_times=np.arange(K) * p0.period_s)
    b.x_ref, b.v_ref = _references(points, b.sample_times)
    b.J = np.stack([p.jacobian for p in points])                  # (N, 6, n)
    Jz = b.J[:, _Z, :]
    b.Jz = Jz
    b.cv, b.cp, b.cu, b.sv, b.sp, b.su = _arm_interval_matrices(points, ns)
    for name in ("cv", "cp", "cu", "sv", "sp", "su"):     # step-major copies, (ns, N, n)
        setattr(b, f"steps_{name}", np.ascontiguousarray(getattr(b, name).transpose(1, 0, 2)))
    # Tool z velocity / displacement coefficients over the interval, (N, ns, n).
    b.Hz = np.stack([p.tcp_z_hessian if p.tcp_z_hessian is not None
                     else np.zeros((n, n)) for p in points])      # (N, n, n)
    b.curved = bool(np.any(b.Hz))
    position, force = np.zeros(6), np.zeros(6)
    force[_Z] = 1.0
    b.G = np.stack([np.stack([law_matrices(p, position), law_matrices(p, force)])
                    for p in points])                             # (N, 2, n, 24 + 2n)
    get = lambda name: np.array([getattr(p, name) for p in points])  # noqa: E731
    b.deadband_z = np.array([p.deadband[_Z] for p in points])
    b.null_gain, b.f_desired = get("null_space_gain_per_s"), get("desired_force_N")
    b.threshold, b.release = get("threshold_N"), get("release_N")
    b.null_offset = np.stack([p.null_space_offset_rad for p in points])
    b.offset = np.stack([p.handover_pose_offset for p in points])
    b.plate = _plate_constants(points)
    b.virtual = _virtual_dynamics(points)
    b.handover = np.array([len(p.approach_u) for p in points])
    b.recorded = [np.zeros((N, max(b.handover.max(), 1), n)) for _ in range(3)]
    for i, p in enumerate(points):
        for store, values in zip(b.recorded, (p.approach_dq, p.approach_v, p.approach_u)):
            store[i, :len(values)] = values
    return b


_ZOH = {}


def _virtual_dynamics(points):
    """The admittance points of a batch and their virtual dynamics, or None.

    Per admittance point its row kinds' mask and the law's own ZOH matrices
    (``compliance_laws.admittance_discretization`` of M, B, K at Ts, as the
    LeafSystem builds them), stacked (Na, 6, ...) for one batched
    ``admittance_update``.
    """
    from types import SimpleNamespace

    index = np.array([i for i, p in enumerate(points) if p.variant in _STATEFUL], dtype=int)
    if index.size == 0:
        return None
    parts = []
    for i in index:
        p = points[i]
        key = (p.mass.tobytes(), p.damping.tobytes(), p.stiffness.tobytes(), p.period_s)
        if key not in _ZOH:
            if len(_ZOH) > 4096:
                _ZOH.clear()
            _ZOH[key] = cl.admittance_discretization(p.mass, p.damping, p.stiffness,
                                                     p.period_s)
        parts.append(_ZOH[key])
    stacked = cl.AdmittanceDiscretization(*(np.stack([getattr(d, name) for d in parts])
                                            for name in ("Phi", "Gamma", "a", "g")))
    return SimpleNamespace(index=index, discretization=stacked,
                           compliant_mask=np.stack([points[i].compliant_mask for i in index]))


def admittance_state_update(virtual, offset, rate, pose_error, force_error, selection):
    """One sample of the admittance's virtual state for a batch of points.

    The LeafSystem's own two calls (``AdmittanceVelocityController.compute_update``):
    ``compliance_laws.row_modes`` of the compliant mask and the selection, then
    ``compliance_laws.admittance_update`` with the law's ZOH matrices, here on
    (Na, 6) arrays at once (docs/reduced_model.md, "The compliant laws").
    """
    modes = cl.row_modes(virtual.compliant_mask,
                         np.broadcast_to(selection, virtual.compliant_mask.shape))
    return cl.admittance_update(offset, rate, pose_error, force_error, modes,
                                virtual.discretization)


def _command(b, k, dq, v, f_z, mode, state=None):
    """The controller's command at sample k for every point: the law's matrix times its inputs.

    ``state``: the admittance points' virtual (e, w), each (Na, 6), before the
    sample; returns (command, the state after it). The force and pose error
    the admittance's state update reads are those the law gets.
    """
    sel = (mode > 0.5).astype(int)
    f6 = np.zeros((b.N, 6))
    # The deadband the LeafSystem passes to the law, applied before it (the
    # z force enters the law only in force mode, where the law applies it).
    f6[:, _Z] = laws.apply_deadband(f_z, b.deadband_z)
    fd6 = np.zeros((b.N, 6))
    fd6[:, _Z] = b.f_desired * sel
    x_e = b.x_ref[:, k] - b.offset - np.einsum("nij,nj->ni", b.J, dq)
    zeta = b.null_gain[:, None] * (b.null_offset - dq)
    inputs = np.concatenate([x_e, f6, fd6, v, zeta, b.v_ref[:, k]], axis=1)
    if b.virtual is not None:
        i = b.virtual.index
        selection6 = np.zeros((i.size, 6))
        selection6[:, _Z] = sel[i]
        e, w = admittance_state_update(b.virtual, state[0], state[1], x_e[i],
                                       fd6[i] - f6[i], selection6)
        state = (e, w)
        # The admittance law's inputs: [x_e; e; w; (q' unused); zeta; x'_d].
        inputs[i, 6:12], inputs[i, 12:18], inputs[i, 18:18 + b.n] = e, w, 0.0
    return np.einsum("nij,nj->ni", b.G[np.arange(b.N), sel], inputs), state


def _tool_height(b, dq, Hdq=None):
    """TCP height above its handover value, J_z dq + dq^T H dq / 2, m; dq (N, S, n) -> (N, S).

    ``Hdq``: H dq if the caller has it (it also gives the velocity)."""
    if not b.curved:
        return (dq @ b.Jz[:, :, None])[..., 0]
    Hdq = dq @ b.Hz if Hdq is None else Hdq
    # (Products over the 7 joints as matmul / two-operand einsum: np.sum over a short
    # last axis is several times slower.)
    return (dq @ b.Jz[:, :, None])[..., 0] + 0.5 * np.einsum("nsj,nsj->ns", dq, Hdq)


def _tool_velocity(b, dq, v, Hdq=None):
    """TCP z velocity (J_z + H dq) v, m/s; dq, v (N, S, n) -> (N, S)."""
    if not b.curved:
        return (v @ b.Jz[:, :, None])[..., 0]
    Hdq = dq @ b.Hz if Hdq is None else Hdq
    return (v @ b.Jz[:, :, None])[..., 0] + np.einsum("nsj,nsj->ns", v, Hdq)


def _tool_over_interval(b, dq, v, u_prev, u, buffers):
    """TCP z at the end of each plant step of the interval and its velocity there, and the
    joint state (dq, v) at the end of the interval (the lag per plant step in closed form,
    _arm_interval_matrices).

    ``buffers``: three (ns, N, n) arrays and one (N, ns, n) it may overwrite
    (:func:`simulate` allocates them once). The steps' joint displacement and velocity are formed in them with
    the operations and order of ``dq + sv v + sp u_prev + su u`` (bit for bit the
    same, without temporaries); the interval's last row is the next sample's state.
    """
    dq_steps, v_steps, term, Hdq = buffers
    # Step-major (ns, N, n): broadcasting a joint vector over the steps is then a
    # long contiguous loop, not one of n = 7 (2.5x faster at a sweep's N).
    np.multiply(b.steps_sv, v, out=dq_steps)
    np.add(dq, dq_steps, out=dq_steps)
    np.multiply(b.steps_sp, u_prev, out=term)
    np.add(dq_steps, term, out=dq_steps)
    np.multiply(b.steps_su, u, out=term)
    np.add(dq_steps, term, out=dq_steps)
    np.multiply(b.steps_cv, v, out=v_steps)
    np.multiply(b.steps_cp, u_prev, out=term)
    np.add(v_steps, term, out=v_steps)
    np.multiply(b.steps_cu, u, out=term)
    np.add(v_steps, term, out=v_steps)
    # The per-point products read them as (N, ns, n) views (BLAS takes the row stride).
    dq_steps, v_steps = dq_steps.transpose(1, 0, 2), v_steps.transpose(1, 0, 2)
    if b.curved:
        np.matmul(dq_steps, b.Hz, out=Hdq)
    s_tool = _tool_height(b, dq_steps, Hdq if b.curved else None)
    v_tool = _tool_velocity(b, dq_steps, v_steps, Hdq if b.curved else None)
    return s_tool, v_tool, dq_steps[:, -1].copy(), v_steps[:, -1].copy()


def simulate(points, *, keep_signals=False):
    """Runs the reduced model for a batch of points (one Ts, duration and arm).

    Returns one dict per point: the metrics of ``metrics.compute_metrics`` on
    the model's signals, plus ``predicted_max_tcp_speed_m_per_s``,
    ``predicted_health_failure`` (that speed above the health limit, or the
    state diverged) and, with ``keep_signals``, the signals themselves.
    """
    points = list(points)
    ns, nl = _check_batch(points)
    b = _batch(points, ns)
    N, n, K = b.N, b.n, b.K
    dq, v, u_prev = np.zeros((N, n)), np.zeros((N, n)), np.zeros((N, n))
    y, vp = np.zeros(N), np.zeros(N)
    gamma = np.zeros((N, K * ns + 1))           # force of the step ending at each plant time
    tool = np.zeros((N, K * ns + 1))            # TCP z displacement at each plant time, m
    sensed, mode_k = np.zeros((N, K)), np.zeros((N, K))   # f_z and mode at the samples
    max_speed = np.zeros(N)
    states = [laws.SwitchState(np.zeros(6), np.full(6, np.nan), math.nan) for _ in points]
    # The switch's z mode and loss timer per point, as arrays (kept equal to ``states``).
    mode, lost = np.zeros(N), np.full(N, np.nan)
    buffers = [np.empty((ns, N, n)) for _ in range(3)] + [np.empty((N, ns, n))]
    virtual = None
    if b.virtual is not None:
        virtual = (np.zeros((b.virtual.index.size, 6)), np.zeros((b.virtual.index.size, 6)))
    last_handover = int(b.handover.max())
    for k in range(K):
        # (An int compare: past every point's handover no mask is needed.)
        approaching = k < b.handover if k < last_handover else None
        if approaching is not None:
            # The approach as the full kinematics gave it (no contact before k_h).
            dq[approaching] = b.recorded[0][approaching, k]
            v[approaching] = b.recorded[1][approaching, k]
        # The plant's first step of the interval, still under u_{k-1}: Drake
        # steps the plant at t_k before the controller, the switch and the
        # sensor hold sample it, so they see the state and the contact force
        # at t_k + h (docs/reduced_model.md, "sample timing").
        dq1 = dq + b.sv[:, 0] * v + b.sp[:, 0] * u_prev
        v1 = b.cv[:, 0] * v + b.cp[:, 0] * u_prev
        y, vp, first = _plate_interval(y, vp, _tool_height(b, dq[:, None, :]),
                                       _tool_velocity(b, dq1[:, None, :], v1[:, None, :]),
                                       b.plate, b.h)
        sample = first[:, 0]
        changed = np.flatnonzero(_switch_may_change(mode, lost, sample, b.threshold, b.release))
        if changed.size:
            _switch_step(states, changed, sample, b.sample_times[k], points)
            mode[changed] = [states[i].force_mode[_Z] for i in changed]
            lost[changed] = [states[i].lost_since[_Z] for i in changed]
        sensed[:, k], mode_k[:, k] = -sample, mode
        u, virtual = _command(b, k, dq1, v1, -sample, mode, virtual)
        if approaching is not None:
            u[approaching] = b.recorded[2][approaching, k]
            if virtual is not None:
                # The recorded approach ran with the virtual state at 0, exactly
                # what the law keeps without a force (no contact before k_h).
                held = approaching[b.virtual.index]
                virtual[0][held], virtual[1][held] = 0.0, 0.0
        s_tool, v_tool, dq, v = _tool_over_interval(b, dq, v, u_prev, u, buffers)
        tool[:, k * ns + 1:(k + 1) * ns + 1] = s_tool
        # The interval's other steps: each starts where the previous one ended.
        y, vp, block = _plate_interval(y, vp, s_tool[:, :-1], v_tool[:, 1:], b.plate, b.h)
        gamma[:, k * ns + 1] = sample
        gamma[:, k * ns + 2:(k + 1) * ns + 1] = block
        u_prev = u
        speed = np.linalg.norm(np.einsum("nij,nj->ni", b.J[:, 3:], v), axis=1)
        max_speed = np.maximum(max_speed, np.where(np.isfinite(speed), speed, np.inf))
    logged = _logged_signals(points[0], gamma, tool, sensed, mode_k, ns, nl)
    diverged = ~(np.isfinite(gamma).all(axis=1) & np.isfinite(max_speed))
    return [_point_metrics(points[i], {key: column[i] for key, column in logged.items()},
                           mode_k[i], max_speed[i], diverged[i], keep_signals)
            for i in range(N)]


def _logged_signals(p, gamma, tool, sensed, mode_k, ns, nl):
    """The run's logged signals rebuilt on the log grid, for the whole batch (N, L) at once.

    Logger publishes at t_j happen before the discrete updates at t_j, so a
    controller sample taken at t_k shows in ``force_z_N`` from the first log
    time after t_k; ``contact_force_z_N`` is the force of the plant step that
    ended at t_j; ``mode`` is the switch's output, the switch's latched
    selection, which shows a switch at t_k from the next log time on. The
    desired force is per point (``force_ref_z_N`` is formed in :func:`_point_metrics`).
    """
    steps = np.arange(0, gamma.shape[1], nl)
    held = np.searchsorted(np.arange(sensed.shape[1]) * ns, steps, side="left") - 1
    taken = np.clip(held, 0, None)
    return dict(time_s=np.broadcast_to(steps * p.plant_step_s, (gamma.shape[0], steps.size)),
                force_z_N=np.nan_to_num(np.where(held >= 0, sensed[:, taken], 0.0)),
                contact_force_z_N=np.nan_to_num(-gamma[:, steps]),
                mode=np.where(held >= 0, mode_k[:, taken], 0.0),
                tcp_z_displacement_m=tool[:, steps])


def _point_metrics(p, logged, mode_k, max_speed, diverged, keep_signals):
    """``compute_metrics`` on one point's logged signals (:func:`_logged_signals`).

    ``switch_time_s`` is, as the runner reports it, the sample time of the
    first switch (the switch's latched switch time).
    """
    ref = p.desired_force_N * (logged["mode"] > 0.5)
    signals = _Columns(time_s=logged["time_s"], force_z_N=logged["force_z_N"],
                       contact_force_z_N=logged["contact_force_z_N"], force_ref_z_N=ref,
                       mode=logged["mode"])
    out = compute_metrics(signals, failed=False, **p.metrics_kwargs)
    switched = np.flatnonzero(mode_k > 0.5)
    if switched.size:
        out["switch_time_s"] = float(switched[0] * p.period_s)
    out["predicted_max_tcp_speed_m_per_s"] = float(max_speed)
    out["predicted_health_failure"] = bool(diverged or max_speed > p.max_tcp_speed_m_per_s)
    if keep_signals:
        out["signals"] = {k: np.array(c.to_numpy()) for k, c in signals.items()}
        out["signals"]["tcp_z_displacement_m"] = logged["tcp_z_displacement_m"].copy()
    return out


def predict(points, *, batch_size=512):
    """:func:`simulate` over any list of points (grouped into compatible batches), in order."""
    points = list(points)
    groups = {}
    for i, p in enumerate(points):
        groups.setdefault((p.period_s, p.plant_step_s, p.log_period_s, p.duration_s,
                           p.num_joints), []).append(i)
    out = [None] * len(points)
    for indices in groups.values():
        for start in range(0, len(indices), batch_size):
            chunk = indices[start:start + batch_size]
            for i, result in zip(chunk, simulate([points[i] for i in chunk])):
                out[i] = result
    return out
