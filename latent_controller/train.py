"""Command line: train a latent controller.

    python -m latent_controller.train --config configs/latent/humanoid.yaml --out runs/humanoid \
        [--iterations N] [--hours H] [--resume] [--seed S] [--device cpu|cuda] [--num-workers W] \
        [--collector local|ray] [--ray-address auto|HOST:PORT] \
        [--set policy.lr=1e-4 --set networks.hidden=128 ...]

Writes ``OUT/latest.pt`` (controller + training state; atomic) every ``--save-every-minutes`` and
at the end, ``OUT/controller.pt`` (the controller alone: the one probes judge, i.e. the weight average
with ``policy.average_tau`` > 0) at the same times, ``OUT/best.pt`` (the controller
with the best in-MuJoCo probe score so far; probes run every ``probe.every_minutes``; with
``logging.save_best_state`` also ``OUT/best_state.pt``, the training state at that point, for
``--resume-from``; the last ``logging.keep_best`` of both also as ``best-ITER.pt`` and
``best_state-ITER.pt``; with ``logging.snapshot_every_minutes`` > 0 also ``OUT/snapshots/controller-ITER.pt``
and ``state-ITER.pt`` that often and at the end), ``OUT/config.yaml``, ``OUT/metrics.jsonl`` and ``OUT/metrics.csv`` (one row per
iteration) and TensorBoard logs under ``OUT/tb``. SIGTERM or Ctrl-C saves and exits cleanly.
``LatentController.load("OUT/latest.pt")`` loads the online controller; ``OUT/controller.pt`` the judged one.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import yaml

from latent_controller.config import load_config, parse_set
from latent_controller.file_checks import BadFileError, check_torch_file, cli_main


def _taken_at(trainer: Any) -> dict[str, Any]:
    """Where in the run a controller file was written: ``export`` turns it into the shipped provenance."""
    return {"iteration": trainer.iteration, "env_steps": trainer.env_steps, "elapsed_s": trainer.elapsed_s}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m latent_controller.train", description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default=None, help="YAML config (configs/latent/<character>.yaml); default: default.yaml")
    p.add_argument("--out", required=True, help="output folder (checkpoint, logs)")
    p.add_argument("--iterations", type=int, default=None, help="stop after this many iterations in total")
    p.add_argument("--hours", type=float, default=None, help="stop cleanly before this wall-clock budget")
    p.add_argument("--resume", action="store_true", help="continue from OUT/latest.pt")
    p.add_argument("--resume-from", default=None, metavar="CKPT",
                   help="continue the run saved in CKPT (e.g. a committed compact copy from "
                        "latent_controller.resumable) into OUT; its own config unless --config is given")
    p.add_argument("--init-controller", default=None, metavar="CTRL",
                   help="start the policy from this controller file (a best.pt or a shipped one) and keep the "
                        "world model, value and buffer of the run (--resume-from); the policy optimiser starts fresh "
                        "and --seed, if given, reseeds the run")
    p.add_argument("--transfer", action="store_true",
                   help="with --resume-from: CKPT is of another morphology of the config's character (e.g. humanoid "
                        "into --set env.character=humanoid@leg=0.9): all but its replay buffer carries over")
    p.add_argument("--forget-best", action="store_true",
                   help="with --resume-from: start this run's best-probe bar empty, so a branch (another seed or "
                        "objective) keeps its own best-*.pt even below the score of the run it branches from")
    p.add_argument("--seed", type=int, default=None,
                   help="the run's seed; with --resume-from (or --init-controller) it branches the resumed run "
                        "onto new random streams; refused with --resume, which restores the saved ones")
    p.add_argument("--device", default=None, help="cpu | cuda")
    p.add_argument("--num-workers", type=int, default=None,
                   help="env worker processes (local; 1 = in-process) or Ray actors (--collector ray)")
    p.add_argument("--collector", choices=("local", "ray"), default=None, help="collection.collector")
    p.add_argument("--ray-address", default=None, help="collection.ray_address: auto | HOST:PORT (default: local Ray)")
    p.add_argument("--save-every-minutes", type=float, default=None)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    p.add_argument("--no-progress", action="store_true", help="no tqdm bar")
    return p


class _MetricsLog:
    """metrics.jsonl + metrics.csv (+ TensorBoard) writer with a fixed column order."""

    def __init__(self, out: Path, keys: list[str], tensorboard: bool) -> None:
        self.keys = keys
        self.jsonl = open(out / "metrics.jsonl", "a")
        path = out / "metrics.csv"
        if path.exists():
            with open(path) as f:
                header = f.readline().strip().split(",")
            if header != keys:  # columns changed: keep the old file, start a new one
                path = out / f"metrics_{int(time.time())}.csv"
        new = not path.exists()
        self.csv_file = open(path, "a", newline="")
        self.csv = csv.writer(self.csv_file)
        if new:
            self.csv.writerow(keys)
        self.tb = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(str(out / "tb"))

    def write(self, m: dict[str, float]) -> None:
        self.jsonl.write(json.dumps({k: (None if math.isnan(v) else v) for k, v in m.items()}) + "\n")
        self.csv.writerow([m[k] for k in self.keys])
        if self.tb is not None:
            step = int(m["iteration"])
            for k, v in m.items():
                if k != "iteration" and not math.isnan(v):
                    self.tb.add_scalar(k, v, step)

    def flush_files(self) -> None:
        self.jsonl.flush()
        self.csv_file.flush()

    def flush(self) -> None:
        self.jsonl.flush()
        self.csv_file.flush()
        if self.tb is not None:
            self.tb.flush()

    def close(self) -> None:
        self.flush()
        self.jsonl.close()
        self.csv_file.close()
        if self.tb is not None:
            self.tb.close()


def _config_of(checkpoint: Path, out: Path) -> Path:
    """Write the training config stored in ``checkpoint`` to ``out/config.yaml``; return its path."""
    from latent_controller.controller import LatentController

    cfg = LatentController.read_checkpoint(checkpoint, training=True)[0].get("config")
    if not cfg:
        raise BadFileError(checkpoint, "a training checkpoint that stores no config: pass --config")
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "config.yaml", "w") as f:
        yaml.safe_dump(cfg, f, sort_keys=False)
    return out / "config.yaml"


def keep_best(out: Path, iteration: int, keep: int, with_state: bool = True) -> list[Path]:
    """Copy ``best.pt`` (and, ``with_state``, ``best_state.pt``) to ``best-ITER.pt``
    (``best_state-ITER.pt``) and drop all but the ``keep`` latest such copies: a later best by the
    short probe is not always the better controller by the milestones, and the one shipped must
    keep its state. Returns the kept copies."""
    if keep <= 0:
        return []
    names = ("best", "best_state") if with_state else ("best",)  # an old best_state.pt is not this best's
    for name in names:
        if (out / f"{name}.pt").exists():
            shutil.copy2(out / f"{name}.pt", out / f"{name}-{iteration:06d}.pt")
    kept: list[Path] = []
    for name in names:
        copies = sorted(out.glob(f"{name}-[0-9]*.pt"))
        for old in copies[:-keep]:
            old.unlink()
        kept += copies[-keep:]
    return kept


def save_latest(out: Path, trainer: Any) -> None:
    """``OUT/latest.pt`` (the run) and ``OUT/controller.pt`` (the judged controller: with a weight
    average, latest.pt's controller is the online one)."""
    trainer.save(str(out / "latest.pt"))
    trainer.judged_controller.save(out / "controller.pt", extra=_taken_at(trainer))


def snapshot(out: Path, iteration: int) -> Path:
    """Copy the files :func:`save_latest` just wrote to ``OUT/snapshots/state-ITER.pt`` (for
    ``--resume-from``) and ``controller-ITER.pt``; returns the controller's copy."""
    d = out / "snapshots"
    d.mkdir(exist_ok=True)
    shutil.copy2(out / "latest.pt", d / f"state-{iteration:06d}.pt")
    path = d / f"controller-{iteration:06d}.pt"
    shutil.copy2(out / "controller.pt", path)
    return path


@cli_main
def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Run training; returns a summary (iterations, mean stage times, last metrics, checkpoint)."""
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    ckpt = out / "latest.pt"
    overrides = parse_set(args.set)
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.device is not None:
        overrides["device"] = args.device
    if args.num_workers is not None:
        overrides["collection.num_workers"] = args.num_workers
    if args.collector is not None:
        overrides["collection.collector"] = args.collector
    if args.ray_address is not None:
        overrides["collection.ray_address"] = args.ray_address
    if args.save_every_minutes is not None:
        overrides["logging.save_every_minutes"] = args.save_every_minutes
    if args.resume and args.resume_from:
        raise SystemExit("give either --resume (OUT/latest.pt) or --resume-from CKPT, not both")
    if args.resume and args.seed is not None:
        raise SystemExit("--seed with --resume: a continued run restores its saved random streams; "
                         "branch it with --resume-from OUT/latest.pt --seed S --out NEW instead")
    if args.resume and args.init_controller:
        raise SystemExit("--init-controller starts a new OUT (with --resume-from or from scratch); "
                         "a run continued with --resume already holds the controller it adopted")
    if args.transfer and not args.resume_from:
        raise SystemExit("--transfer needs --resume-from: the checkpoint of the other morphology to start from")
    if args.forget_best and not args.resume_from:
        raise SystemExit("--forget-best needs --resume-from: a new run starts with no bar, and a run continued "
                         "with --resume keeps its own")
    if args.init_controller is not None:
        check_torch_file(args.init_controller, "controller checkpoint")
    if args.resume_from is not None:
        check_torch_file(args.resume_from, "training checkpoint")  # a text file, a truncated copy: one line now
        if ckpt.exists():
            raise SystemExit(f"{ckpt} exists: continue it with --resume, or choose another --out")
    if args.resume and args.config is None and (out / "config.yaml").exists():
        config_path: Path | None = out / "config.yaml"  # resume with the run's own config
    elif args.resume_from is not None and args.config is None:
        config_path = _config_of(Path(args.resume_from), out)
    else:
        config_path = Path(args.config) if args.config else None
    cfg = load_config(config_path, overrides)
    if args.resume and not ckpt.exists():
        raise SystemExit(f"--resume: no checkpoint at {ckpt}")
    if args.resume:
        check_torch_file(ckpt, "training checkpoint")
    if not args.resume and ckpt.exists():
        raise SystemExit(f"{ckpt} exists: pass --resume to continue it, or choose another --out")

    from latent_controller.trainer import Trainer  # heavy imports after argument checks

    out.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(cfg)
    if args.resume or args.resume_from or args.init_controller:
        try:
            if args.resume or args.resume_from:
                trainer.load(str(args.resume_from or ckpt), transfer=bool(args.transfer))
            if args.init_controller:
                trainer.adopt_controller(args.init_controller)
            if args.seed is not None:
                trainer.reseed(args.seed)  # a branch of the loaded run: --seed picks its random streams
            if args.forget_best:
                trainer.forget_best_probe("--forget-best")
        except BaseException:
            trainer.close()  # e.g. a checkpoint of another character: leave no worker processes behind
            raise
    with open(out / "config.yaml", "w") as f:
        yaml.safe_dump(cfg, f, sort_keys=False)

    stop = {"signal": None}

    def on_signal(signum, frame):  # first signal: finish the iteration, save, exit
        if stop["signal"] is not None:
            raise KeyboardInterrupt
        stop["signal"] = signal.Signals(signum).name

    old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    log = _MetricsLog(out, trainer.metric_keys(), bool(cfg["logging"]["tensorboard"]))
    save_every = float(cfg["logging"]["save_every_minutes"]) * 60.0
    snapshot_every = float(cfg["logging"]["snapshot_every_minutes"]) * 60.0
    print_every = max(1, int(cfg["logging"]["print_every"]))
    start_iter = trainer.iteration
    target = args.iterations
    deadline = None if args.hours is None else time.monotonic() + args.hours * 3600.0
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=None if target is None else max(0, target - start_iter), desc="train", dynamic_ncols=True,
                   file=sys.stderr)
    totals = {"time/collect": 0.0, "time/world_model": 0.0, "time/policy": 0.0, "time/total": 0.0}
    last: dict[str, float] = {}
    last_save = last_snapshot = time.monotonic()
    probe_every = float(cfg["probe"]["every_minutes"]) * 60.0
    last_probe = time.monotonic() - (probe_every if start_iter == 0 else 0.0)
    reason = "iterations"
    try:
        while target is None or trainer.iteration < target:
            if stop["signal"]:
                reason = stop["signal"]
                break
            if deadline is not None:
                per_iter = last.get("time/total", 0.0)
                if time.monotonic() + per_iter > deadline:
                    reason = "hours"
                    break
            last = trainer.train_iteration()
            if probe_every > 0 and time.monotonic() - last_probe >= probe_every:
                last.update({k: float(v) for k, v in trainer.probe().items()})
                last_probe = time.monotonic()
                if last["probe/score"] > trainer.best_probe_score:
                    trainer.best_probe_score = last["probe/score"]
                    trainer.judged_controller.save(out / "best.pt", extra={"probe": {k: v for k, v in last.items()
                                                                               if k.startswith(("probe/", "wm/onpolicy"))},
                                                                     **_taken_at(trainer)})
                    if cfg["logging"]["save_best_state"]:  # resumable from the best point (--resume-from)
                        trainer.save(str(out / "best_state.pt"))
                    keep_best(out, trainer.iteration, int(cfg["logging"]["keep_best"]), cfg["logging"]["save_best_state"])
                if bar is None:
                    print(f"probe it {trainer.iteration}: stand {last['probe/stand_time_up']:.2f}s "
                          f"walk {last['probe/walk_time_up']:.2f}s (err {last['probe/walk_speed_error']:.2f}) "
                          f"score {last['probe/score']:.3f} | wm on-policy up@{cfg['policy']['horizon']} "
                          f"{last.get('wm/onpolicy_up_' + str(cfg['policy']['horizon']), math.nan):.3f}", flush=True)
                if trainer.curriculum_note:  # why the probe widened or held the goals
                    (bar.write if bar is not None else print)(f"  {trainer.curriculum_note}")
            log.write(last)
            log.flush_files()
            for k in totals:
                totals[k] += last[k]
            if bar is not None:
                bar.update(1)
                bar.set_postfix(obj=f"{last['policy/objective']:.3f}", fall=f"{last['collect/fall_rate']:.2f}",
                                spd_err=f"{last['collect/speed_error']:.2f}", wm=f"{last['wm/loss']:.3f}",
                                refresh=False)
            elif trainer.iteration % print_every == 0:
                print(f"it {trainer.iteration}: obj {last['policy/objective']:.4f} fall {last['collect/fall_rate']:.2f} "
                      f"speed_err {last['collect/speed_error']:.3f} wm {last['wm/loss']:.4f} "
                      f"({last['time/total']:.2f}s)", flush=True)
            snapshot_due = snapshot_every > 0 and time.monotonic() - last_snapshot >= snapshot_every
            if snapshot_due or time.monotonic() - last_save >= save_every:
                save_latest(out, trainer)
                log.flush()
                last_save = time.monotonic()
                if snapshot_due:  # a copy of what was just saved: the state is serialised once
                    snapshot(out, trainer.iteration)
                    last_snapshot = last_save
        if target is None and deadline is None and not stop["signal"]:
            reason = "done"
    except KeyboardInterrupt:
        reason = "interrupted"
    finally:
        save_latest(out, trainer)
        if snapshot_every > 0 and trainer.iteration > start_iter:  # the end is a candidate like the others
            snapshot(out, trainer.iteration)
        log.close()
        if bar is not None:
            bar.close()
        trainer.close()
        for s, h in old_handlers.items():
            signal.signal(s, h)
    n = trainer.iteration - start_iter
    means = {k: v / max(n, 1) for k, v in totals.items()}
    print(
        f"stopped ({reason}) at iteration {trainer.iteration} after {n} iterations; mean s/iter: "
        f"collect {means['time/collect']:.2f}, world model {means['time/world_model']:.2f}, "
        f"policy {means['time/policy']:.2f}, total {means['time/total']:.2f}; checkpoint {ckpt}",
        flush=True,
    )
    return {"iterations": n, "iteration": trainer.iteration, "reason": reason, "mean_times": means,
            "last": last, "checkpoint": str(ckpt), "controller": trainer.judged_controller}


if __name__ == "__main__":
    main()
