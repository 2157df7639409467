"""The balance and walking milestones, measured in MuJoCo from reset.

    python -m latent_controller.milestones --checkpoint runs/humanoid/best.pt [--episodes 10] [--json out.json]
    python -m latent_controller.milestones --character chimanoid       # the shipped controller

* **stand**: speed 0 for ``--seconds`` (10 s) in ``--episodes`` episodes (M1: >= 9/10 stand the full time);
* **walk** at 0.5, 1.0 and 1.5 m/s for 10 s (M2: no fall, speed error <= 0.2 m/s after a 2 s settle);
* **switch**: stand for 3 s, then 1.2 m/s for 7 s (M2: survives the switch).

Episodes use seeds ``--seed + i``, the default reset noise and a fixed initial heading.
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
from latent_controller.probe import SETTLE_S, _episode

WALK_SPEEDS = (0.5, 1.0, 1.5)
SWITCH_AT_S, SWITCH_SPEED = 3.0, 1.2


def _switch_episode(env: gym.Env, ctrl: LatentController, seed: int, seconds: float) -> tuple[float, float]:
    """Stand, then walk at SWITCH_SPEED: (time up, speed error over the last 2 s of the walk)."""
    u = env.unwrapped
    obs, _ = env.reset(seed=seed, options={"goal": {"speed": 0.0, "direction": 0.0, "facing": 0.0}})
    steps, switch = int(round(seconds / u.dt)), int(round(SWITCH_AT_S / u.dt))
    speeds: list[float] = []
    t = 0
    for t in range(1, steps + 1):
        if t == switch:
            u.set_goal(speed=SWITCH_SPEED, direction=0.0, facing=0.0)
            obs = np.concatenate([obs[: u.state_dim], u._observation()[u.state_dim:]]).astype(obs.dtype)
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs))
        if t > steps - int(round(SETTLE_S / u.dt)):
            speeds.append(float(info["root_speed"]))
        if terminated or truncated:
            t -= int(terminated)
            break
    fell = t < steps
    err = abs(float(np.mean(speeds)) - SWITCH_SPEED) if speeds and not fell else math.nan
    return t * u.dt, err


def measure(ctrl: LatentController, episodes: int = 10, seconds: float = 10.0, seed: int = 20_000) -> dict[str, Any]:
    """All milestone measures for one controller (see the module docstring)."""
    env = gym.make(env_id(ctrl.character), random_initial_heading=False)
    ctrl.check_env(env)
    steps = int(round(seconds / env.unwrapped.dt))
    full_time = steps * env.unwrapped.dt - 1e-9  # up for every control step (333 x 0.03 s for 10 s)
    out: dict[str, Any] = {"episodes": episodes, "seconds": seconds}
    try:
        tasks = [("stand", 0.0)] + [(f"walk_{v}", v) for v in WALK_SPEEDS]
        for name, speed in tasks:
            ups, errs = [], []
            for i in range(episodes):
                up, err, _, _ = _episode(env, ctrl, {"speed": speed, "direction": 0.0, "facing": 0.0}, seed + i, steps, 0)
                ups.append(up)
                errs.append(err)
            full = [u >= full_time for u in ups]
            ok = [f and not math.isnan(e) and e <= 0.2 for f, e in zip(full, errs)]
            out[name] = {"time_up_mean": float(np.mean(ups)), "time_up_min": float(np.min(ups)),
                         "full": int(sum(full)), "speed_error_mean": float(np.nanmean(errs)) if not all(map(math.isnan, errs)) else None,
                         "passed": int(sum(ok)) if speed > 0 else int(sum(full))}
        ups, errs = zip(*(_switch_episode(env, ctrl, seed + i, seconds) for i in range(episodes)))
        out["switch"] = {"time_up_mean": float(np.mean(ups)), "full": int(sum(u >= full_time for u in ups)),
                         "speed_error_mean": float(np.nanmean(errs)) if not all(map(math.isnan, errs)) else None}
    finally:
        env.close()
    out["M1"] = out["stand"]["full"] >= math.ceil(0.9 * episodes)
    out["M2"] = all(out[f"walk_{v}"]["passed"] == episodes for v in WALK_SPEEDS) and out["switch"]["full"] == episodes
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(prog="python -m latent_controller.milestones", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="a controller or training checkpoint (best.pt, latest.pt, ...)")
    src.add_argument("--character", help="measure the shipped controller of this character")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=20_000)
    p.add_argument("--json", default=None, help="also write the results here")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.checkpoint:
        ctrl = LatentController.load(args.checkpoint)
    else:
        from latent_controller import load_pretrained

        ctrl = load_pretrained(args.character)
    res = measure(ctrl, args.episodes, args.seconds, args.seed)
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
