"""The milestones of every snapshot of one or more training runs, and the best of them.

    python -m latent_controller.snapshot_sweep runs/h52-s0 runs/h52-s1 --max-goal-turn 1.0
    python -m latent_controller.snapshot_sweep runs/h52-s0 --table-only       # what is measured so far

A run with ``logging.snapshot_every_minutes`` > 0 keeps ``OUT/snapshots/controller-ITER.pt``; its
milestones (``python -m latent_controller.milestones``) are what a shipping candidate is chosen by,
since a run's objective and probes do not follow them (training log §25d). Each snapshot's result
goes beside it as ``controller-ITER-ms.json`` and is reused while its settings (episodes, seconds,
seed, latent noise, goal-turn bound) are the ones asked; a snapshot measured with other settings is
measured again. The table gives, per snapshot, M1's stands, M2's episodes passed (of
``--episodes`` x its 8 tasks), the energy row's pairs and how many are cheaper at the lowest goal,
and the verdicts; the best is the one passing the most of M1 / M2 / Energy, then the most M2
episodes, then the most pairs cheaper.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path
from typing import Any, Sequence

from latent_controller.controller import max_goal_turn_arg
from latent_controller.file_checks import cli_main

SNAPSHOT = re.compile(r"^controller-(\d+)\.pt$")
SETTINGS = ("episodes", "seconds", "seed", "latent_noise", "max_goal_turn")


def snapshots(run: str | Path) -> list[tuple[int, Path]]:
    """(iteration, path) of the controller snapshots of ``run`` (a run directory or its
    ``snapshots/`` folder), oldest first; a run with none is a ``FileNotFoundError`` naming it."""
    run = Path(run)
    d = run / "snapshots" if (run / "snapshots").is_dir() else run
    found = sorted((int(m.group(1)), p) for p in d.glob("controller-*.pt") if (m := SNAPSHOT.match(p.name)))
    if not found:
        raise FileNotFoundError(f"{run}: no snapshots/controller-ITER.pt (train with --set logging.snapshot_every_minutes=5)")
    return found


def result_path(snapshot: Path) -> Path:
    return snapshot.with_name(snapshot.stem + "-ms.json")


def cached(snapshot: Path, settings: dict[str, float] | None) -> dict[str, Any] | None:
    """The stored milestones of ``snapshot`` if they were measured with ``settings`` (None: any)."""
    p = result_path(snapshot)
    if not p.is_file():
        return None
    try:
        res = json.loads(p.read_text())
    except (OSError, ValueError):
        return None  # a half-written file from a killed sweep: measure again
    if settings is None:
        return res
    same = all(k in res and math.isclose(float(res[k]), float(v), abs_tol=1e-9) for k, v in settings.items())
    return res if same else None


def row(res: dict[str, Any]) -> dict[str, Any]:
    """One snapshot's table row from its milestones result."""
    from latent_controller.milestones import ENERGY_TASK, m2_episodes

    passed, judged = m2_episodes(res)
    e = res.get(ENERGY_TASK) or {}
    verdicts = [res.get(k) for k in ("M1", "M2", "Energy")]
    return {"stand": res["stand"]["full"], "m2_passed": passed, "m2_judged": judged,
            "pairs": e.get("pairs"), "cheaper": e.get("cheaper_at_low"),
            "M1": verdicts[0], "M2": verdicts[1], "Energy": verdicts[2],
            "verdicts_passed": sum(v is True for v in verdicts)}


def rank_key(r: dict[str, Any]) -> tuple[int, int, int]:
    return r["verdicts_passed"], r["m2_passed"], r["cheaper"] or 0


def _mark(v: bool | None) -> str:
    return {True: "pass", False: "fail", None: "-"}[v]


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    lines = ["| run | iteration | M1 stands | M2 episodes | energy pairs (cheaper) | M1 / M2 / Energy |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        energy = "-" if r["pairs"] is None else f"{r['pairs']} ({r['cheaper']})"
        lines.append(f"| {r['run']} | {r['iteration']} | {r['stand']} | {r['m2_passed']} of {r['m2_judged']} | {energy} | "
                     f"{_mark(r['M1'])} / {_mark(r['M2'])} / {_mark(r['Energy'])} |")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m latent_controller.snapshot_sweep", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", metavar="RUN", help="run directories (or their snapshots/ folders)")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=20_000)
    p.add_argument("--latent-noise", type=float, default=None,
                   help="run-time latent std (default: each checkpoint's own)")
    p.add_argument("--max-goal-turn", type=max_goal_turn_arg, default=None,
                   help="rad: the goal-turn bound (default: each checkpoint's own; 0 = goals as they are)")
    p.add_argument("--every", type=int, default=1, metavar="K", help="measure every K-th snapshot of a run (and its last)")
    p.add_argument("--table-only", action="store_true", help="measure nothing: tabulate the results already stored")
    p.add_argument("--json", default=None, help="also write the table's rows here")
    return p


@cli_main
def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    p = build_parser()
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.every < 1:
        p.error(f"--every must be >= 1, got {args.every}")
    if args.seconds <= 0:
        p.error(f"--seconds must be > 0, got {args.seconds}")
    if args.latent_noise is not None and not (math.isfinite(args.latent_noise) and args.latent_noise >= 0):
        p.error(f"--latent-noise must be a finite number >= 0, got {args.latent_noise}")
    try:
        found = {run: snapshots(run) for run in args.runs}
    except FileNotFoundError as e:
        p.error(str(e))
    todo = []
    for run, snaps in found.items():
        picked = snaps[::args.every]
        if snaps[-1] not in picked:
            picked.append(snaps[-1])
        todo += [(run, it, path) for it, path in picked]

    rows = []
    if not args.table_only:
        from tqdm import tqdm

        from latent_controller.controller import LatentController
        from latent_controller.milestones import measure
        from latent_controller.threads import limit_threads

        limit_threads(1)  # as milestones runs: rows that do not depend on the core count
    for run, it, path in (todo if args.table_only else tqdm(todo, desc="snapshots", unit="snapshot")):
        if args.table_only:
            res = cached(path, None)
            if res is None:
                continue
        else:
            ctrl = LatentController.load(path)
            ctrl.set_latent_noise(args.latent_noise)
            ctrl.set_max_goal_turn(args.max_goal_turn)
            settings = {"episodes": args.episodes, "seconds": args.seconds, "seed": args.seed,
                        "latent_noise": ctrl.latent_noise, "max_goal_turn": ctrl.max_goal_turn}
            res = cached(path, settings)
            if res is None:
                res = measure(ctrl, args.episodes, args.seconds, args.seed)
                tmp = result_path(path).with_suffix(".json.tmp")
                tmp.write_text(json.dumps(res, indent=2))
                tmp.replace(result_path(path))
        rows.append({"run": str(run), "iteration": it, **{k: res.get(k) for k in SETTINGS}, **row(res)})
    if not rows:
        print("no snapshot measured yet (run without --table-only)")
        return rows
    print(format_table(rows))
    groups = {tuple(r[k] for k in SETTINGS) for r in rows}
    for g in sorted(groups, key=str):
        print("settings" + (f" ({len(groups)} sets: rows differ)" if len(groups) > 1 else "") + ": "
              + ", ".join(f"{k} {v}" for k, v in zip(SETTINGS, g)))
    best = max(rows, key=rank_key)
    print(f"best: {best['run']} iteration {best['iteration']} ({best['m2_passed']} of {best['m2_judged']} M2 episodes, "
          f"M1 / M2 / Energy {_mark(best['M1'])} / {_mark(best['M2'])} / {_mark(best['Energy'])})")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return rows


if __name__ == "__main__":
    main()
