"""Plots in the style of the paper's Figs. 3 to 5: TCP position and force over
time, references dashed.

Drawn on a bare ``matplotlib.figure.Figure`` with the Agg canvas, not through
pyplot: no GUI backend is looked for, and the import costs a fraction of
pyplot's (benchmarks/bench_cli_startup.py).
"""

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["plot_run"]


def plot_run(signals, path, *, title="", axis="z", measured_label="measured force"):
    """Writes a two-panel PNG: TCP position along ``axis`` (and reference) and force.

    The measured force is drawn as steps (a held sample stays flat until the
    next one), the contact force as a line.
    """
    t = signals["time_s"]
    fig = Figure(figsize=(7.0, 5.2))
    FigureCanvasAgg(fig)
    ax_pos, ax_force = fig.subplots(2, 1, sharex=True)
    ax_pos.plot(t, 1e3 * signals[f"tcp_{axis}_m"], color="C0", label=f"TCP {axis}")
    ax_pos.plot(t, 1e3 * signals[f"tcp_ref_{axis}_m"], color="C0", linestyle="--",
                label=f"reference {axis}")
    ax_pos.set_ylabel(f"position {axis} / mm")
    ax_pos.legend(loc="best", fontsize="small")
    ax_pos.grid(True, alpha=0.3)
    ax_force.step(t, signals[f"force_{axis}_N"], where="post", color="C1",
                  label=f"{measured_label} {axis}")
    if f"contact_force_{axis}_N" in signals:
        ax_force.plot(t, signals[f"contact_force_{axis}_N"], color="C2", linewidth=0.8,
                      alpha=0.8, label="contact force (ground truth)")
    if f"force_ref_{axis}_N" in signals:
        ax_force.plot(t, signals[f"force_ref_{axis}_N"], color="C1", linestyle="--",
                      label="force reference")
    if "mode" in signals:
        ax_mode = ax_force.twinx()
        ax_mode.step(t, signals["mode"], where="post", color="0.6", linewidth=0.8)
        ax_mode.set_ylim(-0.1, 3.0)
        ax_mode.set_yticks([0, 1])
        ax_mode.set_yticklabels(["pos", "force"], fontsize="x-small", color="0.5")
    ax_force.set_ylabel(f"force {axis} / N")
    ax_force.set_xlabel("time / s")
    ax_force.legend(loc="best", fontsize="small")
    ax_force.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title, fontsize="medium")
    # Fixed margins (room for the labels and the mode axis on the right), not
    # tight_layout: that draws the figure once more, a third of the plot's time.
    fig.subplots_adjust(left=0.11, right=0.91, bottom=0.09, top=0.92 if title else 0.97,
                        hspace=0.12)
    fig.savefig(path, dpi=110)
