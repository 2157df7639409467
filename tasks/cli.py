"""The command line shared by ``python -m tasks.navigate`` and ``python -m tasks.ribbon``
(:func:`main`): train a policy (SB3 PPO) or take the shipped one, evaluate it, and write the
metrics (``eval_<task>.json``), the trajectory plot and optionally a video.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import gymnasium as gym

from freemusco_envs.config import ConfigError, parse_set
from freemusco_envs.registration import env_id as make_env_id
from latent_controller.file_checks import cli_main
from tasks.controllers import CHECKPOINT_DIR_ENV, resolve_controller
from tasks.evaluation import evaluate_navigate, evaluate_ribbon, record_video
from tasks.plots import plot_learning_curves, plot_trajectories
from tasks.policies import (controller_mismatch, load_policy_files, shipped_policy_paths, trained_env_kwargs,
                            training_command)
from tasks.training import train


def report(metrics: Mapping[str, Any]) -> str:
    lines = [f"{k:>28}: {v:.3f}" if isinstance(v, float) else f"{k:>28}: {v}" for k, v in metrics.items()]
    return "\n".join(lines)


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


@cli_main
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
    try:
        sets, hp = parse_set(args.set), parse_set(args.hp, "--hp")
    except ConfigError as e:
        raise SystemExit(str(e)) from None
    env_kwargs = dict(sets)
    if args.checkpoint:
        env_kwargs["checkpoint"] = args.checkpoint
    summary: dict[str, Any] = {}

    if args.eval_only:
        model_path = Path(args.policy) if args.policy else shipped_policy_paths(eid)[0]
        if not model_path.is_file():
            raise SystemExit(f"no policy at {model_path}: train one with\n  {training_command(task, args.character)}"
                             if not args.policy else f"no policy at {model_path}")
        policy = load_policy_files(model_path)  # <stem>_vecnormalize.pkl / vecnormalize.pkl beside it
        env_kwargs = {**trained_env_kwargs(model_path), **env_kwargs}  # e.g. the action_mode it was trained in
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
                                 hyperparams=args.hyperparams, hyperparam_overrides=hp,
                                 checkpoint=args.checkpoint, env_kwargs=sets, n_envs=args.n_envs,
                                 eval_freq=args.eval_freq, eval_episodes=args.eval_episodes, save_freq=args.save_freq,
                                 progress=not args.no_progress, tensorboard=not args.no_tensorboard, vec_env=args.vec_env)
        print(f"trained {summary['train']['timesteps']} steps in {summary['train']['wall_s']:.0f} s "
              f"({summary['train']['env_steps_per_s']:.0f} env steps/s) -> {summary['train']['model']}")
        policy = load_policy_files(out / "model.zip")
        print(f"learning curves: {plot_learning_curves({out.name: out}, out / 'learning_curves.png')}")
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
