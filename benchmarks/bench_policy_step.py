"""Seconds per policy minibatch of the trainer, float32 vs bfloat16 autocast, one core.

Times exactly what ``Trainer.train_policy`` does per minibatch (start states and goals, a rollout
of ``policy.horizon`` steps of posterior + decoder through the world model, the locomotion
objective with the fall-risk value, backward, clipping, the RAdam step) by calling it: a
``Trainer`` is built from ``--config`` (default: the humanoid) with ``policy.batch``,
``policy.horizon`` and ``policy.minibatches`` set from the arguments, a short collection fills
the replay buffer (or ``--checkpoint`` resumes a training checkpoint, read only), and then
``trainer.train_policy()`` runs ``--repeats`` times per precision, float32 and bfloat16
interleaved (A/B/A/B) in one process so that both see the same machine load, after one untimed
warm-up call per precision.

Times are CPU time of the benchmarking thread (``--wall``: wall clock); with one torch thread all
the math runs on it, and time spent descheduled on a loaded machine does not count. The table gives
the best and median seconds per minibatch and the bf16 speed-up (fp32 / bf16 of the medians).
``--profile`` prints a ``torch.profiler`` table per precision (one ``train_policy`` call), sorted
by self CPU time.

Run: ``python benchmarks/bench_policy_step.py [--batch 512] [--horizon 12] [--repeats 3]
[--both | --fp32 | --bf16] [--profile] [--checkpoint checkpoints/in_progress/humanoid.pt]``
(pin to a core with ``taskset -c 1``).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: no BLAS thread pools

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import torch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from latent_controller.config import load_config  # noqa: E402
from latent_controller.trainer import Trainer  # noqa: E402


def build_trainer(args: argparse.Namespace) -> Trainer:
    """A trainer of the config's network sizes with the benchmark's policy batch, horizon and
    minibatches, its buffer filled by a short collection (or resumed from ``--checkpoint``)."""
    overrides = {
        "policy.batch": args.batch, "policy.horizon": args.horizon, "policy.minibatches": args.minibatches,
        "torch_threads": 1, "device": "cpu", "bf16": False, "seed": args.seed,
        "collection.num_envs": 4, "collection.num_workers": 1, "collection.collector": "local",
        "policy.start_states.reset_pool": 16,
    }
    cfg = load_config(args.config, overrides)
    trainer = Trainer(cfg)
    if args.checkpoint:
        trainer.load(args.checkpoint)  # only reads the file
    if len(trainer.buffer) < args.collect:
        trainer.collect(args.collect - len(trainer.buffer))
    return trainer


def set_bf16(trainer: Trainer, on: bool) -> None:
    trainer.controller.bf16 = trainer.world_model.bf16 = bool(on)


def time_minibatches(trainer: Trainer, modes: list[str], repeats: int, clock) -> dict[str, list[float]]:
    """Seconds per policy minibatch, ``repeats`` per mode, modes interleaved (A/B/A/B)."""
    n = int(trainer.config["policy"]["minibatches"])
    times: dict[str, list[float]] = {m: [] for m in modes}
    for mode in modes:  # warm-up: first-call allocations, oneDNN kernel creation
        set_bf16(trainer, mode == "bf16")
        trainer.train_policy()
    for _ in range(repeats):
        for mode in modes:
            set_bf16(trainer, mode == "bf16")
            t0 = clock()
            trainer.train_policy()
            times[mode].append((clock() - t0) / n)
    return times


def profile(trainer: Trainer, mode: str, rows: int) -> None:
    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as torch_profile

    set_bf16(trainer, mode == "bf16")
    trainer.train_policy()  # warm-up
    with torch_profile(activities=[ProfilerActivity.CPU]) as prof:
        trainer.train_policy()
    print(f"\n### profile: {mode}, one train_policy call ({trainer.config['policy']['minibatches']} minibatch(es))\n")
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=rows))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("--config", default=str(ROOT / "configs/latent/humanoid.yaml"), help="training config (default: humanoid)")
    p.add_argument("--checkpoint", default=None, help="training checkpoint to resume (read only); default: fresh networks")
    p.add_argument("--batch", type=int, default=512, help="policy.batch (default 512)")
    p.add_argument("--horizon", type=int, default=12, help="policy.horizon (default 12)")
    p.add_argument("--minibatches", type=int, default=1, help="policy.minibatches per timed call (default 1)")
    p.add_argument("--repeats", type=int, default=3, help="timed calls per precision (default 3)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--both", dest="modes", action="store_const", const=["fp32", "bf16"], help="fp32 and bf16, interleaved (default)")
    g.add_argument("--fp32", dest="modes", action="store_const", const=["fp32"], help="float32 only")
    g.add_argument("--bf16", dest="modes", action="store_const", const=["bf16"], help="bfloat16 autocast only")
    p.add_argument("--profile", action="store_true", help="also print a torch.profiler table per precision")
    p.add_argument("--rows", type=int, default=25, help="rows of the profiler table (default 25)")
    p.add_argument("--collect", type=int, default=512, help="transitions collected to fill the buffer (default 512)")
    p.add_argument("--wall", action="store_true", help="wall clock instead of the thread's CPU time")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    modes = args.modes or ["fp32", "bf16"]

    torch.set_num_threads(1)
    trainer = build_trainer(args)
    try:
        clock = time.perf_counter if args.wall else time.thread_time
        skipped0 = trainer.skipped["policy"]
        times = time_minibatches(trainer, modes, args.repeats, clock)
        print(f"policy minibatch: batch {args.batch}, horizon {args.horizon}, {args.repeats} repeats, "
              f"{'wall clock' if args.wall else 'thread CPU time'}, torch {torch.__version__}, "
              f"{'checkpoint ' + args.checkpoint if args.checkpoint else 'fresh networks'}\n")
        print("| precision | best s | median s | speed-up (median) |")
        print("|---|---|---|---|")
        ref = statistics.median(times[modes[0]])
        for mode in modes:
            med = statistics.median(times[mode])
            print(f"| {mode} | {min(times[mode]):.3f} | {med:.3f} | {ref / med:.2f}x |")
        if trainer.skipped["policy"] != skipped0:  # a skipped step has no backward: its time means little
            print(f"\nwarning: {trainer.skipped['policy'] - skipped0} policy step(s) skipped (non-finite loss or gradient)")
        if args.profile:
            for mode in modes:
                profile(trainer, mode, args.rows)
    finally:
        trainer.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
