"""The peg-in-hole task as a reference sequence: approach, contact, insert, done / jammed.

A pure transition function (:func:`assembly_transition`) and a pure reference
(:func:`assembly_reference`) wrapped by the LeafSystem :class:`AssemblyTaskLatch`
inside the Diagram :class:`AssemblyTaskSequencer`, which replaces the experiment's
``CartesianApproachReference`` + ``ContactSwitch`` pair: it outputs the
controller's ``X_WT_desired``, ``V_WT_desired``, ``selection`` and
``F_TCP_W_desired`` and the task phase ``task_state`` (logged, not inferred
afterwards). It works with every controller of the project (hybrid,
admittance, impedance): "compliant" directions are requested as force
control with f_d = 0 (the admittance and impedance laws then drop their
stiffness in those rows; the hybrid law drives them by D^-1 f_e).

Phases (``task_state`` values), with the peg tip p measured from the
NOMINAL entrance N (the task does not know the fixture's pose error), the
insertion axis -z of W (the nominal hole is vertical), depth
``d = z_N - z_tip`` and the axial force ``f_a = -f_z`` (the tool pushing
down, in the hole's direction, gives f_a > 0):

0 APPROACH  position control; the tip moves at ``approach_speed_m_per_s`` to
            ``approach_height_m`` above N, then down along the axis at
            ``descent_speed_m_per_s`` (a guarded move).
            -> CONTACT when |f_a| > ``contact_threshold_N``;
            -> INSERT when d > ``entry_depth_m`` (entered without touching).
1 CONTACT   z force-controlled with f_d = -``insertion_force_N`` (pressing
            into the hole), ``compliant_directions`` force-controlled with
            f_d = 0 (a chamfer can guide the peg), the rest position-held at
            the contact pose.
            With ``spiral_after_s`` set: after that long in contact without
            entering, x and y become position-controlled along an Archimedean
            spiral around the contact point (pitch ``spiral_pitch_m`` per
            turn, path speed ``spiral_speed_m_per_s``) while z keeps pressing,
            until the peg drops in or the radius exceeds
            ``spiral_max_radius_m``.
            -> INSERT when d > ``entry_depth_m``, or, searching, when d has
            grown by ``spiral_drop_m`` since the contact (over the hole);
            -> JAMMED after ``contact_timeout_s`` without entering, or past
            the spiral's largest radius (missed the hole: the peg sits on
            the top face).
2 INSERT    as CONTACT.
            -> DONE when d >= ``target_depth_m``;
            -> JAMMED when the depth has grown by less than
            ``jam_progress_m`` over ``jam_window_s`` (pushing with no
            progress), or |f| > ``max_force_N``.
3 DONE      position hold at the pose where it ended (all rows position).
4 JAMMED    position hold likewise.

Any phase but DONE goes to JAMMED at ``time_limit_s`` (timeout). DONE and
JAMMED are final. The reason of a JAMMED is held in state
(``jam_reason``: 1 timeout, 2 no progress, 3 force limit, 4 missed).

Timing: the state is latched by a periodic update every ``period_s`` (the
controller's Ts) from t = 0; the outputs are functions of the latched state
and time only (no direct feedthrough), so a transition detected at sample k
reaches the controller at sample k + 1.
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer

from hybrid_systems.config import DIRECTION_NAMES
from hybrid_systems.control import laws
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.config import AssemblyTask
from hybrid_systems.per_step_dispatch import no_python_witness_functions

__all__ = [
    "APPROACH",
    "CONTACT",
    "INSERT",
    "DONE",
    "JAMMED",
    "PHASE_NAMES",
    "JAM_REASONS",
    "TaskState",
    "initial_task_state",
    "assembly_transition",
    "approach_path",
    "spiral_offset",
    "assembly_reference",
    "AssemblyTaskSequencer",
    "AssemblyTaskLatch",
    "TASK_OUTPUT_SIZES",
]

APPROACH, CONTACT, INSERT, DONE, JAMMED = 0, 1, 2, 3, 4
#: The sequencer's output ports and their sizes, in port order.
TASK_OUTPUT_SIZES = {"X_WT_desired": 7, "V_WT_desired": 6, "selection": 6,
                     "F_TCP_W_desired": 6, "task_state": 1}
PHASE_NAMES = ("approach", "contact", "insert", "done", "jammed")
JAM_REASONS = {0: "", 1: "timeout", 2: "no progress", 3: "force limit", 4: "missed the hole"}


@dataclass(frozen=True)
class TaskState:
    """The task's latched state (also its discrete state vector, in this order)."""

    phase: int = APPROACH
    phase_since_s: float = 0.0
    hold_position_W: tuple = (np.nan, np.nan, np.nan)   # tip position held, m
    window_depth_m: float = np.nan                       # depth at the window start
    window_since_s: float = np.nan
    contact_time_s: float = np.nan                       # first contact (NaN before)
    end_time_s: float = np.nan                           # DONE / JAMMED time
    jam_reason: int = 0

    SIZE = 10

    def to_vector(self):
        return np.array([self.phase, self.phase_since_s, *self.hold_position_W,
                         self.window_depth_m, self.window_since_s, self.contact_time_s,
                         self.end_time_s, self.jam_reason], dtype=float)

    @staticmethod
    def from_vector(x):
        # One conversion to Python floats (the same values as float(x[i]); element-wise
        # NumPy indexing cost more than the rest of the decoding).
        v = np.asarray(x, dtype=float).tolist()
        return TaskState(int(round(v[0])), v[1], tuple(v[2:5]), v[5], v[6], v[7], v[8],
                         int(round(v[9])))


def initial_task_state():
    return TaskState()


def validate_task(config):
    """Checks an AssemblyTask; returns the compliant row indices (spatial order)."""
    if not isinstance(config, AssemblyTask):
        raise ConfigError("expected an AssemblyTask", field="task", value=type(config).__name__)
    for name in ("period_s", "approach_height_m", "approach_speed_m_per_s",
                 "descent_speed_m_per_s", "contact_threshold_N", "insertion_force_N",
                 "entry_depth_m", "target_depth_m", "jam_progress_m", "jam_window_s",
                 "contact_timeout_s", "max_force_N", "time_limit_s", "spiral_pitch_m",
                 "spiral_speed_m_per_s", "spiral_max_radius_m", "spiral_drop_m"):
        value = getattr(config, name)
        if not (value is not None and np.isfinite(value) and value > 0):
            raise ConfigError("must be > 0", field=f"task.{name}", value=value)
    if config.spiral_after_s is not None and not (np.isfinite(config.spiral_after_s)
                                                  and config.spiral_after_s > 0):
        raise ConfigError("must be > 0 or None", field="task.spiral_after_s",
                          value=config.spiral_after_s)
    if config.target_depth_m <= config.entry_depth_m:
        raise ConfigError("must exceed entry_depth_m", field="task.target_depth_m",
                          value=config.target_depth_m, allowed=f"> {config.entry_depth_m}")
    rows = laws.direction_indices(config.compliant_directions,
                                  parameter="task.compliant_directions")
    if 5 in rows.tolist():
        raise ConfigError("z carries the insertion force; it cannot be compliant",
                          field="task.compliant_directions", value=config.compliant_directions,
                          allowed=[d for d in DIRECTION_NAMES if d != "z"])
    return rows


def assembly_transition(state, *, time_s, tip_position_W, force_W, entrance_W, config):
    """The next TaskState from the latched one and the sampled measurements.

    ``tip_position_W`` (3): peg tip in W; ``force_W`` (6): measured wrench
    [torque; force] (tool on environment, W); ``entrance_W`` (3): nominal
    entrance centre. Pure: no state outside the arguments.
    """
    # Python floats (the same values; NumPy's per-call cost on 3- and 6-vectors
    # exceeded the arithmetic).
    hold = tuple(np.asarray(tip_position_W, dtype=float).tolist())
    f = np.asarray(force_W, dtype=float).tolist()
    depth = float(entrance_W[2]) - hold[2]
    axial = -f[5]
    t = float(time_s)
    phase = state.phase

    def go(new_phase, **kw):
        return replace(state, phase=new_phase, phase_since_s=t, **kw)

    if phase in (DONE, JAMMED):
        return state
    if t >= config.time_limit_s:
        return go(JAMMED, hold_position_W=hold, end_time_s=t, jam_reason=1)
    if phase == APPROACH:
        if abs(axial) > config.contact_threshold_N:
            return go(CONTACT, hold_position_W=hold, contact_time_s=t, window_depth_m=depth,
                      window_since_s=t)
        if depth > config.entry_depth_m:
            return go(INSERT, hold_position_W=hold, window_depth_m=depth, window_since_s=t)
        return state
    # CONTACT or INSERT
    if _largest_magnitude(f[3], f[4], f[5]) > config.max_force_N:
        return go(JAMMED, hold_position_W=hold, end_time_s=t, jam_reason=3)
    if phase == CONTACT:
        if depth > config.entry_depth_m:
            return go(INSERT, hold_position_W=hold, window_depth_m=depth, window_since_s=t)
        if t - state.phase_since_s >= config.contact_timeout_s:
            return go(JAMMED, hold_position_W=hold, end_time_s=t, jam_reason=4)
        spiral = spiral_offset(t - state.phase_since_s, config)
        if spiral is not None:
            if depth - state.window_depth_m > config.spiral_drop_m:
                # Dropped into the funnel: stop searching, insert compliantly.
                return go(INSERT, hold_position_W=hold, window_depth_m=depth, window_since_s=t)
            if float(np.hypot(*spiral[0])) > config.spiral_max_radius_m:
                return go(JAMMED, hold_position_W=hold, end_time_s=t, jam_reason=4)
        return state
    # INSERT
    if depth >= config.target_depth_m:
        return go(DONE, hold_position_W=hold, end_time_s=t)
    if t - state.window_since_s >= config.jam_window_s:
        if depth - state.window_depth_m < config.jam_progress_m:
            return go(JAMMED, hold_position_W=hold, end_time_s=t, jam_reason=2)
        return replace(state, window_depth_m=depth, window_since_s=t)
    return state


def _largest_magnitude(*values):
    """max |v| as np.max(np.abs(values)) gives it: NaN when any value is NaN."""
    magnitudes = [abs(v) for v in values]
    if any(m != m for m in magnitudes):
        return math.nan
    return max(magnitudes)


def approach_path(t, *, start_W, entrance_W, config):
    """Tip position and velocity of the APPROACH reference at time t (from t = 0).

    A straight move at ``approach_speed_m_per_s`` from ``start_W`` to the
    approach point ``entrance + [0, 0, approach_height]``, then down along -z
    at ``descent_speed_m_per_s`` without end (contact or entry ends it).
    """
    return _approach_at(t, approach_geometry(start_W=start_W, entrance_W=entrance_W,
                                            config=config), config)


def approach_geometry(*, start_W, entrance_W, config):
    """The constants of :func:`approach_path`: (start, approach point, leg, its
    length, the leg's duration, its unit vector or None for a zero leg)."""
    p0 = np.asarray(start_W, dtype=float)
    p_a = np.asarray(entrance_W, dtype=float) + np.array([0.0, 0.0, config.approach_height_m])
    leg = p_a - p0
    length = float(np.linalg.norm(leg))
    duration = length / config.approach_speed_m_per_s
    u = leg / length if duration > 0.0 else None
    return p0, p_a, leg, length, duration, u


def _approach_at(t, geometry, config):
    p0, p_a, _, _, duration, u = geometry
    if t < duration:
        return p0 + config.approach_speed_m_per_s * t * u, config.approach_speed_m_per_s * u
    v = np.array([0.0, 0.0, -config.descent_speed_m_per_s])
    return p_a + (t - duration) * v, v


def spiral_offset(time_in_contact_s, config):
    """Lateral offset and velocity (2,) each of the spiral search, or None (not searching).

    Archimedean spiral ``r = b theta``, ``b = pitch / (2 pi)``, followed at the path
    speed v: with the arc length ``s ~ b theta^2 / 2`` (exact for large theta, the
    spiral starts at the centre), ``theta = sqrt(2 v tau / b)``, tau the time since the
    search started.
    """
    if config.spiral_after_s is None or time_in_contact_s < config.spiral_after_s:
        return None
    tau = time_in_contact_s - config.spiral_after_s
    b = config.spiral_pitch_m / (2.0 * np.pi)
    v = config.spiral_speed_m_per_s
    theta = np.sqrt(2.0 * v * tau / b)
    r = b * theta
    c, s = np.cos(theta), np.sin(theta)
    offset = np.array([r * c, r * s])
    if theta == 0.0:
        return offset, np.zeros(2)
    theta_dot = v / (b * theta)          # from s' = b theta theta' = v
    velocity = b * theta_dot * np.array([c - theta * s, s + theta * c])
    return offset, velocity


def assembly_reference(state, time_s, *, start_W, entrance_W, config, compliant_rows,
                       approach=None):
    """(tip position (3), tip velocity (3), selection (6), F_desired (6)) for the controller.

    ``approach``: :func:`approach_geometry` of the same arguments, when the
    caller keeps it (it is constant); None: computed here.
    """
    selection = np.zeros(6)
    wrench = np.zeros(6)
    if state.phase == APPROACH:
        if approach is None:
            approach = approach_geometry(start_W=start_W, entrance_W=entrance_W, config=config)
        p, v = _approach_at(time_s, approach, config)
        return p, v, selection, wrench
    p = np.asarray(state.hold_position_W, dtype=float)
    v = np.zeros(3)
    if state.phase in (CONTACT, INSERT):
        selection[5] = 1.0
        selection[compliant_rows] = 1.0
        wrench[5] = -config.insertion_force_N
        spiral = (spiral_offset(time_s - state.phase_since_s, config)
                  if state.phase == CONTACT else None)
        if spiral is not None:
            # Searching: x, y follow the spiral in position control, z keeps pressing.
            p = p + np.array([spiral[0][0], spiral[0][1], 0.0])
            v = np.array([spiral[1][0], spiral[1][1], 0.0])
            selection[3:5] = 0.0
    return p, v, selection, wrench


@no_python_witness_functions
class AssemblyTaskLatch(LeafSystem):
    """
    .. pydrake_system::

        name: AssemblyTaskLatch
        input_ports:
        - estimated_state
        - F_TCP_W_measured
        output_ports:
        - X_WT_desired
        - V_WT_desired
        - selection
        - F_TCP_W_desired
        - task_state
        - task_outputs

    The Python part of :class:`AssemblyTaskSequencer` (use that): the
    peg-in-hole sequence of the module docstring. Every ``period_s`` (from
    t = 0) it computes the peg tip's position from ``estimated_state`` (2n:
    q, v of the arm; the kinematics use the plant's own context) and, with the
    measured wrench ``F_TCP_W_measured`` (6), latches
    :func:`assembly_transition`. Outputs, from the latched state and time
    (:func:`assembly_reference`), no direct feedthrough:
    ``X_WT_desired`` (7, [qw qx qy qz x y z]: the TCP pose whose tip is at the
    reference, orientation of the initial pose), ``V_WT_desired`` (6),
    ``selection`` (6), ``F_TCP_W_desired`` (6) and ``task_state`` (1: the
    phase 0..4); ``task_outputs`` (26) is the five in this order, one Python
    call for all of them.

    Preconditions: ``plant`` finalized; ``tip_frame`` fixed to the TCP's body
    (its offset from the TCP is constant); the nominal hole is vertical (axis
    W z).
    """

    def __init__(self, plant, config, *, entrance_W, q0, model_instance=None,
                 tcp_frame="tcp", tip_frame="tcp"):
        LeafSystem.__init__(self)
        self._compliant = validate_task(config)
        if not plant.is_finalized():
            raise ConfigError("the plant must be finalized", field="plant")
        self._config = config
        self._plant = plant
        self._instance = model_instance
        n = plant.num_positions(model_instance) if model_instance is not None else \
            plant.num_positions()
        self._n = n
        self._entrance = np.asarray(entrance_W, dtype=float)
        if self._entrance.shape != (3,):
            raise DimensionError(f"entrance_W must have shape (3,); got {self._entrance.shape}")
        self._tcp = plant.GetFrameByName(tcp_frame)
        self._tip = plant.GetFrameByName(tip_frame)
        self._ctx = plant.CreateDefaultContext()
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (n,):
            raise DimensionError(f"q0 must have shape ({n},); got {q0.shape}")
        self._set_q(q0)
        X_WT0 = self._tcp.CalcPoseInWorld(self._ctx)
        X_WP0 = self._tip.CalcPoseInWorld(self._ctx)
        # Tip in the TCP frame (constant) and the held orientation.
        self._p_TP = X_WT0.inverse().multiply(X_WP0.translation())
        self._R_WT0 = X_WT0.rotation()
        q = self._R_WT0.ToQuaternion()
        self._quaternion = np.array([q.w(), q.x(), q.y(), q.z()])
        self._start = X_WP0.translation().copy()
        # Constants of every output evaluation, computed once: the TCP's offset from
        # the tip in W (held orientation) and the approach leg.
        self._tip_to_tcp_W = self._R_WT0.multiply(self._p_TP)
        self._approach = approach_geometry(start_W=self._start, entrance_W=self._entrance,
                                           config=config)

        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._force_port = self.DeclareVectorInputPort("F_TCP_W_measured", 6)
        self._index = self.DeclareDiscreteState(initial_task_state().to_vector())
        # The latched state decoded once per state value: the latch and the
        # outputs of one sample share one decoding through a one-entry memo of
        # the pure TaskState.from_vector, keyed by the vector's bytes (a cache
        # entry would be one more call into Python per sample; the state changes
        # only at a transition, so most samples decode nothing).
        self._decoded_key, self._decoded_state = None, None
        # task_outputs of the last latched state whose reference is constant in time.
        self._outputs_key, self._outputs = None, None
        latched = {self.discrete_state_ticket(self._index)}
        xd = latched | {self.time_ticket()}
        self.DeclarePeriodicDiscreteUpdateEvent(config.period_s, 0.0, self._latch)
        self.DeclareVectorOutputPort("X_WT_desired", 7, self._calc_pose, prerequisites_of_calc=xd)
        self.DeclareVectorOutputPort("V_WT_desired", 6, self._calc_twist, prerequisites_of_calc=xd)
        self.DeclareVectorOutputPort("selection", 6, self._calc_selection,
                                     prerequisites_of_calc=xd)
        self.DeclareVectorOutputPort("F_TCP_W_desired", 6, self._calc_wrench,
                                     prerequisites_of_calc=xd)
        self.DeclareVectorOutputPort("task_state", 1, self._calc_phase,
                                     prerequisites_of_calc=latched)
        self.DeclareVectorOutputPort("task_outputs", sum(TASK_OUTPUT_SIZES.values()),
                                     self._calc_outputs, prerequisites_of_calc=xd)

    def _set_q(self, q):
        if self._instance is None:
            self._plant.SetPositions(self._ctx, q)
        else:
            self._plant.SetPositions(self._ctx, self._instance, q)

    def tip_position(self, q):
        self._set_q(q)
        return self._tip.CalcPoseInWorld(self._ctx).translation()

    def _state(self, context):
        x = context.get_discrete_state(self._index).get_value()
        key = x.tobytes()
        if key != self._decoded_key:
            self._decoded_key, self._decoded_state = key, TaskState.from_vector(x)
        return self._decoded_state

    def _latch(self, context, discrete_state):
        state = self._state(context)
        if state.phase in (DONE, JAMMED):
            # Final: assembly_transition returns the state whatever it reads, so
            # the inputs and the tip's kinematics are not needed (nothing to write).
            return
        x = self._state_port.Eval(context)
        new = assembly_transition(state, time_s=context.get_time(),
                                  tip_position_W=self.tip_position(x[:self._n]),
                                  force_W=self._force_port.Eval(context),
                                  entrance_W=self._entrance, config=self._config)
        # assembly_transition returns the state itself when nothing changes, and
        # Drake preloads the update with the current values: nothing to write then.
        if new is not state:
            discrete_state.get_mutable_vector(self._index).SetFromVector(new.to_vector())

    def _reference(self, context):
        return assembly_reference(self._state(context), context.get_time(), start_W=self._start,
                                  entrance_W=self._entrance, config=self._config,
                                  compliant_rows=self._compliant, approach=self._approach)

    def _calc_pose(self, context, output):
        p_tip = self._reference(context)[0]
        p_tcp = p_tip - self._tip_to_tcp_W
        output.SetFromVector(np.concatenate([self._quaternion, p_tcp]))

    def _calc_twist(self, context, output):
        output.SetFromVector(np.concatenate([np.zeros(3), self._reference(context)[1]]))

    def _calc_selection(self, context, output):
        output.SetFromVector(self._reference(context)[2])

    def _calc_wrench(self, context, output):
        output.SetFromVector(self._reference(context)[3])

    def _calc_phase(self, context, output):
        output.SetAtIndex(0, float(self._state(context).phase))

    def _calc_outputs(self, context, output):
        # The values of the five ports above, concatenated in TASK_OUTPUT_SIZES' order.
        state = self._state(context)
        key = self._decoded_key
        if key == self._outputs_key:
            # Latched state unchanged and its reference independent of time:
            # the vector computed for it before.
            output.SetFromVector(self._outputs)
            return
        p_tip, v, selection, wrench = self._reference(context)
        p_tcp = p_tip - self._tip_to_tcp_W
        outputs = np.concatenate([self._quaternion, p_tcp, np.zeros(3), v, selection, wrench,
                                  [float(state.phase)]])
        output.SetFromVector(outputs)
        if self._reference_is_constant(state):
            self._outputs_key, self._outputs = key, outputs
            outputs.flags.writeable = False

    def _reference_is_constant(self, state):
        """Whether assembly_reference depends on the latched state only, not on time:
        every phase but APPROACH (the approach path) and a CONTACT that may search
        (the spiral)."""
        if state.phase == APPROACH:
            return False
        return state.phase != CONTACT or self._config.spiral_after_s is None

    def task_state(self, context):
        """The latched TaskState, from the root or this system's context."""
        try:
            context = self.GetMyContextFromRoot(context)
        except RuntimeError:
            pass
        return self._state(context)


class AssemblyTaskSequencer(Diagram):
    """
    .. pydrake_system::

        name: AssemblyTaskSequencer
        input_ports:
        - estimated_state
        - F_TCP_W_measured
        output_ports:
        - X_WT_desired
        - V_WT_desired
        - selection
        - F_TCP_W_desired
        - task_state

    The peg-in-hole sequence of the module docstring: an
    :class:`AssemblyTaskLatch` (the state, its periodic latch and the
    reference, in Python) whose ``task_outputs`` a C++ ``Demultiplexer``
    splits into the five output ports (sizes 7, 6, 6, 6, 1; meanings as the
    latch's ports of the same names). Per sample, Drake calls into Python for
    the latch, one decoding of the state and one output evaluation, instead
    of once per port read (the controller reads three or four, the logger
    three; a call into Python costs more than the work: docs/benchmarks.md).
    The values are the latch's own ports', copied.

    Arguments and preconditions as :class:`AssemblyTaskLatch`.
    """

    def __init__(self, plant, config, *, entrance_W, q0, model_instance=None,
                 tcp_frame="tcp", tip_frame="tcp"):
        Diagram.__init__(self)
        builder = DiagramBuilder()
        latch = builder.AddNamedSystem("latch", AssemblyTaskLatch(
            plant, config, entrance_W=entrance_W, q0=q0, model_instance=model_instance,
            tcp_frame=tcp_frame, tip_frame=tip_frame))
        split = builder.AddNamedSystem("outputs",
                                       Demultiplexer(list(TASK_OUTPUT_SIZES.values())))
        builder.Connect(latch.GetOutputPort("task_outputs"), split.get_input_port())
        for name in ("estimated_state", "F_TCP_W_measured"):
            builder.ExportInput(latch.GetInputPort(name), name)
        for index, name in enumerate(TASK_OUTPUT_SIZES):
            builder.ExportOutput(split.get_output_port(index), name)
        builder.BuildInto(self)
        self._latch = latch

    @property
    def latch(self):
        """The AssemblyTaskLatch inside."""
        return self._latch

    def tip_position(self, q):
        return self._latch.tip_position(q)

    def task_state(self, context):
        """The latched TaskState, from the root context or this diagram's own."""
        try:
            context = self._latch.GetMyContextFromRoot(context)
        except RuntimeError:
            context = self.GetSubsystemContext(self._latch, context)
        return self._latch.task_state(context)
