"""SB3 PPO training of a task (:func:`train`): ``make_vec_env`` + VecNormalize (saved beside the
model), EvalCallback, CheckpointCallback, progress bar, TensorBoard, seeding. Stable-Baselines3 is
imported when training starts.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any, Mapping

import yaml

from freemusco_envs.registration import env_id as make_env_id
from tasks.controllers import file_sha256
from tasks.hyperparams import prepare_hyperparams, read_hyperparams


MONITOR_KEYWORDS = {"navigate": ("reached", "failed"), "ribbon": ("lap_fraction", "mean_deviation")}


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
