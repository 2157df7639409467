"""Simulation throughput per character, one core.

Prints muscles, DoF, raw mj_step/s (a Python loop over mj_step on the same model), env control
steps/s (each = frame_skip physics steps + energy model + features), and the ratio of env physics
throughput to the raw loop. Run: ``python benchmarks/bench_env.py [--seconds 3]``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import freemusco_envs  # noqa: F401
from freemusco_envs.registration import character_names, env_id


def raw_steps_per_second(model, qpos0, ctrl, seconds: float) -> float:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos0
    data.ctrl[:] = ctrl
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(500):
            mujoco.mj_step(model, data)
        n += 500
        if data.qpos[2] < 0.3 or not np.isfinite(data.qpos).all():
            mujoco.mj_resetData(model, data)
            data.qpos[:] = qpos0
            data.ctrl[:] = ctrl
    return n / (time.perf_counter() - t0)


def env_steps_per_second(env, ctrl, seconds: float) -> float:
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(ctrl)
        n += 1
        if term or trunc:
            env.reset()
    return n / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=3.0, help="measuring time per number")
    parser.add_argument("--characters", nargs="*", default=None)
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    rows = []
    for name in args.characters or character_names():
        env = gym.make(env_id(name)).unwrapped
        m = env.model
        rng = np.random.default_rng(0)
        ctrl = np.clip(rng.normal(0.2, 0.05, m.nu), 0, 1).astype(np.float32)
        raw = raw_steps_per_second(m, env._rest_qpos, ctrl, args.seconds)
        ctl = env_steps_per_second(env, ctrl, args.seconds)
        rows.append((name, m.nu, m.nv, m.nbody - 1, raw, ctl, ctl * env.frame_skip / raw))
        env.close()
    print(f"{'character':<12}{'muscles':>8}{'DoF':>5}{'bodies':>7}{'mj_step/s':>11}{'env steps/s':>13}{'ratio':>7}")
    for name, nu, nv, nb, raw, ctl, ratio in rows:
        print(f"{name:<12}{nu:>8}{nv:>5}{nb:>7}{raw:>11.0f}{ctl:>13.0f}{ratio:>7.2f}")


if __name__ == "__main__":
    main()
