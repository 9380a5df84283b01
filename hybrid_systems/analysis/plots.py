"""The plots of ``analyze`` (matplotlib, Agg backend): heat maps of the free-motion
stability over two joints, and the coupling map of the full contact loop."""

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
from matplotlib.colors import TwoSlopeNorm  # noqa: E402

from hybrid_systems.analysis.full_loop import CouplingMap, slow_pole_bound  # noqa: E402

__all__ = ["plot_stability_maps", "plot_coupling_map"]


def plot_stability_maps(grid_map, path, *, joint_names=None, title=None):
    """Side-by-side heat maps (classical, modified) of the largest real part, zero contour drawn.

    ``grid_map`` is the dict of ``hybrid_systems.analysis.linearization.joint_grid_map``.
    The colour scale is shared and symmetric about 0 (clipped at the 2nd/98th
    percentiles so a singular posture does not wash it out). Returns the path.
    """
    variants = [v for v in ("classical", "modified") if v in grid_map]
    values = np.concatenate([grid_map[v].ravel() for v in variants])
    lo, hi = np.percentile(values, [2, 98])
    lo, hi = min(lo, -1e-6), max(hi, 1e-6)
    norm = TwoSlopeNorm(vmin=lo, vcenter=0.0, vmax=hi)
    ja, jb = grid_map["joints"]
    names = joint_names or [f"q{i + 1}" for i in range(max(ja, jb) + 1)]
    fig, axes = plt.subplots(1, len(variants), figsize=(5.5 * len(variants), 4.5), sharey=True,
                             constrained_layout=True)
    axes = np.atleast_1d(axes)
    for ax, v in zip(axes, variants):
        data = np.clip(grid_map[v], lo, hi)
        image = ax.pcolormesh(grid_map["q_a"], grid_map["q_b"], data, cmap="coolwarm", norm=norm,
                              shading="auto")
        if grid_map[v].min() < 0 < grid_map[v].max():
            ax.contour(grid_map["q_a"], grid_map["q_b"], grid_map[v], levels=[0.0], colors="k",
                       linewidths=1.5)
        unstable = float((grid_map[v] > 0).mean())
        ax.set_title(f"{v}: {100 * unstable:.1f} % of the grid unstable")
        ax.set_xlabel(f"{names[ja]} (rad)")
    axes[0].set_ylabel(f"{names[jb]} (rad)")
    fig.colorbar(image, ax=list(axes), label="largest real part of the reduced spectrum (1/s)")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_coupling_map(maps, path, *, title=None):
    """Histograms of c and scatter of the sampled slow rate against c, one colour per arm.

    ``maps``: a CouplingMap or a list of them. Returns the path (Agg backend).
    """
    maps = [maps] if isinstance(maps, CouplingMap) else list(maps)
    fig, (ax_c, ax_r) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    for cm in maps:
        ax_c.hist(cm.coupling, bins=30, range=(0, 1), alpha=0.55,
                  label=f"{cm.arm} (median {np.median(cm.coupling):.2f}, N = {cm.coupling.size})")
        if cm.slow_pole_z is not None:
            rate = -np.log(np.abs(cm.slow_pole_z)) / cm.settings["period_s"]
            label = "sampled"
        else:
            rate = -cm.slow_pole_per_s.real
            label = "continuous"
        ax_r.scatter(cm.coupling, rate, s=8, alpha=0.6, label=f"{cm.arm} ({label})")
    st = maps[0].settings
    k = st["position_gain_per_s"][0]
    cc = np.linspace(0, 1, 101)
    ax_r.plot(cc, k * (1 - cc), "k--", lw=1, label="K_P (1 - c): bound of the slow eigenvalue")
    if len(set(st["time_constants_s"])) == 1 and len(set(st["position_gain_per_s"])) == 1:
        key = "rate_bound_sampled_per_s" if st["period_s"] else "rate_bound_continuous_per_s"
        bound = [slow_pole_bound(v, position_gain_per_s=k, time_constant_s=st["time_constants_s"][0],
                                 period_s=st["period_s"])[key] for v in cc]
        ax_r.plot(cc, bound, "k:", lw=1.2, label="bound of the slow pole's rate (no D exceeds it)")
    ax_c.set_xlabel("coupling c = J_f J_p^+ J_p J_f^+")
    ax_c.set_ylabel("postures")
    ax_c.legend()
    ax_r.set_xlabel("coupling c")
    ax_r.set_ylabel("decay rate of the slow pole (1/s)")
    ax_r.legend()
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
