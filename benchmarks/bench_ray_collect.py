"""Collection throughput on Ray workers, and training iteration time with and without them.

1. Transitions/s of the humanoid under an (untrained, default-size) controller: the in-process
   collector, then the Ray collector with 1, 2, ... workers (each ``--num-envs`` envs, the weights
   broadcast at every call as in training), ``--repeats`` timed calls of ``--steps`` transitions
   after one untimed warm-up call (actor start-up, env build).
2. Seconds per training iteration (``configs/latent/humanoid.yaml``, policy updates from the
   first iteration) with the local collector, the Ray collector and the Ray collector with
   ``collection.overlap``, ``--iterations`` timed iterations after the warm-up one.

Ends with what a machine with ``--cores`` cores would collect at the measured per-worker rate
(one core left to the learner; linear scaling assumed, which a single node's memory bandwidth
and the learner's own speed bound in practice).

Run on an otherwise idle machine: ``python benchmarks/bench_ray_collect.py [--workers 1 2]
[--cpus 0,1]`` (``--cpus`` pins this process, its Ray and its workers to those cores).
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import time

import gymnasium as gym
import ray

import freemusco_envs  # noqa: F401  (registers the env ids)
from latent_controller.collector import VectorEnvCollector
from latent_controller.config import load_config
from latent_controller.controller import LatentController
from latent_controller.ray_collector import ControllerPolicy, RayCollector
from latent_controller.threads import limit_threads

ENV_ID = "FreeMusco/Humanoid-v0"
CONFIG = os.path.join(os.path.dirname(__file__), "..", "configs", "latent", "humanoid.yaml")


def timed_rate(collect, steps: int, repeats: int) -> float:
    """Transitions per wall-clock second over ``repeats`` calls, after one warm-up call."""
    collect(steps)
    t0, n = time.perf_counter(), 0
    for _ in range(repeats):
        n += collect(steps).n_transitions
    return n / (time.perf_counter() - t0)


def collection_rates(workers: list[int], num_envs: int, steps: int, repeats: int) -> list[tuple[str, int, float]]:
    """(collector, Ray workers (0: in-process), transitions/s) rows."""
    env = gym.make(ENV_ID)
    ctrl = LatentController.from_env(env, load_config(CONFIG))
    env.close()
    factory = functools.partial(VectorEnvCollector.from_id, ENV_ID, num_envs=num_envs, action_noise=0.02)
    rows = []
    local, policy = factory(seed=0), ControllerPolicy()

    def local_collect(n):
        policy.load(ctrl.checkpoint())  # the same per-call weight copy the workers get
        return local.collect(policy, n)

    rows.append(("local (in-process)", 0, timed_rate(local_collect, steps, repeats)))
    local.close()
    for w in workers:
        col = RayCollector(factory, w, ctrl.checkpoint, seed=0)
        rows.append((f"ray, {w} worker(s)", w, timed_rate(lambda n: col.collect(None, n), steps, repeats)))
        col.close()
    return rows


def iteration_times(iterations: int, workers: int) -> dict[str, tuple[float, float]]:
    from latent_controller.trainer import Trainer

    out = {}
    for name, extra in (("local", {}), (f"ray, {workers} worker(s)", {"collection.collector": "ray"}),
                        (f"ray, {workers} worker(s), overlap", {"collection.collector": "ray", "collection.overlap": True})):
        cfg = load_config(CONFIG, {"policy.start_iteration": 0, "collection.num_workers": workers if extra else 1,
                                   **extra})
        trainer = Trainer(cfg)
        try:
            trainer.train_iteration()  # warm-up collection (and actor start-up)
            rows = [trainer.train_iteration() for _ in range(iterations)]
        finally:
            trainer.close()
        out[name] = (statistics.mean(r["time/total"] for r in rows), statistics.mean(r["time/collect"] for r in rows))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--num-envs", type=int, default=8, help="envs per worker (and in the local collector)")
    p.add_argument("--steps", type=int, default=1024, help="transitions per collect call")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--iterations", type=int, default=5, help="timed training iterations per collector")
    p.add_argument("--cores", type=int, default=64, help="cores of the machine to extrapolate to")
    p.add_argument("--cpus", default=None, help="pin to these cores, e.g. 0,1")
    args = p.parse_args()
    if args.cpus:
        os.sched_setaffinity(0, {int(c) for c in args.cpus.split(",")})
    limit_threads(1)
    ray.init(num_cpus=max(args.workers), include_dashboard=False, log_to_driver=False)
    try:
        rows = collection_rates(args.workers, args.num_envs, args.steps, args.repeats)
        print(f"\n{ENV_ID}, {args.num_envs} envs per worker, {args.steps} transitions per call, "
              f"{os.cpu_count()} cores\n")
        print("| collector | transitions/s | per worker |")
        print("|---|---|---|")
        for name, w, r in rows:
            print(f"| {name} | {r:,.0f} | {r / max(w, 1):,.0f} |")
        times = iteration_times(args.iterations, max(args.workers))
        print("\n| training collector | s/iteration | of which collect |")
        print("|---|---|---|")
        for name, (total, collect) in times.items():
            print(f"| {name} | {total:.2f} | {collect:.2f} |")
        rate = min(r / w for _, w, r in rows if w)  # the lowest per-worker rate: the cautious estimate
        n = args.cores - 1
        print(f"\n{args.cores} cores: {n} workers x {rate:,.0f} transitions/s = {n * rate:,.0f} transitions/s "
              f"(2048 transitions in {2048 / (n * rate):.3f} s) if collection scales linearly")
    finally:
        ray.shutdown()


if __name__ == "__main__":
    main()
