"""Self-motion that lowers the coupling c: the same TCP pose, another elbow.

A 7-joint arm with a 6-row task has a one-dimensional self-motion through
every regular TCP pose: the curve ``{q : X_WT(q) = X_WT(q0)}``. The coupling
``c = J_f J_p^+ J_p J_f^+`` of ``hybrid_systems.analysis.full_loop`` and the
slow pole of the contact loop change along it while the contact geometry
(where the tool meets the surface, the approach line) does not. This module
traces that curve inside the joint limits (:func:`trace_self_motion`) and
picks the posture on it that minimizes c or maximizes the slow pole's rate
(:func:`optimize_self_motion`).

Tracing: predictor along the unit null vector of J (sign kept continuous),
corrector by Newton steps ``dq = J^+ x_e`` on the pose error
``x_e = [rotation vector of R_d R^T; p_d - p]`` (the controller's error,
``control.laws.pose_error``) to below 1e-12. The curve is followed both ways
from q0 until a joint comes within ``margin_rad`` of a limit or the curve
closes on itself.
"""

from dataclasses import dataclass, field

import numpy as np

from hybrid_systems.analysis.full_loop import coupling_map
from hybrid_systems.errors import ConfigError
from hybrid_systems.control.laws import pose_error

__all__ = ["SelfMotion", "trace_self_motion", "RedundancyResult", "optimize_self_motion"]


@dataclass
class SelfMotion:
    """Postures (N, n) along the self-motion, ordered, with arc length (rad) from q0."""

    postures: np.ndarray
    arc_length_rad: np.ndarray
    start_index: int
    closed: bool
    max_pose_error: float
    stopped_by: list = field(default_factory=list)


def _pose_error(X, X_d):
    return pose_error(X[:3, :3], X[:3, 3], X_d[:3, :3], X_d[:3, 3])


def _correct(kin, q, X_d, iterations=20, tol=1e-12):
    for _ in range(iterations):
        e = _pose_error(kin.tcp_pose(q), X_d)
        if np.abs(e).max() < tol:
            break
        J = kin.tcp_jacobian(q)
        q = q + np.linalg.lstsq(J, e, rcond=None)[0]
    return q, float(np.abs(_pose_error(kin.tcp_pose(q), X_d)).max())


def _null_vector(kin, q):
    _, _, Vt = np.linalg.svd(kin.tcp_jacobian(q))
    return Vt[-1]


def trace_self_motion(kinematics, q0, *, step_rad=0.01, margin_rad=0.1, max_steps=3000):
    """The self-motion curve through ``q0`` inside the limits (less ``margin_rad``).

    ``kinematics``: a ``PlantKinematics`` (or anything with ``tcp_pose``,
    ``tcp_jacobian``, ``position_lower_rad``, ``position_upper_rad``) of a
    7-joint arm. Returns SelfMotion.
    """
    q0 = np.asarray(q0, dtype=float)
    n = q0.size
    J0 = kinematics.tcp_jacobian(q0)
    if J0.shape != (6, n) or n != 7:
        raise ConfigError("the self-motion curve needs 7 joints and a 6-row task (one "
                          "redundant degree of freedom)", field="q0", value=q0.tolist())
    lo = kinematics.position_lower_rad + margin_rad
    hi = kinematics.position_upper_rad - margin_rad
    if np.any(q0 < lo) or np.any(q0 > hi):
        raise ConfigError("q0 is not inside the joint limits less the margin", field="q0",
                          value=q0.tolist())
    X_d = kinematics.tcp_pose(q0)
    branches, worst, stopped, closed = [], 0.0, [], False
    for sign in (1.0, -1.0):
        q, v_prev = q0.copy(), sign * _null_vector(kinematics, q0)
        path = []
        for _ in range(max_steps):
            v = _null_vector(kinematics, q)
            if v @ v_prev < 0:
                v = -v
            q_new, err = _correct(kinematics, q + step_rad * v, X_d)
            if np.any(q_new < lo) or np.any(q_new > hi):
                j = int(np.argmax(np.maximum(lo - q_new, q_new - hi)))
                stopped.append(f"joint {j} limit")
                break
            worst = max(worst, err)
            path.append(q_new)
            v_prev, q = v, q_new
            if len(path) > 10 and np.linalg.norm(q_new - q0) < 0.5 * step_rad:
                closed = True
                stopped.append("closed")
                break
        else:
            stopped.append("max_steps")
        branches.append(path)
        if closed:
            break
    forward = branches[0]
    backward = branches[1][::-1] if len(branches) > 1 else []
    postures = np.array(backward + [q0] + forward)
    steps = np.r_[0.0, np.linalg.norm(np.diff(postures, axis=0), axis=1)]
    arc = np.cumsum(steps)
    start = len(backward)
    return SelfMotion(postures=postures, arc_length_rad=arc - arc[start], start_index=start,
                      closed=closed, max_pose_error=worst, stopped_by=stopped)


@dataclass
class RedundancyResult:
    """The best posture on the self-motion and the figures along it."""

    q_best: np.ndarray
    objective: str
    coupling_best: float
    coupling_start: float
    slow_rate_best_per_s: float
    slow_rate_start_per_s: float
    curve: SelfMotion
    coupling_along: np.ndarray
    slow_rate_along_per_s: np.ndarray
    min_limit_distance_best_rad: float

    def to_dict(self):
        return {"q_best_rad": [float(v) for v in self.q_best], "objective": self.objective,
                "coupling_best": self.coupling_best, "coupling_start": self.coupling_start,
                "coupling_range_along": [float(self.coupling_along.min()),
                                         float(self.coupling_along.max())],
                "slow_rate_best_per_s": self.slow_rate_best_per_s,
                "slow_rate_start_per_s": self.slow_rate_start_per_s,
                "min_limit_distance_best_rad": self.min_limit_distance_best_rad,
                "curve_postures": int(self.curve.postures.shape[0]),
                "curve_closed": self.curve.closed}


def optimize_self_motion(kinematics, q0, *, time_constants_s, force_directions, task_directions,
                         damping, stiffness_N_per_m, position_gain_per_s, period_s=None,
                         velocity_feedback=0.0, objective="coupling", step_rad=0.01,
                         margin_rad=0.1, refine=True):
    """The posture through the TCP pose of q0 that minimizes c or maximizes the slow rate.

    objective: "coupling" (minimize the largest eigenvalue of c) or
    "slow_pole" (maximize the decay rate of the slow pole of the full loop,
    sampled when ``period_s`` is given, with the given D, K_P, T_VR, K_e).
    ``refine``: re-trace with a 10 x smaller step around the best point.
    Returns RedundancyResult (q_best, figures at q0 and q_best, the curve).
    """
    if objective not in ("coupling", "slow_pole"):
        raise ConfigError("unknown objective", field="objective", value=objective,
                          allowed=["coupling", "slow_pole"])

    def figures(postures):
        cm = coupling_map(kinematics.tcp_jacobian, postures, arm="", min_singular_value=0.0,
                          time_constants_s=time_constants_s, force_directions=force_directions,
                          task_directions=task_directions, damping=damping,
                          stiffness_N_per_m=stiffness_N_per_m,
                          position_gain_per_s=position_gain_per_s,
                          velocity_feedback=velocity_feedback, period_s=period_s)
        rate = (-np.log(np.abs(cm.slow_pole_z)) / period_s if period_s is not None
                else -cm.slow_pole_per_s.real)
        return cm.coupling, rate

    curve = trace_self_motion(kinematics, q0, step_rad=step_rad, margin_rad=margin_rad)
    c_along, rate_along = figures(curve.postures)
    score = c_along if objective == "coupling" else -rate_along
    i = int(np.argmin(score))
    q_best = curve.postures[i]
    if refine and step_rad > 1e-4:
        local = trace_self_motion(kinematics, q_best, step_rad=step_rad / 10,
                                  margin_rad=margin_rad, max_steps=15)
        c_loc, r_loc = figures(local.postures)
        s_loc = c_loc if objective == "coupling" else -r_loc
        q_best = local.postures[int(np.argmin(s_loc))]
    c_best, r_best = figures(q_best[None, :])
    lo, hi = kinematics.position_lower_rad, kinematics.position_upper_rad
    return RedundancyResult(
        q_best=q_best, objective=objective, coupling_best=float(c_best[0]),
        coupling_start=float(c_along[curve.start_index]), slow_rate_best_per_s=float(r_best[0]),
        slow_rate_start_per_s=float(rate_along[curve.start_index]), curve=curve,
        coupling_along=c_along, slow_rate_along_per_s=rate_along,
        min_limit_distance_best_rad=float(np.min(np.minimum(q_best - lo, hi - q_best))))
