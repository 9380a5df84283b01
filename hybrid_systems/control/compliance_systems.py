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

from typing import Optional

import numpy as np

from pydrake.systems.framework import LeafSystem

from hybrid_systems.control import compliance_laws as cl
from hybrid_systems.control import laws
from hybrid_systems.control.systems import (
    TaskVelocityControllerBase, _spatial_values, AddHybridController,
)
from hybrid_systems.errors import ConfigError
from hybrid_systems.part_registry import kind_in_slot
from hybrid_systems.config import (
    AdmittanceController, CompliantControllerBase, ImpedanceController,
)

__all__ = [
    "AdmittanceVelocityController",
    "ImpedanceVelocityController",
    "MakeCompliantController",
    "AddCompliantController",
]


class _CompliantVelocityController(TaskVelocityControllerBase):
    """The plumbing of :class:`TaskVelocityControllerBase` plus the per-row
    mass, damping and stiffness both compliant laws take."""

    _CONFIG = CompliantControllerBase

    def __init__(self, plant, config, *, model_instance=None, time_constants_s=None,
                 q_rest=None, virtual_states=0):
        LeafSystem.__init__(self)
        self._init_task(plant, config, model_instance, (self._CONFIG,))
        self._T = None
        if time_constants_s is not None:
            self._T = laws.validate_gain_vector(time_constants_s, name="time_constants_s",
                                                size=self._n)
        self._init_common(config, q_rest)
        self._declare_ports(virtual_states)
        # Zero widths everywhere: apply_deadband is then f + 0.0 (the same values:
        # f, with -0.0 as +0.0), one operation instead of five.
        self._deadband_active = bool(np.any(self._deadband > 0))

    def _mass_damping_stiffness(self, config, *, damping_strictly_positive):
        """M, B, K per task row (M > 0, K >= 0; B > 0 or >= 0)."""
        rows = self._rows
        self._mass = _spatial_values(config.inertia_kg_m2, config.mass_kg, rows,
                                     "controller.inertia_kg_m2", "controller.mass_kg",
                                     strictly_positive=True)
        self._damping = _spatial_values(config.damping_N_m_s_per_rad, config.damping_N_s_per_m,
                                        rows, "controller.damping_N_m_s_per_rad",
                                        "controller.damping_N_s_per_m",
                                        strictly_positive=damping_strictly_positive)
        self._stiffness = _spatial_values(config.stiffness_N_m_per_rad, config.stiffness_N_per_m,
                                          rows, "controller.stiffness_N_m_per_rad",
                                          "controller.stiffness_N_per_m", strictly_positive=False)

    def _sample(self, q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired):
        """Task-space quantities of one sample (dict; f deadbanded)."""
        J, x_e, selection, f, f_d, ff, zeta = self._task_sample(
            q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired)
        f = laws.apply_deadband(f, self._deadband) if self._deadband_active else f + 0.0
        return dict(J=J, x_e=x_e, selection=selection, f=f, f_d=f_d, zeta=zeta, ff=ff)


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
        self._init_position_gain(config, self._T)
        self._mass_damping_stiffness(config, damping_strictly_positive=False)
        selected = laws.direction_indices(config.selected_axes,
                                          parameter="controller.selected_axes")
        self._compliant = np.array([r in selected for r in self._rows])
        self._zoh = cl.admittance_discretization(self._mass, self._damping, self._stiffness,
                                                 self._period)
        self._modes_by_selection = {}

    def _row_modes(self, selection):
        """cl.row_modes of the compliant mask and ``selection`` (m,), cached per
        selection (a sample sees one of a few); read-only."""
        key = selection.tobytes()
        modes = self._modes_by_selection.get(key)
        if modes is None:
            modes = cl.row_modes(self._compliant, selection)
            modes.flags.writeable = False
            if len(self._modes_by_selection) < 256:
                self._modes_by_selection[key] = modes
        return modes

    def compute_update(self, q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired,
                       offset, rate):
        """(q'_r, e_new, w_new) from one sample and the previous virtual state."""
        s = self._sample(q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired)
        modes = self._row_modes(s["selection"])
        e, w = cl.admittance_update(offset, rate, s["x_e"], s["f_d"] - s["f"], modes, self._zoh)
        command = cl.admittance_velocity_command(
            jacobian=s["J"], pose_error=s["x_e"], offset=e, rate=w, modes=modes,
            position_gain=self._kp, null_space_vector=s["zeta"], reference_velocity=s["ff"],
            pinv_damping=self._pinv_damping, manipulability_threshold=self._pinv_threshold,
            validate=False)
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
        self._mass_damping_stiffness(config, damping_strictly_positive=True)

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
    kind = kind_in_slot(config, "controller", field="controller",
                        what="compliant controller config", accepts=lambda k: k.compliant)
    cls = kind.velocity_controller_class()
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

    return AddHybridController(
        builder=builder, plant=plant, model_instance=model_instance,
        controller_config=controller_config, switch_config=switch_config,
        reference_config=reference_config, time_constants_s=time_constants_s, q0=q0,
        fixed_selection=fixed_selection, fixed_desired_wrench_W=fixed_desired_wrench_W,
        X_WT0=X_WT0, name_prefix=name_prefix, controller_factory=MakeCompliantController)
