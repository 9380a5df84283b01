"""The stability analysis of one configuration as a dict (the CLI's ``--json``) and a text table.

``analyze`` takes plain arrays: the task Jacobian at the posture, the
selection, the gains; the CLI builds them from a scenario (posture =
initial_joint_positions_rad, T_VR from velocity_loop, K_P from controller,
S from contact_switch.directions). Keys are documented in docs/analysis.md.
"""

import numpy as np

from hybrid_systems.analysis.bounds import alpha_1_range, alpha_2_bound, lyapunov_check
from hybrid_systems.analysis.linearization import (
    VARIANTS,
    _check_stack,
    free_motion_eigenvalues,
    sampled_spectral_radius,
    selection_vector,
)
from hybrid_systems.errors import ConfigError, DimensionError

__all__ = ["analyze", "analysis_report"]


def _pairs(values):
    order = np.lexsort((np.imag(values), -np.real(values)))
    return [[float(np.real(v)), float(np.imag(v))] for v in np.asarray(values)[order]]


def analyze(*, J, force_directions, task_directions, position_gain_per_s, time_constants_s,
            variant, damping=None, mass_matrix=None, sample_jacobians=None, sample_postures=None,
            period_s=None, alpha_1=None):
    """Free-motion stability and the paper's bounds for one configuration.

    Parameters
    ----------
    J : (m, n) task Jacobian at the posture (rows = task_directions).
    force_directions, task_directions : direction names; S = 1 on the force rows.
    position_gain_per_s, time_constants_s : (n,) K_P and T_VR.
    variant : "classical" or "modified".
    damping : (m,) diagonal of D (N s/m, N m s/rad) for alpha_2; optional.
    mass_matrix : (n, n) M(q) at the posture, or (N, n, n) at ``sample_postures``
        with ``sample_jacobians`` (N, m, n): alpha_2 is then the bound of (25)
        over those samples.
    period_s : controller period for the sampled-loop spectral radius; optional.
    alpha_1 : value for the numerical Lyapunov check; default: middle of (19).

    Returns
    -------
    dict (JSON-ready), keys in docs/analysis.md.
    """
    if variant not in VARIANTS:
        raise ConfigError("unknown controller variant", field="variant", value=variant,
                          allowed=list(VARIANTS))
    J, m, n = _check_stack(J)
    if J.ndim != 2:
        raise DimensionError(f"J must be one (m, n) matrix; got shape {J.shape}")
    s = selection_vector(force_directions, task_directions)
    if s.size != m:
        raise DimensionError(f"J has {m} rows but there are {s.size} task directions")
    eig = {v: free_motion_eigenvalues(J, s, position_gain_per_s, time_constants_s, v)
           for v in VARIANTS}
    full = free_motion_eigenvalues(J, s, position_gain_per_s, time_constants_s, variant,
                                   reduced=False)
    rng = alpha_1_range(position_gain_per_s, time_constants_s)
    out = {
        "variant": variant,
        "task_directions": list(task_directions),
        "force_directions": [d for d in task_directions if d in force_directions],
        "eigenvalues": _pairs(eig[variant]),
        "max_real_part": float(eig[variant].real.max()),
        "stable": bool(eig[variant].real.max() < 0),
        "structural_zero_eigenvalues": int(full.size - eig[variant].size),
        "max_real_part_by_variant": {v: float(eig[v].real.max()) for v in VARIANTS},
        "smallest_singular_value_J": float(np.linalg.svd(J, compute_uv=False).min()),
        "alpha_1_range": rng.to_list(),
        "alpha_1_range_reason": rng.reason,
        "alpha_2": None,
        "alpha_2_worst_posture_rad": None,
        "alpha_2_selected": None,
        "sampled_spectral_radius": None,
        "lyapunov_check": None,
    }
    if not rng.empty:
        a1 = 0.5 * (rng.lo + rng.hi) if alpha_1 is None else float(alpha_1)
        check = lyapunov_check(J, s, position_gain_per_s, time_constants_s, a1, variant=variant)
        out["lyapunov_check"] = {"alpha_1": a1, **check}
    if period_s is not None:
        out["sampled_spectral_radius"] = float(sampled_spectral_radius(
            J, s, position_gain_per_s, time_constants_s, variant, period_s))
    if damping is not None and mass_matrix is not None:
        M = np.asarray(mass_matrix, dtype=float)
        Js = J[None] if M.ndim == 2 else np.asarray(sample_jacobians, dtype=float)
        Ms = M[None] if M.ndim == 2 else M
        res = alpha_2_bound(Js, Ms, damping, sample_postures, selection=s)
        out["alpha_2"] = res.alpha_2
        out["alpha_2_selected"] = res.alpha_2_selected
        out["alpha_2_worst_posture_rad"] = list(res.worst_posture_rad) or None
    return out


def analysis_report(result):
    """A text table of an ``analyze`` result."""
    lines = [
        f"variant                      {result['variant']}",
        f"task / force directions      {' '.join(result['task_directions'])} / "
        f"{' '.join(result['force_directions']) or '-'}",
        f"smallest singular value J    {result['smallest_singular_value_J']:.4g}",
        f"max real part (1/s)          {result['max_real_part']:+.6g}  "
        f"({'stable' if result['stable'] else 'UNSTABLE'}; "
        f"{result['structural_zero_eigenvalues']} structural zeros removed)",
    ]
    for v, value in result["max_real_part_by_variant"].items():
        lines.append(f"  {v:<26} {value:+.6g}")
    if result["sampled_spectral_radius"] is not None:
        lines.append(f"sampled spectral radius      {result['sampled_spectral_radius']:.6g}")
    a1 = result["alpha_1_range"]
    lines.append("alpha_1 range (19) (1/s)     " + (f"[{a1[0]:.6g}, {a1[1]:.6g}]" if a1 else
                                                    f"empty: {result['alpha_1_range_reason']}"))
    if result["lyapunov_check"]:
        c = result["lyapunov_check"]
        lines.append(f"Lyapunov check alpha_1={c['alpha_1']:.4g}  P>0: {c['positive_definite']}  "
                     f"Gamma_Vdot>=0: {c['derivative_negative_semidefinite']} "
                     f"(min eig {c['min_eig_Gamma_Vdot']:.3g})")
    if result["alpha_2"] is not None:
        lines.append(f"alpha_2 (25)                 {result['alpha_2']:.6g}   "
                     f"(selected rows: {result['alpha_2_selected']:.6g})")
    lines.append("eigenvalues (re, im):")
    lines.extend(f"  {re:+14.6g} {im:+14.6g}j" for re, im in result["eigenvalues"])
    lines.extend(contact_loop_report(result))
    return "\n".join(lines)


def _c_text(coupling):
    c = np.atleast_2d(np.asarray(coupling, dtype=float))
    return ", ".join(f"{v:.4f}" for v in np.linalg.eigvals(c).real)


def contact_loop_report(result):
    """Text lines of the ``full_loop``, ``slow_pole_bound`` and ``coupling_map`` keys."""
    loop = result.get("full_loop")
    if loop is None:
        reason = result.get("full_loop_reason")
        return [f"full contact loop: not analyzed ({reason})"] if reason else []
    lines = [f"full contact loop at the initial posture ({loop['variant']}, force "
             f"{' '.join(loop['force_directions'])}, D = "
             f"{', '.join(f'{v:.5g}' for v in loop['damping'])}, K_e = "
             f"{', '.join(f'{v:.5g}' for v in loop['stiffness_N_per_m'])} N/m):",
             f"  coupling c                 {_c_text(loop['coupling'])}",
             f"  slow pole (continuous)     {loop['slow_pole_per_s'][0]:+.5g}"
             f"{loop['slow_pole_per_s'][1]:+.5g}j 1/s"]
    if loop.get("slow_pole_z") is not None:
        z = complex(*loop["slow_pole_z"])
        lines.append(f"  slow pole (sampled)        z = {z.real:.5f}{z.imag:+.5f}j, rate "
                     f"{loop['discrete_decay_rate_per_s']:.4g} 1/s, smallest damping ratio "
                     f"{loop['min_damping_ratio_discrete']:.3f}")
    bound = result.get("slow_pole_bound")
    if bound:
        text = f"  no D lifts the slow pole above: K_P (1 - c) = {bound['lam_bound']:.4g}, rate " \
               f"< {bound['rate_bound_continuous_per_s']:.4g} 1/s continuous"
        if "rate_bound_sampled_per_s" in bound:
            text += f", < {bound['rate_bound_sampled_per_s']:.4g} 1/s sampled"
        lines.append(text)
    lines.append(f"  structural poles (self-motion, z = 1): {loop['structural_poles']}")
    key = "discrete_poles" if loop.get("discrete_poles") else "continuous_poles"
    lines.append(f"  every pole ({'z' if key == 'discrete_poles' else '1/s'}):")
    lines.extend(f"    {re:+.6f} {im:+.6f}j" for re, im in loop[key])
    if loop.get("posture_optimization"):
        po = loop["posture_optimization"]
        used = po.get("damping_used")
        with_d = f" with D = {', '.join(f'{v:.5g}' for v in used)}" if used else ""
        lines.append(f"  posture from the self-motion ({po['objective']}): c "
                     f"{po['coupling_start']:.4f} -> {po['coupling_best']:.4f}; slow rate"
                     f"{with_d} (the search's, before any gain design) "
                     f"{po['slow_rate_start_per_s']:.4g} -> {po['slow_rate_best_per_s']:.4g} 1/s")
    maps = ([result["coupling_map"]] if result.get("coupling_map") else []) + list(
        (result.get("coupling_map_other_arms") or {}).values())
    for cm in maps:
        text = (f"coupling map ({cm['arm']}, {cm['postures']} non-singular sampled postures): "
                f"c median {cm['coupling_median']:.3f} (min {cm['coupling_min']:.3f}, max "
                f"{cm['coupling_max']:.3f}); slow rate median "
                f"{cm['slow_rate_median_per_s']:.3g} 1/s continuous")
        if "sampled_slow_rate_median_per_s" in cm:
            text += f", {cm['sampled_slow_rate_median_per_s']:.3g} 1/s sampled"
        lines.append(text)
    return lines
