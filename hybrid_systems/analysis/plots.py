"""Heat maps of the free-motion stability over two joints (matplotlib, Agg backend)."""

import numpy as np

__all__ = ["plot_stability_maps"]


def plot_stability_maps(grid_map, path, *, joint_names=None, title=None):
    """Side-by-side heat maps (classical, modified) of the largest real part, zero contour drawn.

    ``grid_map`` is the dict of ``hybrid_systems.analysis.linearization.joint_grid_map``.
    The colour scale is shared and symmetric about 0 (clipped at the 2nd/98th
    percentiles so a singular posture does not wash it out). Returns the path.
    """
    # lazy: matplotlib is heavy; loaded only when this runs
    import matplotlib

    matplotlib.use("Agg")
    # lazy: matplotlib.pyplot is heavy; loaded only when this runs
    import matplotlib.pyplot as plt
    # lazy: matplotlib.colors is heavy; loaded only when this runs
    from matplotlib.colors import TwoSlopeNorm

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
