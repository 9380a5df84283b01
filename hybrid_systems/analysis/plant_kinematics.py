"""Vectorized kinematics of any serial arm, read from a finalized Drake plant.

``hybrid_systems.analysis.kinematics`` rebuilds the YuMi from its table by
hand. This module reads the same information from the plant instead, once:
for every joint on the path from the world to the TCP frame's body, the pose
of its frame on the parent body (X_PF), of its frame on the child body (X_CM)
and, for a revolute joint, its axis in F; for a weld joint its X_FM. Then

    X_WT(q) = A_0 Rz(q_1) A_1 Rz(q_2) ... Rz(q_n) A_n,

where every A_i is a constant 4 x 4 (welds, X_PF, X_CM^-1 and the rotation
R_a that maps z onto the joint axis a, since Rot(a, q) = R_a Rz(q) R_a^T), is
evaluated for a whole stack of postures with NumPy batched products: no
Python loop over postures, no Drake call per posture.

The spatial Jacobian is Drake's ``CalcJacobianSpatialVelocity(context, kV,
tcp, [0, 0, 0], world, world)``: rows ``[w; v]`` = ``[rx ry rz x y z]``,
about the TCP origin, expressed in W; column i is
``[a_i; a_i x (p_T - o_i)]`` with a_i the axis and o_i a point of joint i in W.
"""

import numpy as np

from hybrid_systems.analysis.kinematics import _as_postures, _rot_z, select_rows
from pydrake.multibody.tree import JointIndex, RevoluteJoint, WeldJoint
from hybrid_systems.serial_arm import ChainBranchError, UnsupportedJointError, load_serial_arm

__all__ = ["PlantKinematics", "plant_kinematics", "rotation_taking_z_to"]


def rotation_taking_z_to(axis):
    """A rotation R (3 x 3) with R e_z = axis (unit); R = I when axis is +z."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, a)
    s, c = np.linalg.norm(v), float(z @ a)
    if s < 1e-15:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = v / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1.0 - c) * K @ K


def _matrix(X):
    """RigidTransform -> 4 x 4 array."""
    return np.asarray(X.GetAsMatrix4(), dtype=float)


class PlantKinematics:
    """Batched forward kinematics and TCP Jacobian of a serial chain in a finalized plant.

    Parameters
    ----------
    plant : finalized MultibodyPlant.
    joints : sequence of the chain's revolute joints (or their names, with
        ``model_instance``), base to flange; q is in this order.
    tcp_frame : the plant's Frame (or its name, with ``model_instance``).
    model_instance : optional, to look names up.

    Raises ``hybrid_systems.serial_arm.ChainBranchError`` (a ValueError) when
    the path from the world to the TCP holds a movable joint that is not
    among ``joints``, or a joint of ``joints`` is not on that path, in order.
    """

    def __init__(self, plant, joints, tcp_frame, *, model_instance=None):
        if not plant.is_finalized():
            raise ValueError("PlantKinematics needs a finalized plant")
        if isinstance(tcp_frame, str):
            tcp_frame = plant.GetFrameByName(tcp_frame, model_instance) \
                if model_instance is not None else plant.GetFrameByName(tcp_frame)
        joints = [plant.GetJointByName(j, model_instance) if isinstance(j, str) and
                  model_instance is not None else
                  (plant.GetJointByName(j) if isinstance(j, str) else j) for j in joints]
        self.joint_names = tuple(j.name() for j in joints)
        self.num_joints = len(joints)
        self.position_lower_rad = np.array([j.position_lower_limits()[0] for j in joints])
        self.position_upper_rad = np.array([j.position_upper_limits()[0] for j in joints])
        self.tcp_frame_name = tcp_frame.name()

        # The path world -> TCP body through the tree's inboard joints.
        inboard = {}
        for k in range(plant.num_joints()):
            j = plant.get_joint(JointIndex(k))
            inboard[j.child_body().index()] = j
        path, body = [], tcp_frame.body()
        world = plant.world_body().index()
        while body.index() != world:
            j = inboard.get(body.index())
            if j is None:
                raise ChainBranchError(f"no joint path from the world to body {body.name()!r}")
            path.append(j)
            body = j.parent_body()
        path.reverse()
        chain_index = {j.index(): i for i, j in enumerate(joints)}
        seen = [chain_index[j.index()] for j in path if j.index() in chain_index]
        if seen != list(range(self.num_joints)):
            raise ChainBranchError(
                f"the joints {list(self.joint_names)} are not, in this order, the movable joints "
                f"on the path from the world to the TCP frame {tcp_frame.name()!r}: "
                f"{[j.name() for j in path if j.num_velocities()]}")

        fixed = [np.eye(4)]                 # A_0 .. A_n
        for j in path:
            X_PF = _matrix(j.frame_on_parent().GetFixedPoseInBodyFrame())
            X_MC = np.linalg.inv(_matrix(j.frame_on_child().GetFixedPoseInBodyFrame()))
            if isinstance(j, WeldJoint):
                fixed[-1] = fixed[-1] @ X_PF @ _matrix(j.X_FM()) @ X_MC
            elif isinstance(j, RevoluteJoint) and j.index() in chain_index:
                Ra = np.eye(4)
                Ra[:3, :3] = rotation_taking_z_to(j.revolute_axis())
                fixed[-1] = fixed[-1] @ X_PF @ Ra
                fixed.append(Ra.T @ X_MC)
            elif j.num_velocities() == 0:
                raise UnsupportedJointError(f"joint {j.name()!r} ({j.type_name()}) with no "
                                            f"velocities is not a weld joint")
            else:
                raise ChainBranchError(f"movable joint {j.name()!r} ({j.type_name()}) on the "
                                       f"path to the TCP is not one of {list(self.joint_names)}")
        fixed[-1] = fixed[-1] @ _matrix(tcp_frame.GetFixedPoseInBodyFrame())
        self._fixed = np.stack(fixed)

    # ------------------------------------------------------------------

    def _postures(self, q):
        return _as_postures(q, self.num_joints)

    def joint_frames(self, q):
        """(X_WJ (..., n, 4, 4), X_WT (..., 4, 4)): joint frames (z = axis) and the TCP in W."""
        q = self._postures(q)
        batch = q.shape[:-1]
        rot = _rot_z(q)
        X = np.broadcast_to(self._fixed[0], batch + (4, 4))
        frames = []
        for i in range(self.num_joints):
            frames.append(X)
            X = X @ rot[..., i, :, :] @ self._fixed[i + 1]
        return np.stack(frames, axis=-3), X

    def tcp_pose(self, q):
        """X_WT, shape (..., 4, 4)."""
        return self.joint_frames(q)[1]

    def tcp_jacobian(self, q):
        """Spatial-velocity Jacobian of the TCP in W, (..., 6, n), rows [rx ry rz x y z]."""
        X_WJ, X_WT = self.joint_frames(q)
        axes = X_WJ[..., :3, 2]
        lever = X_WT[..., None, :3, 3] - X_WJ[..., :3, 3]
        linear = np.cross(axes, lever)
        return np.concatenate([np.swapaxes(axes, -1, -2), np.swapaxes(linear, -1, -2)], axis=-2)

    def task_jacobian(self, q, task_directions):
        """Rows ``task_directions`` (Drake order kept) of :meth:`tcp_jacobian`."""
        return select_rows(self.tcp_jacobian(q), task_directions)

    def random_postures(self, count, *, margin_rad=0.3, seed=0):
        """Uniform postures inside the limits shrunk by ``margin_rad`` (the ``analyze`` sampling)."""
        rng = np.random.default_rng(seed)
        lo, hi = self.position_lower_rad + margin_rad, self.position_upper_rad - margin_rad
        return lo + (hi - lo) * rng.random((count, self.num_joints))


def plant_kinematics(config):
    """PlantKinematics of a ``config.SerialArm`` (its own finalized plant); returns (kin, ArmInfo)."""
    plant, info = load_serial_arm(config)
    return PlantKinematics(plant, info.joints, info.tcp_frame), info
