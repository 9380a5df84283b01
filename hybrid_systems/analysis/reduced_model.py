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

import math
from types import SimpleNamespace

import numpy as np

from hybrid_systems import config as cfg
from hybrid_systems.analysis.reduced_point import (STATEFUL_VARIANTS, arm_interval_matrices,
                                                   law_matrices)
from hybrid_systems.control import compliance_laws as cl
from hybrid_systems.control import laws
from hybrid_systems.control.switch_reference import straight_approach
from hybrid_systems.errors import ConfigError
from hybrid_systems.metrics import compute_metrics

__all__ = ["MODEL_NAME", "DEVELOPED_ON_SWEEPS", "simulate", "predict", "PREDICTED_COLUMNS"]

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

_Z = cfg.DIRECTION_NAMES.index("z")

#: Metrics of ``compute_metrics`` the model predicts (its ``predicted_*`` columns).
PREDICTED_COLUMNS = ("contact_onsets", "peak_contact_force_N", "controlled_peak_force_N",
                     "force_rebound_fraction", "force_settling_time_s", "switch_time_s",
                     "final_force_N")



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
    p0, N, n = points[0], len(points), points[0].num_joints
    K = int(round(p0.duration_s / p0.period_s))
    b = SimpleNamespace(N=N, n=n, K=K, ns=ns, h=p0.plant_step_s,
                        sample_times=np.arange(K) * p0.period_s)
    b.x_ref, b.v_ref = _references(points, b.sample_times)
    b.J = np.stack([p.jacobian for p in points])                  # (N, 6, n)
    Jz = b.J[:, _Z, :]
    b.Jz = Jz
    b.cv, b.cp, b.cu, b.sv, b.sp, b.su = arm_interval_matrices(points, ns)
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
    index = np.array([i for i, p in enumerate(points) if p.variant in STATEFUL_VARIANTS], dtype=int)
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
    arm_interval_matrices).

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


def predict(points, *, batch_size=512, keep_signals=False):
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
            for i, result in zip(chunk, simulate([points[i] for i in chunk],
                                                 keep_signals=keep_signals)):
                out[i] = result
    return out
