"""Controller inference throughput on one core: ``LatentController.act`` calls/s on a single
observation, and ``LatentActionWrapper`` env steps/s (decoder + physics) in both action modes.

    python benchmarks/bench_inference.py [--character humanoid] [--checkpoint PATH] [--steps 300]

Without ``--checkpoint`` an untrained full-size controller is used (the same network sizes as the
shipped ones). Times are CPU time of this process, so descheduling on a loaded machine does not
count; still, run it on an idle machine before quoting its numbers.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from freemusco_envs.locomotion import LocomotionEnv
from latent_controller import LatentController
from latent_controller.threads import limit_threads
from latent_controller.wrappers import ACTION_MODES, LatentActionWrapper


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--character", default="humanoid")
    p.add_argument("--checkpoint", help="a controller .pt (default: untrained, full size)")
    p.add_argument("--steps", type=int, default=300)
    args = p.parse_args(argv)
    limit_threads(1)
    loco = LocomotionEnv(character=args.character)
    c = (LatentController.load(args.checkpoint) if args.checkpoint else LatentController.from_env(loco, {})).eval()
    obs = np.random.default_rng(0).normal(size=c.state_dim + c.goal_dim).astype(np.float32)
    for _ in range(20):
        c.act(obs)
    t = time.process_time()
    for _ in range(args.steps):
        c.act(obs)
    print(f"| {args.character} | act(), one observation | {args.steps / (time.process_time() - t):.0f} calls/s |")
    actions = np.random.default_rng(1).normal(0, 0.37, (args.steps, c.latent_dim)).astype(np.float32)
    for mode in ACTION_MODES:
        w = LatentActionWrapper(loco, c, action_mode=mode)
        w.reset(seed=0)
        for a in actions[:10]:  # warm-up (first decoder calls build the numpy copy)
            w.step(a)
        w.reset(seed=0)
        t = time.process_time()
        for a in actions:
            _, _, term, trunc, _ = w.step(a)
            if term or trunc:
                w.reset()
        print(f"| {args.character} | LatentActionWrapper.step, {mode} | {args.steps / (time.process_time() - t):.0f} env steps/s |")
    loco.close()


if __name__ == "__main__":
    main()
