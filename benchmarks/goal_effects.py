"""Which goal features a controller hears, on the states of its own walk (issue 17's energy row).

    python benchmarks/goal_effects.py --character humanoid                 # the shipped controller
    python benchmarks/goal_effects.py --checkpoint runs/h40/best.pt --speed 1.3 --energy-goals 10 25

Walks ``--speed`` m/s straight ahead for ``--seconds`` (MuJoCo, the controller's run-time latent),
keeps the states after a 2 s settle and, on those states with the goal they were walked under,
prints how much each goal change alone moves the decoder's excitations (mean |a' - a| over mean
|a|) and the posterior's mean latent (the angle between the two unit latents), as
:meth:`LatentController.goal_change` measures them: the energy goal at its lowest against its highest (default: the
env's range), the speed 20 % lower, the facing 0.5 rad to the left. An energy effect near 0 beside a
speed effect well above it is an encoder deaf to the energy goal: no training objective can then
make the metabolic rate follow that goal at run time.
"""

from __future__ import annotations

import argparse
import math
from typing import Callable

import gymnasium as gym
import numpy as np
import torch

import freemusco_envs  # noqa: F401
from freemusco_envs.registration import env_id
from latent_controller import load_controller
from latent_controller.controller import with_energy
from latent_controller.milestones import check_energy_goals
from latent_controller.threads import limit_threads


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="a controller or training checkpoint")
    src.add_argument("--character", help="the shipped controller of this character")
    p.add_argument("--speed", type=float, default=1.3, help="walk speed asked (m/s, default 1.3)")
    p.add_argument("--energy", type=float, default=15.0, help="energy goal of the walk itself (W/kg, default 15)")
    p.add_argument("--energy-goals", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                   help="W/kg: the energy goals compared (default: the env's range)")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    if not args.seconds > 2.5:
        p.error(f"--seconds must be > 2.5 (2 s settle), got {args.seconds}")

    limit_threads(1)
    ctrl, _ = load_controller(args.character, args.checkpoint)
    env = gym.make(env_id(ctrl.character), random_initial_heading=False)
    ctrl.check_env(env)
    ctrl.set_latent_noise(None, seed=args.seed)  # the run-time latent's noise, reproducible
    u = env.unwrapped
    try:
        lo, hi = check_energy_goals(args.energy_goals, u.goal_ranges["energy"])
    except ValueError as e:
        p.error(f"--energy-goals: {e}")
    obs, _ = env.reset(seed=args.seed, options={"goal": {"speed": args.speed, "energy": args.energy}})
    kept, settle = [], int(round(2.0 / u.dt))
    for t in range(int(round(args.seconds / u.dt))):
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs))
        if t >= settle:
            kept.append(obs.copy())
        if terminated or truncated:
            break
    env.close()
    if len(kept) < 10:
        raise SystemExit(f"the walk fell after {t + 1} steps: too few states to measure on")
    x = torch.from_numpy(np.asarray(kept, dtype=np.float32))
    sd, scale = ctrl.state_dim, u.energy_scale
    state_f, goal_f = x[:, :sd], x[:, sd:]

    def variant(change: Callable[[torch.Tensor], object]) -> torch.Tensor:
        g = goal_f.clone()
        change(g)
        return g

    slow = variant(lambda g: g[:, 0:2].mul_(0.8))
    turn = math.cos(0.5), math.sin(0.5)  # rotate the facing by +0.5 rad in the heading frame
    left = variant(lambda g: g[:, 2:4].copy_(torch.stack([g[:, 2] * turn[0] - g[:, 3] * turn[1],
                                                          g[:, 2] * turn[1] + g[:, 3] * turn[0]], -1)))
    print(f"{ctrl.character}: {len(kept)} states of a {args.speed:g} m/s walk (energy goal {args.energy:g} W/kg)")
    for name, a, b in ((f"energy goal {lo:g} -> {hi:g} W/kg", with_energy(goal_f, lo / scale), with_energy(goal_f, hi / scale)),
                       ("speed -20 %", goal_f, slow), ("facing +0.5 rad", goal_f, left)):
        c = ctrl.goal_change(state_f, a, b)
        print(f"  {name:32s} excitation effect {c['effect']:7.4f}   latent angle {c['angle_deg']:6.2f} deg   "
              f"mean excitation {c['excitation_a']:.4f} -> {c['excitation_b']:.4f}")


if __name__ == "__main__":
    main()
