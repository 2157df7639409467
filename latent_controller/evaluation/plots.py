"""The evaluation plots (PNG): speed tracking, facing while turning, gait diagrams, energy per
condition and runtime target posture. matplotlib is imported (Agg backend) when a plot is drawn.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from latent_controller.evaluation.targets import SPEED_ERROR_MAX


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_speed_tracking(res: dict, path: Path, title: str) -> None:
    plt = pyplot()
    rows = res["per_speed"]
    tgt = [r["target"] for r in rows]
    fig, ax = plt.subplots(figsize=(4.5, 4))
    hi = max(tgt + [x["achieved"] for x in rows if math.isfinite(x["achieved"])] + [0.5]) * 1.1
    ax.plot([0, hi], [0, hi], "k--", lw=0.8, label="ideal")
    ax.fill_between([0, hi], [-SPEED_ERROR_MAX, hi - SPEED_ERROR_MAX], [SPEED_ERROR_MAX, hi + SPEED_ERROR_MAX],
                    color="0.9", label=f"±{SPEED_ERROR_MAX} m/s")
    ax.plot(tgt, [r["achieved"] for r in rows], "o-", label="displacement / time")
    ax.plot(tgt, [r["achieved_inst"] for r in rows], "s", mfc="none", label="mean instantaneous")
    for r in rows:
        if r["fell"]:
            ax.plot(r["target"], 0, "rx", ms=9)
    ax.set(xlabel="commanded speed (m/s)", ylabel="achieved speed (m/s)", xlim=(0, hi), ylim=(0, hi),
           title=f"{title}: speed tracking")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_direction(res: dict, path: Path, title: str) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for key, tr in res["traces"].items():
        t = np.arange(len(tr["facing"])) * tr["dt"]
        f = np.degrees(np.unwrap(np.asarray(tr["facing"]) - tr["yaw0"]))
        g = np.degrees(np.unwrap(np.asarray(tr["goal"]) - tr["yaw0"]))
        (line,) = ax.plot(t, f, label=f"turn {key}°: facing")
        ax.plot(t, g, "--", color=line.get_color(), lw=0.8, label=f"turn {key}°: goal")
    ax.set(xlabel="time since walking started (s)", ylabel="angle (deg)", title=f"{title}: facing")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_gait_diagram(contacts: np.ndarray, names: Sequence[str], dt: float, path: Path, title: str) -> None:
    plt = pyplot()
    c = np.asarray(contacts, bool)
    fig, ax = plt.subplots(figsize=(6, 0.5 + 0.4 * max(len(names), 1)))
    for k, n in enumerate(names):
        on = np.flatnonzero(c[:, k]) if c.size else []
        runs = []
        if len(on):
            breaks = np.flatnonzero(np.diff(on) > 1)
            starts = np.concatenate([[on[0]], on[breaks + 1]])
            stops = np.concatenate([on[breaks], [on[-1]]]) + 1
            runs = [(s * dt, (e - s) * dt) for s, e in zip(starts, stops)]
        ax.broken_barh(runs, (k - 0.4, 0.8), color="C0" if "foot" in n else "C3")
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set(xlabel="time (s)", xlim=(0, max(c.shape[0], 1) * dt), title=title)
    ax.invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_energy(res: dict, path: Path, title: str) -> None:
    plt = pyplot()
    conds = res["conditions"]
    x = np.arange(len(conds))
    fig, axes = plt.subplots(1, 2, figsize=(7, 3))
    axes[0].bar(x, [c["metabolic_rate_wkg"] for c in conds], color=["C0" if c["energy_level"] == "low" else "C3" for c in conds])
    axes[0].set(ylabel="metabolic rate (W/kg)")
    axes[1].bar(x, [c["cost_of_transport_jkgm"] for c in conds], color=["C0" if c["energy_level"] == "low" else "C3" for c in conds])
    axes[1].set(ylabel="cost of transport (J/kg/m)")
    for ax in axes:
        ax.set_xticks(x, [c["key"] for c in conds], rotation=30, fontsize=7)
    fig.suptitle(f"{title}: energy (blue: low goal, red: high goal)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_posture(res: dict, path: Path, title: str) -> None:
    """Per condition, the targeted joints' held angles with the rest-pose goal and with the
    target asked, at each speed (mean over the episodes that stayed up), against the target."""
    plt = pyplot()
    names = list(res["conditions"])
    speeds = res["speeds"]
    fig, axes = plt.subplots(1, max(len(names), 1), figsize=(3.4 * max(len(names), 1), 3.2), squeeze=False)
    width = 0.8 / (2 * max(len(speeds), 1))
    for ax, name in zip(axes[0], names):
        joints = list(res["conditions"][name])
        x = np.arange(len(joints))
        for k, v in enumerate(speeds):
            eps = [e for e in res["per_episode"] if e["condition"] == name and e["speed_goal"] == v
                   and not e["fell"] and not e["fell_rest_goal"]]
            for j, (key, label, alpha) in enumerate((("held_rest_goal", "rest goal", 0.45), ("held_asked", "asked", 1.0))):
                h = np.mean([e[key] for e in eps], 0) if eps else np.full(len(joints), np.nan)
                ax.bar(x + (2 * k + j - len(speeds) + 0.5) * width, h, width, color=f"C{k}", alpha=alpha,
                       label=f"{v:g} m/s, {label}")
        target = [res["conditions"][name][jn] for jn in joints]
        ax.plot(x, target, "k_", ms=22, mew=2, label="target")
        ax.set_xticks(x, joints, rotation=40, fontsize=7)
        ax.set(title=name, ylabel="held angle (rad)")
    axes[0][0].legend(fontsize=6)
    fig.suptitle(f"{title}: runtime target posture (faint: rest-pose goal)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
