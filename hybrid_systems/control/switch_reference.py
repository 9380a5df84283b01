"""The contact switch and the Cartesian reference of Fig. 1: the systems beside
the controller that decide what it regulates (the selection S and f_d) and
where it goes (X_WT_desired). Re-exported by ``hybrid_systems.control.systems``.
"""

import math

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, ValueProducer

from hybrid_systems.config import DIRECTION_NAMES, CartesianApproach, ContactSwitchConfig
from hybrid_systems.control import laws
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.per_step_dispatch import no_python_witness_functions
from pydrake.systems.primitives import (
    ConstantVectorSource, Demultiplexer, Multiplexer, TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

__all__ = ["ContactSwitch", "CartesianApproachReference", "straight_approach",
           "pose_vector_from_transform"]


def pose_vector_from_transform(X):
    """[qw qx qy qz x y z] of a RigidTransform (Drake's floating-body order)."""
    quat = X.rotation().ToQuaternion()
    p = X.translation()
    return np.array([quat.w(), quat.x(), quat.y(), quat.z(), p[0], p[1], p[2]])




def _check_positive(value, field, *, allow_zero=False, allow_none=False):
    if value is None and allow_none:
        return
    ok = value is not None and np.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ConfigError("out of range", field=field, value=value,
                          allowed=">= 0" if allow_zero else "> 0")


@no_python_witness_functions
class ContactSwitch(LeafSystem):
    """
    .. pydrake_system::

        name: ContactSwitch
        input_ports:
        - F_TCP_W_measured
        output_ports:
        - selection
        - F_TCP_W_desired
        - mode
        - latched_mode
        - latched_selection
        - switch_time

    Switches the configured directions from position to force control on
    contact (the paper's section 5: S_z = 1 once |f_z| > 0.3 N, then f_d = 0),
    with optional hysteresis and return to position control
    (:func:`laws.contact_switch_transition`).

    Timing: the state (mode, loss timer, first switch time) is latched by a
    periodic update every ``period_s`` starting at t = 0. The outputs are the
    transition applied to the latched state AND the current input at the
    current time, i.e. exactly what the next latch will store. A controller
    that samples ``selection`` at the same instants therefore sees the switch
    at the very sample whose force crossed the threshold, not one period
    later.

    Outputs: ``selection`` (6, 0/1 per spatial direction of W),
    ``F_TCP_W_desired`` (6, [torque; force] in W: ``desired_force`` in each
    force-controlled switched direction, 0 elsewhere), ``mode`` (1: 0
    position, 1 force, of the first switched direction), ``latched_mode`` (1:
    the mode held in state since the latest sample, i.e. the mode the
    controller acts on; no feedthrough), ``latched_selection`` (6: the held
    selection, a state output port, which the runner logs without a Python
    call per sample), ``switch_time``
    (1: time of the first switch, NaN before).

    ``initial_force_controlled`` starts the switched directions in force
    control (free-motion demonstrations of a fixed selection).

    Preconditions: directions are names of DIRECTION_NAMES (axes of W);
    thresholds > 0.
    """

    _LOST, _TIME = slice(0, 6), 6

    def __init__(self, config, *, period_s):
        LeafSystem.__init__(self)
        if not isinstance(config, ContactSwitchConfig):
            raise ConfigError("expected a ContactSwitchConfig", field="contact_switch",
                              value=type(config).__name__, allowed=["ContactSwitchConfig"])
        period = config.period_s if config.period_s is not None else period_s
        _check_positive(period, "contact_switch.period_s")
        _check_positive(config.threshold_N, "contact_switch.threshold_N")
        _check_positive(config.threshold_N_m, "contact_switch.threshold_N_m")
        release = config.release_threshold_N
        if release is not None and not (0.0 < release <= config.threshold_N):
            raise ConfigError("release threshold out of range",
                              field="contact_switch.release_threshold_N", value=release,
                              allowed=f"0 < release <= threshold_N = {config.threshold_N}")
        _check_positive(config.return_to_position_after_s,
                        "contact_switch.return_to_position_after_s", allow_none=True)
        indices = laws.direction_indices(config.directions, parameter="contact_switch.directions")
        if len(indices) == 0:
            raise ConfigError("at least one direction is needed", field="contact_switch.directions",
                              value=[], allowed=list(DIRECTION_NAMES))
        desired = np.asarray(config.desired_force, dtype=float)
        if desired.shape != (len(indices),):
            raise DimensionError(
                f"contact_switch.desired_force must have one value per direction "
                f"({len(indices)}: {list(config.directions)}); got {desired.tolist()}")
        self._period = float(period)
        self._first = int(indices[0])
        self._switched = np.zeros(6, dtype=bool)
        self._switched[indices] = True
        self._desired = np.zeros(6)
        self._desired[indices] = desired
        self._desired_list = self._desired.tolist()
        self._threshold = np.array([config.threshold_N_m] * 3 + [config.threshold_N] * 3)
        ratio = 1.0 if release is None else release / config.threshold_N
        # Rotational directions use the same release ratio as the translational ones.
        self._release = self._threshold * ratio
        self._return_after = config.return_to_position_after_s
        # The same constants as tuples of Python floats / bools, the form the
        # transition reads without converting.
        self._switched_tuple = tuple(bool(s) for s in self._switched.tolist())
        self._threshold_tuple = tuple(self._threshold.tolist())
        self._release_tuple = tuple(self._release.tolist())

        self._force_port = self.DeclareVectorInputPort("F_TCP_W_measured", 6)
        initial_mode = (self._switched.astype(float) if config.initial_force_controlled
                        else np.zeros(6))
        # Two groups: the held selection (its own group, so a state output port
        # serves it without a Python call) and the loss timers plus switch time.
        self._mode_index = self.DeclareDiscreteState(initial_mode)
        self._state_index = self.DeclareDiscreteState(np.full(7, np.nan))
        # The transition of the current context, computed once and shared by
        # the latch and every output (the controller reads two of them at
        # each sample); it depends on time, state and the force input.
        self._transition = self.DeclareCacheEntry(
            description="contact switch transition",
            value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(None),
                                         calc=self._calc_transition),
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket(),
                                   self.input_port_ticket(self._force_port.get_index())})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._latch)
        self.DeclareVectorOutputPort("selection", 6, self._calc_selection)
        if self._desired_is_zero():
            # f_d = +0.0 in every direction whatever the mode: computed once, never
            # invalidated (no call into Python per sample for a constant).
            self.DeclareVectorOutputPort("F_TCP_W_desired", 6, self._calc_desired,
                                         prerequisites_of_calc={self.nothing_ticket()})
        else:
            self.DeclareVectorOutputPort("F_TCP_W_desired", 6, self._calc_desired)
        self.DeclareVectorOutputPort("mode", 1, self._calc_mode)
        self.DeclareVectorOutputPort(
            "latched_mode", 1, self._calc_latched_mode,
            prerequisites_of_calc={self.discrete_state_ticket(self._mode_index)})
        self.DeclareStateOutputPort("latched_selection", self._mode_index)
        self.DeclareVectorOutputPort("switch_time", 1, self._calc_switch_time)

    @property
    def period_s(self):
        return self._period

    def _desired_is_zero(self):
        """True when every desired force is +0.0: F_TCP_W_desired is then +0.0 in
        each direction in either mode (a -0.0 would show the mode in its sign)."""
        return all(d == 0.0 and math.copysign(1.0, d) > 0.0 for d in self._desired_list)

    def _next(self, context):
        """The transition at ``context`` (cached: computed once per context)."""
        return self._transition.Eval(context)

    def _calc_transition(self, context, value):
        value.set_value(self._compute_next(context))

    def _compute_next(self, context):
        mode = context.get_discrete_state(self._mode_index).get_value()
        x = context.get_discrete_state(self._state_index).get_value()
        f = self._force_port.Eval(context)
        # The transition reads its inputs into new arrays: no copies needed here.
        state = laws.SwitchState(mode, x[self._LOST], float(x[self._TIME]))
        # |f| on Python floats: the same values as np.abs(f).
        return laws.contact_switch_transition(
            state, tuple([abs(v) for v in f.tolist()]), context.get_time(),
            switched=self._switched_tuple, threshold=self._threshold_tuple,
            release=self._release_tuple, return_after_s=self._return_after)

    def _latch(self, context, discrete_state):
        new = self._next(context)
        discrete_state.get_mutable_vector(self._mode_index).SetFromVector(new.force_mode)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            np.concatenate([new.lost_since, [new.switch_time]]))

    def _calc_selection(self, context, output):
        output.SetFromVector(self._next(context).force_mode)

    def _calc_desired(self, context, output):
        mode = self._next(context).force_mode.tolist()
        output.SetFromVector(
            np.array([d if m > 0.5 else 0.0 for m, d in zip(mode, self._desired_list)]))

    def _calc_mode(self, context, output):
        output.SetAtIndex(0, self._next(context).force_mode[self._first])

    def _calc_latched_mode(self, context, output):
        x = context.get_discrete_state(self._mode_index).get_value()
        output.SetAtIndex(0, x[self._first])

    def _calc_switch_time(self, context, output):
        output.SetAtIndex(0, self._next(context).switch_time)

    def _own_context(self, context):
        try:
            return self.GetMyContextFromRoot(context)
        except RuntimeError:
            return context

    def latched_switch_time(self, context):
        """Time of the first switch to force control held in state (NaN before), s.

        ``context``: the root (Diagram) context or this system's own context.
        """
        x = self._own_context(context).get_discrete_state(self._state_index).get_value()
        return float(x[self._TIME])

    def latched_selection(self, context):
        """The selection held in state (6), without the current input."""
        x = self._own_context(context).get_discrete_state(self._mode_index).get_value()
        return x.copy()

    @property
    def first_switched_index(self):
        """Index (spatial order) of the first switched direction: what ``mode`` reports."""
        return self._first


def straight_approach(t, p_start, direction, speed, distance, delay):
    """Position and velocity of a straight approach at time t.

    ``s(t) = speed * clip(t - delay, 0, distance / speed)``; p = p_start + s u,
    v = speed u while moving, on the closed interval [delay, delay + distance /
    speed] (the convention of a first-order-hold trajectory's derivative), 0
    before and after (speed 0: always at p_start).
    """
    if speed <= 0.0 or distance <= 0.0:
        return np.asarray(p_start, dtype=float).copy(), np.zeros(3)
    duration = distance / speed
    tau = t - delay
    if tau < 0.0:
        return np.asarray(p_start, dtype=float).copy(), np.zeros(3)
    if tau > duration:
        return np.asarray(p_start) + distance * np.asarray(direction), np.zeros(3)
    return np.asarray(p_start) + speed * tau * np.asarray(direction), speed * np.asarray(direction)


class CartesianApproachReference(Diagram):
    """
    .. pydrake_system::

        name: CartesianApproachReference
        input_ports: []
        output_ports:
        - X_WT_desired
        - V_WT_desired

    The experiment's reference: the TCP starts at X_WT0 shifted by
    ``start_offset_m``, waits ``start_delay_s``, moves ``distance_m`` along the
    unit ``direction`` at ``speed_m_per_s`` and holds; the orientation stays
    that of X_WT0. A pure function of time (no state):
    ``X_WT_desired`` = [qw qx qy qz x y z], ``V_WT_desired`` = [0; v].

    Built from Drake's C++ systems (one first-order-hold TrajectorySource of
    [quaternion; position] with its derivative, split by a Demultiplexer; with a
    -0.0 in the quaternion, the position's trajectory with constant sources and
    multiplexers), so it adds no Python call to the simulation's steps;
    :meth:`position_at` evaluates the same reference in Python
    (``straight_approach``) for post-processing.

    Preconditions: direction non-zero (it is normalized), speed, distance and
    delay >= 0.
    """

    def __init__(self, config, X_WT0):
        Diagram.__init__(self)
        if not isinstance(config, CartesianApproach):
            raise ConfigError("expected a CartesianApproach", field="reference",
                              value=type(config).__name__, allowed=["CartesianApproach"])
        direction = np.asarray(config.direction, dtype=float)
        if direction.shape != (3,):
            raise DimensionError(f"reference.direction must have 3 entries; got {direction.tolist()}")
        norm = float(np.linalg.norm(direction))
        if not norm > 1e-12:
            raise ConfigError("must be non-zero", field="reference.direction",
                              value=direction.tolist(), allowed="a non-zero 3-vector")
        for name in ("speed_m_per_s", "distance_m", "start_delay_s"):
            _check_positive(getattr(config, name), f"reference.{name}", allow_zero=True)
        offset = np.asarray(config.start_offset_m, dtype=float)
        if offset.shape != (3,):
            raise DimensionError(f"reference.start_offset_m must have 3 entries; got {offset.tolist()}")
        if not isinstance(X_WT0, RigidTransform):
            X_WT0 = RigidTransform(X_WT0)
        self._direction = direction / norm
        self._speed = float(config.speed_m_per_s)
        self._distance = float(config.distance_m)
        self._delay = float(config.start_delay_s)
        self._p_start = X_WT0.translation() + offset
        self._quaternion = pose_vector_from_transform(X_WT0)[:4]
        self._build()

    def _build(self):
        breaks, samples = self._path_samples()
        builder = DiagramBuilder()
        quaternion = np.asarray(self._quaternion, dtype=float)
        if np.any((quaternion == 0.0) & np.signbit(quaternion)):
            # A -0.0 entry would come out of a polynomial as +0.0: keep it in a
            # constant source (the pose's sign bits are part of the reference).
            self._build_with_constant_orientation(builder, breaks, samples)
        else:
            self._build_single_source(builder, breaks, samples)
        builder.BuildInto(self)

    def _path_samples(self):
        """(breaks, positions) of the first-order-hold path: hold p_start until
        the delay, move to the end in distance / speed, hold there."""
        p0 = self._p_start
        if self._speed > 0.0 and self._distance > 0.0:
            duration = self._distance / self._speed
            p1 = p0 + self._distance * self._direction
            breaks = ([0.0] if self._delay <= 0.0 else [0.0, self._delay]) + [
                self._delay + duration]
            return breaks, [p0] * (len(breaks) - 1) + [p1]
        return [0.0, 1.0], [p0, p0]

    def _build_single_source(self, builder, breaks, samples):
        """One first-order-hold TrajectorySource of [quaternion; p] (7 rows) and
        its derivative, split by one Demultiplexer: 2 systems where the
        general form has 6 (each subsystem costs the simulation a little at
        every plant step, used or not: docs/benchmarks.md).

        The quaternion rows are constant segments: their value is
        ``c + 0.0 tau = c`` and their derivative 0.0, so X_WT_desired and
        V_WT_desired = [0; v] are the same numbers as from constant sources;
        each row of a PiecewisePolynomial is evaluated on its own, so the
        position rows and their derivative are those of the 3-row trajectory
        (:meth:`_build_with_constant_orientation`)."""
        rows = [np.concatenate([self._quaternion, p]) for p in samples]
        path = PiecewisePolynomial.FirstOrderHold(breaks, np.column_stack(rows))
        source = builder.AddNamedSystem("path", TrajectorySource(
            path, output_derivative_order=1, zero_derivatives_beyond_limits=True))
        # [q (4), p (3) | dq/dt: w-row (1), x, y, z rows (3), v (3)].
        split = builder.AddNamedSystem("split", Demultiplexer([7, 1, 6]))
        builder.Connect(source.get_output_port(), split.get_input_port())
        builder.ExportOutput(split.get_output_port(0), "X_WT_desired")
        builder.ExportOutput(split.get_output_port(2), "V_WT_desired")

    def _build_with_constant_orientation(self, builder, breaks, samples):
        """The position's TrajectorySource with the orientation and the zero
        angular velocity from constant sources, joined by multiplexers."""
        # First-order hold: linear between breaks, clamped beyond them; its
        # derivative (zero beyond the limits) is the reference velocity.
        path = PiecewisePolynomial.FirstOrderHold(breaks, np.column_stack(samples))
        source = builder.AddNamedSystem("path", TrajectorySource(
            path, output_derivative_order=1, zero_derivatives_beyond_limits=True))
        split = builder.AddNamedSystem("split", Demultiplexer([3, 3]))
        quaternion = builder.AddNamedSystem("orientation", ConstantVectorSource(self._quaternion))
        no_rotation = builder.AddNamedSystem("no_rotation", ConstantVectorSource(np.zeros(3)))
        pose = builder.AddNamedSystem("pose", Multiplexer([4, 3]))
        twist = builder.AddNamedSystem("twist", Multiplexer([3, 3]))
        builder.Connect(source.get_output_port(), split.get_input_port())
        builder.Connect(quaternion.get_output_port(), pose.get_input_port(0))
        builder.Connect(split.get_output_port(0), pose.get_input_port(1))
        builder.Connect(no_rotation.get_output_port(), twist.get_input_port(0))
        builder.Connect(split.get_output_port(1), twist.get_input_port(1))
        builder.ExportOutput(pose.get_output_port(), "X_WT_desired")
        builder.ExportOutput(twist.get_output_port(), "V_WT_desired")

    def position_at(self, t):
        """Reference TCP position and velocity at time t."""
        return straight_approach(t, self._p_start, self._direction, self._speed,
                                 self._distance, self._delay)
