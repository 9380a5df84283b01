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

from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable, ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from hybrid_systems.config import (
    DIRECTION_NAMES,
    CartesianApproach,
    ClassicalHybridController,
    ContactSwitchConfig,
    ModifiedHybridController,
)
from hybrid_systems.control import laws
from hybrid_systems.control.defaults import default_position_gain_per_s
from hybrid_systems.control.switch_reference import (
    CartesianApproachReference, ContactSwitch, _check_positive,
)
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.parts.registry import kind_of, registered_kinds
from hybrid_systems.per_step_dispatch import no_python_witness_functions

__all__ = [
    "HybridForceMotionController",
    "HybridControllerSystems",
    "AddHybridController",
    "ConnectHybridController",
]


def _frame_names(plant, model_instance):
    indices = (plant.GetFrameIndices(model_instance) if model_instance is not None
               else [f for inst in range(plant.num_model_instances())
                     for f in plant.GetFrameIndices(_model_instance(inst))])
    return sorted({plant.get_frame(i).name() for i in indices})


def _model_instance(i):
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


def _null_space_mode(null_space):
    """The registered null-space kind's ``mode`` ("none", "posture", "joint_limit")."""
    try:
        kind = kind_of(null_space)
    except ConfigError:
        kind = None
    if kind is None or kind.slot != "controller.null_space":
        raise ConfigError("unknown null-space config", field="controller.null_space",
                          value=type(null_space).__name__,
                          allowed=[k.name for k in registered_kinds("controller.null_space")])
    return kind.mode


@no_python_witness_functions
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

    @property
    def position_gain(self):
        """K_P in use (n,), 1/s."""
        return self._kp.copy()

    def _init_hybrid_gains(self, config, time_constants_s, *, velocity_feedback):
        """K_P (T_VR^-1 / 4 of ``time_constants_s`` when the config has none), D per task
        row and, with ``velocity_feedback``, the extra feedback P (None when all zero):
        the gains every hybrid law reads the same way."""
        T = None
        if config.position_gain_per_s is None and time_constants_s is not None:
            T = laws.validate_gain_vector(time_constants_s, name="time_constants_s", size=self._n)
        self._init_position_gain(config, T)
        self._damping = _spatial_values(config.damping_N_m_s_per_rad, config.damping_N_s_per_m,
                                        self._rows, "controller.damping_N_m_s_per_rad",
                                        "controller.damping_N_s_per_m", strictly_positive=True)
        self._velocity_feedback = None
        if velocity_feedback:
            P = _spatial_values(config.velocity_feedback_angular, config.velocity_feedback_linear,
                                self._rows, "controller.velocity_feedback_angular",
                                "controller.velocity_feedback_linear", strictly_positive=False)
            self._velocity_feedback = P if np.any(P > 0) else None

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
            self._kp = default_position_gain_per_s(time_constants_s)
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
        mode = _null_space_mode(null_space)
        if mode == "none":
            return
        if mode == "posture":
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
        if mode == "joint_limit":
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
        raise ConfigError(f"null-space mode {mode!r} has no law here",
                          field="controller.null_space", value=type(null_space).__name__,
                          allowed=["none", "posture", "joint_limit"])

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
        self._variant = kind_of(config).variant
        # Gains (the time constants are read only for the default K_P).
        self._init_hybrid_gains(config, time_constants_s,
                                velocity_feedback=self._variant == "modified")
        self._init_common(config, q_rest)
        if not np.any(self._deadband > 0):
            self._deadband = None
        self._declare_ports()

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
