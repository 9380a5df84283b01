"""The hybrid controller as an FMU: its parameters from a scenario, and the Drake system.

The controller FMU (``fmus/src/models/hybrid_controller.c``, built by
:func:`hybrid_systems.fmu_models.controller_model`) computes what the Python
controller path computes (:class:`~hybrid_systems.control.systems.HybridForceMotionController`
with the :class:`~hybrid_systems.control.switch_reference.ContactSwitch`),
with its own kinematics from the chain given as parameters.

- :func:`chain_parameters`: the kinematic chain of the arm as FMU parameters,
  read from a finalized plant (``analysis.plant_kinematics``'s form
  ``A_0 Rz(q_1) A_1 ... Rz(q_n) A_n``);
- :func:`controller_parameters`: every gain, selection, deadband, switch
  setting and the chain, from a built Python controller (so the scenario's
  values go through the one validation and derivation the Python path has);
- :class:`FmuController`: the LeafSystem that runs the FMU in the Drake loop
  in place of the Python law (``controller.implementation: !FmuImplementation``).

The Python controller stays the reference: the FMU is tested against it
(tests/test_controller_fmu.py). See docs/fmus.md, "The controller FMU".
"""

import math

import numpy as np

from hybrid_systems.config import ContactSwitchConfig, FmuParameter
from hybrid_systems.control import laws
from hybrid_systems.control.decoupled import DecoupledForceMotionController
from hybrid_systems.control.systems import HybridForceMotionController
from hybrid_systems.errors import ConfigError, SimulationError
from hybrid_systems.fmu_build import ensure_controller_fmu
from hybrid_systems.fmu_models import CONTROLLER_SCHEMES
from hybrid_systems.analysis.plant_kinematics import PlantKinematics
from hybrid_systems.environments.fmi_instance import FmuInstance
from hybrid_systems.part_registry import kind_of, registered_kinds

__all__ = [
    "SPATIAL_SUFFIXES",
    "INFINITE_LIMIT_RAD",
    "chain_parameters",
    "controller_parameters",
    "switch_parameters",
    "fmu_controller_kinds",
    "require_fmu_controller",
    "controller_fmu_io_names",
    "FmuController",
    "DecoupledFmuController",
    "MakeFmuController",
]

SPATIAL_SUFFIXES = ("rx", "ry", "rz", "x", "y", "z")
#: An infinite joint limit as an FMU parameter (FMI values are finite; a limit
#: this far never acts, exactly as an infinite one).
INFINITE_LIMIT_RAD = 1e300


def arm_joints(plant, model_instance):
    """The single-dof joints of ``model_instance`` in the order of its positions."""
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(model_instance)
              if plant.get_joint(j).num_positions() == 1]
    return sorted(joints, key=lambda j: j.position_start())


def chain_parameters(plant, model_instance, tcp_frame):
    """The chain_T*/chain_axis* parameters of the arm's kinematic chain (dict name -> value).

    ``A_0 .. A_n`` are the fixed transforms of
    :class:`hybrid_systems.analysis.plant_kinematics.PlantKinematics` (every
    joint axis z in its frame); the joints are those of ``model_instance`` in
    the order of its positions (the order of the controller's q).
    """

    kin = PlantKinematics(plant, arm_joints(plant, model_instance), tcp_frame)
    out = {}
    for i, A in enumerate(kin._fixed):
        for r in range(3):
            for c in range(3):
                out[f"chain_T{i}_R{r + 1}{c + 1}"] = float(A[r, c])
        for k, a in enumerate("xyz"):
            out[f"chain_T{i}_p{a}"] = float(A[k, 3])
    for i in range(1, kin.num_joints + 1):
        out.update({f"chain_axis{i}_x": 0.0, f"chain_axis{i}_y": 0.0, f"chain_axis{i}_z": 1.0})
    return out


def _spatial(values_per_row, rows, fill):
    full = [fill] * 6
    for value, r in zip(np.asarray(values_per_row, dtype=float).tolist(), rows.tolist()):
        full[r] = value
    return full


def fmu_controller_kinds() -> list:
    """The names of the controller kinds the controller FMU runs (their ``fmu_scheme``)."""
    return [k.name for k in registered_kinds("controller") if k.fmu_scheme is not None]


def require_fmu_controller(controller, message="only the hybrid schemes exist as an FMU"):
    """ConfigError at ``controller`` unless its kind runs in the controller FMU."""
    if kind_of(controller).fmu_scheme is None:
        raise ConfigError(message, field="controller", value=type(controller).__name__,
                          allowed=fmu_controller_kinds())


def switch_parameters(switch_config, controller_period_s):
    """The contact switch's parameters (dict), computed as ``ContactSwitch`` does.

    ``switch_config`` None: the internal switch is off (the selection inputs
    decide). The switch must sample with the controller: one FMU step is one
    sample of both.
    """
    if switch_config is None:
        return {"contact_switch": 0.0}
    if not isinstance(switch_config, ContactSwitchConfig):
        raise ConfigError("expected a ContactSwitchConfig", field="contact_switch",
                          value=type(switch_config).__name__, allowed=["ContactSwitchConfig"])
    period = switch_config.period_s
    if period is not None and period != controller_period_s:
        raise ConfigError("the controller FMU runs its contact switch at every sample: the "
                          "switch period must be the controller's", field="contact_switch.period_s",
                          value=period, allowed=[None, controller_period_s])
    indices = laws.direction_indices(switch_config.directions,
                                     parameter="contact_switch.directions").tolist()
    threshold_N, threshold_N_m = switch_config.threshold_N, switch_config.threshold_N_m
    release = switch_config.release_threshold_N
    ratio = 1.0 if release is None else release / threshold_N
    out = {"contact_switch": 1.0,
           "switch_threshold_force": float(threshold_N),
           "switch_threshold_torque": float(threshold_N_m),
           # ContactSwitch: release = threshold * ratio, the same products.
           "release_threshold_force": float(np.float64(threshold_N) * ratio),
           "release_threshold_torque": float(np.float64(threshold_N_m) * ratio),
           "return_to_position_after": (-1.0 if switch_config.return_to_position_after_s is None
                                        else float(switch_config.return_to_position_after_s)),
           "initial_force_controlled": float(bool(switch_config.initial_force_controlled))}
    out.update({f"switch_{a}": float(i in indices) for i, a in enumerate(SPATIAL_SUFFIXES)})
    return out


def desired_wrench_of_switch(switch_config):
    """f_d (6, [torque; force] in W) of the switched directions: the FMU's wrench_desired."""
    wrench = np.zeros(6)
    if switch_config is not None:
        indices = laws.direction_indices(switch_config.directions,
                                         parameter="contact_switch.directions")
        wrench[indices] = np.asarray(switch_config.desired_force, dtype=float)
    return wrench


def controller_parameters(controller, *, switch_config=None):
    """Every parameter of the controller FMU (dict name -> value) of a Python controller.

    ``controller``: a :class:`HybridForceMotionController` or a
    :class:`~hybrid_systems.control.decoupled.DecoupledForceMotionController`
    (its gains, task rows, deadbands, pseudo-inverses and null space, as it
    validated and derived them from the scenario, and the chain of its plant).
    ``switch_config``: the scenario's contact switch (None: the selection
    inputs decide, as with a fixed selection or the assembly task).
    """
    c, config, rows = controller, controller._config, controller._rows
    n = c._n
    decoupled = kind_of(config).fmu_scheme == "decoupled"
    out = {"scheme": _scheme(c), "sample_period": float(c._period)}
    if decoupled:
        out.update({"force_pinv_damping": c._force_pinv_damping,
                    "force_manipulability_threshold": c._force_pinv_threshold,
                    "position_inverse": float(c._cartesian_gain is not None)})
        if c._cartesian_gain is not None:
            out["cartesian_position_gain"] = c._cartesian_gain
    out.update({f"task_row_{a}": float(i in rows.tolist()) for i, a in enumerate(SPATIAL_SUFFIXES)})
    out.update({f"position_gain_{i + 1}": float(k) for i, k in enumerate(c._kp.tolist())})
    damping = _spatial(c._damping, rows, 1.0)  # rows that are no task rows: never read
    out.update({f"damping_{a}": damping[i] for i, a in enumerate(SPATIAL_SUFFIXES)})
    feedback = _spatial(np.zeros(len(rows)) if c._velocity_feedback is None
                        else c._velocity_feedback, rows, 0.0)
    out.update({f"velocity_feedback_{a}": feedback[i] for i, a in enumerate(SPATIAL_SUFFIXES)})
    out.update({"force_deadband": float(config.force_deadband_N),
                "torque_deadband": float(config.torque_deadband_N_m),
                "feedforward_reference_velocity": float(bool(
                    config.feedforward_reference_velocity)),
                "pinv_damping": c._pinv_damping,
                "manipulability_threshold": c._pinv_threshold,
                "clamp_null_space": float(bool(config.clamp_null_space_to_joint_speed))})
    kind = c._null_kind
    out["null_space"] = {"none": 0.0, "posture": 1.0, "joint_limit": 2.0}[kind]
    if kind != "none":
        out["null_space_gain"] = c._null_gain
    if kind == "posture":
        out.update({f"q_rest_{i + 1}": float(v) for i, v in enumerate(c._q_rest.tolist())})
    if kind == "joint_limit":
        out["null_space_margin"] = c._margin
        for name, values, sign in (("q_lower", c._lower, -1.0), ("q_upper", c._upper, 1.0)):
            out.update({f"{name}_{i + 1}": (float(v) if math.isfinite(v)
                                            else sign * INFINITE_LIMIT_RAD)
                        for i, v in enumerate(np.asarray(values, dtype=float).tolist())})
    out.update(switch_parameters(switch_config, c._period))
    out.update(chain_parameters(c._plant, c._model_instance, c._tcp))
    if len([k for k in out if k.startswith("chain_axis")]) != 3 * n:
        raise ConfigError("the kinematic chain does not have one joint per controlled position",
                          field="controller.tcp_frame", value=config.tcp_frame)
    return out


def _scheme(controller):
    """The FMU's ``scheme`` value of a Python controller (fmu_models.CONTROLLER_SCHEMES)."""
    return CONTROLLER_SCHEMES[kind_of(controller._config).fmu_scheme]


def controller_fmu_io_names(num_joints):
    """(inputs, outputs) of the controller FMU in the order :class:`FmuController` sets them."""
    n = int(num_joints)
    wrench = ("tx", "ty", "tz", "fx", "fy", "fz")
    inputs = ([f"q_{i}" for i in range(1, n + 1)] + [f"qd_{i}" for i in range(1, n + 1)]
              + [f"wrench_measured_{a}" for a in wrench]
              + [f"pose_desired_{a}" for a in ("qw", "qx", "qy", "qz", "x", "y", "z")]
              + [f"twist_desired_{a}" for a in ("wx", "wy", "wz", "vx", "vy", "vz")]
              + [f"wrench_desired_{a}" for a in wrench]
              + [f"selection_{a}" for a in SPATIAL_SUFFIXES])
    outputs = ([f"qdot_cmd_{i}" for i in range(1, n + 1)]
               + [f"selection_active_{a}" for a in SPATIAL_SUFFIXES])
    return inputs, outputs


class _FmuStepping:
    """The FMI half of :class:`FmuController` and :class:`DecoupledFmuController`: it
    replaces the Python controller's ``_update`` by one FMU step per sample (the
    Python controller it is mixed into supplies the ports, the configuration the
    parameters come from, and ``compute_command``, the reference law)."""

    def _init_fmu(self, switch_config, fmi_version, fmu_path):
        self._switch_config = switch_config
        self._parameters = controller_parameters(self, switch_config=switch_config)
        self._desired_of_switch = desired_wrench_of_switch(switch_config)
        self._fmu_path = (ensure_controller_fmu(self._n, int(fmi_version)) if fmu_path is None
                          else fmu_path)
        self._fmu = None
        self._next_time = None
        self._selection_active_index = self.DeclareDiscreteState(6)
        self.DeclareStateOutputPort("selection_active", self._selection_active_index)

    @property
    def fmu_parameters(self):
        """The FMU's parameters (name -> value), a copy."""
        return dict(self._parameters)

    def _open(self):
        inputs, outputs = controller_fmu_io_names(self._n)
        self._fmu = FmuInstance(self._fmu_path, inputs=inputs, outputs=outputs,
                                parameters=[FmuParameter(name=k, value=v)
                                            for k, v in self._parameters.items()],
                                instance_name=self.get_name() or "controller")
        self._next_time = 0.0

    def _update(self, context, discrete_state):
        t = context.get_time()
        if self._fmu is None or (t == 0.0 and self._next_time != 0.0):
            self.close()
            self._open()
        if abs(t - self._next_time) > 1e-9 * self._period:
            raise SimulationError(f"{self.get_name()}: the controller FMU was stepped to "
                                  f"{self._next_time:.9g} s and cannot go to {t:.9g} s "
                                  "(it holds the contact switch's state)", time_s=t)
        q, v, X_d, V_d, F, selection, F_d = self._inputs(context)
        values = self._fmu.input_values
        n = self._n
        values[:n] = q.tolist()
        values[n:2 * n] = v.tolist()
        values[2 * n:2 * n + 6] = F.tolist()
        values[2 * n + 6:2 * n + 13] = X_d.tolist()
        values[2 * n + 13:2 * n + 19] = V_d.tolist() if V_d is not None else [0.0] * 6
        wrench = self._desired_of_switch if self._switch_config is not None else F_d
        values[2 * n + 19:2 * n + 25] = np.asarray(wrench, dtype=float).tolist()
        values[2 * n + 25:2 * n + 31] = selection.tolist()
        self._fmu.time = t  # the communication point is Drake's sample time, exactly
        out = self._fmu.step(self._period)
        self._next_time = t + self._period
        active = out[n:n + 6]
        if self._switch_config is not None and list(active) != selection.tolist():
            raise SimulationError(f"{self.get_name()}: the controller FMU's contact switch "
                                  f"selected {list(active)}, the station's {selection.tolist()}",
                                  time_s=t)
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(out[:n])
        discrete_state.get_mutable_vector(self._selection_active_index).SetFromVector(active)

    def close(self):
        """Frees the FMU instance (idempotent; a later sample at t = 0 opens a new one)."""
        if self._fmu is not None:
            self._fmu.close()
            self._fmu = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: nothing left to free
            pass


class FmuController(_FmuStepping, HybridForceMotionController):
    """
    .. pydrake_system::

        name: FmuController
        input_ports:
        - estimated_state
        - X_WT_desired
        - V_WT_desired
        - F_TCP_W_measured
        - selection
        - F_TCP_W_desired
        output_ports:
        - velocity_command
        - selection_active

    The hybrid controller of :class:`HybridForceMotionController` (the same
    ports, the same law: modified eqs. 12a, 12b or classical section 2.2),
    computed by the controller FMU through FMI instead of by ``laws``. Every
    ``period_s`` from t = 0 it sets the FMU's inputs from its ports, steps
    the FMU by one sample (doStep(t, Ts): the command of the inputs at t),
    and holds the command in discrete state (zero-order hold, 0 before the
    first sample).

    The FMU's parameters are those :func:`controller_parameters` derives from
    this very system's Python configuration (gains, rows, deadbands, null
    space, pseudo-inverse, the plant's kinematic chain), so the Python law
    (``compute_command``, inherited) and the FMU differ only in the code
    that evaluates them.

    With ``switch_config`` the FMU's own contact switch decides the
    selection (the FMU's ``wrench_desired`` is the switch's f_d); the
    ``selection`` input, which the station's Python ``ContactSwitch`` drives
    for its logs, is then a check: a sample whose FMU selection differs from
    it raises SimulationError. Without ``switch_config`` the ``selection``
    and ``F_TCP_W_desired`` inputs go to the FMU (a fixed selection, the
    assembly task). ``selection_active`` (6): the selection of the latest sample.

    Preconditions: those of :class:`HybridForceMotionController`; the
    switch's period is the controller's; the simulation runs forward from its
    start (the FMU holds the switch state: a context that goes back in time
    raises SimulationError).
    """

    def __init__(self, plant, config, *, model_instance=None, time_constants_s=None,
                 q_rest=None, switch_config=None, fmi_version=2, fmu_path=None):
        HybridForceMotionController.__init__(self, plant, config, model_instance=model_instance,
                                             time_constants_s=time_constants_s, q_rest=q_rest)
        self._init_fmu(switch_config, fmi_version, fmu_path)


class DecoupledFmuController(_FmuStepping, DecoupledForceMotionController):
    """
    .. pydrake_system::

        name: DecoupledFmuController
        input_ports:
        - estimated_state
        - X_WT_desired
        - V_WT_desired
        - F_TCP_W_measured
        - selection
        - F_TCP_W_desired
        output_ports:
        - velocity_command
        - selection_active

    :class:`FmuController` for the decoupled scheme: the law of
    :class:`~hybrid_systems.control.decoupled.DecoupledForceMotionController`
    (docs/decoupled_controller.md, eq. D1; ``compute_command``, inherited, is
    the reference) computed by the controller FMU with ``scheme = 3``, its
    parameters (with ``force_pinv_damping`` and
    ``force_manipulability_threshold`` of the damped (S J N_p)^+) derived from
    this system's own configuration. Sampling, hold, the contact-switch check
    and ``selection_active`` as :class:`FmuController`.

    Preconditions: those of ``DecoupledForceMotionController`` and of
    :class:`FmuController`.
    """

    def __init__(self, plant, config, *, model_instance=None, time_constants_s=None,
                 q_rest=None, switch_config=None, fmi_version=2, fmu_path=None):
        DecoupledForceMotionController.__init__(self, plant, config,
                                                model_instance=model_instance,
                                                time_constants_s=time_constants_s, q_rest=q_rest)
        self._init_fmu(switch_config, fmi_version, fmu_path)


def MakeFmuController(*, switch_config=None, fmi_version=2, fmu_path=None):
    """A ``controller_factory`` for :func:`~hybrid_systems.control.systems.AddHybridController`
    that makes an :class:`FmuController` (a :class:`DecoupledFmuController` for a
    ``DecoupledHybridController`` config)."""

    def make(plant, config, *, model_instance=None, time_constants_s=None, q_rest=None):
        system = (DecoupledFmuController if kind_of(config).fmu_scheme == "decoupled"
                  else FmuController)
        return system(plant, config, model_instance=model_instance,
                      time_constants_s=time_constants_s, q_rest=q_rest,
                      switch_config=switch_config, fmi_version=fmi_version, fmu_path=fmu_path)

    return make
