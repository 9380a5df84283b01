"""Wrist force/torque sensor: the reaction wrench of the weld between flange and tool.

Sign convention (docs/conventions.md): the reading is the wrench the TOOL
EXERTS ON THE ENVIRONMENT, [torque; force] about the TCP, expressed in W.
"""

import numpy as np

from pydrake.multibody.tree import WeldJoint
from pydrake.systems.framework import LeafSystem

from hybrid_systems.config import FtSensorConfig
from hybrid_systems.errors import ConfigError, DimensionError

__all__ = ["WristForceTorqueSensor", "AddWristForceTorqueSensor", "noise_sample"]


def noise_sample(seed, index, std6):
    """Zero-mean Gaussian noise of sample ``index`` (6,), a pure function of (seed, index).

    A counter-based generator (Philox keyed by the seed, counter = sample
    index) makes every sample reproducible without keeping a generator outside
    the Context: the same seed gives the same signal, also after a context is
    cloned or reset.
    """
    rng = np.random.Generator(np.random.Philox(key=int(seed), counter=[0, 0, 0, int(index)]))
    return rng.standard_normal(6) * std6


class WristForceTorqueSensor(LeafSystem):
    """
    .. pydrake_system::

        name: WristForceTorqueSensor
        input_ports:
        - reaction_forces
        - body_poses
        - body_spatial_velocities
        - body_spatial_accelerations
        output_ports:
        - F_TCP_W_measured

    Reads the weld joint ``weld_joint_name`` (between the sensor body and the
    tool) from the plant's ``reaction_forces`` (F_CJc_Jc: the wrench the joint
    applies ON the child body C = the tool, at the joint's child frame Jc,
    expressed in Jc), and reports the wrench the tool exerts on the
    environment about the TCP, in W. Newton-Euler for the tool (all bodies
    welded to the child body), with F_J the joint wrench, G the tool's weight
    and L' its rate of change of spatial momentum, all about the TCP in W::

        F_J + G + F_env->tool = L'   =>   F_tool->env = F_J + G - L'

    The reading is ``F_J + [G if compensate_gravity] - [L' if
    compensate_inertia] + bias (+ noise, low-pass)``. Without gravity
    compensation it therefore reads ``-G = -m g`` more (m|g| upward) than the
    contact wrench; without inertia compensation ``+L'`` more (``+m a_cm`` in
    free air).

    With noise (``noise_std_*`` > 0) or a filter (``filter_time_constant_s``
    > 0) the reading is sampled every ``sample_period_s`` into discrete state::

        y[k+1] = y[k] + alpha (u[k] + w[k] - y[k]),  alpha = 1 - exp(-h / tau)

    (alpha = 1 without filter; w[k] seeded white noise, :func:`noise_sample`),
    and the output is y (initial 0). Otherwise the output is computed on demand
    from the inputs, with no state and no periodic event.

    A discrete plant with sampled output ports (Drake's default) reports the
    reaction forces of its last step; before the first step they are all zero
    and the reading is then 0 (not the uncompensated weight).

    Preconditions: ``plant`` finalized; the joint is a WeldJoint; the TCP
    frame is fixed to a body welded to the tool (or the tool itself). Masses
    and inertias are the plant's default parameters; bodies attached to the
    tool by non-weld joints are not compensated.
    """

    def __init__(self, plant, config, *, model_instance=None, weld_joint_name="ft_sensor_weld",
                 tcp_frame_name="tcp"):
        LeafSystem.__init__(self)
        if not isinstance(config, FtSensorConfig):
            raise ConfigError("expected an FtSensorConfig", field="ft_sensor",
                              value=type(config).__name__, allowed=["FtSensorConfig"])
        if not plant.is_finalized():
            raise ConfigError("the plant must be finalized before adding the sensor",
                              field="plant", value="not finalized")
        self._plant = plant
        self._config = config
        joint = self._find_joint(plant, weld_joint_name, model_instance)
        self._joint_index = int(joint.index())
        self._child_index = int(joint.child_body().index())
        self._X_CJc = joint.frame_on_child().GetFixedPoseInBodyFrame()
        self._tool = self._tool_bodies(plant, joint)
        if model_instance is not None and plant.HasFrameNamed(tcp_frame_name, model_instance):
            tcp = plant.GetFrameByName(tcp_frame_name, model_instance)
        elif model_instance is None and plant.HasFrameNamed(tcp_frame_name):
            tcp = plant.GetFrameByName(tcp_frame_name)
        else:
            raise ConfigError(f"TCP frame {tcp_frame_name!r} not found", field="tcp_frame_name",
                              value=tcp_frame_name)
        self._tcp_body_index = int(tcp.body().index())
        self._p_BT = tcp.GetFixedPoseInBodyFrame().translation()
        self._gravity = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
        # Sampled output ports carry no feedthrough from the actuation input.
        self._sampled_plant = plant.time_step() > 0 and not plant.HasDirectFeedthrough(
            plant.get_actuation_input_port().get_index(),
            plant.get_reaction_forces_output_port().get_index())

        bias_f = np.asarray(config.bias_N, dtype=float)
        bias_t = np.asarray(config.bias_N_m, dtype=float)
        if bias_f.shape != (3,) or bias_t.shape != (3,):
            raise DimensionError(f"ft_sensor.bias_N and bias_N_m must have 3 entries; got "
                                 f"{bias_f.tolist()} and {bias_t.tolist()}")
        self._bias = np.concatenate([bias_t, bias_f])
        for name in ("noise_std_N", "noise_std_N_m", "filter_time_constant_s"):
            value = getattr(config, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError("out of range", field=f"ft_sensor.{name}", value=value,
                                  allowed=">= 0")
        self._noise_std = np.array([config.noise_std_N_m] * 3 + [config.noise_std_N] * 3)
        self._noisy = bool(np.any(self._noise_std > 0))
        self._filtered = config.filter_time_constant_s > 0
        self._seed = int(config.seed)

        self._reaction_port = self.DeclareAbstractInputPort(
            "reaction_forces", plant.get_reaction_forces_output_port().Allocate())
        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate())
        self._velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities", plant.get_body_spatial_velocities_output_port().Allocate())
        self._accelerations_port = self.DeclareAbstractInputPort(
            "body_spatial_accelerations",
            plant.get_body_spatial_accelerations_output_port().Allocate())

        if self._noisy or self._filtered:
            h = config.sample_period_s
            if not (np.isfinite(h) and h > 0):
                raise ConfigError("out of range", field="ft_sensor.sample_period_s", value=h,
                                  allowed="> 0")
            self._alpha = (1.0 - np.exp(-h / config.filter_time_constant_s)
                           if self._filtered else 1.0)
            # State: the held reading (6) and the sample counter (1) that keys the noise.
            self._state_index = self.DeclareDiscreteState(7)
            self.DeclarePeriodicDiscreteUpdateEvent(h, 0.0, self._sample)
            self.DeclareVectorOutputPort("F_TCP_W_measured", 6, self._calc_held,
                                         prerequisites_of_calc={self.xd_ticket()})
        else:
            self.DeclareVectorOutputPort("F_TCP_W_measured", 6, self._calc_on_demand,
                                         prerequisites_of_calc={self.all_input_ports_ticket()})

    # ---- set-up helpers

    @staticmethod
    def _find_joint(plant, name, model_instance):
        found = (plant.HasJointNamed(name, model_instance) if model_instance is not None
                 else plant.HasJointNamed(name))
        if not found:
            names = sorted(plant.get_joint(j).name() for j in plant.GetJointIndices()
                           if isinstance(plant.get_joint(j), WeldJoint))
            raise ConfigError(f"weld joint {name!r} not found", field="weld_joint_name",
                              value=name, allowed=names)
        joint = (plant.GetJointByName(name, model_instance) if model_instance is not None
                 else plant.GetJointByName(name))
        if not isinstance(joint, WeldJoint):
            raise ConfigError(f"joint {name!r} is a {type(joint).__name__}, not a WeldJoint",
                              field="weld_joint_name", value=name)
        return joint

    @staticmethod
    def _tool_bodies(plant, joint):
        """(index, mass, p_BoBcm_B, I_Bcm_B) of the child body and every body welded below it."""
        inboard = {}
        for j in plant.GetJointIndices():
            jj = plant.get_joint(j)
            inboard[int(jj.child_body().index())] = jj
        child = int(joint.child_body().index())
        tool = []
        for b in range(plant.num_bodies()):
            k = b
            while k != child:
                jj = inboard.get(k)
                if jj is None or not isinstance(jj, WeldJoint) or int(jj.index()) == int(joint.index()):
                    break
                k = int(jj.parent_body().index())
            if k != child:
                continue
            body = plant.get_body(_body_index(b))
            mass = body.default_mass()
            com = np.asarray(body.default_com(), dtype=float)
            # Inertia about Bo (default parameters) -> about the centre of mass.
            I_Bo = body.default_rotational_inertia().CopyToFullMatrix3()
            I_cm = I_Bo - mass * (np.dot(com, com) * np.eye(3) - np.outer(com, com))
            tool.append((b, mass, com, I_cm))
        return tool

    @property
    def tool_mass_kg(self):
        """Mass of the compensated tool (all bodies welded below the sensor), kg."""
        return float(sum(t[1] for t in self._tool))

    # ---- the measurement

    def ideal_reading(self, context):
        """Noise- and filter-free reading (6): compensated wrench about the TCP in W, plus bias.

        Written for speed (the loggers evaluate it every logging period): one
        3 x 4 pose matrix per body, 3-vector cross products in scalar
        arithmetic (:func:`_cross`; ``np.cross`` costs ~40 us per call here).
        """
        coeffs = self._reaction_port.Eval(context)[self._joint_index].get_coeffs()
        if self._sampled_plant and not coeffs.any():
            # No plant step taken yet: sampled outputs are still at their zero initial value.
            return np.zeros(6)
        poses = self._poses_port.Eval(context)
        M_WTb = poses[self._tcp_body_index].GetAsMatrix34()
        p_WT = M_WTb[:, 3] + M_WTb[:, :3] @ self._p_BT
        M_WJc = poses[self._child_index].multiply(self._X_CJc).GetAsMatrix34()
        R_WJc = M_WJc[:, :3]
        force = R_WJc @ coeffs[3:]
        torque = R_WJc @ coeffs[:3] + _cross(M_WJc[:, 3] - p_WT, force)
        config = self._config
        if config.compensate_gravity or config.compensate_inertia:
            if config.compensate_inertia:
                velocities = self._velocities_port.Eval(context)
                accelerations = self._accelerations_port.Eval(context)
            for b, mass, com_B, I_cm_B in self._tool:
                M_WB = poses[b].GetAsMatrix34()
                R_WB = M_WB[:, :3]
                r = R_WB @ com_B
                lever = M_WB[:, 3] + r - p_WT
                if config.compensate_gravity:
                    weight = mass * self._gravity
                    force = force + weight
                    torque = torque + _cross(lever, weight)
                if config.compensate_inertia:
                    V = velocities[b].get_coeffs()
                    A = accelerations[b].get_coeffs()
                    w, alpha = V[:3], A[:3]
                    a_cm = A[3:] + _cross(alpha, r) + _cross(w, _cross(w, r))
                    I_cm = R_WB @ I_cm_B @ R_WB.T
                    f_in = mass * a_cm
                    force = force - f_in
                    torque = torque - (I_cm @ alpha + _cross(w, I_cm @ w) + _cross(lever, f_in))
        out = np.empty(6)
        out[:3] = torque
        out[3:] = force
        return out + self._bias

    def _calc_on_demand(self, context, output):
        output.SetFromVector(self.ideal_reading(context))

    def _sample(self, context, discrete_state):
        x = context.get_discrete_state(self._state_index).get_value()
        k = int(x[6])
        u = self.ideal_reading(context)
        if self._noisy:
            u = u + noise_sample(self._seed, k, self._noise_std)
        y = x[:6] + self._alpha * (u - x[:6])
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            np.concatenate([y, [k + 1]]))

    def _calc_held(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state_index).get_value()[:6])


def _cross(a, b):
    """a x b of two 3-vectors, in scalar arithmetic (a new array)."""
    ax, ay, az = a.tolist()
    bx, by, bz = b.tolist()
    return np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def _body_index(i):
    from pydrake.multibody.tree import BodyIndex
    return BodyIndex(i)


def AddWristForceTorqueSensor(*, builder, plant, config, model_instance=None,
                              weld_joint_name="ft_sensor_weld", tcp_frame_name="tcp",
                              name="wrist_ft_sensor"):
    """Adds a :class:`WristForceTorqueSensor` and connects it to the plant's ports
    of the same names (reaction_forces, body_poses, body_spatial_velocities,
    body_spatial_accelerations). Returns the sensor; read its ``F_TCP_W_measured``."""
    sensor = builder.AddSystem(WristForceTorqueSensor(
        plant, config, model_instance=model_instance, weld_joint_name=weld_joint_name,
        tcp_frame_name=tcp_frame_name))
    sensor.set_name(name)
    builder.Connect(plant.get_reaction_forces_output_port(), sensor.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    sensor.GetInputPort("body_spatial_velocities"))
    builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                    sensor.GetInputPort("body_spatial_accelerations"))
    return sensor
