"""Vectorized forward kinematics and geometric Jacobians, independent of Drake.

The YuMi right arm is rebuilt here from its kinematic table
(``hybrid_systems.arm.YUMI_RIGHT_ARM_TABLE`` and the wrist transforms), so the
analysis has its own, second implementation of ``J(q)`` (eq. 2) that the tests
check against Drake's ``CalcJacobianSpatialVelocity`` on the parsed URDF.

Every function takes ``q`` of shape ``(..., n)`` and works on the whole stack
at once (no Python loop over postures), which is what makes the 10,000-posture
scans of ``hybrid_systems.analysis.linearization`` cheap.

Rows of a spatial Jacobian follow Drake's order ``[w; v]`` =
``[rx, ry, rz, x, y, z]`` (docs/conventions.md).
"""

import numpy as np

from hybrid_systems.arm import (
    FLANGE_TO_SENSOR,
    GRIPPER_TO_TCP,
    SENSOR_TO_GRIPPER,
    YUMI_RIGHT_ARM_TABLE,
)
from hybrid_systems.config import DIRECTION_NAMES
from hybrid_systems.control.laws import direction_indices as _direction_indices
from hybrid_systems.errors import DimensionError

__all__ = [
    "rpy_to_rotation",
    "yumi_joint_frames",
    "tcp_pose",
    "tcp_jacobian",
    "planar_forward",
    "planar_jacobian",
    "select_rows",
]

PLANAR_DIRECTION_NAMES = ("x", "y")


def rpy_to_rotation(rpy):
    """URDF fixed-axis roll-pitch-yaw to a rotation: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = (float(a) for a in rpy)
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return Rz @ Ry @ Rx


def _homogeneous(xyz, rpy):
    X = np.eye(4)
    X[:3, :3] = rpy_to_rotation(rpy)
    X[:3, 3] = np.asarray(xyz, dtype=float)
    return X


# Fixed transforms, built once: parent link -> joint frame for each row, and
# flange -> TCP for the wrist chain.
_JOINT_ORIGINS = np.stack([_homogeneous(r.xyz_m, r.rpy_rad) for r in YUMI_RIGHT_ARM_TABLE])
_FLANGE_TO_TCP = (_homogeneous(*FLANGE_TO_SENSOR) @ _homogeneous(*SENSOR_TO_GRIPPER)
                  @ _homogeneous(*GRIPPER_TO_TCP))
YUMI_NUM_JOINTS = len(YUMI_RIGHT_ARM_TABLE)


def _as_postures(q, n, name="q"):
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != n:
        raise DimensionError(f"{name} must have shape (..., {n}); got shape {q.shape}")
    return q


def _rot_z(angle):
    """Stacked 4x4 rotations about z, shape (..., 4, 4)."""
    c, s = np.cos(angle), np.sin(angle)
    X = np.zeros(angle.shape + (4, 4))
    X[..., 0, 0] = c
    X[..., 0, 1] = -s
    X[..., 1, 0] = s
    X[..., 1, 1] = c
    X[..., 2, 2] = 1.0
    X[..., 3, 3] = 1.0
    return X


def yumi_joint_frames(q):
    """Poses in W of the 7 joint frames (before their rotation) and of the TCP.

    Parameters
    ----------
    q : array_like, shape (..., 7)
        Joint positions in chain order (j1, j2, j7, j3, j4, j5, j6), rad.

    Returns
    -------
    X_WJ : ndarray, shape (..., 7, 4, 4)
        Joint frame i in W; its z axis is joint i's axis, its origin a point on it.
    X_WT : ndarray, shape (..., 4, 4)
        The TCP frame in W.
    """
    q = _as_postures(q, YUMI_NUM_JOINTS)
    batch = q.shape[:-1]
    X = np.broadcast_to(np.eye(4), batch + (4, 4))
    frames = []
    rotations = _rot_z(q)
    for i in range(YUMI_NUM_JOINTS):
        X = X @ _JOINT_ORIGINS[i]
        frames.append(X)
        X = X @ rotations[..., i, :, :]
    X_WT = X @ _FLANGE_TO_TCP
    return np.stack(frames, axis=-3), X_WT


def tcp_pose(q):
    """TCP pose in W, shape (..., 4, 4), for q of shape (..., 7)."""
    return yumi_joint_frames(q)[1]


def tcp_jacobian(q):
    """Geometric spatial-velocity Jacobian of the TCP in W, eq. (2).

    Column i is ``[z_i; z_i x (p_T - o_i)]`` with ``z_i`` the axis and ``o_i``
    the origin of joint frame i in W, ``p_T`` the TCP position: the same
    quantity as Drake's ``CalcJacobianSpatialVelocity(context, kV, tcp, 0,
    world, world)``.

    Parameters
    ----------
    q : array_like, shape (..., 7)

    Returns
    -------
    ndarray, shape (..., 6, 7), rows [rx, ry, rz, x, y, z].
    """
    X_WJ, X_WT = yumi_joint_frames(q)
    axes = X_WJ[..., :3, 2]                     # (..., 7, 3)
    origins = X_WJ[..., :3, 3]                  # (..., 7, 3)
    lever = X_WT[..., None, :3, 3] - origins    # (..., 7, 3)
    linear = np.cross(axes, lever)
    return np.concatenate([np.swapaxes(axes, -1, -2), np.swapaxes(linear, -1, -2)], axis=-2)


def planar_forward(q, lengths):
    """End point (x, y) of a planar serial arm with revolute joints, shape (..., 2)."""
    lengths = np.asarray(lengths, dtype=float)
    q = _as_postures(q, lengths.size)
    phi = np.cumsum(q, axis=-1)
    return np.stack([(lengths * np.cos(phi)).sum(-1), (lengths * np.sin(phi)).sum(-1)], axis=-1)


def planar_jacobian(q, lengths, *, with_orientation=False):
    """Jacobian of a planar n-link arm, rows (x, y) (m = 2), shape (..., 2, n).

    Joint j moves every link from j on: ``dx/dq_j = -sum_{k>=j} l_k sin(phi_k)``,
    ``dy/dq_j = sum_{k>=j} l_k cos(phi_k)`` with ``phi_k = q_1 + ... + q_k``.
    With ``with_orientation`` the row of the end link's angle (all ones) is put
    first, as the rotational row in Drake's order: rows (rz, x, y).
    """
    lengths = np.asarray(lengths, dtype=float)
    if lengths.ndim != 1 or lengths.size < 1 or np.any(lengths <= 0):
        raise DimensionError(f"lengths must be a 1-D array of positive link lengths; got {lengths!r}")
    q = _as_postures(q, lengths.size)
    phi = np.cumsum(q, axis=-1)
    # Suffix sums: column j collects links j..n-1.
    dx = -np.flip(np.cumsum(np.flip(lengths * np.sin(phi), -1), -1), -1)
    dy = np.flip(np.cumsum(np.flip(lengths * np.cos(phi), -1), -1), -1)
    rows = [dx, dy]
    if with_orientation:
        rows.insert(0, np.ones_like(dx))
    return np.stack(rows, axis=-2)


def select_rows(J, task_directions, allowed=DIRECTION_NAMES):
    """The task Jacobian: rows of ``J`` (..., len(allowed), n) named in ``task_directions``,
    in the order named (the controller's task-row order, so the rows line up
    with ``linearization.selection_vector(force_directions, task_directions)``)."""
    J = np.asarray(J, dtype=float)
    if J.shape[-2] != len(allowed):
        raise DimensionError(f"J must have {len(allowed)} rows {list(allowed)}; got shape {J.shape}")
    return J[..., _direction_indices(task_directions, parameter="task_directions",
                                     within=allowed), :]
