"""What a latent-space PPO policy's Gaussian does to the latent it picks (issue 17's PPO diagnosis).

    python benchmarks/ppo_action_stats.py --env FreeMusco/HumanoidNavigate-v0            # the shipped policy
    python benchmarks/ppo_action_stats.py --env FreeMusco/HumanoidNavigate-v0 --policy runs/nav/model.zip

Rolls the policy out deterministically for ``--steps`` control steps and, on the observations it
visited, prints: the std (``exp(log_std)``), the mean action ``mu`` per dimension (median / p99 /
max of ``|mu|``, the share of dimensions past the Box's [-1, 1] clip), ``|mu|`` against the noise's
norm ``|sigma|``, and the angle between the latent the deterministic action picks and the one a
sampled action picks (both clipped as SB3 clips, then put on the unit sphere as the wrapper's
``direction`` mode does). In direction mode only ``a / |a|`` matters, so a growing ``|mu|`` narrows
the latent's exploration with no change in ``log_std``; dimensions past the clip are moved by the
update without moving the latent.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import freemusco_envs  # noqa: F401  (registers the env ids, the tasks' included)
from latent_controller.networks import normalize_latent
from tasks.policies import load_policy, trained_env_kwargs


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="FreeMusco/HumanoidNavigate-v0", help="task env id")
    p.add_argument("--policy", default=None, help="PPO zip or training folder (default: the shipped policy)")
    p.add_argument("--steps", type=int, default=400, help="control steps to roll out (default 400)")
    p.add_argument("--samples", type=int, default=64, help="sampled actions per observation (default 64)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    if args.steps < 1 or args.samples < 1:
        p.error(f"--steps and --samples must be >= 1, got {args.steps} / {args.samples}")

    import torch

    policy = load_policy(args.env, args.policy)
    env = gym.make(args.env, **trained_env_kwargs(policy.source))  # e.g. the action_mode it was trained in
    obs, _ = env.reset(seed=args.seed)
    seen = []
    for _ in range(args.steps):
        seen.append(policy.normalize(obs))
        obs, _, term, trunc, _ = env.step(policy(obs))
        if term or trunc:
            obs, _ = env.reset()
    env.close()

    sb3 = policy.model.policy
    x = torch.as_tensor(np.stack(seen), dtype=torch.float32)
    with torch.no_grad():
        dist = sb3.get_distribution(x).distribution
        mu, std = dist.mean, dist.stddev
        low, high = (torch.as_tensor(b) for b in (policy.action_space.low, policy.action_space.high))
        # SB3 clips to the Box, then the direction mode puts the action on the sphere
        eps = torch.randn((args.samples,) + tuple(mu.shape), generator=torch.Generator().manual_seed(args.seed))
        sampled = normalize_latent(torch.clamp(mu + std * eps, low, high))
        cos = (sampled * normalize_latent(torch.clamp(mu, low, high))).sum(-1).clamp(-1, 1)
        angle = torch.rad2deg(torch.arccos(cos)).numpy()
    mu, std, low, high = mu.numpy(), std.numpy(), low.numpy(), high.numpy()
    a = np.abs(mu)
    d = mu.shape[1]
    print(f"{args.env} {policy.source}: {len(seen)} observations, {d}-d action")
    print(f"std            mean {std.mean():.3f}  (log_std {np.log(std).mean():.2f}; min {std.min():.3f}, max {std.max():.3f})")
    print(f"|mu| per dim   median {np.median(a):.2f}  p99 {np.quantile(a, 0.99):.2f}  max {a.max():.2f};"
          f" past the clip {100 * np.mean((mu < low) | (mu > high)):.1f} %")
    print(f"|mu|           mean {np.linalg.norm(mu, axis=1).mean():.2f}  against the noise's "
          f"|sigma| = {np.sqrt((std ** 2).sum(axis=1)).mean():.2f}")
    print(f"latent angle   sampled vs deterministic: median {np.median(angle):.1f} deg, p90 {np.quantile(angle, 0.9):.1f}"
          f" (two random directions: ~90)")


if __name__ == "__main__":
    main()
