"""Command line: what a controller does from reset under one goal, step by step, and how it falls.

    python -m latent_controller.trace --character NAME [--checkpoint PATH] [--speed 1.0]
        [--direction 0] [--energy 0] [--seconds 6] [--seeds 0 1] [--every 0.1] [--out DIR]

Plays the controller (``ctrl.act`` with its run-time latent, seeded per episode as the probes and
milestones do) from reset and prints, every ``--every`` seconds, the root height, speed, velocity
along the goal direction, trunk up (z of the root's z axis: 1 upright), metabolic rate and the
effectors touching the ground. Each episode ends with how it fell: the time the root first sank
below ``SINK`` of its start height and the time the trunk first tilted past ``TILT``; the one that
came first names the fall (``sank``: the legs folded under an upright trunk; ``tipped``: it leaned
over first). With ``--out`` it also writes trace.png (those quantities against time, one line per
seed; the contacts of the first seed) and trace.json.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from latent_controller.evaluation.plots import pyplot
from latent_controller.file_checks import cli_main

SINK = 0.85  # root height as a share of the start height
TILT = 0.8  # trunk up below this (~37 deg from vertical)


def _first(mask: np.ndarray, dt: float) -> float:
    """Time (s) of the first True step, NaN if none."""
    idx = np.flatnonzero(mask)
    return float((idx[0] + 1) * dt) if idx.size else math.nan


def fall_kind(height: np.ndarray, up: np.ndarray, h0: float, dt: float) -> dict[str, Any]:
    """When the root sank below ``SINK`` x ``h0`` and when the trunk tilted past ``TILT``, and
    which came first (``sank`` / ``tipped``; ``None`` when neither happened)."""
    t_sink, t_tilt = _first(height < SINK * h0, dt), _first(up < TILT, dt)
    if math.isnan(t_sink) and math.isnan(t_tilt):
        kind = None
    elif math.isnan(t_tilt) or (not math.isnan(t_sink) and t_sink <= t_tilt):
        kind = "sank"
    else:
        kind = "tipped"
    return {"sink_time": t_sink, "tilt_time": t_tilt, "kind": kind}


def summarize(tr, goal: dict[str, float], h0: float) -> dict[str, Any]:
    """One episode's record as plain lists, its time up and its fall."""
    along = tr.arr("velocity") @ np.array([math.cos(goal["direction"]), math.sin(goal["direction"])])
    height, up = tr.arr("height"), tr.arr("up")
    out = {"time_up": len(tr) * tr.dt - (tr.dt if tr.fell else 0.0), "fell": tr.fell, "start_height": h0,
           "height": height.tolist(), "speed": tr.arr("speed").tolist(), "along": along.tolist(),
           "up": up.tolist(), "energy": tr.arr("energy").tolist(),
           "contacts": tr.arr("contacts").astype(int).tolist(), "names": list(tr.names)}
    out.update(fall_kind(height, up, h0, tr.dt))
    return out


def print_episode(seed: int, ep: dict[str, Any], dt: float, every: float) -> None:
    stride = max(1, int(round(every / dt)))
    print(f"seed {seed}: start height {ep['start_height']:.2f} m")
    print("     t  height   speed   along     up  W/kg  contacts")
    for k in range(stride - 1, len(ep["height"]), stride):
        touching = ",".join(n for n, c in zip(ep["names"], ep["contacts"][k]) if c) or "-"
        print(f"{(k + 1) * dt:6.2f}  {ep['height'][k]:6.2f}  {ep['speed'][k]:6.2f}  {ep['along'][k]:6.2f}  "
              f"{ep['up'][k]:5.2f}  {ep['energy'][k]:4.1f}  {touching}")
    fell = f"fell at {ep['time_up']:.2f} s" if ep["fell"] else f"up for all {ep['time_up']:.2f} s"
    how = ("" if ep["kind"] is None else
           f"; {ep['kind']} first (height < {SINK:g} x start at {ep['sink_time']:.2f} s, "
           f"up < {TILT:g} at {ep['tilt_time']:.2f} s)")
    print(f"seed {seed}: {fell}{how}\n")


def plot(episodes: dict[int, dict[str, Any]], dt: float, goal: dict[str, float], path: Path, title: str) -> None:
    plt = pyplot()

    panels = [("height", "root height (m)"), ("along", "velocity along goal (m/s)"), ("up", "trunk up"),
              ("energy", "metabolic rate (W/kg)")]
    fig, axes = plt.subplots(len(panels) + 1, 1, figsize=(8, 10), sharex=True)
    for ax, (key, label) in zip(axes, panels):
        for seed, ep in episodes.items():
            t = dt * (np.arange(len(ep[key])) + 1)
            ax.plot(t, ep[key], label=f"seed {seed}")
        ax.set_ylabel(label)
    axes[1].axhline(goal["speed"], color="k", lw=0.8, ls="--")
    axes[2].axhline(TILT, color="k", lw=0.8, ls=":")
    axes[0].legend(loc="lower left", fontsize="small")
    seed0, ep0 = next(iter(episodes.items()))
    c = np.asarray(ep0["contacts"], dtype=float).reshape(-1, len(ep0["names"]))
    axes[-1].imshow(c.T, aspect="auto", interpolation="nearest", cmap="Greys",
                    extent=(0, len(c) * dt, len(ep0["names"]) - 0.5, -0.5))
    axes[-1].set_yticks(range(len(ep0["names"])), ep0["names"], fontsize="small")
    axes[-1].set_ylabel(f"contacts, seed {seed0}")
    axes[-1].set_xlabel("time from reset (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m latent_controller.trace", description=__doc__.split("\n\n")[0],
                                epilog="The quantities and the fall test are described in the module docstring.")
    p.add_argument("--character", default=None, help="character name (default: the checkpoint's)")
    p.add_argument("--checkpoint", default=None, help="controller or training checkpoint (default: the pretrained one)")
    p.add_argument("--speed", type=float, default=1.0, help="goal speed, m/s")
    p.add_argument("--direction", type=float, default=0.0, help="goal travel direction, rad from the start heading")
    p.add_argument("--energy", type=float, default=0.0, help="goal metabolic rate, W/kg (0: as cheap as it can)")
    p.add_argument("--seconds", type=float, default=6.0)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--every", type=float, default=0.1, help="print a row every this many seconds")
    p.add_argument("--latent-noise", type=float, default=None,
                   help="run-time latent: 0 = mean, > 0 = sampled with this std (default: the checkpoint's)")
    p.add_argument("--out", default=None, help="folder for trace.png and trace.json")
    return p


@cli_main
def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    p = build_parser()
    args = p.parse_args(argv)
    for name in ("seconds", "every"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            p.error(f"--{name} must be a finite number > 0, got {v}")
    if args.latent_noise is not None and not (math.isfinite(args.latent_noise) and args.latent_noise >= 0):
        p.error(f"--latent-noise must be a finite number >= 0, got {args.latent_noise}")
    if not (args.checkpoint or args.character):
        p.error("give --character (its pretrained controller) or --checkpoint")
    from latent_controller import load_controller
    from latent_controller.evaluation.runner import Runner, make_env
    from latent_controller.threads import limit_threads

    limit_threads(1)
    ctrl, label = load_controller(args.character, args.checkpoint)
    character = args.character or ctrl.character
    env = make_env(character)
    ctrl.check_env(env)
    ctrl.set_latent_noise(args.latent_noise)
    goal = {"speed": args.speed, "direction": args.direction, "energy": args.energy}
    try:
        env.unwrapped.goal_ranges_obj.make(goal, env.unwrapped.rest_pose)
    except ValueError as e:
        p.error(f"goal: {e}")
    runner = Runner(env, ctrl.act)
    n = runner.steps(args.seconds)
    episodes: dict[int, dict[str, Any]] = {}
    for seed in args.seeds:
        ctrl.set_latent_noise(seed=seed)
        runner.reset(seed, **goal)
        h0 = float(runner.sim_state[2])  # the root body's height at reset
        tr = runner.trace()
        runner.run(n, tr)
        episodes[seed] = ep = summarize(tr, goal, h0)
        print_episode(seed, ep, runner.dt, args.every)
    env.close()
    res = {"checkpoint": label, "character": character, "goal": goal, "dt": runner.dt, "seconds": args.seconds,
           "latent_noise": ctrl.latent_noise, "episodes": {str(s): e for s, e in episodes.items()}}
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "trace.json").write_text(json.dumps(res))
        plot(episodes, runner.dt, goal, out / "trace.png",
             f"{character} ({label}): {args.speed:g} m/s at {args.direction:g} rad")
        print(f"wrote {out / 'trace.png'} and {out / 'trace.json'}")
    return res


if __name__ == "__main__":
    main()
