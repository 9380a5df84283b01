"""Environments as FMUs in a Drake diagram: the ``FmuEnvironment`` LeafSystem.

:class:`FmuEnvironment` maps the TCP's motion along an axis to the inputs of
an FMI 2.0 or 3.0 Co-Simulation FMU and its force output to an
``ExternallyAppliedSpatialForce`` on the tool body at the TCP;
:func:`AddFmuEnvironment` adds and connects it. The FMU itself (loading,
checks, stepping, state snapshots, the ``FmuError`` family) is Drake-free:
:mod:`hybrid_systems.environments.fmi_description` reads and checks it,
:mod:`hybrid_systems.environments.fmi_instance` runs it; their public names are
re-exported here; FMU paths are resolved by
:func:`hybrid_systems.paths.resolve_fmu_path`.

Coupling (explicit co-simulation, see docs/environments.md): at each
communication point ``t_k`` the TCP position and velocity of the plant at
``t_k`` are set, the FMU advances to ``t_k + h``, and the force it returns
(its output at ``t_k + h``) is held in state and applied by the plant over
``[t_k + h, t_k + 2h)``: the sampled plant's step is an unrestricted update
too, and Drake computes simultaneous updates from the same context, so the
plant's step at ``t_k`` applies the force of the previous communication step.

The FMU's internal state lives OUTSIDE the Drake Context, in the FMU
instance; see :class:`FmuEnvironment` for how it is tied to contexts.
"""

import ctypes
from collections import deque

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem

from hybrid_systems.arm import TCP_FRAME_NAME
from hybrid_systems.config import FmuEnvironment as FmuEnvironmentConfig
from hybrid_systems.environments.fmi_description import FmuStateError
from hybrid_systems.environments.fmi_instance import _FMI_WARNING, FmuInstance
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.paths import resolve_fmu_path
from hybrid_systems.per_step_dispatch import no_python_witness_functions

__all__ = [
    "FmuEnvironment",
    "TcpPointKinematics",
    "AddFmuEnvironment",
    "AddResolvedFmuEnvironment",
]


# --------------------------------------------------------------------------
# the LeafSystem


class _Snapshot:
    __slots__ = ("handle", "handle_ref", "time_s")

    def __init__(self, handle, time_s):
        self.handle = handle
        self.handle_ref = ctypes.byref(handle)  # for in-place fmiGetFMUstate
        self.time_s = time_s


class TcpPointKinematics:
    """Position and velocity in W of a frame's origin, from the plant's state vector.

    ``position_velocity(x)`` with ``x = [q; v]`` of the whole plant returns
    ``p_WT`` (3,) and ``v_WT = J_v(q) v`` (3,), ``J_v`` the translational
    Jacobian of the frame's origin w.r.t. v. It sets q in a scratch context
    of the plant that only ever holds kinematics (no state of any system
    lives there), so it is a pure function of ``x``.
    """

    def __init__(self, plant, frame):
        self._plant = plant
        self._frame = frame
        self._world = plant.world_frame()
        self._context = plant.CreateDefaultContext()
        self._nq = plant.num_positions()
        self._origin = np.zeros(3)

    def position_velocity(self, x):
        plant, ctx, nq = self._plant, self._context, self._nq
        plant.SetPositions(ctx, x[:nq])
        J_v = plant.CalcJacobianTranslationalVelocity(
            ctx, JacobianWrtVariable.kV, self._frame, self._origin, self._world, self._world)
        # The pose reuses the position kinematics the Jacobian just cached.
        p_WT = self._frame.CalcPoseInWorld(ctx).translation()
        return p_WT, J_v @ x[nq:]


@no_python_witness_functions
class FmuEnvironment(LeafSystem):
    """An environment FMU (FMI 2.0/3.0 Co-Simulation) acting on the tool at the TCP.

    .. pydrake_system::

        name: FmuEnvironment
        input_ports:
        - plant_state
        output_ports:
        - applied_spatial_force
        - F_contact_W
        - fmu_outputs

    Mapping (``a`` = ``config.axis``, unit; ``sigma`` = ``config.sign``;
    ``o`` = offset): with the TCP at ``p_WT`` moving at ``v_WT``, the FMU
    receives ``position = sigma (a . p_WT - o)`` and ``velocity =
    sigma a . v_WT``; its force output ``F`` (>= 0 when pushing back) is
    applied to the tool body at the TCP as ``f_W = -sigma F a`` (the
    environment pushes back). ``F_contact_W = +sigma F a`` is the force the
    tool exerts on the environment (docs/conventions.md). ``p_WT`` and
    ``v_WT = J_v v`` come from ``plant_state`` (the plant's [q; v]) through
    a kinematics-only scratch context of the plant (:class:`TcpPointKinematics`):
    two vector reads instead of the plant's lists of all body poses and
    velocities, which cost more than the FMU step. ``fmu_outputs``
    holds all Real outputs of the FMU (``output_names``), end of the last
    step. All three outputs are state outputs: no feedthrough, no algebraic
    loop, and the plant's per-step evaluation calls no Python.

    Coupling: a periodic unrestricted update at the communication step
    ``h`` (an integer multiple of the plant step) reads the TCP at ``t_k``,
    calls set-inputs / doStep(t_k, h) / get-outputs and holds the result,
    the FMU's output at ``t_k + h``; the plant's step at ``t_k``, computed
    from the same context, still applies the previous one, so this force acts
    over ``[t_k + h, t_k + 2h)`` (explicit co-simulation of Jacobi type: the
    force lags the tool by one communication step;
    tests/test_fmu_environment.py pins it).

    State model. The FMU's state lives OUTSIDE the Context, in the one FMU
    instance this system owns. To keep contexts honest, every update gives
    the resulting FMU state a new serial number, stores it in the Context's
    abstract state and, if the FMU supports it, keeps a snapshot
    (fmiGetFMUstate, reusing the memory of a ring of ``snapshot_history``
    handles). Before an update the Context's serial is compared with the
    instance's live one; on a mismatch (a reset, a copied or cloned context,
    a repeated update of the same context) the matching snapshot is
    restored. Serial 0 is the initialized state: a default context (or a
    Simulator reset to it) re-initializes the FMU at the context's time, so
    resets work even for FMUs that cannot save their state. Limits: a
    context whose serial is older than the ring (and not pinned with
    :meth:`PinState`) cannot be restored and raises FmuStateError; FMU
    parameters are fixed at construction (not Context parameters); only one
    instance per system, so contexts are advanced one at a time (no
    threads).

    Preconditions: the plant is finalized, discrete (time step > 0) and has
    the frame ``tcp_frame_name``; its kinematic parameters are the defaults
    (the scratch context's); ``applied_spatial_force`` is connected to
    the plant's ``applied_spatial_force`` input (see
    :func:`AddFmuEnvironment`). Call :meth:`close` (idempotent) or use the
    system as a context manager to free the FMU.
    """

    def __init__(self, *, plant, config, fmu_path, X_WT0=None, tcp_frame_name=TCP_FRAME_NAME,
                 snapshot_history=4):
        super().__init__()
        self._fmu = None
        if not isinstance(config, FmuEnvironmentConfig):
            raise ConfigError("expected an FmuEnvironment config", field="environment",
                              value=type(config).__name__)
        if not plant.is_finalized():
            raise ConfigError("the plant must be finalized", field="plant")
        self.communication_step_s = self._communication_step(plant, config)
        self._set_axis_sign_and_offset(config, X_WT0)
        tcp = self._bind_tcp(plant, tcp_frame_name)
        if snapshot_history < 0 or int(snapshot_history) != snapshot_history:
            raise ConfigError("must be an integer >= 0", field="snapshot_history",
                              value=snapshot_history)
        initial_outputs = self._open_fmu(config, fmu_path, X_WT0, snapshot_history)
        self._declare_state_and_ports(plant, tcp, initial_outputs)

    @staticmethod
    def _communication_step(plant, config):
        """The FMU's communication step: an integer multiple (>= 1) of the plant's step."""
        plant_step = plant.time_step()
        if not plant_step > 0:
            raise ConfigError("the plant must be discrete (time_step > 0)",
                              field="plant.time_step", value=plant_step)
        h = plant_step if config.communication_step_s is None else config.communication_step_s
        ratio = h / plant_step
        if not (np.isfinite(h) and ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) < 1e-6):
            raise ConfigError(f"must be an integer multiple (>= 1) of the plant step "
                              f"{plant_step:g} s", field="environment.communication_step_s",
                              value=h)
        return round(ratio) * plant_step

    def _set_axis_sign_and_offset(self, config, X_WT0):
        """The contact axis a (unit), the sign sigma and the offset o of the FMU coordinate."""
        axis = np.asarray(config.axis, float)
        if axis.shape != (3,):
            raise DimensionError(f"environment.axis must have shape (3,); got {axis.shape}")
        if not np.linalg.norm(axis) > 1e-9:
            raise ConfigError("must be a non-zero vector", field="environment.axis",
                              value=list(axis))
        self.axis_W = axis / np.linalg.norm(axis)
        if config.sign not in (1.0, -1.0):
            raise ConfigError("must be +1 or -1", field="environment.sign", value=config.sign)
        self.sign = float(config.sign)
        if config.offset_m is not None:
            self.offset_m = float(config.offset_m)
        else:
            if X_WT0 is None:
                raise ConfigError("offset_m is None, so X_WT0 (the initial TCP pose) is needed",
                                  field="environment.offset_m")
            self.offset_m = float(self.axis_W @ X_WT0.translation()) + float(config.gap_m)

    def _bind_tcp(self, plant, tcp_frame_name):
        """The TCP frame's body and point, and the force applied there; returns the frame."""
        if not plant.HasFrameNamed(tcp_frame_name):
            raise ConfigError(f"the plant has no frame '{tcp_frame_name}'",
                              field="tcp_frame_name", value=tcp_frame_name)
        tcp = plant.GetFrameByName(tcp_frame_name)
        self._body_index = tcp.body().index()
        self.p_BT = np.asarray(tcp.GetFixedPoseInBodyFrame().translation(), float)
        self._p_BT_list = self.p_BT.tolist()
        self._axis_list = self.axis_W.tolist()
        self._F_tool = np.zeros(6)
        self._applied = ExternallyAppliedSpatialForce()
        self._applied.body_index = self._body_index
        self._applied.p_BoBq_B = self.p_BT
        return tcp

    def _open_fmu(self, config, fmu_path, X_WT0, snapshot_history):
        """Instantiates the FMU at the TCP's start coordinate and keeps its initialized state
        (snapshot serial 0); returns its initial outputs."""
        inputs = [config.position_input] + ([config.velocity_input] if config.velocity_input else [])
        x0, v0 = 0.0, 0.0
        if X_WT0 is not None:
            x0 = self.sign * (float(self.axis_W @ X_WT0.translation()) - self.offset_m)
        initial = [x0, v0][:len(inputs)]
        self._fmu = FmuInstance(fmu_path, parameters=config.parameters, inputs=inputs,
                                required_outputs=[config.force_output],
                                initial_inputs=initial, start_time=0.0)
        fmu = self._fmu
        self.output_names = fmu.output_names
        self._force_index = self.output_names.index(config.force_output)
        self._has_velocity = bool(config.velocity_input)
        self.fmu_name = fmu.name

        # Serial 0 = the initialized FMU state (see the class docstring).
        self._snapshots = {}
        self._pinned = {0}
        self._ring = deque()
        self._ring_size = int(snapshot_history) if fmu.can_get_and_set_state else 0
        self._live_serial = 0
        self._next_serial = 1
        if fmu.can_get_and_set_state:
            self._snapshots[0] = _Snapshot(fmu.get_state(), fmu.time)
        initial_outputs = np.array(fmu.output_values[:], float)
        # A numpy view of the ctypes output buffer (no copy per step).
        self._output_view = np.ctypeslib.as_array(fmu.output_values)
        self._initial_outputs = initial_outputs
        return initial_outputs

    def _declare_state_and_ports(self, plant, tcp, initial_outputs):
        """The plant-state input, the FMU outputs, contact force, applied force and snapshot
        serial as state, their output ports and the periodic update."""
        self._kinematics = TcpPointKinematics(plant, tcp)
        self._state_port = self.DeclareVectorInputPort("plant_state",
                                                       plant.num_multibody_states())
        force0 = initial_outputs[self._force_index]
        self._outputs_index = self.DeclareDiscreteState(initial_outputs)
        self._force_W_index = self.DeclareDiscreteState(self.sign * force0 * self.axis_W)
        self._applied_index = self.DeclareAbstractState(
            AbstractValue.Make([self._applied_force(force0)]))
        # The serial is an integer kept in a float64 discrete state (exact up
        # to 2**53); a Python-object abstract value would be deep-copied.
        self._serial_index = self.DeclareDiscreteState(np.zeros(1))
        self.DeclareStateOutputPort("applied_spatial_force", self._applied_index)
        self.DeclareStateOutputPort("F_contact_W", self._force_W_index)
        self.DeclareStateOutputPort("fmu_outputs", self._outputs_index)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.communication_step_s, 0.0, self._update)

    # ---- the law ------------------------------------------------------------

    def point_coordinates(self, p_WT, v_WT):
        """FMU position and velocity of a TCP at ``p_WT`` moving at ``v_WT``
        (both in W): ``sigma (a . p_WT - o)``, ``sigma a . v_WT``."""
        ax, ay, az = self._axis_list
        along = ax * p_WT[0] + ay * p_WT[1] + az * p_WT[2]
        rate = ax * v_WT[0] + ay * v_WT[1] + az * v_WT[2]
        return self.sign * (along - self.offset_m), self.sign * rate

    def tool_coordinates(self, X_WB, V_WB):
        """FMU position and velocity of the TCP from the tool body's pose and
        spatial velocity: :meth:`point_coordinates` of ``p_WT = p_WB + R_WB
        p_BT`` and ``v_WT = v_WB + w_WB x (R_WB p_BT)`` (a second route to
        the same numbers as the update's Jacobian one; the tests compare them).

        Plain float arithmetic: numpy's small-array calls cost more than the
        FMU step here.
        """
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = \
            X_WB.GetAsMatrix34().tolist()
        bx, by, bz = self._p_BT_list
        # r = R_WB p_BT (the TCP offset in W)
        rx = r00 * bx + r01 * by + r02 * bz
        ry = r10 * bx + r11 * by + r12 * bz
        rz = r20 * bx + r21 * by + r22 * bz
        wx, wy, wz, vx, vy, vz = V_WB.get_coeffs().tolist()
        ax, ay, az = self._axis_list
        along = ax * (px + rx) + ay * (py + ry) + az * (pz + rz)
        rate = (ax * (vx + wy * rz - wz * ry) + ay * (vy + wz * rx - wx * rz)
                + az * (vz + wx * ry - wy * rx))
        return self.sign * (along - self.offset_m), self.sign * rate

    def _applied_force(self, force):
        """The ExternallyAppliedSpatialForce on the tool for FMU force ``force``
        (one object, updated in place; the state copies it)."""
        self._F_tool[3:] = (-self.sign * force) * self.axis_W
        self._applied.F_Bq_W = SpatialForce(self._F_tool)
        return self._applied

    # ---- state model --------------------------------------------------------

    def _make_live(self, serial, t):
        """Puts the FMU into the state of the context with this serial at time t."""
        fmu = self._fmu
        tol = 1e-9 + 1e-12 * abs(t)
        if serial == self._live_serial and not fmu.failed and abs(fmu.time - t) <= tol:
            return
        snapshot = self._snapshots.get(serial)
        if snapshot is not None and abs(snapshot.time_s - t) <= tol:
            fmu.set_state(snapshot.handle, snapshot.time_s)
        elif serial == 0:
            fmu.initialize(t)
            if 0 in self._snapshots:
                fmu.get_state(self._snapshots[0].handle)
                self._snapshots[0].time_s = t
        else:
            where = ("its snapshot was taken at "
                     f"{snapshot.time_s:.6g} s" if snapshot is not None else
                     "no snapshot of it is kept (older than the ring of "
                     f"{self._ring_size} snapshots and not pinned"
                     + ("" if fmu.can_get_and_set_state else
                        "; this FMU cannot save its state") + ")")
            raise FmuStateError(f"cannot restore FMU state #{serial} for a context at "
                                f"t = {t:.6g} s: {where}", fmu=self.fmu_name, time_s=t)
        self._live_serial = serial

    def _remember(self, serial):
        """Snapshots the live state as ``serial`` into the ring, reusing the
        memory of the oldest snapshot (FMI's in-place fmiGetFMUstate)."""
        ring = self._ring
        fmu = self._fmu
        if len(ring) >= self._ring_size:
            snapshot = self._snapshots.pop(ring.popleft())
            status = fmu._raw_get_state(fmu._component, snapshot.handle_ref)
            if status > _FMI_WARNING:
                fmu._fail("getFMUstate", status, time_s=fmu.time, error=FmuStateError)
            snapshot.time_s = fmu.time
        else:
            snapshot = _Snapshot(fmu.get_state(), fmu.time)
        self._snapshots[serial] = snapshot
        ring.append(serial)

    def _update(self, context, state):
        t = context.get_time()
        serial = int(context.get_discrete_state(self._serial_index).GetAtIndex(0))
        fmu = self._fmu
        # Fast path: this context owns the live FMU state (see _make_live).
        if not (serial == self._live_serial and not fmu.failed
                and abs(fmu.time - t) <= 1e-9 + 1e-12 * abs(t)):
            self._make_live(serial, t)
        p_WT, v_WT = self._kinematics.position_velocity(self._state_port.Eval(context))
        x, v = self.point_coordinates(p_WT.tolist(), v_WT.tolist())
        values = fmu.input_values
        values[0] = x
        if self._has_velocity:
            values[1] = v
        fmu.step(self.communication_step_s)
        outputs = self._output_view
        force = float(outputs[self._force_index])
        new_serial = self._next_serial
        self._next_serial = new_serial + 1
        self._live_serial = new_serial
        if self._ring_size:
            self._remember(new_serial)
        state.get_mutable_discrete_state(self._outputs_index).set_value(outputs)
        scale = self.sign * force
        ax, ay, az = self._axis_list
        state.get_mutable_discrete_state(self._force_W_index).set_value(
            [scale * ax, scale * ay, scale * az])
        previous = context.get_discrete_state(self._outputs_index).GetAtIndex(self._force_index)
        if force != previous:  # else the state (a copy of the context's) already holds it
            state.get_mutable_abstract_state(self._applied_index).set_value(
                [self._applied_force(force)])
        state.get_mutable_discrete_state(self._serial_index).SetAtIndex(0, new_serial)

    # ---- public helpers -----------------------------------------------------

    def PinState(self, context):
        """Keeps the FMU state of ``context`` until :meth:`UnpinState` or close,
        so a copy of this context can be advanced later (beyond the ring)."""
        serial = int(context.get_discrete_state(self._serial_index).GetAtIndex(0))
        if serial in self._pinned:
            return
        if serial in self._ring:
            self._ring.remove(serial)
        elif serial == self._live_serial:
            self._snapshots[serial] = _Snapshot(self._fmu.get_state(), self._fmu.time)
        else:
            raise FmuStateError(f"FMU state #{serial} is no longer kept", fmu=self.fmu_name,
                                time_s=context.get_time())
        self._pinned.add(serial)

    def UnpinState(self, context):
        """Releases a state pinned with :meth:`PinState` (frees its snapshot)."""
        serial = int(context.get_discrete_state(self._serial_index).GetAtIndex(0))
        if serial == 0 or serial not in self._pinned:
            return
        self._pinned.discard(serial)
        snapshot = self._snapshots.pop(serial, None)
        if snapshot is not None:
            self._fmu.free_state(snapshot.handle)

    @property
    def fmu(self):
        """The FmuInstance (for diagnostics and benchmarks)."""
        return self._fmu

    def close(self):
        """Frees the FMU (snapshots, instance, extracted files). Idempotent."""
        if self._fmu is not None:
            self._fmu.close()
            self._snapshots = {}
            self._ring.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def AddFmuEnvironment(*, builder: "DiagramBuilder", plant: "MultibodyPlant",
                      config: "FmuEnvironmentConfig", X_WT0: "Optional[RigidTransform]",
                      scenario_dir: "Optional[PathLike]" = None,
                      tcp_frame_name: "str" = TCP_FRAME_NAME,
                      name: "str" = "fmu_environment") -> "FmuEnvironment":
    """Adds an :class:`FmuEnvironment` and connects it to the plant by port name.

    ``plant_state`` comes from the plant's ``state`` output (the whole
    plant's [q; v]); ``applied_spatial_force`` drives the plant's
    input of that name (which must not be connected yet; to combine several
    external forces use an ``ExternallyAppliedSpatialForceMultiplexer``).
    ``config.fmu_path`` is resolved with :func:`resolve_fmu_path` (the station,
    which has resolved it already, calls :func:`AddResolvedFmuEnvironment`).

    Returns the system (call its ``close()`` after the simulation).
    """
    _require_fmu_config(config)
    return AddResolvedFmuEnvironment(
        builder=builder, plant=plant, config=config,
        fmu_path=resolve_fmu_path(config.fmu_path, scenario_dir), X_WT0=X_WT0,
        tcp_frame_name=tcp_frame_name, name=name)


def AddResolvedFmuEnvironment(*, builder: "DiagramBuilder", plant: "MultibodyPlant",
                              config: "FmuEnvironmentConfig", fmu_path: "PathLike",
                              X_WT0: "Optional[RigidTransform]",
                              tcp_frame_name: "str" = TCP_FRAME_NAME,
                              name: "str" = "fmu_environment") -> "FmuEnvironment":
    """:func:`AddFmuEnvironment` of an FMU file found already: ``fmu_path`` is the
    existing absolute file (``ResolvedScenario.fmu_path``, what
    :func:`resolve_fmu_path` returned), read as it is."""
    _require_fmu_config(config)
    applied_input = plant.GetInputPort("applied_spatial_force")
    if builder.IsConnectedOrExported(applied_input):
        raise ConfigError("the plant's applied_spatial_force input is already connected; "
                          "combine the forces with an ExternallyAppliedSpatialForceMultiplexer",
                          field="environment")
    env = FmuEnvironment(plant=plant, config=config, fmu_path=fmu_path, X_WT0=X_WT0,
                         tcp_frame_name=tcp_frame_name)
    try:
        builder.AddNamedSystem(name, env)
        builder.Connect(plant.get_state_output_port(), env.GetInputPort("plant_state"))
        builder.Connect(env.GetOutputPort("applied_spatial_force"), applied_input)
    except Exception:
        env.close()
        raise
    return env


def _require_fmu_config(config):
    if not isinstance(config, FmuEnvironmentConfig):
        raise ConfigError("expected an FmuEnvironment config", field="environment",
                          value=type(config).__name__)
