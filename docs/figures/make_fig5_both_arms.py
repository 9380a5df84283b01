"""Draws docs/figures/fig5_both_arms.png from the runs' signals.csv.

    for s in fig5_designed fig5_least_coupled panda_fig5_designed panda_fig5_least_coupled \
             panda_fig5_full_loop_design; do hybrid-sim run scenarios/$s.yaml --out results/$s; done
    python3 docs/figures/make_fig5_both_arms.py results docs/figures/fig5_both_arms.png
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

RUNS = {
    "YuMi": [("fig5_designed", "home (reference)"), ("fig5_least_coupled", "least-coupled posture")],
    "Franka Panda": [("panda_fig5_designed", "home (reference)"),
                     ("panda_fig5_least_coupled", "least-coupled posture"),
                     ("panda_fig5_full_loop_design", "least-coupled, P = 0.5, full-loop D")],
}


def main(results, out):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True, constrained_layout=True)
    for ax, (arm, runs) in zip(axes, RUNS.items()):
        for name, label in runs:
            sig = pd.read_csv(Path(results) / name / "signals.csv")
            ax.plot(sig["time_s"], sig["contact_force_z_N"], label=f"{label} ({name})")
        ax.axhline(-0.3, color="k", lw=0.6, ls=":")
        ax.set_title(f"Fig. 5 on the {arm}: contact force z")
        ax.set_xlabel("time / s")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    axes[0].set_ylabel("contact force z / N (0.3 N deadband dotted)")
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
