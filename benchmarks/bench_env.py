"""Simulation throughput per character, one core.

Prints, per character, muscles, DoF, bodies, the integrator, raw mj_step/s (a Python loop over
mj_step on the same model), env control steps/s (each = frame_skip physics steps + energy model
+ features + reward + info) and the ratio of env physics throughput (env steps/s × frame_skip) to
the raw loop: 1 - ratio is the share of an env step spent outside MuJoCo.

The raw loop steps the env's own model and data through the same states as the env: each run
alternates chunks of 10 control steps, raw loop first from a saved state, then, from the same state,
env.step (same excitation; a new episode after a fall, untimed), so the two see the same physics
and, milliseconds apart, the same machine load. ``--repeats`` runs (seeds 0, 1, ...) of
``--seconds`` of env stepping each; the table gives the best run (the least disturbed by other
processes) and the median. ``ratio`` uses the best runs, ``ratio med`` is the median of the
per-run ratios. Times are CPU time of the benchmarking thread (``--wall``: wall clock), so that
time the process spends descheduled on a loaded machine does not count. Output is a markdown table.

Run: ``python benchmarks/bench_env.py [--seconds 0.5] [--repeats 9] [--characters humanoid ...]``
(``--integrator Euler`` overrides the env config's integrator; ``--cpu N`` pins to one core).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: no BLAS thread pools

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import freemusco_envs  # noqa: E402,F401
from freemusco_envs.registration import character_names, env_id  # noqa: E402


INTEGRATOR_NAMES = {0: "Euler", 1: "RK4", 2: "implicit", 3: "implicitfast"}  # mjtIntegrator, MJCF spelling
_clock = time.thread_time  # CPU time of this thread: time spent descheduled does not count


def paired_run(env, ctrl, seconds: float, seed: int, chunk: int = 10) -> tuple[float, float]:
    """(raw mj_step/s, env control steps/s) from one run of interleaved chunks.

    From each saved state the raw loop (``mj_step`` on the env's own model and data, under the
    same excitation) and then ``env.step`` simulate the same ``chunk`` control steps, so both
    see the same states and, ms apart, the same machine load. Resets after a fall are untimed.
    """
    m, d, fs = env.model, env.data, env.frame_skip
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(m, spec))
    excitation = np.clip(ctrl, 0.0, 1.0)
    step = mujoco.mj_step
    env.reset(seed=seed)
    n_raw = n_env = 0
    t_raw = t_env = 0.0
    while t_env < seconds:
        mujoco.mj_getState(m, d, state, spec)
        d.ctrl[:] = excitation
        t0 = _clock()
        for _ in range(chunk * fs):
            step(m, d)
        t1 = _clock()
        mujoco.mj_setState(m, d, state, spec)
        done = False
        t2 = _clock()
        for _ in range(chunk):
            _, _, term, trunc, _ = env.step(ctrl)
            n_env += 1
            if term or trunc:
                done = True
                break
        t3 = _clock()
        n_raw += chunk * fs
        t_raw += t1 - t0
        t_env += t3 - t2
        if done:
            env.reset()
    return n_raw / t_raw, n_env / t_env


def bench(name: str, seconds: float, repeats: int, integrator: str | None) -> dict:
    kwargs = {} if integrator is None else {"integrator": integrator}
    env = gym.make(env_id(name), **kwargs).unwrapped
    m = env.model
    rng = np.random.default_rng(0)
    ctrl = np.clip(rng.normal(0.2, 0.05, m.nu), 0, 1).astype(np.float32)
    paired_run(env, ctrl, 0.2 * seconds, seed=0)  # warm-up: caches, first allocations
    runs = [paired_run(env, ctrl, seconds, seed=r) for r in range(repeats)]
    raws, envs = [r for r, _ in runs], [e for _, e in runs]
    fs = env.frame_skip
    ratios = [e * fs / r for r, e in runs]
    row = dict(
        character=name, muscles=m.nu, dof=m.nv, bodies=m.nbody - 1,
        integrator=INTEGRATOR_NAMES.get(int(m.opt.integrator), str(m.opt.integrator)),
        frame_skip=fs, raw_best=max(raws), raw_med=statistics.median(raws),
        env_best=max(envs), env_med=statistics.median(envs),
        ratio=max(envs) * fs / max(raws), ratio_med=statistics.median(ratios),
    )
    env.close()
    return row


def markdown_table(rows: list[dict]) -> str:
    head = ("| character | muscles | DoF | bodies | integrator | mj_step/s best | mj_step/s med "
            "| env steps/s best | env steps/s med | ratio | ratio med |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        lines.append(
            f"| {r['character']} | {r['muscles']} | {r['dof']} | {r['bodies']} | {r['integrator']} "
            f"| {r['raw_best']:.0f} | {r['raw_med']:.0f} | {r['env_best']:.0f} | {r['env_med']:.0f} "
            f"| {r['ratio']:.2f} | {r['ratio_med']:.2f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=0.5, help="timed env stepping per run (s)")
    parser.add_argument("--repeats", type=int, default=9, help="runs per character")
    parser.add_argument("--characters", nargs="*", default=None)
    parser.add_argument("--integrator", default=None, help="override the env config's integrator")
    parser.add_argument("--wall", action="store_true", help="time with the wall clock instead of CPU time")
    parser.add_argument("--cpu", type=int, default=None, help="pin the process to this CPU core")
    args = parser.parse_args(argv)
    if args.wall:
        global _clock
        _clock = time.perf_counter
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    rows = [bench(name, args.seconds, args.repeats, args.integrator) for name in args.characters or character_names()]
    print(markdown_table(rows))


if __name__ == "__main__":
    main()
