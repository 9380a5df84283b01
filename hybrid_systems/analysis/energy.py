"""Energy audit of a contact run: the dissipation inequality (26) checked on recorded arrays.

Storage (22): S_f = 1/2 alpha_2 q'^T T_VR q'. Supply rate: q'^T tau_e, with
tau_e the paper's input of (21), f_e = J^{T#} tau_e; tau_e = J^T f_e is the
choice consistent with that (J^{T#} J^T = I), where f_e = f_d - f_ext and
f_ext is the wrench the tool exerts on the environment (docs/conventions.md).
With f_d = 0, tau_e = -J^T f_ext are the joint torques of the wrench the
environment exerts on the arm, and q'^T tau_e is the power it delivers.

The integral form of (26) audited here is, for every t,

    margin(t) = int_0^t [q'^T tau_e - alpha_2 q'^T q' + alpha_2 q'^T (I - J^+ J) zeta] dt
                - (S_f(t) - S_f(0))  >= 0,

integrated with the trapezoidal rule on the samples given.

Note (measured, see tests/test_analysis_energy.py): along the ideal model (21)
the inequality holds with equality when alpha_2 (SJ)^+ D^-1 J^{T#} is the
identity (one joint, alpha_2 from (25)); with several joints the step from
(24)/(25) to (26) does not follow (q'^T (I - alpha_2 A) tau_e has no sign),
and the audit can show a negative margin on a trajectory of (21).
"""

from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid

from hybrid_systems.errors import DimensionError

__all__ = ["EnergyAudit", "energy_audit", "external_joint_torques"]


@dataclass(frozen=True)
class EnergyAudit:
    """Result of ``energy_audit``: margin(t) >= 0 everywhere means (26) held on this run."""

    holds: bool
    worst_margin: float
    worst_time_s: float
    # Arrays over time: storage S_f, supply integral, dissipation integral, margin.
    storage: np.ndarray
    supply_integral: np.ndarray
    dissipation_integral: np.ndarray
    margin: np.ndarray
    tolerance: float

    def to_dict(self):
        return {"holds": self.holds, "worst_margin": self.worst_margin,
                "worst_time_s": self.worst_time_s, "tolerance": self.tolerance,
                "final_storage_change": float(self.storage[-1] - self.storage[0]),
                "final_supply_integral": float(self.supply_integral[-1])}


def external_joint_torques(J, f_ext, f_d=None):
    """tau_e = J^T (f_d - f_ext) for stacks J (N, m, n), f_ext (N, m) (f_d = 0 by default)."""
    J = np.asarray(J, dtype=float)
    f_e = -np.asarray(f_ext, dtype=float)
    if f_d is not None:
        f_e = f_e + np.asarray(f_d, dtype=float)
    return np.einsum("...mn,...m->...n", J, f_e)


def energy_audit(*, time_s, joint_velocities, tau_e, time_constants_s, alpha_2,
                 null_space_velocity=None, tolerance=None):
    """Checks S_f(t) - S_f(0) <= int supply - alpha_2 int q'^T q' (+ null-space term).

    Parameters
    ----------
    time_s : (N,) increasing sample times.
    joint_velocities : (N, n) q' at those times.
    tau_e : (N, n) the input torques of (21) (see ``external_joint_torques``).
    time_constants_s : (n,) T_VR.
    alpha_2 : float > 0, e.g. from ``hybrid_systems.analysis.bounds.alpha_2_bound``.
    null_space_velocity : (N, n), optional: (I - J^+ J) zeta at each sample.
    tolerance : allowed negative margin; default 1e-9 times the largest of the
        integrated magnitudes (rounding of the quadrature).
    """
    t = np.asarray(time_s, dtype=float)
    qd = np.asarray(joint_velocities, dtype=float)
    tau = np.asarray(tau_e, dtype=float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise DimensionError(f"time_s must be 1-D, increasing, >= 2 samples; got shape {t.shape}")
    if qd.shape != (t.size, qd.shape[-1]) or tau.shape != qd.shape:
        raise DimensionError(f"joint_velocities {qd.shape} and tau_e {tau.shape} must both have "
                             f"shape ({t.size}, n)")
    T = np.asarray(time_constants_s, dtype=float)
    if T.shape != (qd.shape[1],):
        raise DimensionError(f"time_constants_s must have shape ({qd.shape[1]},); got {T.shape}")
    if not alpha_2 > 0:
        raise DimensionError(f"alpha_2 must be > 0; got {alpha_2}")
    storage = 0.5 * alpha_2 * np.einsum("ti,i,ti->t", qd, T, qd)
    supply = cumulative_trapezoid(np.einsum("ti,ti->t", qd, tau), t, initial=0.0)
    rate = -alpha_2 * np.einsum("ti,ti->t", qd, qd)
    if null_space_velocity is not None:
        rate = rate + alpha_2 * np.einsum("ti,ti->t", qd, np.asarray(null_space_velocity, float))
    dissipation = cumulative_trapezoid(rate, t, initial=0.0)
    margin = supply + dissipation - (storage - storage[0])
    if tolerance is None:
        scale = max(np.abs(supply).max(), np.abs(dissipation).max(), np.abs(storage).max(), 1e-300)
        tolerance = 1e-9 * scale
    i = int(np.argmin(margin))
    return EnergyAudit(bool(margin[i] >= -tolerance), float(margin[i]), float(t[i]), storage,
                       supply, dissipation, margin, float(tolerance))
