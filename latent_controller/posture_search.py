"""Command line: the target posture (and energy goal) with the lowest measured cost of transport.

    python -m latent_controller.posture_search --character humanoid --speeds 1.0 1.3 --out runs/cot-humanoid
    python -m latent_controller.posture_search --checkpoint runs/h/best.pt --joints hip_flex knee --no-energy

CMA-ES over the hip / knee / ankle target angles (both sides alike; ``--joints``) within ``--span``
rad of the rest pose, and the energy goal, with the controller fixed; each candidate is walked in
MuJoCo on the same seeds and scored by its net cost of transport (J/kg/m, basal removed). The best
goal and the rest pose (lowest energy goal) are walked again on held-out seeds. Writes
``OUT/cot_search.json`` and ``OUT/cot_search.png``; see ``latent_controller/evaluation/cot_search.py``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any, Sequence

from latent_controller import load_controller
from latent_controller.controller import max_goal_turn_arg
from latent_controller.file_checks import cli_main


def _fmt(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.2f}"


def _line(name: str, s: dict[str, Any], n: int) -> str:
    return (f"  {name:<28} net CoT {_fmt(s['net_cot'])} J/kg/m  speed {_fmt(s['speed'])} m/s  "
            f"falls {s['falls']}/{n}{'' if s['valid'] else '  (fails the walk)'}")


@cli_main
def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    p = argparse.ArgumentParser(prog="python -m latent_controller.posture_search", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="a controller or training checkpoint (.pt)")
    src.add_argument("--character", help="search for the shipped controller of this character")
    p.add_argument("--speeds", type=float, nargs="+", default=[1.3], help="m/s, one search each (default 1.3)")
    p.add_argument("--joints", nargs="+", default=None,
                   help="pose-goal joints searched, without _r/_l (default: hip_flex knee ankle, the ostrich's intertarsal)")
    p.add_argument("--span", type=float, default=0.5, help="rad around the rest pose searched per joint (default 0.5)")
    p.add_argument("--no-energy", action="store_true", help="keep the energy goal at its lowest instead of searching it")
    p.add_argument("--generations", type=int, default=8)
    p.add_argument("--popsize", type=int, default=None, help="candidates per generation (default 4 + 3 ln n)")
    p.add_argument("--sigma", type=float, default=0.3, help="initial CMA-ES step, as a share of each bound (default 0.3)")
    p.add_argument("--episodes", type=int, default=2, help="walks per candidate, on the same seeds (default 2)")
    p.add_argument("--check-episodes", type=int, default=4, help="held-out walks of the best and the rest pose (default 4)")
    p.add_argument("--walk-seconds", type=float, default=8.0, help="walk length after the stand; CoT over its last half")
    p.add_argument("--speed-tol", type=float, default=0.2, help="m/s: a candidate whose speed misses by more is invalid")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-goal-turn", type=max_goal_turn_arg, default=None,
                   help="rad: the goal-turn bound the controller runs with (default: the checkpoint's)")
    p.add_argument("--out", default="runs/cot-search", help="output folder (default runs/cot-search)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    for name in ("generations", "episodes", "check_episodes"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.popsize is not None and args.popsize < 2:
        p.error(f"--popsize must be >= 2, got {args.popsize}")
    for name in ("sigma", "walk_seconds", "speed_tol"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            p.error(f"--{name.replace('_', '-')} must be a finite number > 0, got {v}")

    from latent_controller.evaluation.cmaes import default_popsize
    from latent_controller.evaluation.cot_search import SETTLE_S, plot_search, search, search_space
    from latent_controller.evaluation.report import json_safe
    from latent_controller.evaluation.runner import make_env
    from latent_controller.threads import limit_threads

    limit_threads(1)  # the controller's numpy fast path; results do not depend on the core count
    ctrl, label = load_controller(args.character, args.checkpoint)
    ctrl.set_max_goal_turn(args.max_goal_turn)
    env = make_env(ctrl.character)
    try:
        ctrl.check_env(env)
        u = env.unwrapped
        try:
            space = search_space(u, args.joints, args.span, energy=not args.no_energy)
        except ValueError as e:
            p.error(f"--joints / --span: {e}")
        lo_v, hi_v = u.goal_ranges["speed"]
        for v in args.speeds:
            if not (math.isfinite(v) and lo_v < v <= hi_v):
                p.error(f"--speeds: {v} is outside the character's speed goals ({lo_v:g}, {hi_v:g}] m/s")
        out = Path(args.out)
        try:  # a bad --out fails now, not after the searches
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            p.error(f"--out: {e}")
        from tqdm import tqdm

        lam = args.popsize or default_popsize(len(space.names))
        record: dict[str, Any] = {"controller": label, "max_goal_turn": ctrl.max_goal_turn,
                                  "latent_noise": ctrl.latent_noise, "settle_s": SETTLE_S, "searches": []}
        results = record["searches"]
        for v in args.speeds:
            bar = tqdm(total=args.generations * lam, disable=args.no_progress, desc=f"CoT search at {v:g} m/s",
                       unit="candidate")
            res = search(env, ctrl.act, v, space, generations=args.generations, popsize=lam, sigma0=args.sigma,
                         episodes=args.episodes, check_episodes=args.check_episodes, seed=args.seed,
                         walk_s=args.walk_seconds, window_s=args.walk_seconds / 2, speed_tol=args.speed_tol, progress=bar)
            bar.close()
            results.append(res)
            # rewritten after each speed: a search cut off later keeps the ones done
            (out / "cot_search.json").write_text(json.dumps(json_safe(record), indent=1, allow_nan=False))
            best, held = res["best"], res["held_out"]
            print(f"{v:g} m/s ({args.generations} generations of {res['popsize']}, {args.episodes} walks each):")
            print(_line("rest pose, search seeds", res["rest_search"], args.episodes))
            goal = ", ".join(f"{n} {x:.2f}" for n, x in zip(res["names"], best["values"]))
            print(_line(f"best (generation {best['generation']})", best, args.episodes) + f"\n    goal: {goal}")
            print(_line("rest pose, held-out seeds", held["rest"], args.check_episodes))
            print(_line("best, held-out seeds", held["best"], args.check_episodes))
    finally:
        env.close()
    print(f"wrote {out / 'cot_search.json'} and {plot_search(results, out / 'cot_search.png')}")
    return results


if __name__ == "__main__":
    main()
