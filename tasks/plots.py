"""The top-view trajectory plot of evaluated task episodes (:func:`plot_trajectories`); matplotlib
is imported when a plot is drawn.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np


def plot_trajectories(task: str, result: Mapping[str, Any], path: str | os.PathLike, max_episodes: int = 3) -> Path:
    """Top-view PNG: root trajectories with the targets (navigate: green reached, red failed) or the
    ribbon path (ribbon)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    eps = list(result["episodes"])[:max_episodes]
    fig, axes = plt.subplots(1, len(eps), figsize=(5 * len(eps), 5), squeeze=False)
    for i, (ax, ep) in enumerate(zip(axes[0], eps)):
        tr = ep["trajectory"]
        if task == "ribbon":
            p = np.vstack([ep["path"], ep["path"][:1]])
            ax.plot(p[:, 0], p[:, 1], "--", color="0.6", lw=1.5, label="path")
            ax.scatter(p[:1, 0], p[:1, 1], marker="s", color="k", zorder=3, label="start")
            ax.set_title(f"episode {i}: lap {ep['lap_fraction']:.0%}, mean dev {ep['mean_deviation']:.2f} m")
        else:
            colors = {"reached": "tab:green", "timeout": "tab:red", "fall": "tab:purple", None: "0.5"}
            for k, t in enumerate(ep["targets"]):
                ax.add_patch(plt.Circle(t["xy"], 0.5, color=colors[t["outcome"]], alpha=0.35))
                ax.annotate(str(k + 1), t["xy"], ha="center", va="center", fontsize=8)
            if i == 0:
                for name, col in (("reached", colors["reached"]), ("timed out", colors["timeout"]), ("fall", colors["fall"])):
                    ax.scatter([], [], s=80, color=col, alpha=0.5, label=f"target: {name}")
            n_ok = sum(t["outcome"] == "reached" for t in ep["targets"])
            ax.set_title(f"episode {i}: {n_ok}/{len(ep['targets'])} targets reached")
        ax.plot(tr[:, 0], tr[:, 1], color="tab:blue", lw=1.2, label="root")
        ax.scatter(tr[:1, 0], tr[:1, 1], color="tab:blue", marker="o", zorder=3)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
