"""The command line ``python -m latent_controller.evaluate`` (:func:`main`): load a checkpoint or the
character's pretrained controller, evaluate it (:func:`~latent_controller.evaluation.suite.evaluate`)
and print the targets table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from latent_controller import load_controller
from latent_controller.controller import max_goal_turn_arg
from latent_controller.evaluation.config import SECTIONS
from latent_controller.evaluation.report import markdown_report
from latent_controller.evaluation.runner import make_env
from latent_controller.evaluation.suite import evaluate
from latent_controller.file_checks import cli_main


@cli_main
def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m latent_controller.evaluate",
        description="Evaluate a FreeMusco controller in the real simulator: speed tracking, direction and "
                    "turning, robustness to goal switches, energy and gait, runtime target posture, latent space, "
                    "throughput.",
    )
    p.add_argument("--character", required=True, help="character name (humanoid, chimanoid, ostrich, ...)")
    p.add_argument("--checkpoint", default=None, help="LatentController checkpoint (.pt); default: the pretrained one")
    p.add_argument("--out", required=True, help="output folder for metrics.json, metrics.md and plots")
    p.add_argument("--video", action="store_true", help="also record demo.mp4, demo.gif and demo.png")
    p.add_argument("--quick", action="store_true", help="fewer and shorter conditions (smoke run)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS), help="run only these sections")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--max-goal-turn", type=max_goal_turn_arg, default=None,
                   help="rad: the goal-turn bound the controller runs with (default: the one it was shipped with; "
                        "0: goals shown as they are), as in latent_controller.milestones")
    p.add_argument("--postures", default=None,
                   help="postures YAML for the posture section (default configs/evaluation/postures.yaml)")
    args = p.parse_args(argv)

    import torch

    from latent_controller.threads import limit_threads

    limit_threads(1)  # torch and numpy's BLAS: one thread (enables the controller's numpy fast path)
    torch.manual_seed(args.seed)
    try:
        ctrl, ckpt = load_controller(args.character, args.checkpoint)
    except FileNotFoundError as e:
        print(f"error: cannot load a controller for '{args.character}': {e}", file=sys.stderr)
        return 2
    ctrl.set_max_goal_turn(args.max_goal_turn)  # None: the one it was shipped with
    env = make_env(args.character)
    if hasattr(ctrl, "check_env"):
        ctrl.check_env(env)
    m = evaluate(
        args.character, ctrl.act, args.out, env=env, decode=getattr(ctrl, "decode", None),
        state_dim=getattr(ctrl, "state_dim", None), latent_dim=getattr(ctrl, "latent_dim", None),
        checkpoint=ckpt, seed=args.seed, video=args.video, quick=args.quick, sections=args.sections,
        progress=not args.no_progress, max_goal_turn=ctrl.max_goal_turn,
        postures_file=args.postures,
    )
    env.close()
    print(markdown_report(m).split("\n## Speed")[0])
    print(f"wrote {Path(args.out) / 'metrics.json'}")
    return 0
