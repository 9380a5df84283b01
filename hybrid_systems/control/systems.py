"""Drake systems of the hybrid force/motion controller (thin wrappers around ``laws``).

- :class:`HybridForceMotionController`: the discrete controller of Fig. 1
  (modified or classical, chosen by the config class);
- :class:`ContactSwitch`: position -> force control on contact (section 5);
- :class:`CartesianApproachReference`: the straight approach of the experiment;
- :func:`AddHybridController` / :func:`ConnectHybridController`: entry points.

Timing: the controller and the switch update periodically at ``period_s``
(0.04 s in the paper), first at t = 0; the command is held in discrete state
between samples (zero-order hold). See docs/controller.md.
"""

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.primitives import ConstantVectorSource

from hybrid_systems.config import (
    DIRECTION_NAMES,
    CartesianApproach,
    ClassicalHybridController,
    ContactSwitchConfig,
    JointLimitNullSpace,
    ModifiedHybridController,
    NoNullSpace,
    PostureNullSpace,
)
from hybrid_systems.control import laws
from hybrid_systems.errors import ConfigError, DimensionError

__all__ = [
    "HybridForceMotionController",
    "ContactSwitch",
    "CartesianApproachReference",
    "HybridControllerSystems",
    "AddHybridController",
    "ConnectHybridController",
    "pose_vector_from_transform",
]


def pose_vector_from_transform(X):
    """[qw qx qy qz x y z] of a RigidTransform (Drake's floating-body order)."""
    quat = X.rotation().ToQuaternion()
    p = X.translation()
    return np.array([quat.w(), quat.x(), quat.y(), quat.z(), p[0], p[1], p[2]])




def _frame_names(plant, model_instance):
    indices = (plant.GetFrameIndices(model_instance) if model_instance is not None
               else [f for inst in range(plant.num_model_instances())
                     for f in plant.GetFrameIndices(_model_instance(inst))])
    return sorted({plant.get_frame(i).name() for i in indices})


def _model_instance(i):
    from pydrake.multibody.tree import ModelInstanceIndex
    return ModelInstanceIndex(i)


def _find_frame(plant, name, model_instance, *, field):
    if name == "world":
        return plant.world_frame()
    if model_instance is not None and plant.HasFrameNamed(name, model_instance):
        return plant.GetFrameByName(name, model_instance)
    if model_instance is None and plant.HasFrameNamed(name):
        return plant.GetFrameByName(name)
    raise ConfigError(f"frame {name!r} not found in the plant", field=field, value=name,
                      allowed=["world"] + _frame_names(plant, model_instance))


def _check_positive(value, field, *, allow_zero=False, allow_none=False):
    if value is None and allow_none:
        return
    ok = value is not None and np.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ConfigError("out of range", field=field, value=value,
                          allowed=">= 0" if allow_zero else "> 0")


def _spatial_values(angular, linear, rows, field_angular, field_linear, *, strictly_positive):
    """Per-task-row values from a 3-vector angular and a 3-vector linear config field."""
    ang = np.asarray(angular, dtype=float)
    lin = np.asarray(linear, dtype=float)
    for arr, name in ((ang, field_angular), (lin, field_linear)):
        if arr.shape != (3,):
            raise DimensionError(f"{name} must have 3 entries (x, y, z); got {arr.shape} ({arr.tolist()})")
        bad = (arr <= 0) if strictly_positive else (arr < 0)
        if bad.any() or not np.all(np.isfinite(arr)):
            raise ConfigError("out of range", field=name, value=arr.tolist(),
                              allowed="> 0" if strictly_positive else ">= 0")
    full = np.concatenate([ang, lin])
    return full[rows]


class TaskVelocityControllerBase(LeafSystem):
    """Plumbing of the controllers at the velocity interface (not a system by itself).

    What the hybrid, admittance and impedance controllers share: config and
    plant checks, the arm's velocity columns, the task rows, the TCP frame
    (task frame: W only), deadband / pseudo-inverse / null-space setup, the
    kinematics cache (:meth:`tcp_kinematics`), the task-row picking of one
    sample (:meth:`_task_sample`) and the port block of
    :class:`HybridForceMotionController` (:meth:`_declare_ports`). The control
    laws stay in ``laws`` / ``compliance_laws`` (pure NumPy).
    """

    def _init_task(self, plant, config, model_instance, config_types):
        """Config type, plant, joints, period, task rows, TCP and task frame."""
        names = [t.__name__ for t in config_types]
        if not isinstance(config, tuple(config_types)):
            raise ConfigError(f"controller config must be {' or '.join(names)}",
                              field="controller", value=type(config).__name__, allowed=names)
        if not plant.is_finalized():
            raise ConfigError("the plant must be finalized before building the controller",
                              field="plant", value="not finalized")
        self._plant = plant
        self._config = config
        self._model_instance = model_instance
        if model_instance is None:
            n, nv = plant.num_positions(), plant.num_velocities()
            self._velocity_columns = np.arange(nv)
        else:
            n = plant.num_positions(model_instance)
            nv = plant.num_velocities(model_instance)
            self._velocity_columns = plant.GetVelocitiesFromArray(
                model_instance, np.arange(plant.num_velocities(), dtype=float)).astype(int)
        if n != nv:
            raise ConfigError("the controlled joints need one position per velocity",
                              field="model_instance", value=(n, nv), allowed="nq == nv")
        self._n = n

        _check_positive(config.period_s, "controller.period_s")
        self._period = float(config.period_s)
        self._rows = laws.direction_indices(config.task_directions,
                                            parameter="controller.task_directions")
        self._m = m = len(self._rows)
        if m == 0:
            raise ConfigError("at least one task direction is needed",
                              field="controller.task_directions", value=[],
                              allowed=list(DIRECTION_NAMES))
        self._tcp = _find_frame(plant, config.tcp_frame, model_instance,
                                field="controller.tcp_frame")
        if config.task_frame != "world":
            # The task rows are those of W: the selection, the gains and the
            # wrenches refer to W's axes (scenario validation allows no other).
            raise ConfigError("the task frame must be the world frame",
                              field="controller.task_frame", value=config.task_frame,
                              allowed=["world"])

    def _init_common(self, config, q_rest):
        """Deadband, pseudo-inverse, null space and the kinematics cache."""
        plant = self._plant
        _check_positive(config.force_deadband_N, "controller.force_deadband_N", allow_zero=True)
        _check_positive(config.torque_deadband_N_m, "controller.torque_deadband_N_m",
                        allow_zero=True)
        self._deadband = laws.deadband_per_direction(config.task_directions,
                                                     config.force_deadband_N,
                                                     config.torque_deadband_N_m)
        _check_positive(config.pseudo_inverse.damping, "controller.pseudo_inverse.damping",
                        allow_zero=True)
        _check_positive(config.pseudo_inverse.manipulability_threshold,
                        "controller.pseudo_inverse.manipulability_threshold", allow_zero=True)
        self._pinv_damping = float(config.pseudo_inverse.damping)
        self._pinv_threshold = float(config.pseudo_inverse.manipulability_threshold)
        self._setup_null_space(config.null_space, q_rest)

        # Shortcuts of the hot path: skip picking columns / rows that are all of them.
        self._select_columns = not np.array_equal(self._velocity_columns,
                                                  np.arange(plant.num_velocities()))
        self._identity_rows = np.array_equal(self._rows, np.arange(6))
        # Kinematics cache: the controller's own plant context (not state).
        self._plant_context = plant.CreateDefaultContext()
        self._zero_point = np.zeros(3)
        self._world = plant.world_frame()

    def _init_position_gain(self, config, time_constants_s):
        """K_P: ``config.position_gain_per_s``, or T_VR^-1 / 4 from ``time_constants_s``
        (validated, or None)."""
        n = self._n
        if config.position_gain_per_s is None:
            if time_constants_s is None:
                raise ConfigError("position_gain_per_s is None (K_P = T_VR^-1/4) but no "
                                  "time_constants_s were given", field="controller.position_gain_per_s",
                                  value=None, allowed=f"{n} gains > 0, or pass time_constants_s")
            self._kp = laws.default_position_gain_per_s(time_constants_s)
        else:
            self._kp = laws.validate_gain_vector(config.position_gain_per_s,
                                                 name="controller.position_gain_per_s", size=n)

    def _declare_ports(self, virtual_states=0):
        """The ports of HybridForceMotionController, the command (n) in discrete
        state (plus ``virtual_states``), updated every ``period_s`` from t = 0."""
        n = self._n
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._X_desired_port = self.DeclareVectorInputPort("X_WT_desired", 7)
        self._V_desired_port = self.DeclareVectorInputPort("V_WT_desired", 6)
        self._F_measured_port = self.DeclareVectorInputPort("F_TCP_W_measured", 6)
        self._selection_port = self.DeclareVectorInputPort("selection", 6)
        self._F_desired_port = self.DeclareVectorInputPort("F_TCP_W_desired", 6)
        self._command_index = self.DeclareDiscreteState(n)
        self._virtual_index = (self.DeclareDiscreteState(virtual_states)
                               if virtual_states else None)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        self.DeclareStateOutputPort("velocity_command", self._command_index)

    # ---- configuration helpers

    def _setup_null_space(self, null_space, q_rest):
        n = self._n
        self._null_kind = "none"
        if isinstance(null_space, NoNullSpace):
            return
        if isinstance(null_space, PostureNullSpace):
            _check_positive(null_space.gain_per_s, "controller.null_space.gain_per_s")
            rest = null_space.q_rest_rad if null_space.q_rest_rad is not None else q_rest
            if rest is None:
                raise ConfigError("the posture null space needs a rest posture: set q_rest_rad or "
                                  "pass q_rest", field="controller.null_space.q_rest_rad",
                                  value=None, allowed=f"{n} joint positions, rad")
            rest = np.asarray(rest, dtype=float)
            if rest.shape != (n,):
                raise DimensionError(f"controller.null_space.q_rest_rad must have shape ({n},); "
                                     f"got {rest.shape}")
            self._q_rest = rest
            self._null_gain = float(null_space.gain_per_s)
            self._null_kind = "posture"
            return
        if isinstance(null_space, JointLimitNullSpace):
            _check_positive(null_space.gain_per_s, "controller.null_space.gain_per_s")
            _check_positive(null_space.margin_rad, "controller.null_space.margin_rad")
            lower = self._plant.GetPositionLowerLimits()
            upper = self._plant.GetPositionUpperLimits()
            if self._model_instance is not None:
                lower = self._plant.GetPositionsFromArray(self._model_instance, lower)
                upper = self._plant.GetPositionsFromArray(self._model_instance, upper)
            self._lower, self._upper = lower, upper
            self._margin = float(null_space.margin_rad)
            self._null_gain = float(null_space.gain_per_s)
            self._null_kind = "joint_limit"
            return
        raise ConfigError("unknown null-space config", field="controller.null_space",
                          value=type(null_space).__name__,
                          allowed=["NoNullSpace", "PostureNullSpace", "JointLimitNullSpace"])

    @property
    def period_s(self):
        return self._period

    @property
    def task_rows(self):
        """Indices of the task directions in the 6 spatial directions."""
        return self._rows.copy()

    # ---- one sample

    def tcp_kinematics(self, q):
        """X_WT and the task Jacobian J (m x n, rows of W) at q (uses the cache context)."""
        plant, ctx = self._plant, self._plant_context
        if self._model_instance is None:
            plant.SetPositions(ctx, q)
        else:
            plant.SetPositions(ctx, self._model_instance, q)
        X_WT = self._tcp.CalcPoseInWorld(ctx)
        J6 = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self._tcp,
                                               self._zero_point, self._world, self._world)
        if self._select_columns:
            J6 = J6[:, self._velocity_columns]
        return X_WT, (J6 if self._identity_rows else J6[self._rows])

    def _to_task(self, vector6):
        # All six rows in spatial order: nothing to pick (the laws do not modify inputs).
        return vector6 if self._identity_rows else vector6[self._rows]

    def _task_sample(self, q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired):
        """(J, x_e, selection, f, f_d, ff, zeta) of one sample, in the task rows.

        f is the measured wrench as given (not deadbanded); ff is None without
        feed-forward (``V_WT_desired`` may then be None), zeta None without
        null space.
        """
        X_WT, J = self.tcp_kinematics(q)
        e_R = laws.orientation_error_quaternion_scalars(X_WT.rotation().ToQuaternion().wxyz(),
                                                         X_WT_desired[:4])
        p_d = X_WT_desired[4:].tolist() if isinstance(X_WT_desired, np.ndarray) else [
            float(value) for value in X_WT_desired[4:]]
        px, py, pz = X_WT.translation().tolist()
        x_e6 = np.array([e_R[0], e_R[1], e_R[2], p_d[0] - px, p_d[1] - py, p_d[2] - pz])
        x_e = self._to_task(x_e6)
        selection = np.asarray(selection6, dtype=float)
        if not self._identity_rows:
            selection = selection[self._rows]
        if not set(selection.tolist()) <= {0.0, 1.0}:
            laws.validate_selection(selection, size=self._m)
        f = self._to_task(np.asarray(F_measured, dtype=float))
        f_d = self._to_task(np.asarray(F_desired, dtype=float))
        ff = (self._to_task(np.asarray(V_WT_desired, dtype=float))
              if self._config.feedforward_reference_velocity else None)
        zeta = None
        if self._null_kind == "posture":
            zeta = laws.posture_zeta(q, self._q_rest, self._null_gain)
        elif self._null_kind == "joint_limit":
            zeta = laws.joint_limit_zeta(q, self._lower, self._upper, self._margin,
                                         self._null_gain)
        if zeta is not None and self._config.clamp_null_space_to_joint_speed:
            zeta = laws.clamp_null_space_vector(zeta, v)
        return J, x_e, selection, f, f_d, ff, zeta

    def _inputs(self, context):
        """(q, v, X_WT_desired, V_WT_desired, F_measured, selection, F_desired) at ``context``."""
        x = self._state_port.Eval(context)
        n = self._n
        # V_WT_desired is read only with feed-forward (it is not evaluated otherwise).
        V_desired = (self._V_desired_port.Eval(context)
                     if self._config.feedforward_reference_velocity else None)
        return (x[:n], x[n:], self._X_desired_port.Eval(context), V_desired,
                self._F_measured_port.Eval(context), self._selection_port.Eval(context),
                self._F_desired_port.Eval(context))


class HybridForceMotionController(TaskVelocityControllerBase):
    """
    .. pydrake_system::

        name: HybridForceMotionController
        input_ports:
        - estimated_state
        - X_WT_desired
        - V_WT_desired
        - F_TCP_W_measured
        - selection
        - F_TCP_W_desired
        output_ports:
        - velocity_command

    Discrete hybrid force/motion controller of the paper's Fig. 1. Every
    ``period_s`` it samples its inputs and computes the joint velocity
    reference, held until the next sample (initial value 0):

    modified (``ModifiedHybridController``, eqs. 12a, 12b)::

        q'_r = K_P (S_perp J)^+ x_e + (S J)^+ (D^-1 (f_d - f_ext) - P J q')
               + (I - J^+ J) zeta

    classical (``ClassicalHybridController``, section 2.2)::

        q'_r = K_P J^+ S_perp x_e + J^+ S D^-1 (f_d - f_ext) + (I - J^+ J) zeta

    with J the rows ``task_directions`` of the TCP's spatial velocity Jacobian
    (w.r.t. v, about the origin of ``tcp_frame``, expressed in W, the task frame),
    x_e = [rotation vector of R_d R^T; p_d - p] (:func:`laws.orientation_error`),
    f the deadbanded measured wrench (tool on environment), S from the
    ``selection`` input, zeta from the null-space config.

    Ports: ``estimated_state`` (2n: q, v of the arm), ``X_WT_desired`` (7:
    [qw qx qy qz x y z]), ``V_WT_desired`` (6: [w; v], used with
    feed-forward only), ``F_TCP_W_measured`` and ``F_TCP_W_desired`` (6,
    [torque; force] in W), ``selection`` (6, 0/1 per spatial direction of the
    world frame; only task rows are read). Output ``velocity_command`` (n).

    Preconditions: ``plant`` finalized; the arm's joints have one position per
    velocity (revolute/prismatic); other model instances do not move the arm's
    base (the kinematics use only the arm's positions). K_P defaults to
    T_VR^-1 / 4, which needs ``time_constants_s``.
    """

    def __init__(self, plant, config, *, model_instance=None, time_constants_s=None,
                 q_rest=None):
        LeafSystem.__init__(self)
        self._init_task(plant, config, model_instance,
                        (ModifiedHybridController, ClassicalHybridController))
        self._variant = "modified" if isinstance(config, ModifiedHybridController) else "classical"
        n = self._n

        # Gains (the time constants are read only for the default K_P).
        T = None
        if config.position_gain_per_s is None and time_constants_s is not None:
            T = laws.validate_gain_vector(time_constants_s, name="time_constants_s", size=n)
        self._init_position_gain(config, T)
        self._damping = _spatial_values(config.damping_N_m_s_per_rad, config.damping_N_s_per_m,
                                        self._rows, "controller.damping_N_m_s_per_rad",
                                        "controller.damping_N_s_per_m", strictly_positive=True)
        self._velocity_feedback = None
        if self._variant == "modified":
            P = _spatial_values(config.velocity_feedback_angular, config.velocity_feedback_linear,
                                self._rows, "controller.velocity_feedback_angular",
                                "controller.velocity_feedback_linear", strictly_positive=False)
            self._velocity_feedback = P if np.any(P > 0) else None
        self._init_common(config, q_rest)
        if not np.any(self._deadband > 0):
            self._deadband = None
        self._declare_ports()

    @property
    def position_gain(self):
        """K_P in use (n,), 1/s."""
        return self._kp.copy()

    # ---- the law

    def compute_command(self, q, v, X_WT_desired, V_WT_desired, F_measured, selection6,
                        F_desired):
        """q'_r from sampled inputs (the update's body; also usable outside a Diagram).

        ``V_WT_desired`` is used only with feed-forward (may be None otherwise).
        """
        J, x_e, selection, f, f_d, ff, zeta = self._task_sample(
            q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired)
        if self._variant == "modified":
            return laws.modified_velocity_command(
                jacobian=J, pose_error=x_e, force_measured=f, force_desired=f_d,
                joint_velocity=v, selection=selection, position_gain=self._kp,
                damping=self._damping, velocity_feedback=self._velocity_feedback,
                null_space_vector=zeta, reference_velocity=ff, deadband=self._deadband,
                pinv_damping=self._pinv_damping, manipulability_threshold=self._pinv_threshold,
                validate=False)
        return laws.classical_velocity_command(
            jacobian=J, pose_error=x_e, force_measured=f, force_desired=f_d,
            selection=selection, position_gain=self._kp, damping=self._damping,
            null_space_vector=zeta, reference_velocity=ff, deadband=self._deadband,
            pinv_damping=self._pinv_damping, manipulability_threshold=self._pinv_threshold,
            validate=False)

    def _update(self, context, discrete_state):
        command = self.compute_command(*self._inputs(context))
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(command)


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
        return laws.contact_switch_transition(
            state, np.abs(f), context.get_time(), switched=self._switched,
            threshold=self._threshold, release=self._release, return_after_s=self._return_after)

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

    Built from Drake's C++ systems (a first-order-hold TrajectorySource of the
    position with its derivative, constant sources, multiplexers), so it adds
    no Python call to the simulation's steps; :meth:`position_at` evaluates
    the same reference in Python (``straight_approach``) for post-processing.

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
        from pydrake.systems.primitives import (ConstantVectorSource, Demultiplexer,
                                                Multiplexer, TrajectorySource)
        from pydrake.trajectories import PiecewisePolynomial
        p0 = self._p_start
        if self._speed > 0.0 and self._distance > 0.0:
            duration = self._distance / self._speed
            p1 = p0 + self._distance * self._direction
            breaks = ([0.0] if self._delay <= 0.0 else [0.0, self._delay]) + [
                self._delay + duration]
            samples = [p0] * (len(breaks) - 1) + [p1]
        else:
            breaks, samples = [0.0, 1.0], [p0, p0]
        # First-order hold: linear between breaks, clamped beyond them; its
        # derivative (zero beyond the limits) is the reference velocity.
        path = PiecewisePolynomial.FirstOrderHold(breaks, np.column_stack(samples))
        builder = DiagramBuilder()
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
        builder.BuildInto(self)

    def position_at(self, t):
        """Reference TCP position and velocity at time t."""
        return straight_approach(t, self._p_start, self._direction, self._speed,
                                 self._distance, self._delay)


@dataclass
class HybridControllerSystems:
    """What :func:`AddHybridController` added. ``switch`` is None when the selection
    is fixed (then ``selection_source``/``desired_wrench_source`` feed the controller)."""

    controller: HybridForceMotionController
    reference: CartesianApproachReference
    switch: Optional[ContactSwitch] = None
    selection_source: Optional[ConstantVectorSource] = None
    desired_wrench_source: Optional[ConstantVectorSource] = None
    X_WT0: Optional[RigidTransform] = None


def AddHybridController(*, builder: "DiagramBuilder", plant: "MultibodyPlant",
                        model_instance: "ModelInstanceIndex",
                        controller_config: "ControllerConfig",
                        switch_config: "Optional[ContactSwitchConfig]",
                        reference_config: "Optional[CartesianApproach]",
                        time_constants_s: "ArrayLike", q0: "Optional[ArrayLike]",
                        fixed_selection=None, fixed_desired_wrench_W=None,
                        X_WT0: "Optional[RigidTransform]" = None,
                        name_prefix="hybrid",
                        controller_factory: "Optional[Callable]" = None,
                        ) -> "HybridControllerSystems":
    """Adds the controller, the contact switch and the reference, connected among themselves.

    ``controller_factory(plant, config, *, model_instance, time_constants_s,
    q_rest)`` makes the controller: default HybridForceMotionController; any
    system with the same ports and a ``tcp_kinematics(q)`` whose first value
    is X_WT serves (the admittance and impedance laws,
    ``compliance_systems.MakeCompliantController``).

    The reference starts at the TCP pose of ``q0``; the posture null space
    (when its ``q_rest_rad`` is None) rests at ``q0``. With ``switch_config``
    None there is no switch: the selection is the constant ``fixed_selection``
    (6, default all 0) and the desired wrench ``fixed_desired_wrench_W`` (6,
    default 0). With ``reference_config`` None the reference holds X_WT0.
    ``X_WT0``: the TCP pose the reference starts from (default: the
    controller's own kinematics at ``q0``). The switch samples at
    ``switch_config.period_s`` (None: the controller's period). Systems are
    named ``{name_prefix}_controller`` etc., or ``controller``,
    ``reference``, ``contact_switch`` with an empty prefix.

    Left for the station builder (see :func:`ConnectHybridController`): the
    controller's ``estimated_state`` and ``F_TCP_W_measured``, the switch's
    ``F_TCP_W_measured``, and the controller's ``velocity_command`` output.
    """
    q0 = np.asarray(q0, dtype=float)
    make = controller_factory or HybridForceMotionController
    controller = builder.AddSystem(make(plant, controller_config, model_instance=model_instance,
                                        time_constants_s=time_constants_s, q_rest=q0))

    def named(part):
        return f"{name_prefix}_{part}" if name_prefix else part

    controller.set_name(named("controller"))
    if q0.shape != (controller._n,):
        raise DimensionError(f"q0 must have shape ({controller._n},); got {q0.shape}")
    if X_WT0 is None:
        X_WT0 = controller.tcp_kinematics(q0)[0]
    reference = builder.AddSystem(CartesianApproachReference(
        reference_config if reference_config is not None else CartesianApproach(distance_m=0.0),
        X_WT0))
    reference.set_name(named("reference"))
    builder.Connect(reference.GetOutputPort("X_WT_desired"), controller.GetInputPort("X_WT_desired"))
    builder.Connect(reference.GetOutputPort("V_WT_desired"), controller.GetInputPort("V_WT_desired"))
    systems = HybridControllerSystems(controller=controller, reference=reference, X_WT0=X_WT0)
    if switch_config is not None:
        switch = builder.AddSystem(ContactSwitch(
            switch_config, period_s=switch_config.period_s or controller_config.period_s))
        switch.set_name(named("contact_switch"))
        builder.Connect(switch.GetOutputPort("selection"), controller.GetInputPort("selection"))
        builder.Connect(switch.GetOutputPort("F_TCP_W_desired"),
                        controller.GetInputPort("F_TCP_W_desired"))
        systems.switch = switch
    else:
        selection = np.zeros(6) if fixed_selection is None else np.asarray(fixed_selection, float)
        wrench = np.zeros(6) if fixed_desired_wrench_W is None else np.asarray(
            fixed_desired_wrench_W, float)
        if selection.shape != (6,) or wrench.shape != (6,):
            raise DimensionError(f"fixed_selection and fixed_desired_wrench_W must have shape (6,); "
                                 f"got {selection.shape} and {wrench.shape}")
        laws.validate_selection(selection, size=6, name="fixed_selection")
        systems.selection_source = builder.AddSystem(ConstantVectorSource(selection))
        systems.selection_source.set_name(named("selection"))
        systems.desired_wrench_source = builder.AddSystem(ConstantVectorSource(wrench))
        systems.desired_wrench_source.set_name(named("desired_wrench"))
        builder.Connect(systems.selection_source.get_output_port(),
                        controller.GetInputPort("selection"))
        builder.Connect(systems.desired_wrench_source.get_output_port(),
                        controller.GetInputPort("F_TCP_W_desired"))
    return systems


def ConnectHybridController(*, builder: "DiagramBuilder", systems: "HybridControllerSystems",
                            estimated_state: "OutputPort", F_TCP_W_measured: "OutputPort",
                            velocity_command: "InputPort") -> "None":
    """Wires the systems of :func:`AddHybridController` to the arm and the sensor.

    ``estimated_state``: the arm's state output (2n); ``F_TCP_W_measured``:
    the sensor's output (6); ``velocity_command``: the velocity loop's input (n).
    """
    builder.Connect(estimated_state, systems.controller.GetInputPort("estimated_state"))
    builder.Connect(F_TCP_W_measured, systems.controller.GetInputPort("F_TCP_W_measured"))
    if systems.switch is not None:
        builder.Connect(F_TCP_W_measured, systems.switch.GetInputPort("F_TCP_W_measured"))
    builder.Connect(systems.controller.GetOutputPort("velocity_command"), velocity_command)
