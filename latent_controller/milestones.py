"""The balance and walking milestones, measured in MuJoCo from reset.

    python -m latent_controller.milestones --checkpoint runs/humanoid/best.pt [--episodes 10] [--json out.json]
    python -m latent_controller.milestones --character chimanoid       # the shipped controller

* **stand**: speed 0 for ``--seconds`` (10 s) in ``--episodes`` episodes (M1: >= 9/10 stand the full time);
* **walk** at 0.5, 1.0 and 1.5 m/s for 10 s (M2: no fall, speed error <= 0.2 m/s after a 2 s settle);
* **switch**: stand for 3 s, then 1.2 m/s for 7 s (M2: survives the switch).

Episodes use seeds ``--seed + i``, the default reset noise and a fixed initial heading. The
controller runs its own run-time latent (``latent_noise``: the one it was trained with) unless
``--latent-noise`` picks the mean (0) or another std.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import gymnasium as gym
import numpy as np

import freemusco_envs  # noqa: F401
from freemusco_envs.registration import env_id
from latent_controller.controller import LatentController
from latent_controller.file_checks import cli_main
from latent_controller.probe import run_episode

WALK_SPEEDS = (0.5, 1.0, 1.5)
SWITCH_AT_S, SWITCH_SPEED = 3.0, 1.2


def measure(ctrl: LatentController, episodes: int = 10, seconds: float = 10.0, seed: int = 20_000) -> dict[str, Any]:
    """All milestone measures for one controller (see the module docstring)."""
    env = gym.make(env_id(ctrl.character), random_initial_heading=False)
    ctrl.check_env(env)
    steps = int(round(seconds / env.unwrapped.dt))
    stand = {"speed": 0.0, "direction": 0.0, "facing": 0.0}
    out: dict[str, Any] = {"episodes": episodes, "seconds": seconds, "latent_noise": float(getattr(ctrl, "latent_noise", 0.0))}
    try:
        runs: dict[str, tuple[float, Any]] = {"stand": (0.0, None)}
        runs.update({f"walk_{v}": (v, None) for v in WALK_SPEEDS})
        runs["switch"] = (SWITCH_SPEED, (int(round(SWITCH_AT_S / env.unwrapped.dt)), {**stand, "speed": SWITCH_SPEED}))
        for name, (speed, switch) in runs.items():
            start = stand if switch is not None else {**stand, "speed": speed}
            eps = [run_episode(env, ctrl, start, seed + i, steps, switch=switch) for i in range(episodes)]
            ups = [e.time_up for e in eps]
            # a speed error counts only for an episode that stayed up
            errs = [e.speed_error if e.full else math.nan for e in eps] if switch is not None else [e.speed_error for e in eps]
            full = [e.full for e in eps]
            ok = [f and not math.isnan(e) and e <= 0.2 for f, e in zip(full, errs)]
            out[name] = {"time_up_mean": float(np.mean(ups)), "time_up_min": float(np.min(ups)), "full": int(sum(full)),
                         "speed_error_mean": None if all(map(math.isnan, errs)) else float(np.nanmean(errs)),
                         "passed": int(sum(ok)) if speed > 0 else int(sum(full))}
    finally:
        env.close()
    out["M1"] = out["stand"]["full"] >= math.ceil(0.9 * episodes)
    out["M2"] = all(out[f"walk_{v}"]["passed"] == episodes for v in WALK_SPEEDS) and out["switch"]["full"] == episodes
    return out


@cli_main
def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(prog="python -m latent_controller.milestones", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="a controller or training checkpoint (best.pt, latest.pt, ...)")
    src.add_argument("--character", help="measure the shipped controller of this character")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=20_000)
    p.add_argument("--latent-noise", type=float, default=None,
                   help="run-time latent: 0 = the mean latent, > 0 = sampled with this std, seeded per episode "
                        "(default: the checkpoint's latent_noise, i.e. the latent it was trained with)")
    p.add_argument("--json", default=None, help="also write the results here")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.latent_noise is not None and not (math.isfinite(args.latent_noise) and args.latent_noise >= 0):
        p.error(f"--latent-noise must be a finite number >= 0, got {args.latent_noise}")
    if args.checkpoint:
        ctrl = LatentController.load(args.checkpoint)
    else:
        from latent_controller import load_pretrained

        ctrl = load_pretrained(args.character)
    ctrl.set_latent_noise(args.latent_noise)
    res = measure(ctrl, args.episodes, args.seconds, args.seed)
    print(f"latent: {'mean' if ctrl.latent_noise == 0 else f'sampled, std {ctrl.latent_noise:g}'}")
    for name in ("stand", *(f"walk_{v}" for v in WALK_SPEEDS), "switch"):
        r = res[name]
        err = r["speed_error_mean"]
        print(f"{name:9s} up {r['time_up_mean']:5.2f} s  full {r['full']}/{args.episodes}  "
              f"speed err {'-' if err is None else f'{err:.2f}'} m/s")
    print(f"M1 (stand >= 90 %): {'pass' if res['M1'] else 'fail'};  M2 (walk 0.5/1.0/1.5 + switch): "
          f"{'pass' if res['M2'] else 'fail'}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)
    return res


if __name__ == "__main__":
    main()
