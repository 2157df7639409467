"""Plots of the tasks: the top view of evaluated episodes (:func:`plot_trajectories`) and PPO's
learning curves of training runs (:func:`plot_learning_curves`); matplotlib is imported when a plot
is drawn.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from latent_controller.evaluation.plots import pyplot


def plot_trajectories(task: str, result: Mapping[str, Any], path: str | os.PathLike, max_episodes: int = 3) -> Path:
    """Top-view PNG: root trajectories with the targets (navigate: green reached, red failed) or the
    ribbon path (ribbon)."""
    plt = pyplot()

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


def read_monitors(run_dir: str | os.PathLike) -> dict[str, np.ndarray]:
    """A training run's episodes from ``OUT/monitor/*.monitor.csv``, in the order they ended:
    ``steps`` (env steps done by all envs when it ended, estimated from the episode lengths), ``r``,
    ``l`` and the task's keywords (navigate: ``reached``, ``failed``; ribbon: ``lap_fraction``)."""
    import csv

    rows: list[dict[str, float]] = []
    for f in sorted(Path(run_dir, "monitor").glob("*.monitor.csv")):
        with open(f) as fh:
            fh.readline()  # the JSON header line
            rows += [{k: float(v) for k, v in r.items() if v not in ("", None)} for r in csv.DictReader(fh)]
    if not rows:
        raise FileNotFoundError(f"no episodes in {Path(run_dir, 'monitor')} (*.monitor.csv)")
    rows.sort(key=lambda r: r["t"])
    out = {k: np.array([r.get(k, np.nan) for r in rows]) for k in rows[0]}
    out["steps"] = np.cumsum(out["l"])
    return out


def read_scalars(run_dir: str | os.PathLike, tags: tuple[str, ...] = ("train/approx_kl", "train/clip_fraction")
                 ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """SB3's TensorBoard scalars of a run (``OUT/tb/*/events*``): tag -> (env steps, values)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for events in sorted(Path(run_dir, "tb").glob("*/events.out.tfevents.*")):
        acc = EventAccumulator(str(events), size_guidance={"scalars": 0})
        acc.Reload()
        for tag in tags:
            if tag in acc.Tags().get("scalars", []):
                ev = acc.Scalars(tag)
                out[tag] = (np.array([e.step for e in ev]), np.array([e.value for e in ev]))
    return out


def episode_success(ep: dict[str, np.ndarray]) -> tuple[np.ndarray, str]:
    """Per episode of :func:`read_monitors`, the task's success and what it is: navigate the share
    of targets reached, ribbon the lap fraction."""
    if "reached" in ep:
        return ep["reached"] / np.maximum(ep["reached"] + ep["failed"], 1), "targets reached (share)"
    return ep.get("lap_fraction", np.full_like(ep["r"], np.nan)), "lap fraction"


def run_summary(run_dir: str | os.PathLike, window: int = 20) -> dict[str, float]:
    """One line of numbers for a PPO run: env steps, episodes, success over its last ``window``
    episodes (navigate: share of targets reached; ribbon: lap fraction), and the spread of PPO's
    approx. KL (median / p90 / max over updates) and clip fraction (median)."""
    ep = read_monitors(run_dir)
    success, _ = episode_success(ep)
    scalars = read_scalars(run_dir)
    kl = scalars.get("train/approx_kl", (None, np.array([np.nan])))[1]
    clip = scalars.get("train/clip_fraction", (None, np.array([np.nan])))[1]
    return {"steps": float(ep["steps"][-1]), "episodes": float(len(ep["r"])),
            "success_last": float(np.nanmean(success[-window:])), "updates": float(len(kl)),
            "kl_median": float(np.nanmedian(kl)), "kl_p90": float(np.nanpercentile(kl, 90)),
            "kl_max": float(np.nanmax(kl)), "clip_median": float(np.nanmedian(clip))}


def plot_learning_curves(runs: Mapping[str, str | os.PathLike], path: str | os.PathLike, window: int = 20) -> Path:
    """PNG of PPO runs side by side against env steps: the task's success per episode (navigate:
    share of targets reached; ribbon: lap fraction) and the return, as a moving average over
    ``window`` episodes, and PPO's approx. KL and clip fraction per update."""
    plt = pyplot()

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 4, figsize=(18, 3.8))
    for label, run in runs.items():
        ep = read_monitors(run)
        success, what = episode_success(ep)
        k = np.ones(min(window, len(ep["r"]))) / min(window, len(ep["r"]))
        for ax, y in ((axes[0], success), (axes[1], ep["r"])):
            ax.plot(ep["steps"][len(k) - 1:], np.convolve(y, k, mode="valid"), label=label)
        scalars = read_scalars(run)
        for ax, tag in zip(axes[2:], ("train/approx_kl", "train/clip_fraction")):
            x, y = scalars.get(tag, (np.array([]), np.array([])))
            ax.plot(x, np.maximum(y, 1e-8) if tag == "train/approx_kl" else y, label=label)  # KL: log axis
        axes[0].set_ylabel(what)
    for ax, title in zip(axes, (f"success (mean of {window} episodes)", f"return (mean of {window} episodes)",
                                "approx. KL per update", "clip fraction per update")):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
    axes[2].set_yscale("log")  # one runaway update (KL >> 1) would flatten the rest
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
