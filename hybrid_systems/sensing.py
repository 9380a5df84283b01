"""Wrist force/torque sensor: the reaction wrench of the weld between flange and tool.

Sign convention (docs/conventions.md): the reading is the wrench the TOOL
EXERTS ON THE ENVIRONMENT, [torque; force] about the TCP, expressed in W.
"""

import numpy as np

from pydrake.multibody.tree import WeldJoint, BodyIndex
from pydrake.systems.framework import LeafSystem

from hybrid_systems.config import FtSensorConfig
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.per_step_dispatch import no_python_witness_functions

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


@no_python_witness_functions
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
        self._gravity = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
        # The same as plain tuples for the scalar arithmetic of ideal_reading.
        self._tool_terms = [
            (b, float(mass), tuple(com.tolist()), tuple(tuple(row) for row in I_cm.tolist()),
             tuple((mass * self._gravity).tolist()))
            for b, mass, com, I_cm in self._tool]
        if model_instance is not None and plant.HasFrameNamed(tcp_frame_name, model_instance):
            tcp = plant.GetFrameByName(tcp_frame_name, model_instance)
        elif model_instance is None and plant.HasFrameNamed(tcp_frame_name):
            tcp = plant.GetFrameByName(tcp_frame_name)
        else:
            raise ConfigError(f"TCP frame {tcp_frame_name!r} not found", field="tcp_frame_name",
                              value=tcp_frame_name)
        self._tcp_body_index = int(tcp.body().index())
        self._p_BT = tuple(tcp.GetFixedPoseInBodyFrame().translation().tolist())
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
        self._bias_list = self._bias.tolist()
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

        Written for speed (the controller and switch read it every sample, and a
        ``logging.measured_force: every_sample`` log every logging period): the
        3-vector algebra is done in scalar arithmetic on tuples (NumPy's
        per-call overhead on 3-vectors, ~40 us for one ``np.cross`` here,
        dominated the reading), and ``I_cm alpha`` is evaluated as
        ``R (I_B (R^T alpha))`` without forming ``R I_B R^T``.
        """
        wrench = self._reaction_port.Eval(context)[self._joint_index].get_coeffs().tolist()
        if self._sampled_plant and not any(wrench):
            # No plant step taken yet: sampled outputs are still at their zero initial value.
            # (any() of the floats is ndarray.any(): only +-0.0 are false.)
            return np.zeros(6)
        t0, t1, t2, f0, f1, f2 = wrench
        poses = self._poses_port.Eval(context)
        # Each body's pose matrix converted once per reading (the TCP's body is
        # usually one of the tool's).
        matrices = {}

        def pose_matrix(b):
            M = matrices.get(b)
            if M is None:
                M = matrices[b] = poses[b].GetAsMatrix34().tolist()
            return M

        p_WT = _transform_point(pose_matrix(self._tcp_body_index), self._p_BT)
        M_WJc = poses[self._child_index].multiply(self._X_CJc).GetAsMatrix34().tolist()
        force = _rotate(M_WJc, (f0, f1, f2))
        lever_J = (M_WJc[0][3] - p_WT[0], M_WJc[1][3] - p_WT[1], M_WJc[2][3] - p_WT[2])
        torque = _add(_rotate(M_WJc, (t0, t1, t2)), _cross(lever_J, force))
        config = self._config
        gravity, inertia = config.compensate_gravity, config.compensate_inertia
        if gravity or inertia:
            if inertia:
                velocities = self._velocities_port.Eval(context)
                accelerations = self._accelerations_port.Eval(context)
            for b, mass, com_B, I_cm_B, weight in self._tool_terms:
                M_WB = pose_matrix(b)
                r = _rotate(M_WB, com_B)
                lever = (M_WB[0][3] + r[0] - p_WT[0], M_WB[1][3] + r[1] - p_WT[1],
                         M_WB[2][3] + r[2] - p_WT[2])
                if gravity:
                    force = _add(force, weight)
                    torque = _add(torque, _cross(lever, weight))
                if inertia:
                    w0, w1, w2, _, _, _ = velocities[b].get_coeffs().tolist()
                    a0, a1, a2, c0, c1, c2 = accelerations[b].get_coeffs().tolist()
                    w, alpha = (w0, w1, w2), (a0, a1, a2)
                    a_cm = _add(_add((c0, c1, c2), _cross(alpha, r)), _cross(w, _cross(w, r)))
                    f_in = (mass * a_cm[0], mass * a_cm[1], mass * a_cm[2])
                    # I_cm v = R_WB (I_B (R_WB^T v)), I_B about the centre of mass in B.
                    I_alpha = _rotate(M_WB, _matvec(I_cm_B, _rotate_transposed(M_WB, alpha)))
                    I_w = _rotate(M_WB, _matvec(I_cm_B, _rotate_transposed(M_WB, w)))
                    force = (force[0] - f_in[0], force[1] - f_in[1], force[2] - f_in[2])
                    torque = _sub(torque, _add(_add(I_alpha, _cross(w, I_w)),
                                               _cross(lever, f_in)))
        bias = self._bias_list
        return np.array([torque[0] + bias[0], torque[1] + bias[1], torque[2] + bias[2],
                         force[0] + bias[3], force[1] + bias[4], force[2] + bias[5]])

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


# Scalar 3-vector helpers of ideal_reading: vectors are tuples, a pose is the
# nested list of its 3 x 4 matrix [R | p].


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _rotate(M, v):
    """R v for the rotation R of the 3 x 4 pose matrix M."""
    (r00, r01, r02, _), (r10, r11, r12, _), (r20, r21, r22, _) = M
    x, y, z = v
    return (r00 * x + r01 * y + r02 * z, r10 * x + r11 * y + r12 * z,
            r20 * x + r21 * y + r22 * z)


def _rotate_transposed(M, v):
    """R^T v for the rotation R of the 3 x 4 pose matrix M."""
    (r00, r01, r02, _), (r10, r11, r12, _), (r20, r21, r22, _) = M
    x, y, z = v
    return (r00 * x + r10 * y + r20 * z, r01 * x + r11 * y + r21 * z,
            r02 * x + r12 * y + r22 * z)


def _transform_point(M, p):
    """R p + t of the 3 x 4 pose matrix M = [R | t]."""
    (r00, r01, r02, tx), (r10, r11, r12, ty), (r20, r21, r22, tz) = M
    x, y, z = p
    return (r00 * x + r01 * y + r02 * z + tx, r10 * x + r11 * y + r12 * z + ty,
            r20 * x + r21 * y + r22 * z + tz)


def _matvec(A, v):
    """A v for a 3 x 3 matrix given as a tuple of row tuples."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = A
    x, y, z = v
    return (a00 * x + a01 * y + a02 * z, a10 * x + a11 * y + a12 * z,
            a20 * x + a21 * y + a22 * z)


def _body_index(i):
    return BodyIndex(i)


def AddWristForceTorqueSensor(*, builder: "DiagramBuilder", plant: "MultibodyPlant",
                              config: "FtSensorConfig",
                              model_instance: "ModelInstanceIndex" = None,
                              weld_joint_name: "str" = "ft_sensor_weld",
                              tcp_frame_name: "str" = "tcp",
                              name: "str" = "wrist_ft_sensor") -> "WristForceTorqueSensor":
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
