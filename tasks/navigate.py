"""Point-goal navigation on the latent action space: ``FreeMusco/<Character>Navigate-v0``.

## Task
The character must walk to a target point on the floor. A target counts as reached when the root
(pelvis) is within ``reach_radius`` (0.5 m, horizontal distance); then a new target appears
``target_distance`` (3-8 m) away from the character in a uniformly random direction. A target not
reached within ``target_timeout_seconds`` (15 s) counts as failed and is replaced the same way.
``reset(options={"targets": [[x, y], ...]})`` fixes the sequence of targets instead (world frame,
metres); once its last target is reached or failed the episode ends (terminated, ``info["targets_done"]``).

## Action space
``Box(-1, 1, (latent_dim,), float32)``: a latent for the low-level decoder, projected onto the
unit sphere each control step (0.03 s); zero = the prior's default behaviour
(``latent_controller.wrappers.LatentActionWrapper``).

## Observation space
``Box(-inf, inf, (state_dim + 3,), float32)``: the character state features, then the target
relative to the character in its heading frame (yaw-only frame at the root; x forward, y left):
``[x, y, distance]`` (metres, ``distance = hypot(x, y)``).

## Reward
``progress_weight * (d_prev - d)`` per step (the decrease of the target distance), plus
``reach_bonus`` on reaching a target, minus ``fall_penalty`` on a fall.

## Episode end
Terminated on a fall or an unstable simulation of the character (``info["fallen"]`` /
``info["unstable"]``) and when a fixed target list is used up; truncated after ``episode_seconds``
(60 s).

## Info
``reached`` / ``failed`` (targets so far this episode), ``distance`` (m, to the current target),
``target`` (world xy), ``target_index``, ``target_time`` (s spent on the current target),
``last_target_time`` (s the last reached/failed target took; None before the first), ``reached_now`` / ``failed_now``,
``targets_done``, and the base keys ``time``, ``root_xy``, ``heading``, ``fallen``, ``unstable``,
``latent``, ``energy``, ``root_speed``.

All settings: ``configs/tasks/navigate.yaml`` (any key can be passed to ``gymnasium.make``).
Command line: ``python -m tasks.navigate --help``.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from tasks.base import LatentTaskEnv, sphere_marker


class NavigateEnv(LatentTaskEnv):
    """Reach successive random (or given) target points; see the module docstring."""

    task_name = "navigate"
    task_obs_dim = 3

    def __init__(self, character: str = "chimanoid", checkpoint: Any = None, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        super().__init__(character=character, checkpoint=checkpoint, render_mode=render_mode, **kwargs)
        c = self.config
        self.reach_radius = float(c["reach_radius"])
        lo, hi = (float(v) for v in c["target_distance"])
        if not 0 < lo <= hi:
            raise ValueError(f"target_distance must be 0 < low <= high, got {c['target_distance']}")
        self.target_distance = (lo, hi)
        self.timeout_steps = max(1, int(round(float(c["target_timeout_seconds"]) / self.dt)))
        self.target = np.zeros(2)
        self.distance = 0.0
        self._queue: list[np.ndarray] | None = None

    # ------------------------------------------------------------------ targets
    def sample_target(self) -> np.ndarray:
        """A random target ``target_distance`` away from the character, in a random direction."""
        r = float(self.np_random.uniform(*self.target_distance))
        a = float(self.np_random.uniform(-math.pi, math.pi))
        return self.root_xy + r * np.array([math.cos(a), math.sin(a)])

    def _next_target(self) -> bool:
        """Activate the next target; False when a fixed list is used up."""
        if self._queue is not None:
            if not self._queue:
                return False
            self.target = self._queue.pop(0)
        else:
            self.target = self.sample_target()
        self.target_index += 1
        self._target_steps = 0
        self.distance = float(np.hypot(*(self.target - self.root_xy)))
        return True

    # ------------------------------------------------------------------ hooks
    def _check_options(self, options: Mapping[str, Any]) -> None:
        targets = options.get("targets")
        if targets is not None:
            arr = np.asarray(targets, dtype=np.float64)
            if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) == 0 or not np.isfinite(arr).all():
                raise ValueError(f"options['targets'] must be a non-empty list of finite [x, y] pairs, got shape {arr.shape}")

    def _task_reset(self, options: Mapping[str, Any]) -> dict[str, Any]:
        targets = options.get("targets")
        if targets is not None:
            self._queue = [t.copy() for t in np.asarray(targets, dtype=np.float64)]
        else:
            self._queue = None
        self.reached = 0
        self.failed = 0
        self.target_index = -1
        self.last_target_time: float | None = None
        self._next_target()
        return self._task_info(False, False, False)

    def _task_obs(self) -> np.ndarray:
        rel = self.to_heading_frame(self.target)
        return np.array([rel[0], rel[1], self.distance], dtype=np.float32)

    def _task_step(self) -> tuple[float, bool, dict[str, Any]]:
        c = self.config
        self._target_steps += 1
        d = float(np.hypot(*(self.target - self.root_xy)))
        reward = float(c["progress_weight"]) * (self.distance - d)
        self.distance = d
        reached_now = d < self.reach_radius
        failed_now = (not reached_now) and self._target_steps >= self.timeout_steps
        done = False
        if reached_now or failed_now:
            self.last_target_time = self._target_steps * self.dt
            if reached_now:
                self.reached += 1
                reward += float(c["reach_bonus"])
            else:
                self.failed += 1
            done = not self._next_target()
        return reward, done, self._task_info(reached_now, failed_now, done)

    def _task_info(self, reached_now: bool, failed_now: bool, done: bool) -> dict[str, Any]:
        return {"reached": self.reached, "failed": self.failed, "distance": self.distance,
                "target": self.target.copy(), "target_index": self.target_index,
                "target_time": self._target_steps * self.dt, "last_target_time": self.last_target_time,
                "reached_now": bool(reached_now), "failed_now": bool(failed_now), "targets_done": bool(done)}

    def render_markers(self) -> list[dict[str, Any]]:
        marks = [sphere_marker(self.target, self.reach_radius * 0.4, (1.0, 0.3, 0.1, 0.8))]
        for t in (self._queue or [])[:3]:
            marks.append(sphere_marker(t, 0.1, (1.0, 0.7, 0.2, 0.5)))
        return marks


def main(argv=None):
    from tasks.cli import main as _main

    return _main("navigate", argv)


if __name__ == "__main__":
    from tasks.cli import run_cli

    run_cli("navigate")
