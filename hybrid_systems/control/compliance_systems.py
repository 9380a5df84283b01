"""Admittance and impedance controllers at the velocity interface (Drake systems).

Thin wrappers around :mod:`hybrid_systems.control.compliance_laws`, with the
SAME ports as :class:`hybrid_systems.control.systems.HybridForceMotionController`
(inputs ``estimated_state``, ``X_WT_desired``, ``V_WT_desired``,
``F_TCP_W_measured``, ``selection``, ``F_TCP_W_desired``; output
``velocity_command``) and the same timing (periodic discrete update every
``period_s`` from t = 0, command held in discrete state), so a station can
swap them for the hybrid controller by the config's YAML tag:

    controller: !AdmittanceController {mass_kg: [1, 1, 1], damping_N_s_per_m: [170, 170, 170]}
    controller: !ImpedanceController {damping_N_s_per_m: [165, 165, 165]}

The config classes live in the schema (``hybrid_systems/config.py``, in the
``ControllerConfig`` union) and are re-exported here.
Design rules for the gains: docs/compliance_controllers.md.
"""

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem

from hybrid_systems.config import (
    DIRECTION_NAMES,
    JointLimitNullSpace,
    NoNullSpace,
    NullSpaceConfig,
    PostureNullSpace,
    PseudoInverseConfig,
)
from hybrid_systems.control import compliance_laws as cl
from hybrid_systems.control import laws
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.config import (  # noqa: F401  (re-exported: the schema owns them)
    AdmittanceController,
    CompliantControllerBase,
    ImpedanceController,
)

__all__ = [
    "CompliantControllerBase",
    "AdmittanceController",
    "ImpedanceController",
    "AdmittanceVelocityController",
    "ImpedanceVelocityController",
    "MakeCompliantController",
    "AddCompliantController",
]


# --------------------------------------------------------------------------
# helpers


def _check_scalar(value, name, *, allow_zero=False):
    ok = value is not None and np.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ConfigError("out of range", field=name, value=value,
                          allowed=">= 0" if allow_zero else "> 0")
    return float(value)


def _per_row(angular, linear, rows, name_angular, name_linear, *, strictly_positive):
    values = []
    for arr, name in ((angular, name_angular), (linear, name_linear)):
        a = np.asarray(arr, dtype=float)
        if a.shape != (3,):
            raise DimensionError(f"{name} must have 3 entries; got {a.shape} ({a.tolist()})")
        bad = (a <= 0) if strictly_positive else (a < 0)
        if bad.any() or not np.all(np.isfinite(a)):
            raise ConfigError("out of range", field=name, value=a.tolist(),
                              allowed="> 0" if strictly_positive else ">= 0")
        values.append(a)
    return np.concatenate(values)[rows]


def _find_frame(plant, name, model_instance, *, field_name):
    if name == "world":
        return plant.world_frame()
    if model_instance is not None and plant.HasFrameNamed(name, model_instance):
        return plant.GetFrameByName(name, model_instance)
    if model_instance is None and plant.HasFrameNamed(name):
        return plant.GetFrameByName(name)
    raise ConfigError(f"frame {name!r} not found in the plant", field=field_name, value=name)


class _CompliantVelocityController(LeafSystem):
    """Ports, kinematics and null space shared by both controllers."""

    _CONFIG = CompliantControllerBase

    def __init__(self, plant, config, *, model_instance=None, time_constants_s=None,
                 q_rest=None, virtual_states=0):
        LeafSystem.__init__(self)
        if not isinstance(config, self._CONFIG):
            raise ConfigError(f"controller config must be {self._CONFIG.__name__}",
                              field="controller", value=type(config).__name__,
                              allowed=[self._CONFIG.__name__])
        if not plant.is_finalized():
            raise ConfigError("the plant must be finalized before building the controller",
                              field="plant", value="not finalized")
        self._plant = plant
        self._config = config
        self._model_instance = model_instance
        if model_instance is None:
            n, nv = plant.num_positions(), plant.num_velocities()
            self._columns = np.arange(nv)
        else:
            n, nv = plant.num_positions(model_instance), plant.num_velocities(model_instance)
            self._columns = plant.GetVelocitiesFromArray(
                model_instance, np.arange(plant.num_velocities(), dtype=float)).astype(int)
        if n != nv:
            raise ConfigError("the controlled joints need one position per velocity",
                              field="model_instance", value=(n, nv), allowed="nq == nv")
        self._n = n
        self._period = _check_scalar(config.period_s, "controller.period_s")
        self._rows = laws.direction_indices(config.task_directions,
                                            parameter="controller.task_directions")
        self._m = len(self._rows)
        if self._m == 0:
            raise ConfigError("at least one task direction is needed",
                              field="controller.task_directions", value=[])
        self._tcp = _find_frame(plant, config.tcp_frame, model_instance,
                                field_name="controller.tcp_frame")
        self._task_frame = _find_frame(plant, config.task_frame, model_instance,
                                       field_name="controller.task_frame")
        self._world_task = config.task_frame == "world"
        if not self._world_task:
            laws.block_rotation(np.eye(3), config.task_directions)  # complete triples
        self._T = None
        if time_constants_s is not None:
            self._T = laws.validate_gain_vector(time_constants_s, name="time_constants_s", size=n)
        _check_scalar(config.force_deadband_N, "controller.force_deadband_N", allow_zero=True)
        _check_scalar(config.torque_deadband_N_m, "controller.torque_deadband_N_m",
                      allow_zero=True)
        self._deadband = laws.deadband_per_direction(config.task_directions,
                                                     config.force_deadband_N,
                                                     config.torque_deadband_N_m)
        self._pinv_damping = _check_scalar(config.pseudo_inverse.damping,
                                           "controller.pseudo_inverse.damping", allow_zero=True)
        self._pinv_threshold = _check_scalar(config.pseudo_inverse.manipulability_threshold,
                                             "controller.pseudo_inverse.manipulability_threshold",
                                             allow_zero=True)
        self._setup_null_space(config.null_space, q_rest)
        self._plant_context = plant.CreateDefaultContext()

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

    def _setup_null_space(self, null_space, q_rest):
        n = self._n
        self._null_kind = "none"
        if isinstance(null_space, NoNullSpace):
            return
        if isinstance(null_space, PostureNullSpace):
            _check_scalar(null_space.gain_per_s, "controller.null_space.gain_per_s")
            rest = null_space.q_rest_rad if null_space.q_rest_rad is not None else q_rest
            if rest is None:
                raise ConfigError("the posture null space needs a rest posture",
                                  field="controller.null_space.q_rest_rad", value=None)
            rest = np.asarray(rest, dtype=float)
            if rest.shape != (n,):
                raise DimensionError(f"controller.null_space.q_rest_rad must have shape ({n},); "
                                     f"got {rest.shape}")
            self._q_rest, self._null_gain, self._null_kind = rest, float(null_space.gain_per_s), \
                "posture"
            return
        if isinstance(null_space, JointLimitNullSpace):
            _check_scalar(null_space.gain_per_s, "controller.null_space.gain_per_s")
            _check_scalar(null_space.margin_rad, "controller.null_space.margin_rad")
            lower = self._plant.GetPositionLowerLimits()
            upper = self._plant.GetPositionUpperLimits()
            if self._model_instance is not None:
                lower = self._plant.GetPositionsFromArray(self._model_instance, lower)
                upper = self._plant.GetPositionsFromArray(self._model_instance, upper)
            self._lower, self._upper = lower, upper
            self._margin, self._null_gain = float(null_space.margin_rad), float(null_space.gain_per_s)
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
        return self._rows.copy()

    def tcp_kinematics(self, q):
        """X_WT, the task-frame Jacobian J (m x n) and R_WF (None for W) at q."""
        plant, ctx = self._plant, self._plant_context
        if self._model_instance is None:
            plant.SetPositions(ctx, q)
        else:
            plant.SetPositions(ctx, self._model_instance, q)
        X_WT = self._tcp.CalcPoseInWorld(ctx)
        J6 = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self._tcp,
                                               np.zeros(3), plant.world_frame(),
                                               plant.world_frame())[:, self._columns]
        if self._world_task:
            return X_WT, J6[self._rows], None
        R_WF = self._task_frame.CalcPoseInWorld(ctx).rotation().matrix()
        J6 = np.vstack([R_WF.T @ J6[:3], R_WF.T @ J6[3:]])
        return X_WT, J6[self._rows], R_WF

    def _to_task(self, vector6, R_WF):
        v = np.asarray(vector6, dtype=float)
        if R_WF is not None:
            v = np.concatenate([R_WF.T @ v[:3], R_WF.T @ v[3:]])
        return v[self._rows]

    def _sample(self, q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired):
        """Task-space quantities of one sample (dict)."""
        X_WT, J, R_WF = self.tcp_kinematics(q)
        X_d = np.asarray(X_WT_desired, dtype=float)
        e_R = laws.orientation_error_quaternion_scalars(X_WT.rotation().ToQuaternion().wxyz(),
                                                         X_d[:4])
        x_e6 = np.concatenate([np.asarray(e_R, float), X_d[4:] - X_WT.translation()])
        selection = np.asarray(selection6, dtype=float)[self._rows]
        if not set(selection.tolist()) <= {0.0, 1.0}:
            laws.validate_selection(selection, size=self._m)
        f = self._to_task(F_measured, R_WF)
        f = laws.apply_deadband(f, self._deadband)
        zeta = None
        if self._null_kind == "posture":
            zeta = laws.posture_zeta(q, self._q_rest, self._null_gain)
        elif self._null_kind == "joint_limit":
            zeta = laws.joint_limit_zeta(q, self._lower, self._upper, self._margin,
                                         self._null_gain)
        if zeta is not None and self._config.clamp_null_space_to_joint_speed:
            zeta = laws.clamp_null_space_vector(zeta, v)
        ff = (self._to_task(V_WT_desired, R_WF)
              if self._config.feedforward_reference_velocity else None)
        return dict(J=J, x_e=self._to_task(x_e6, R_WF), selection=selection, f=f,
                    f_d=self._to_task(F_desired, R_WF), zeta=zeta, ff=ff)

    def _inputs(self, context):
        x = self._state_port.Eval(context)
        n = self._n
        V_d = (self._V_desired_port.Eval(context)
               if self._config.feedforward_reference_velocity else None)
        return (x[:n], x[n:], self._X_desired_port.Eval(context), V_d,
                self._F_measured_port.Eval(context), self._selection_port.Eval(context),
                self._F_desired_port.Eval(context))


class AdmittanceVelocityController(_CompliantVelocityController):
    """
    .. pydrake_system::

        name: AdmittanceVelocityController
        input_ports:
        - estimated_state
        - X_WT_desired
        - V_WT_desired
        - F_TCP_W_measured
        - selection
        - F_TCP_W_desired
        output_ports:
        - velocity_command

    Admittance control at the velocity interface, the paper's Remark 3 (the
    position part uses J^+ for every row, ``(S_perp J)^+ = J^+``). Every
    ``period_s``, per task row with ``f_e = f_d - f_ext`` (deadbanded),
    held over the period, the virtual state (e, w) is advanced EXACTLY (ZOH):

        compliant rows (``selected_axes``, selection 0): M e'' + B e' + K e = f_e
        force rows (selection 1):  M w' + B w = f_e,   e := x - x_d  (bumpless)
        position rows:             e = w = 0

    and the command, from the updated state, is

        q'_r = K_P J^+ c + J^+ v + (I - J^+ J) zeta,
        c = x_e + e (compliant), 0 (force), x_e (position);  v = w (0 in position rows)
        [+ x'_d in the non-force rows of v with feed-forward]

    With equal K_P = k and T_VR = T, each Cartesian row obeys
    ``T x'' + x' = k c + v`` (J J^+ = I): the arm tracks the compliant frame
    ``x_d + e`` through the position loop; a force row is the paper's force
    law ``D^-1 f_e`` with D = B behind a first-order filter of time constant
    M / B. Design rules: docs/compliance_controllers.md.

    Discrete state: the command (n) and [e; w] (2m). Ports as
    HybridForceMotionController (``V_WT_desired`` read with feed-forward
    only).

    Preconditions: ``plant`` finalized; 1-DoF joints; K_P defaults to
    T_VR^-1 / 4 and then needs ``time_constants_s``. Force rows use J^+ on the
    remaining position rows (Remark 3), i.e. the classical ``J^+ S_perp``
    structure: kinematically stable for equal K_P T_VR on all joints (docs).
    """

    _CONFIG = AdmittanceController

    def __init__(self, plant, config, *, model_instance=None, time_constants_s=None,
                 q_rest=None):
        m = len(getattr(config, "task_directions", []))
        super().__init__(plant, config, model_instance=model_instance,
                         time_constants_s=time_constants_s, q_rest=q_rest,
                         virtual_states=2 * m if m else 2)
        rows = self._rows
        if config.position_gain_per_s is None:
            if self._T is None:
                raise ConfigError("position_gain_per_s is None (K_P = T_VR^-1/4) but no "
                                  "time_constants_s were given",
                                  field="controller.position_gain_per_s", value=None)
            self._kp = laws.default_position_gain_per_s(self._T)
        else:
            self._kp = laws.validate_gain_vector(config.position_gain_per_s,
                                                 name="controller.position_gain_per_s",
                                                 size=self._n)
        self._mass = _per_row(config.inertia_kg_m2, config.mass_kg, rows,
                              "controller.inertia_kg_m2", "controller.mass_kg",
                              strictly_positive=True)
        self._damping = _per_row(config.damping_N_m_s_per_rad, config.damping_N_s_per_m, rows,
                                 "controller.damping_N_m_s_per_rad",
                                 "controller.damping_N_s_per_m", strictly_positive=False)
        self._stiffness = _per_row(config.stiffness_N_m_per_rad, config.stiffness_N_per_m, rows,
                                   "controller.stiffness_N_m_per_rad",
                                   "controller.stiffness_N_per_m", strictly_positive=False)
        selected = laws.direction_indices(config.selected_axes,
                                          parameter="controller.selected_axes")
        self._compliant = np.array([r in selected for r in rows])
        self._zoh = cl.admittance_discretization(self._mass, self._damping, self._stiffness,
                                                 self._period)

    @property
    def position_gain(self):
        return self._kp.copy()

    def compute_update(self, q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired,
                       offset, rate):
        """(q'_r, e_new, w_new) from one sample and the previous virtual state."""
        s = self._sample(q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired)
        modes = cl.row_modes(self._compliant, s["selection"])
        e, w = cl.admittance_update(offset, rate, s["x_e"], s["f_d"] - s["f"], modes, self._zoh)
        command = cl.admittance_velocity_command(
            jacobian=s["J"], pose_error=s["x_e"], offset=e, rate=w, modes=modes,
            position_gain=self._kp, null_space_vector=s["zeta"], reference_velocity=s["ff"],
            pinv_damping=self._pinv_damping, manipulability_threshold=self._pinv_threshold)
        return command, e, w

    def _update(self, context, discrete_state):
        xv = context.get_discrete_state(self._virtual_index).get_value()
        m = self._m
        command, e, w = self.compute_update(*self._inputs(context), xv[:m], xv[m:])
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(command)
        discrete_state.get_mutable_vector(self._virtual_index).SetFromVector(
            np.concatenate([e, w]))

    def virtual_state(self, context):
        """(e, w): compliant offset and its rate per task row, from the root or own context."""
        try:
            context = self.GetMyContextFromRoot(context)
        except RuntimeError:
            pass
        xv = context.get_discrete_state(self._virtual_index).get_value()
        return xv[:self._m].copy(), xv[self._m:].copy()


class ImpedanceVelocityController(_CompliantVelocityController):
    """
    .. pydrake_system::

        name: ImpedanceVelocityController
        input_ports:
        - estimated_state
        - X_WT_desired
        - V_WT_desired
        - F_TCP_W_measured
        - selection
        - F_TCP_W_desired
        output_ports:
        - velocity_command

    Impedance (Cartesian spring-damper) control realized through the velocity
    command. Target per task row, with f_e = f_d - f_ext (deadbanded):

        M (x'' - x_d'') + B (x' - x_d') + K (x - x_d) = f_e     (K = 0 in force rows)

    With the lag (6) in Cartesian form ``x'' = Lambda (u - x')``,
    ``Lambda = J T_VR^-1 J^+`` (``T^-1 I`` for equal constants), the command

        u = x' + Lambda^-1 M^-1 (f_e + B (x'_d - x') + K x_e),   x' = J q'
        q'_r = J^+ u + (I - J^+ J) zeta          (x'_d = 0 without feed-forward)

    makes the continuous closed loop exactly the target (x_d'' = 0, J' q'
    neglected, joint motion in the row space of J for unequal constants).
    ``M = T B / (1 + P)`` gives the paper's force law with D = B / (1 + P)
    and velocity feedback P. Sampled at Ts the velocity feedback is delayed;
    the sampled design (docs/compliance_controllers.md) takes it into account.

    Discrete state: the command (n). Ports as HybridForceMotionController.

    Preconditions: ``plant`` finalized; 1-DoF joints; ``time_constants_s``
    (T_VR per joint, > 0) given.
    """

    _CONFIG = ImpedanceController

    def __init__(self, plant, config, *, model_instance=None, time_constants_s=None,
                 q_rest=None):
        super().__init__(plant, config, model_instance=model_instance,
                         time_constants_s=time_constants_s, q_rest=q_rest)
        if self._T is None:
            raise ConfigError("the impedance law needs the velocity loop's time constants",
                              field="time_constants_s", value=None,
                              allowed=f"{self._n} values > 0, s")
        rows = self._rows
        self._mass = _per_row(config.inertia_kg_m2, config.mass_kg, rows,
                              "controller.inertia_kg_m2", "controller.mass_kg",
                              strictly_positive=True)
        self._damping = _per_row(config.damping_N_m_s_per_rad, config.damping_N_s_per_m, rows,
                                 "controller.damping_N_m_s_per_rad",
                                 "controller.damping_N_s_per_m", strictly_positive=True)
        self._stiffness = _per_row(config.stiffness_N_m_per_rad, config.stiffness_N_per_m, rows,
                                   "controller.stiffness_N_m_per_rad",
                                   "controller.stiffness_N_per_m", strictly_positive=False)

    def compute_command(self, q, v, X_WT_desired, V_WT_desired, F_measured, selection6,
                        F_desired):
        """q'_r from sampled inputs (the update's body)."""
        s = self._sample(q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired)
        return cl.impedance_velocity_command(
            jacobian=s["J"], pose_error=s["x_e"], force_measured=s["f"], force_desired=s["f_d"],
            joint_velocity=v, selection=s["selection"], mass=self._mass, damping=self._damping,
            stiffness=self._stiffness, time_constants_s=self._T, null_space_vector=s["zeta"],
            reference_velocity=s["ff"], pinv_damping=self._pinv_damping,
            manipulability_threshold=self._pinv_threshold)

    def _update(self, context, discrete_state):
        command = self.compute_command(*self._inputs(context))
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(command)


def MakeCompliantController(plant: "MultibodyPlant", config: "ControllerConfig", *,
                            model_instance: "ModelInstanceIndex" = None,
                            time_constants_s: "ArrayLike" = None, q_rest=None):
    """The controller system for ``config`` (AdmittanceController or ImpedanceController)."""
    if isinstance(config, AdmittanceController):
        cls = AdmittanceVelocityController
    elif isinstance(config, ImpedanceController):
        cls = ImpedanceVelocityController
    else:
        raise ConfigError("not a compliant controller config", field="controller",
                          value=type(config).__name__,
                          allowed=["AdmittanceController", "ImpedanceController"])
    return cls(plant, config, model_instance=model_instance, time_constants_s=time_constants_s,
               q_rest=q_rest)


def AddCompliantController(*, builder: "DiagramBuilder", plant: "MultibodyPlant",
                           model_instance: "ModelInstanceIndex", controller_config, switch_config,
                           reference_config, time_constants_s: "ArrayLike",
                           q0: "Optional[ArrayLike]", fixed_selection=None,
                           fixed_desired_wrench_W=None, X_WT0=None, name_prefix="compliant"):
    """:func:`hybrid_systems.control.systems.AddHybridController` with the
    admittance or impedance controller (:func:`MakeCompliantController`) in
    place of the hybrid one: the same reference, contact switch (or constant
    selection and wrench), ports and wiring (``ConnectHybridController``).
    """
    from hybrid_systems.control.systems import AddHybridController

    return AddHybridController(
        builder=builder, plant=plant, model_instance=model_instance,
        controller_config=controller_config, switch_config=switch_config,
        reference_config=reference_config, time_constants_s=time_constants_s, q0=q0,
        fixed_selection=fixed_selection, fixed_desired_wrench_W=fixed_desired_wrench_W,
        X_WT0=X_WT0, name_prefix=name_prefix, controller_factory=MakeCompliantController)
