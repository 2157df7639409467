"""Shared pieces of the FreeMusco high-level tasks.

* :class:`LatentTaskEnv`: base Gymnasium env of a task. It owns a ``LocomotionEnv`` wrapped in a
  :class:`~latent_controller.wrappers.LatentActionWrapper`, so its action is a latent
  (``Box(-1, 1, (latent_dim,))``) and its observation starts with the character state features;
  subclasses add the task features, reward and episode logic.
* Controller lookup (:func:`resolve_controller`): the ``checkpoint`` kwarg (a ``.pt`` file, a folder
  holding ``<character>.pt``, or a LatentController), else ``$FREEMUSCO_CHECKPOINT_DIR/<character>.pt``,
  else ``latent_controller.load_pretrained(character)``.
* rl-zoo3-format PPO hyperparameters (:func:`read_hyperparams`, :func:`prepare_hyperparams`), with a
  whitelisting parser for the ``policy_kwargs`` / ``normalize`` strings (:func:`safe_eval`) instead of
  ``eval``.
* SB3 training (:func:`train`): ``make_vec_env`` + VecNormalize (saved beside the model),
  EvalCallback, CheckpointCallback, progress bar, TensorBoard, seeding.
* Shipped policies (:func:`load_policy_files`) and evaluation / reporting (success rate, time per
  target, deviation, top-view trajectory plot, video).
* The command line shared by ``python -m tasks.navigate`` and ``python -m tasks.ribbon`` (:func:`main`).

Stable-Baselines3 and matplotlib are imported lazily: creating a task env needs neither.
"""

from __future__ import annotations

import argparse
import ast
import copy
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import gymnasium as gym
import numpy as np
import yaml
from gymnasium import spaces

from freemusco_envs.config import ConfigError, config_dir, deep_merge, load_yaml
from freemusco_envs.locomotion import LocomotionEnv
from freemusco_envs.observation import heading
from freemusco_envs.registration import env_id as make_env_id

PACKAGE_DIR = Path(__file__).resolve().parent
PRETRAINED_DIR = PACKAGE_DIR / "pretrained"
CHECKPOINT_DIR_ENV = "FREEMUSCO_CHECKPOINT_DIR"
TASK_NAMES = ("navigate", "ribbon")
MONITOR_KEYWORDS = {"navigate": ("reached", "failed"), "ribbon": ("lap_fraction", "mean_deviation")}


# ====================================================================== task configs
def load_task_config(task: str, character: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``configs/tasks/<task>.yaml``: its ``default`` block, then the character's block, then
    ``overrides`` (gymnasium.make kwargs). Unknown keys are errors, except inside ``locomotion``
    (passed on to the LocomotionEnv, which checks them itself)."""
    path = config_dir() / "tasks" / f"{task}.yaml"
    raw = load_yaml(path)
    cfg = raw["default"]
    for label, block in ((f"{path.name}, block '{character}'", raw.get(character) or {}), ("env kwargs", overrides or {})):
        try:
            cfg = deep_merge(cfg, block, free_form={"locomotion"})
        except ConfigError as err:
            raise ConfigError(f"{label}: {err}") from None
    return cfg


# ====================================================================== controllers
_CONTROLLER_CACHE: dict[tuple[str, float], Any] = {}


def _load_cached(path: Path):
    from latent_controller.controller import LatentController

    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _CONTROLLER_CACHE:  # n_envs in one process share one (inference-only) controller
        _CONTROLLER_CACHE[key] = LatentController.load(path)
    return _CONTROLLER_CACHE[key]


def resolve_controller(character: str, checkpoint: Any = None) -> tuple[Any, str]:
    """The low-level controller for ``character`` and a description of where it came from."""
    from latent_controller.controller import LatentController

    if isinstance(checkpoint, LatentController):
        return checkpoint, "<LatentController object>"
    if checkpoint is not None and str(checkpoint) != "":
        p = Path(os.path.expanduser(str(checkpoint)))
        if p.is_dir():
            p = p / f"{character}.pt"
        if not p.is_file():
            raise FileNotFoundError(f"controller checkpoint not found: {p}")
        return _load_cached(p), str(p)
    env_dir = os.environ.get(CHECKPOINT_DIR_ENV)
    if env_dir:
        p = Path(env_dir) / f"{character}.pt"
        if not p.is_file():
            raise FileNotFoundError(f"${CHECKPOINT_DIR_ENV} is set to {env_dir} but {p} does not exist")
        return _load_cached(p), str(p)
    from latent_controller import load_pretrained, pretrained_path

    p = pretrained_path(character)
    if p.is_file():
        return _load_cached(p), str(p)
    return load_pretrained(character), str(p)  # raises FileNotFoundError naming the training command


def file_sha256(path: str | os.PathLike) -> str | None:
    try:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        return h.hexdigest()
    except OSError:
        return None


# ====================================================================== base env
def rotate_to_heading(vec_xy: np.ndarray, yaw: float) -> np.ndarray:
    """World-frame xy vector(s) (..., 2) in the heading frame (rotate by -yaw): ``Hᵀ v``."""
    c, s = math.cos(yaw), math.sin(yaw)
    v = np.asarray(vec_xy, dtype=np.float64)
    return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1]], axis=-1)


class LatentTaskEnv(gym.Env):
    """Base class of a task on the latent action space of a character.

    Observation = ``[state features (state_dim), task features (task_obs_dim)]``; action = a latent
    (``Box(-1, 1, (latent_dim,))``, projected onto the unit sphere; zero = the prior's default, see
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
        self.latent_env = LatentActionWrapper(self.locomotion, self.controller)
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
        super().reset(seed=seed)
        options = dict(options or {})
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


# ====================================================================== hyperparameters
_ALLOWED_NAMES: dict[str, Any] | None = None


def _allowed_names() -> dict[str, Any]:
    """Dotted names ``safe_eval`` resolves: ``dict``/``list``/``tuple``, activation classes and
    optimisers (the spellings rl-zoo3 files use: ``nn.X``, ``th.nn.X``, ``torch.nn.X``, ``th.optim.X``)."""
    global _ALLOWED_NAMES
    if _ALLOWED_NAMES is None:
        import torch
        from torch import nn

        names: dict[str, Any] = {"dict": dict, "list": list, "tuple": tuple, "True": True, "False": False, "None": None}
        for act in ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus", "Identity", "SELU", "Mish"):
            for prefix in ("nn", "th.nn", "torch.nn"):
                names[f"{prefix}.{act}"] = getattr(nn, act)
        for opt in ("Adam", "AdamW", "RMSprop", "SGD"):
            for prefix in ("th.optim", "torch.optim"):
                names[f"{prefix}.{opt}"] = getattr(torch.optim, opt)
        _ALLOWED_NAMES = names
    return _ALLOWED_NAMES


def safe_eval(text: str) -> Any:
    """Evaluate a hyperparameter string such as ``"dict(net_arch=dict(pi=[256, 256]), activation_fn=nn.ReLU)"``
    or ``"{'norm_obs': True, 'norm_reward': False}"`` without ``eval``: only literals, lists, tuples,
    dicts, ``dict(...)``/``list(...)``/``tuple(...)`` calls and whitelisted names are accepted;
    anything else raises ``ValueError`` naming it."""
    names = _allowed_names()

    def dotted(node: ast.AST) -> str:
        if isinstance(node, ast.Name):
            return node.id
        if isinstance(node, ast.Attribute):
            return f"{dotted(node.value)}.{node.attr}"
        raise ValueError(f"not allowed in a hyperparameter string: {ast.dump(node)[:60]}")

    def ev(node: ast.AST) -> Any:
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise ValueError("unary +/- only applies to numbers")
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.List):
            return [ev(e) for e in node.elts]
        if isinstance(node, ast.Tuple):
            return tuple(ev(e) for e in node.elts)
        if isinstance(node, ast.Dict):
            if any(k is None for k in node.keys):
                raise ValueError("'**' is not allowed in a hyperparameter string")
            return {ev(k): ev(v) for k, v in zip(node.keys, node.values)}
        if isinstance(node, (ast.Name, ast.Attribute)):
            name = dotted(node)
            if name not in names:
                raise ValueError(f"name '{name}' is not allowed in a hyperparameter string (allowed: dict, list, "
                                 f"tuple, nn.<activation>, th.optim.<optimizer>)")
            return names[name]
        if isinstance(node, ast.Call):
            fn = dotted(node.func)
            if fn not in ("dict", "list", "tuple"):
                raise ValueError(f"call of '{fn}' is not allowed in a hyperparameter string (only dict/list/tuple)")
            if any(kw.arg is None for kw in node.keywords):
                raise ValueError("'**' is not allowed in a hyperparameter string")
            args = [ev(a) for a in node.args]
            kwargs = {kw.arg: ev(kw.value) for kw in node.keywords}
            return names[fn](*args, **kwargs)
        raise ValueError(f"not allowed in a hyperparameter string: {type(node).__name__}")

    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise ValueError(f"cannot parse hyperparameter string {text!r}: {e}") from None
    return ev(tree.body)


def default_hyperparams_path() -> Path:
    return config_dir() / "hyperparams" / "ppo.yml"


def read_hyperparams(path: str | os.PathLike | None, env_id: str) -> dict[str, Any]:
    """The block of ``env_id`` in an rl-zoo3-format YAML file (``default`` if the id is missing)."""
    path = Path(path) if path else default_hyperparams_path()
    if not path.is_file():
        raise FileNotFoundError(f"hyperparameter file not found: {path}")
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if env_id in data:
        return copy.deepcopy(data[env_id])
    if "default" in data:
        return copy.deepcopy(data["default"])
    raise KeyError(f"{path}: no hyperparameters for {env_id} (ids there: {', '.join(map(str, data))})")


_SETUP_KEYS = ("n_envs", "n_timesteps", "normalize", "policy", "env_kwargs")
_SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")


def _linear_schedule(initial: float) -> Callable[[float], float]:
    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


def prepare_hyperparams(raw: Mapping[str, Any], overrides: Mapping[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split an rl-zoo3 block into ``(ppo_kwargs, setup)``.

    ``setup`` = ``{n_envs, n_timesteps, policy, normalize (bool), normalize_kwargs, env_kwargs}``;
    ``ppo_kwargs`` go to ``PPO(...)``, with ``policy_kwargs`` parsed by :func:`safe_eval` and
    ``lin_<x>`` schedules turned into linear schedules (as rl-zoo3 does).
    """
    hp = dict(raw)
    hp.update(overrides or {})
    setup: dict[str, Any] = {
        "n_envs": int(hp.pop("n_envs", 1)),
        "n_timesteps": int(float(hp.pop("n_timesteps", 1e6))),
        "policy": hp.pop("policy", "MlpPolicy"),
        "env_kwargs": dict(hp.pop("env_kwargs", None) or {}),
    }
    norm = hp.pop("normalize", False)
    if isinstance(norm, str):
        norm = safe_eval(norm)
    if isinstance(norm, Mapping):
        setup["normalize"], setup["normalize_kwargs"] = True, dict(norm)
    else:
        setup["normalize"], setup["normalize_kwargs"] = bool(norm), {}
    if setup["normalize"] and "gamma" in hp:
        setup["normalize_kwargs"].setdefault("gamma", float(hp["gamma"]))
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = safe_eval(hp["policy_kwargs"])
    for key in _SCHEDULE_KEYS:
        v = hp.get(key)
        if isinstance(v, str):
            kind, _, value = v.partition("_")
            if kind != "lin":
                raise ValueError(f"{key}: unknown schedule {v!r} (use a number or lin_<initial value>)")
            hp[key] = _linear_schedule(float(value))
    unsupported = {"frame_stack", "env_wrapper", "vec_env_wrapper", "callback", "monitor_kwargs", "normalize_kwargs"} & set(hp)
    if unsupported:
        raise ValueError(f"hyperparameter keys not supported by tasks.common: {sorted(unsupported)}")
    return hp, setup


# ====================================================================== policies
def slug(env_id: str) -> str:
    """File-name form of an env id: ``FreeMusco/ChimanoidNavigate-v0`` -> ``FreeMusco-ChimanoidNavigate-v0``."""
    return env_id.replace("/", "-")


def shipped_policy_paths(env_id: str) -> tuple[Path, Path]:
    """``tasks/pretrained/<slug>.zip`` and its ``<slug>_vecnormalize.pkl``."""
    s = slug(env_id)
    return PRETRAINED_DIR / f"{s}.zip", PRETRAINED_DIR / f"{s}_vecnormalize.pkl"


def vecnormalize_path_for(model_path: Path) -> Path | None:
    """The VecNormalize statistics saved beside a model zip (``<stem>_vecnormalize.pkl``,
    ``vecnormalize.pkl`` in the same folder, or rl-zoo3's ``<stem>/vecnormalize.pkl``), or None."""
    for p in (model_path.with_name(f"{model_path.stem}_vecnormalize.pkl"), model_path.parent / "vecnormalize.pkl",
              model_path.parent / model_path.stem / "vecnormalize.pkl"):  # the last: rl-zoo3's layout
        if p.is_file():
            return p
    return None


def training_command(task: str, character: str) -> str:
    eid = make_env_id(character, task.capitalize())
    model, vn = shipped_policy_paths(eid)

    def rel(p: Path) -> str:
        try:
            return str(p.relative_to(PACKAGE_DIR.parent))
        except ValueError:
            return str(p)

    return (f"python -m tasks.{task} --character {character} --out runs/{task}-{character} && "
            f"cp runs/{task}-{character}/model.zip {rel(model)} && "
            f"cp runs/{task}-{character}/vecnormalize.pkl {rel(vn)}")


class Policy:
    """A trained PPO policy as ``policy(obs) -> action`` (deterministic), with the VecNormalize
    observation statistics applied first (reward statistics are irrelevant here). Accepts one
    observation ``(D,)`` or a batch ``(B, D)``."""

    def __init__(self, model: Any, vecnormalize: Any | None, source: str = "") -> None:
        self.model = model
        self.vecnormalize = vecnormalize
        self.source = source
        self.observation_space = model.observation_space
        self.action_space = model.action_space

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        vn = self.vecnormalize
        if vn is None or not getattr(vn, "norm_obs", True):
            return obs
        return vn.normalize_obs(obs).astype(np.float32)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self.model.predict(self.normalize(obs), deterministic=True)
        return action


def load_policy_files(model_path: str | os.PathLike, vecnormalize_path: str | os.PathLike | None = None) -> Policy:
    """Load a PPO zip (and its VecNormalize ``.pkl``, found beside it when not given) as a :class:`Policy`."""
    import pickle

    from stable_baselines3 import PPO

    model_path = Path(model_path)
    if not model_path.is_file():
        raise FileNotFoundError(f"policy not found: {model_path}")
    custom = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}
    model = PPO.load(model_path, device="cpu", custom_objects=custom)
    vn_path = Path(vecnormalize_path) if vecnormalize_path else vecnormalize_path_for(model_path)
    vn = None
    if vn_path is not None:
        with open(vn_path, "rb") as f:  # VecNormalize.load without a venv: only the statistics are needed
            vn = pickle.load(f)
        vn.training = False
    return Policy(model, vn, str(model_path))


# ====================================================================== training
def _make_vec(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any], vec_env: str = "dummy",
              monitor_dir: str | None = None, task: str = "") -> Any:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    return make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=cls,
                        monitor_dir=monitor_dir, monitor_kwargs={"info_keywords": MONITOR_KEYWORDS.get(task, ())})


def train(task: str, character: str = "chimanoid", *, out: str | os.PathLike | None = None, timesteps: int | None = None,
          seed: int = 0, hyperparams: str | os.PathLike | None = None, hyperparam_overrides: Mapping[str, Any] | None = None,
          checkpoint: str | None = None, env_kwargs: Mapping[str, Any] | None = None, n_envs: int | None = None,
          eval_freq: int = 50_000, eval_episodes: int = 2, save_freq: int = 100_000, progress: bool = True,
          tensorboard: bool = True, vec_env: str = "dummy", verbose: int = 1) -> dict[str, Any]:
    """Train PPO on ``FreeMusco/<Character><Task>-v0``; write ``OUT/model.zip``, ``OUT/vecnormalize.pkl``,
    ``OUT/hyperparams.yml``, ``OUT/train.json``, ``OUT/best/``, ``OUT/checkpoints/``, ``OUT/tb/`` and
    ``OUT/monitor/``. Returns a summary (paths, timesteps, wall time, env steps/s)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    eid = make_env_id(character, task.capitalize())
    out = Path(out or f"runs/{task}-{character}")
    out.mkdir(parents=True, exist_ok=True)
    raw = read_hyperparams(hyperparams, eid)
    overrides = dict(hyperparam_overrides or {})
    if n_envs is not None:
        overrides["n_envs"] = n_envs
    ppo_kwargs, setup = prepare_hyperparams(raw, overrides)
    total = int(timesteps if timesteps is not None else setup["n_timesteps"])
    kwargs = {**setup["env_kwargs"], **dict(env_kwargs or {})}
    if checkpoint:
        kwargs["checkpoint"] = str(checkpoint)
    set_random_seed(seed)
    (out / "monitor").mkdir(exist_ok=True)
    venv = _make_vec(eid, setup["n_envs"], seed, kwargs, vec_env, str(out / "monitor"), task)
    if setup["normalize"]:
        venv = VecNormalize(venv, **setup["normalize_kwargs"])
    saved = {"env_id": eid, "seed": seed, "timesteps": total, "env_kwargs": kwargs,
             "hyperparams": {**raw, **overrides}}
    (out / "hyperparams.yml").write_text(yaml.safe_dump(saved, sort_keys=True))

    callbacks: list[Any] = []
    eval_env = None
    n = setup["n_envs"]
    if eval_freq and eval_freq > 0:

        class _SaveVecNormalize(BaseCallback):
            def _on_step(self) -> bool:
                vn = self.model.get_vec_normalize_env()
                if vn is not None:
                    vn.save(str(out / "best" / "vecnormalize.pkl"))
                return True

        eval_env = _make_vec(eid, 1, seed + 10_000, kwargs, "dummy", None, task)
        if setup["normalize"]:
            eval_env = VecNormalize(eval_env, training=False, norm_reward=False, **{
                k: v for k, v in setup["normalize_kwargs"].items() if k not in ("training", "norm_reward")})
        callbacks.append(EvalCallback(eval_env, callback_on_new_best=_SaveVecNormalize(), n_eval_episodes=eval_episodes,
                                      eval_freq=max(eval_freq // n, 1), best_model_save_path=str(out / "best"),
                                      log_path=str(out / "eval"), deterministic=True, verbose=verbose))
    if save_freq and save_freq > 0:
        callbacks.append(CheckpointCallback(save_freq=max(save_freq // n, 1), save_path=str(out / "checkpoints"),
                                            name_prefix="ppo", save_vecnormalize=True, verbose=verbose))
    model = PPO(setup["policy"], venv, seed=seed, device="cpu", verbose=verbose,
                tensorboard_log=str(out / "tb") if tensorboard else None, **ppo_kwargs)
    t0 = time.perf_counter()
    model.learn(total_timesteps=total, callback=callbacks or None, progress_bar=progress, tb_log_name="ppo")
    wall = time.perf_counter() - t0
    model.save(str(out / "model.zip"))
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(out / "vecnormalize.pkl"))
    u = venv.get_attr("controller_source", [0])[0] if hasattr(venv, "get_attr") else None
    summary = {"env_id": eid, "model": str(out / "model.zip"),
               "vecnormalize": str(out / "vecnormalize.pkl") if vn is not None else None,
               "timesteps": int(model.num_timesteps), "wall_s": wall, "env_steps_per_s": model.num_timesteps / max(wall, 1e-9),
               "n_envs": n, "controller": u, "controller_sha256": file_sha256(u) if u else None}
    (out / "train.json").write_text(json.dumps(summary, indent=2))
    venv.close()
    if eval_env is not None:
        eval_env.close()
    return summary


# ====================================================================== evaluation
def check_policy_spaces(policy: Any, env: gym.Env) -> None:
    """A policy object with spaces (e.g. :class:`Policy`) must fit the env (a policy trained on
    another character or low-level controller does not)."""
    for what in ("observation_space", "action_space"):
        ps = getattr(policy, what, None)
        if ps is not None and getattr(ps, "shape", None) != getattr(env, what).shape:
            raise ValueError(f"policy {what} {ps.shape} does not match the env's {getattr(env, what).shape} "
                             f"(trained for another character or low-level controller?)")


def controller_mismatch(model_path: str | os.PathLike, controller_source: str) -> str | None:
    """A warning when the ``train.json`` beside a policy names a low-level controller whose file
    hash differs from the one the env now uses (the policy's latents would mean other motions)."""
    mp = Path(model_path)
    for meta in (mp.with_suffix(".json"), mp.parent / "train.json"):
        if meta.is_file():
            try:
                want = json.loads(meta.read_text()).get("controller_sha256")
            except (OSError, ValueError):
                return None
            have = file_sha256(controller_source)
            if want and have and want != have:
                return (f"warning: the policy was trained with another low-level controller (sha256 {want[:12]}…) "
                        f"than {controller_source} ({have[:12]}…)")
            return None
    return None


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


def report(metrics: Mapping[str, Any]) -> str:
    lines = [f"{k:>28}: {v:.3f}" if isinstance(v, float) else f"{k:>28}: {v}" for k, v in metrics.items()]
    return "\n".join(lines)


# ====================================================================== command line
def parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``KEY=VALUE`` pairs (values parsed as YAML) -> dict."""
    out: dict[str, Any] = {}
    for it in items:
        key, sep, value = it.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set expects KEY=VALUE, got {it!r}")
        out[key] = yaml.safe_load(value)
    return out


def build_parser(task: str) -> argparse.ArgumentParser:
    what = {"navigate": "point-goal navigation (targets 3-8 m away)",
            "ribbon": "following a figure-eight (ribbon) path"}[task]
    p = argparse.ArgumentParser(
        prog=f"python -m tasks.{task}",
        description=f"Train (SB3 PPO) or evaluate a high-level policy for {what} on the latent action space "
                    f"of a FreeMusco character. Without --eval-only: train, save OUT/model.zip + "
                    f"OUT/vecnormalize.pkl, then evaluate the result.")
    p.add_argument("--character", default="chimanoid", help="character name (configs/characters); default chimanoid")
    p.add_argument("--timesteps", type=int, default=None, help="training env steps (default: n_timesteps of the hyperparameter file)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--eval-only", action="store_true",
                   help="no training: evaluate the shipped policy tasks/pretrained/<env-id-slug>.zip (or --policy)")
    p.add_argument("--policy", default=None, help="policy .zip to evaluate (its vecnormalize .pkl is found beside it)")
    if task == "navigate":
        p.add_argument("--targets", type=int, default=50, help="evaluation targets (default 50, each within 15 s)")
    else:
        p.add_argument("--episodes", type=int, default=5, help="evaluation episodes (default 5)")
    p.add_argument("--video", default=None, metavar="OUT.mp4", help="also record a video of the policy")
    p.add_argument("--video-seconds", type=float, default=20.0)
    p.add_argument("--hyperparams", default=None, help="rl-zoo3-format PPO file (default configs/hyperparams/ppo.yml)")
    p.add_argument("--hp", action="append", default=[], metavar="KEY=VALUE", help="override one PPO hyperparameter")
    p.add_argument("--out", default=None, help=f"output folder (default runs/{task}-<character>)")
    p.add_argument("--checkpoint", default=None,
                   help="low-level LatentController .pt (or a folder with <character>.pt); default: "
                        f"${CHECKPOINT_DIR_ENV}/<character>.pt, else the pretrained controller")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=f"override a configs/tasks/{task}.yaml key")
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: n_envs of the hyperparameter file)")
    p.add_argument("--vec-env", choices=("dummy", "subproc"), default="dummy")
    p.add_argument("--eval-freq", type=int, default=50_000, help="EvalCallback period in env steps (<= 0: off)")
    p.add_argument("--eval-episodes", type=int, default=2, help="EvalCallback episodes")
    p.add_argument("--save-freq", type=int, default=100_000, help="CheckpointCallback period in env steps (<= 0: off)")
    p.add_argument("--threads", type=int, default=1, help="torch / BLAS threads (default 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-tensorboard", action="store_true")
    return p


def main(task: str, argv: Sequence[str] | None = None) -> dict[str, Any]:
    args = build_parser(task).parse_args(argv)
    from latent_controller.threads import limit_threads

    limit_threads(args.threads)
    eid = make_env_id(args.character, task.capitalize())
    if eid not in gym.registry:
        import freemusco_envs  # noqa: F401  (registers the ids)
    if eid not in gym.registry:
        raise SystemExit(f"unknown env id {eid} (characters: see configs/characters)")
    out = Path(args.out or f"runs/{task}-{args.character}")
    env_kwargs = parse_set(args.set)
    if args.checkpoint:
        env_kwargs["checkpoint"] = args.checkpoint
    summary: dict[str, Any] = {}

    if args.eval_only:
        model_path = Path(args.policy) if args.policy else shipped_policy_paths(eid)[0]
        if not model_path.is_file():
            raise SystemExit(f"no policy at {model_path}: train one with\n  {training_command(task, args.character)}"
                             if not args.policy else f"no policy at {model_path}")
        policy = load_policy_files(model_path)  # <stem>_vecnormalize.pkl / vecnormalize.pkl beside it
        try:
            _, source = resolve_controller(args.character, args.checkpoint)
        except FileNotFoundError as e:
            raise SystemExit(str(e)) from None
        warning = controller_mismatch(model_path, source)
        if warning:
            print(warning, file=sys.stderr)
    else:
        try:
            resolve_controller(args.character, args.checkpoint)
        except FileNotFoundError as e:
            raise SystemExit(str(e)) from None
        summary["train"] = train(task, args.character, out=out, timesteps=args.timesteps, seed=args.seed,
                                 hyperparams=args.hyperparams, hyperparam_overrides=parse_set(args.hp),
                                 checkpoint=args.checkpoint, env_kwargs=parse_set(args.set), n_envs=args.n_envs,
                                 eval_freq=args.eval_freq, eval_episodes=args.eval_episodes, save_freq=args.save_freq,
                                 progress=not args.no_progress, tensorboard=not args.no_tensorboard, vec_env=args.vec_env)
        print(f"trained {summary['train']['timesteps']} steps in {summary['train']['wall_s']:.0f} s "
              f"({summary['train']['env_steps_per_s']:.0f} env steps/s) -> {summary['train']['model']}")
        policy = load_policy_files(out / "model.zip")
    try:
        if task == "navigate":
            result = evaluate_navigate(policy, eid, n_targets=args.targets, seed=args.seed + 12345, env_kwargs=env_kwargs)
        else:
            result = evaluate_ribbon(policy, eid, episodes=args.episodes, seed=args.seed + 12345, env_kwargs=env_kwargs)
    except FileNotFoundError as e:
        raise SystemExit(str(e)) from None
    m = result["metrics"]
    m["policy"] = policy.source
    out.mkdir(parents=True, exist_ok=True)
    png = plot_trajectories(task, result, out / f"{task}_trajectories.png")
    (out / f"eval_{task}.json").write_text(json.dumps(m, indent=2))
    print(report(m))
    print(f"trajectory plot: {png}\nmetrics: {out / f'eval_{task}.json'}")
    if args.video:
        v = record_video(policy, eid, args.video, seconds=args.video_seconds, seed=args.seed, env_kwargs=env_kwargs)
        print(f"video: {v}")
    summary["eval"] = m
    return summary


def run_cli(task: str) -> None:
    try:
        main(task)
    except KeyboardInterrupt:
        sys.exit(130)
