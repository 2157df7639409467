"""Measuring a trained task policy in MuJoCo: navigation episodes (success rate, time per target,
falls, per-target outcomes; :func:`evaluate_navigate`), ribbon episodes (lap completion, lap
fraction, lateral deviation; :func:`evaluate_ribbon`), and a video of a rollout
(:func:`record_video`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Callable, Mapping

import gymnasium as gym
import numpy as np

from tasks.policies import check_policy_spaces


def _rollout_policy(policy: Callable[[np.ndarray], np.ndarray], obs: np.ndarray) -> np.ndarray:
    return np.asarray(policy(obs), dtype=np.float32).reshape(-1)


def evaluate_navigate(policy: Callable, env_id: str, n_targets: int = 50, seed: int = 0,
                      env_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Random targets 3–8 m away (the env's ``target_distance``), each to be reached within the
    per-target timeout (15 s by default); a fall fails the current target and restarts the character.
    Returns success rate, time per reached target, falls, trajectories and per-target outcomes."""
    kwargs = dict(env_kwargs or {})
    timeout = kwargs.get("target_timeout_seconds")
    env = gym.make(env_id, **kwargs)
    check_policy_spaces(policy, env)
    u = env.unwrapped
    timeout = float(timeout or u.config["target_timeout_seconds"])
    # one long episode per life: the per-target timeout, not the training time limit, ends attempts
    u.max_steps = int(math.ceil((n_targets * timeout + 1.0) / u.dt))
    outcomes: list[dict[str, Any]] = []
    episodes: list[dict[str, Any]] = []
    ep = 0
    while len(outcomes) < n_targets:
        obs, info = env.reset(seed=seed + ep)
        traj = [info["root_xy"].copy()]
        targets = [{"xy": info["target"].copy(), "outcome": None}]
        reached0, failed0 = 0, 0
        done = False
        while not done and len(outcomes) < n_targets:
            obs, _, term, trunc, info = env.step(_rollout_policy(policy, obs))
            traj.append(info["root_xy"].copy())
            done = term or trunc
            if info["reached"] > reached0 or info["failed"] > failed0:
                ok = info["reached"] > reached0
                reached0, failed0 = info["reached"], info["failed"]
                targets[-1]["outcome"] = "reached" if ok else "timeout"
                outcomes.append({"outcome": targets[-1]["outcome"], "time": info["last_target_time"]})
                if len(outcomes) < n_targets and not done:
                    targets.append({"xy": info["target"].copy(), "outcome": None})
            elif done:
                targets[-1]["outcome"] = "fall" if info["fallen"] or info["unstable"] else "timeout"
                outcomes.append({"outcome": targets[-1]["outcome"], "time": info["target_time"]})
        episodes.append({"trajectory": np.array(traj), "targets": targets})
        ep += 1
    env.close()
    times = [o["time"] for o in outcomes if o["outcome"] == "reached"]
    res = {
        "env_id": env_id, "targets": len(outcomes),
        "success_rate": len(times) / max(len(outcomes), 1),
        "mean_time_per_target_s": float(np.mean(times)) if times else float("nan"),
        "median_time_per_target_s": float(np.median(times)) if times else float("nan"),
        "falls": sum(o["outcome"] == "fall" for o in outcomes),
        "timeouts": sum(o["outcome"] == "timeout" for o in outcomes),
        "episodes": len(episodes),
    }
    return {"metrics": res, "episodes": episodes, "outcomes": outcomes}


def evaluate_ribbon(policy: Callable, env_id: str, episodes: int = 5, seed: int = 0,
                    env_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Episodes on random ribbons: lap completion, lap fraction, lateral deviation (mean / max)
    and lap time."""
    env = gym.make(env_id, **dict(env_kwargs or {}))
    check_policy_spaces(policy, env)
    eps = []
    for ep in range(episodes):
        obs, info = env.reset(seed=seed + ep)
        traj, devs = [info["root_xy"].copy()], []
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(_rollout_policy(policy, obs))
            traj.append(info["root_xy"].copy())
            devs.append(info["lateral_deviation"])
            done = term or trunc
        eps.append({"trajectory": np.array(traj), "path": env.unwrapped.path.points.copy(),
                    "lap_fraction": info["lap_fraction"], "complete": bool(info["lap_complete"]),
                    "fallen": bool(info["fallen"]), "time": info["time"],
                    "mean_deviation": float(np.mean(devs)), "max_deviation": float(np.max(devs))})
    env.close()
    done_t = [e["time"] for e in eps if e["complete"]]
    res = {
        "env_id": env_id, "episodes": len(eps),
        "completion_rate": float(np.mean([e["complete"] for e in eps])),
        "mean_lap_fraction": float(np.mean([e["lap_fraction"] for e in eps])),
        "mean_lateral_deviation_m": float(np.mean([e["mean_deviation"] for e in eps])),
        "max_lateral_deviation_m": float(np.max([e["max_deviation"] for e in eps])),
        "mean_lap_time_s": float(np.mean(done_t)) if done_t else float("nan"),
        "falls": int(sum(e["fallen"] for e in eps)),
    }
    return {"metrics": res, "episodes": eps}


def record_video(policy: Callable, env_id: str, path: str | os.PathLike, seconds: float = 20.0, seed: int = 0,
                 env_kwargs: Mapping[str, Any] | None = None, width: int = 480, height: int = 360) -> Path:
    """Roll the policy out with ``render_mode="rgb_array"`` and write an MP4 (targets drawn as markers)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import imageio.v2 as imageio

    env = gym.make(env_id, render_mode="rgb_array", width=width, height=height, **dict(env_kwargs or {}))
    obs, _ = env.reset(seed=seed)
    fps = env.metadata.get("render_fps", 33)
    steps = int(round(seconds * fps))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with imageio.get_writer(str(path), fps=fps, macro_block_size=1) as w:
        w.append_data(env.render())
        for _ in range(steps):
            obs, _, term, trunc, _ = env.step(_rollout_policy(policy, obs))
            w.append_data(env.render())
            if term or trunc:
                obs, _ = env.reset()
    env.close()
    return path
