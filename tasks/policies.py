"""Trained task policies: where the shipped ones live (``tasks/pretrained/<slug>.zip`` + its
VecNormalize ``.pkl``), loading a PPO zip as a deterministic ``policy(obs) -> action``
(:class:`Policy`, :func:`load_policy`, :func:`load_policy_files`; a file that is no PPO zip or
VecNormalize pickle raises ``latent_controller.file_checks.BadFileError`` naming it), and the
checks that a policy fits an env (:func:`check_policy_spaces`) and the low-level controller it was
trained with (:func:`controller_mismatch`), read from the records training wrote beside it
(:func:`beside_policy`, :func:`trained_env_kwargs`). Stable-Baselines3 is imported when a policy is loaded.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from freemusco_envs.registration import env_id as make_env_id
from latent_controller.file_checks import BadFileError, check_zip, read_pickle
from tasks.controllers import file_sha256


PACKAGE_DIR = Path(__file__).resolve().parent
PRETRAINED_DIR = PACKAGE_DIR / "pretrained"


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


def read_ppo_zip(path: str | os.PathLike) -> Any:
    """The SB3 PPO model saved in ``path`` (on the CPU, schedules replaced: inference only); a file
    that is not one (text, truncated, a torch checkpoint, another zip, ...) raises ``BadFileError``."""
    from stable_baselines3 import PPO

    what = "Stable-Baselines3 PPO model zip"
    p = check_zip(path, what, members=("data", "policy.pth"))
    custom = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}
    try:
        return PPO.load(p, device="cpu", custom_objects=custom)
    except Exception as e:  # SB3 fails on a damaged or foreign model with any error: name the file instead
        raise BadFileError(p, f"a model zip Stable-Baselines3 cannot load as PPO ({type(e).__name__}: {e}), "
                              f"not a usable {what}") from None


def read_vecnormalize(path: str | os.PathLike) -> Any:
    """The VecNormalize statistics pickled in ``path`` (``training`` off); any other file raises
    ``BadFileError``. Like ``VecNormalize.load`` it unpickles: for files one trusts."""
    from stable_baselines3.common.vec_env import VecNormalize

    vn = read_pickle(path, "VecNormalize pickle", VecNormalize)
    vn.training = False
    return vn


def load_policy_files(model_path: str | os.PathLike, vecnormalize_path: str | os.PathLike | None = None) -> Policy:
    """Load a PPO zip (and its VecNormalize ``.pkl``, found beside it when not given) as a :class:`Policy`.
    A missing file raises ``FileNotFoundError``, any other bad file ``BadFileError``, both naming it."""
    model_path = Path(model_path)
    model = read_ppo_zip(model_path)
    vn_path = Path(vecnormalize_path) if vecnormalize_path else vecnormalize_path_for(model_path)
    vn = None if vn_path is None else read_vecnormalize(vn_path)  # without a venv: only the statistics are needed
    return Policy(model, vn, str(model_path))


def load_policy(env_id: str, path: str | os.PathLike | None = None) -> Policy:
    """A trained task policy as a callable ``policy(obs) -> action`` (deterministic), with its
    VecNormalize observation statistics applied.

    Without ``path`` the shipped policy ``tasks/pretrained/<slug>.zip`` (+ ``<slug>_vecnormalize.pkl``)
    of ``env_id`` (e.g. ``FreeMusco/ChimanoidNavigate-v0`` -> ``FreeMusco-ChimanoidNavigate-v0``) is
    loaded; ``path`` may be a model ``.zip`` or a training output folder (``model.zip`` +
    ``vecnormalize.pkl``). A missing policy raises ``FileNotFoundError`` naming the training command.
    """
    if path is not None:
        p = Path(path)
        return load_policy_files(p / "model.zip" if p.is_dir() else p)
    model, _ = shipped_policy_paths(env_id)
    if not model.is_file():
        name = env_id.split("/")[-1].split("-")[0]
        task = next((t for t in ("Navigate", "Ribbon") if name.endswith(t)), None)
        hint = training_command(task.lower(), name[: -len(task)].lower()) if task else "python -m tasks.navigate --help"
        raise FileNotFoundError(f"no shipped policy for {env_id} at {model}; train one with\n  {hint}")
    return load_policy_files(model)


def check_policy_spaces(policy: Any, env: gym.Env) -> None:
    """A policy object with spaces (e.g. :class:`Policy`) must fit the env (a policy trained on
    another character or low-level controller does not)."""
    for what in ("observation_space", "action_space"):
        ps = getattr(policy, what, None)
        if ps is not None and getattr(ps, "shape", None) != getattr(env, what).shape:
            problem = (f"policy {what} {ps.shape} does not match the env's {getattr(env, what).shape} "
                       f"(trained for another character or low-level controller?)")
            source = getattr(policy, "source", "")
            raise BadFileError(source, problem) if source else ValueError(problem)  # a policy file: name it


def beside_policy(model_path: str | os.PathLike, name: str) -> Path | None:
    """The record ``name`` (``train.json``, ``hyperparams.yml``) that training wrote for a policy:
    ``<stem>.<name>`` beside a shipped zip (``tasks/pretrained``), else ``<name>`` in a training
    output folder beside its ``model.zip``; None when there is none."""
    mp = Path(model_path)
    for path in (mp.with_name(f"{mp.stem}.{name}"), mp.parent / name if mp.name == "model.zip" else None):
        if path is not None and path.is_file():
            return path
    return None


def controller_mismatch(model_path: str | os.PathLike, controller_source: str) -> str | None:
    """A warning when the ``train.json`` beside a policy names a low-level controller whose file
    hash differs from the one the env now uses (the policy's latents would mean other motions)."""
    meta = beside_policy(model_path, "train.json")
    if meta is None:
        return None
    try:
        want = json.loads(meta.read_text()).get("controller_sha256")
    except (OSError, ValueError):
        return None
    have = file_sha256(controller_source)
    if want and have and want != have:
        return (f"warning: the policy was trained with another low-level controller (sha256 {want[:12]}…) "
                f"than {controller_source} ({have[:12]}…)")
    return None


def trained_env_kwargs(model_path: str | os.PathLike) -> dict[str, Any]:
    """The task keys a policy was trained with (``env_kwargs`` of its ``hyperparams.yml``), less the
    controller checkpoint: evaluating it in another action mode would be a silently wrong result.
    ``{}`` for a policy without that record."""
    path = beside_policy(model_path, "hyperparams.yml")
    saved = (yaml.safe_load(path.read_text()) or {}) if path is not None else {}
    return {k: v for k, v in (saved.get("env_kwargs") or {}).items() if k != "checkpoint"}
