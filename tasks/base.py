"""The base Gymnasium env of a task on a character's latent action space (:class:`LatentTaskEnv`),
the reader of its settings (``configs/tasks/<task>.yaml``, :func:`load_task_config`) and the small
geometry the task envs share (heading-frame rotation, marker geoms).

:class:`LatentTaskEnv` owns a ``LocomotionEnv`` wrapped in a
:class:`~latent_controller.wrappers.LatentActionWrapper`, so its action is a latent
(``Box(-1, 1, (latent_dim,))``) and its observation starts with the character state features;
subclasses add the task features, reward and episode logic. Creating a task env needs neither
Stable-Baselines3 nor matplotlib.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from freemusco_envs.characters.morphology import base_character
from freemusco_envs.config import ConfigError, config_dir, deep_merge, load_yaml
from freemusco_envs.locomotion import LocomotionEnv
from freemusco_envs.observation import heading
from tasks.controllers import resolve_controller


def load_task_config(task: str, character: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``configs/tasks/<task>.yaml``: its ``default`` block, then the character's block, then
    ``overrides`` (gymnasium.make kwargs). Unknown keys are errors, except inside ``locomotion``
    (passed on to the LocomotionEnv, which checks them itself)."""
    path = config_dir() / "tasks" / f"{task}.yaml"
    raw = load_yaml(path)
    cfg = raw["default"]
    base = base_character(character)  # a variant (humanoid@leg=0.9) has its character's block
    for label, block in ((f"{path.name}, block '{base}'", raw.get(base) or {}), ("env kwargs", overrides or {})):
        try:
            cfg = deep_merge(cfg, block, free_form={"locomotion"})
        except ConfigError as err:
            raise ConfigError(f"{label}: {err}") from None
    return cfg


def rotate_to_heading(vec_xy: np.ndarray, yaw: float) -> np.ndarray:
    """World-frame xy vector(s) (..., 2) in the heading frame (rotate by -yaw): ``Hᵀ v``."""
    c, s = math.cos(yaw), math.sin(yaw)
    v = np.asarray(vec_xy, dtype=np.float64)
    return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1]], axis=-1)


class LatentTaskEnv(gym.Env):
    """Base class of a task on the latent action space of a character.

    Observation = ``[state features (state_dim), task features (task_obs_dim)]``; action = a latent
    (``Box(-1, 1, (latent_dim,))``, projected onto the unit sphere; zero = the prior's default; with
    the ``action_mode`` key ``prior_offset`` an offset of the prior's mean; see
    ``latent_controller.wrappers``). Episodes end on a fall or instability of the character
    (terminated), when the subclass says so (terminated) or after ``episode_seconds`` (truncated).
    The locomotion env's own goal is fixed (no resampling) and its reward is ignored.

    Attributes: ``locomotion`` (the LocomotionEnv), ``latent_env`` (its LatentActionWrapper),
    ``controller``, ``controller_source``, ``config``, ``root_xy``, ``yaw``, ``dt``.
    """

    task_name = ""
    task_obs_dim = 0
    metadata = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 33}

    def __init__(self, character: str = "chimanoid", checkpoint: Any = None, render_mode: str | None = None,
                 width: int = 480, height: int = 360, **config: Any) -> None:
        from latent_controller.wrappers import LatentActionWrapper

        self.config = load_task_config(self.task_name, character, config)
        self.character = character
        self.locomotion = LocomotionEnv(character=character, render_mode=render_mode, width=width, height=height,
                                        **(self.config.get("locomotion") or {}))
        self.controller, self.controller_source = resolve_controller(character, checkpoint)
        self.latent_env = LatentActionWrapper(self.locomotion, self.controller, action_mode=self.config["action_mode"],
                                              offset_scale=float(self.config["offset_scale"]))
        self.locomotion.set_goal()  # a fixed goal: no resampling (the decoder never sees it)
        self.layout = self.locomotion.layout
        self.state_dim = self.latent_env.state_dim
        self.latent_dim = self.latent_env.latent_dim
        self.dt = float(self.locomotion.dt)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.render_mode = render_mode
        self.max_steps = max(1, int(round(float(self.config["episode_seconds"]) / self.dt)))
        self.action_space = self.latent_env.action_space
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.state_dim + self.task_obs_dim,), np.float32)
        self.root_xy = np.zeros(2)
        self.yaw = 0.0
        self.steps = 0
        self._state = np.zeros(self.state_dim, np.float32)

    # ------------------------------------------------------------------ subclass hooks
    def _check_options(self, options: Mapping[str, Any]) -> None:
        """Raise ``ValueError`` for bad reset options *before* anything is reset."""

    def _task_reset(self, options: Mapping[str, Any]) -> dict[str, Any]:
        raise NotImplementedError

    def _task_step(self) -> tuple[float, bool, dict[str, Any]]:
        """Reward, task-terminated flag and task info after the character moved."""
        raise NotImplementedError

    def _task_obs(self) -> np.ndarray:
        raise NotImplementedError

    def render_markers(self) -> list[dict[str, Any]]:
        """Marker geoms (gymnasium MujocoRenderer ``add_marker`` kwargs) drawn in rendered frames."""
        return []

    # ------------------------------------------------------------------ helpers
    def _read_root(self, sim_state: np.ndarray) -> None:
        pos, rot, _, _, _ = self.layout.split(sim_state)
        self.root_xy = pos[0, :2].astype(np.float64).copy()
        self.yaw = float(heading(rot[0]))

    def to_heading_frame(self, world_xy: np.ndarray) -> np.ndarray:
        """World-frame point(s) (..., 2) relative to the character, in its heading frame."""
        return rotate_to_heading(np.asarray(world_xy, dtype=np.float64) - self.root_xy, self.yaw)

    def _obs(self) -> np.ndarray:
        return np.concatenate([self._state, self._task_obs()]).astype(np.float32)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        options = dict(options or {})
        self._check_options(options)  # a rejected option leaves the episode as it was
        super().reset(seed=seed)
        loco_seed = None if seed is None else int(np.random.SeedSequence(seed).generate_state(1)[0])
        self._state, info = self.latent_env.reset(seed=loco_seed)
        self._read_root(info["sim_state"])
        self.steps = 0
        task_info = self._task_reset(options)
        return self._obs(), {**self._base_info({"fallen": False, "unstable": False}), **task_info}

    def step(self, action):
        self._state, _, loco_term, _, info = self.latent_env.step(action)
        self.steps += 1
        self._read_root(info["sim_state"])
        reward, task_done, task_info = self._task_step()
        fallen = bool(loco_term)
        if fallen:
            reward -= float(self.config["fall_penalty"])
        terminated = fallen or bool(task_done)
        truncated = (not terminated) and self.steps >= self.max_steps
        out = {**self._base_info(info), **task_info}
        if self.render_mode == "human":
            self.render()
        return self._obs(), float(reward), terminated, truncated, out

    def _base_info(self, info: Mapping[str, Any]) -> dict[str, Any]:
        out = {"time": self.steps * self.dt, "root_xy": self.root_xy.copy(), "heading": self.yaw,
               "fallen": bool(info.get("fallen", False)), "unstable": bool(info.get("unstable", False))}
        for k in ("latent", "energy", "root_speed"):
            if k in info:
                out[k] = info[k]
        return out

    def render(self):
        loco = self.locomotion
        if self.render_mode is None:
            return loco.render()  # warns
        if getattr(loco, "_renderer", None) is None:
            loco.render()  # creates the renderer (first frame discarded)
        try:
            viewer = loco._renderer._get_viewer(self.render_mode)
            for m in self.render_markers():
                viewer.add_marker(**m)
        except AttributeError:  # another renderer: frames without markers
            pass
        return loco.render()

    def close(self) -> None:
        self.locomotion.close()


def sphere_marker(xy: Sequence[float], radius: float, rgba: Sequence[float], z: float | None = None) -> dict[str, Any]:
    import mujoco

    return {"type": mujoco.mjtGeom.mjGEOM_SPHERE, "size": np.full(3, radius),
            "pos": np.array([xy[0], xy[1], radius if z is None else z]), "rgba": np.asarray(rgba, np.float32)}
