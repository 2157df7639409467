"""The balance and walking milestones, measured in MuJoCo from reset.

    python -m latent_controller.milestones --checkpoint runs/humanoid/best.pt [--episodes 10] [--json out.json]
    python -m latent_controller.milestones --character chimanoid       # the shipped controller

* **stand**: speed 0 for ``--seconds`` (10 s) in ``--episodes`` episodes (M1: >= 9/10 stand the full time);
* **walk** at 0.5, 1.0 and 1.5 m/s (the ostrich: 0.7, 1.4 and 2.0) straight ahead for 10 s (M2: >= 9/10 with no fall and a speed
  error <= 0.2 m/s after a 2 s settle);
* **any** direction at the same speeds: each episode's travel direction (and facing) is drawn
  uniformly from [-pi, pi) by its seed, and the error is that of the velocity *along* it, so a
  character that walks the wrong way fails (M2: >= 9/10 each);
* **switch**: stand for 3 s, then 1.2 m/s for 7 s; **stop**: 1.2 m/s for 5 s, then stand for 5 s
  (M2: >= 9/10 survive each);
* **energy**: walk 1.3 m/s straight ahead for 10 s at the lowest and at the highest energy goal of
  the env's range (``--energy-goals LO HI``: of another band inside it, e.g. the one a run was
  trained on), the same seed for both; a pair counts when both walks stay up within 0.2 m/s.
  Its net cost of transport (J/kg/m, basal removed) is measured over the steps after the settle.
  (Energy: >= 9/10 pairs count and in >= 9/10 the walk at the lowest goal costs less per metre;
  the mean costs are reported beside it.)

``--tasks walk_1.5,any_1.5`` measures only the tasks named (the same seeds and rule, so a row is
the full run's row); M1 / M2 / Energy are then reported only if all of their tasks are among them.

Episodes use seeds ``--seed + i``, the default reset noise and a fixed initial heading. The
controller runs its own run-time latent (``latent_noise``: the one it was trained with) unless
``--latent-noise`` picks the mean (0) or another std, and with the goal-turn bound it was shipped
with (``max_goal_turn``) unless ``--max-goal-turn`` sets another (0: goals shown as they are). Per task the mean measured speed is reported
beside the error (a controller that stands still has an error equal to the goal speed).
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any, Sequence

import gymnasium as gym
import numpy as np

import freemusco_envs  # noqa: F401
from freemusco_envs.config import load_env_config
from freemusco_envs.registration import make_character_env
from latent_controller import load_controller
from latent_controller.controller import LatentController, max_goal_turn_arg
from latent_controller.file_checks import cli_main
from latent_controller.probe import run_episode

WALK_SPEEDS = (0.5, 1.0, 1.5)
# the walking issue's M3 asks the ostrich (a runner, legs ~1.3x the humanoid's) for faster walks
WALK_SPEEDS_BY_CHARACTER = {"ostrich": (0.7, 1.4, 2.0)}
SWITCH_AT_S, SWITCH_SPEED = 3.0, 1.2
STOP_AT_S = 5.0
PASS_SHARE = 0.9  # M1 and M2: >= 9 of 10 episodes
MAX_SPEED_ERROR = 0.2
ENERGY_TASK, ENERGY_SPEED = "energy", 1.3


def episode_direction(seed: int) -> float:
    """The travel direction of an ``any`` episode (rad, world frame), drawn by its seed."""
    return float(np.random.default_rng([seed, 7]).uniform(-math.pi, math.pi))


STAND = {"speed": 0.0, "direction": 0.0, "facing": 0.0}
Task = tuple[float, float, "tuple[float, dict[str, float]] | None", bool]


def walk_speeds(character: str) -> tuple[float, ...]:
    """The walk / any-direction speeds (m/s) a character's M2 asks for."""
    from freemusco_envs.characters.morphology import base_character

    return WALK_SPEEDS_BY_CHARACTER.get(base_character(character), WALK_SPEEDS)


def tasks_for(character: str) -> dict[str, Task]:
    """name -> (start speed, judged speed, switch (seconds, goal) or None, any direction); the
    judged speed is the goal in force at the end."""
    speeds = walk_speeds(character)
    return {
        "stand": (0.0, 0.0, None, False),
        **{f"walk_{v}": (v, v, None, False) for v in speeds},
        **{f"any_{v}": (v, v, None, True) for v in speeds},
        "switch": (0.0, SWITCH_SPEED, (SWITCH_AT_S, {**STAND, "speed": SWITCH_SPEED}), False),
        "stop": (SWITCH_SPEED, 0.0, (STOP_AT_S, STAND), False),
    }


TASKS = tasks_for("humanoid")


def m2_counts(tasks: Sequence[str]) -> dict[str, str]:
    """M2's tasks among ``tasks`` -> the count it judges: walks by ``passed`` (up and within the speed
    error), switch and stop by ``full`` (up the whole episode)."""
    return {t: "full" if t in ("switch", "stop") else "passed" for t in tasks if t != "stand" and t != ENERGY_TASK}


def m2_episodes(result: dict) -> tuple[int, int]:
    """(episodes M2 counts as passed, episodes it judged) in a :func:`measure` result."""
    m2 = m2_counts([t for t in result if isinstance(result[t], dict)])
    return sum(int(result[t][k]) for t, k in m2.items()), int(result["episodes"]) * len(m2)


def check_tasks(tasks: Sequence[str] | None, character: str = "humanoid") -> list[str]:
    """The task names to measure, in :func:`tasks_for` order (None: all); an unknown name is a
    ``ValueError`` naming it and the character's valid ones."""
    valid = [*tasks_for(character), ENERGY_TASK]
    if tasks is None:
        return list(valid)
    unknown = [t for t in tasks if t not in valid]
    if unknown or not tasks:
        raise ValueError(f"unknown task {', '.join(map(repr, unknown)) or '(none given)'} for the {character}; "
                         f"its tasks are: {', '.join(valid)}")
    return [t for t in valid if t in tasks]


def measure(ctrl: LatentController, episodes: int = 10, seconds: float = 10.0, seed: int = 20_000,
            tasks: Sequence[str] | None = None, energy_goals: tuple[float, float] | None = None) -> dict[str, Any]:
    """The milestone measures for one controller (see the module docstring): every task, or the
    ``tasks`` named; M1 / M2 / Energy are None unless all of their tasks were measured.
    ``energy_goals``: the energy row's (lowest, highest) goal in W/kg (None: the env's range)."""
    all_tasks = tasks_for(ctrl.character)
    names = check_tasks(tasks, ctrl.character)
    goals = check_energy_goals(energy_goals, load_env_config(ctrl.character)["goal_ranges"]["energy"])
    env = make_character_env(ctrl.character, random_initial_heading=False)
    ctrl.check_env(env)
    steps = int(round(seconds / env.unwrapped.dt))
    out: dict[str, Any] = {"episodes": episodes, "seconds": seconds, "seed": seed, "latent_noise": float(getattr(ctrl, "latent_noise", 0.0)),
                           "max_goal_turn": float(getattr(ctrl, "max_goal_turn", 0.0))}
    try:
        for name in names:
            if name == ENERGY_TASK:
                out[name] = _energy_row(env, ctrl, episodes, seed, steps, goals)
                continue
            start_speed, speed, switch_s, anywhere = all_tasks[name]
            switch = None if switch_s is None else (int(round(switch_s[0] / env.unwrapped.dt)), switch_s[1])
            dirs = [episode_direction(seed + i) if anywhere else 0.0 for i in range(episodes)]
            eps = [run_episode(env, ctrl, {"speed": start_speed, "direction": d, "facing": d}, seed + i, steps,
                               switch=switch) for i, d in enumerate(dirs)]
            ups = [e.time_up for e in eps]
            full = [e.full for e in eps]
            # an error counts only for an episode that stayed up; any direction: the velocity along the goal's
            errs = [(e.along_error if anywhere else e.speed_error) if e.full else math.nan for e in eps]
            measured = [e.speed if e.full else math.nan for e in eps]
            ok = [f and not math.isnan(x) and x <= MAX_SPEED_ERROR for f, x in zip(full, errs)]
            out[name] = {"time_up_mean": float(np.mean(ups)), "time_up_min": float(np.min(ups)), "full": int(sum(full)),
                         "speed_error_mean": _nanmean(errs), "speed_mean": _nanmean(measured),
                         "passed": int(sum(ok)) if speed > 0 else int(sum(full))}
            if anywhere:
                out[name]["directions"] = dirs
    finally:
        env.close()
    need = math.ceil(PASS_SHARE * episodes)
    # M1: the stand; M2: every other task, walks by their speed error, switch and stop by surviving
    out["M1"] = out["stand"]["full"] >= need if "stand" in out else None
    m2 = m2_counts(all_tasks)
    out["M2"] = all(out[t][k] >= need for t, k in m2.items()) if all(t in out for t in m2) else None
    e = out.get(ENERGY_TASK)
    out["Energy"] = None if e is None else bool(e["pairs"] >= need and e["cheaper_at_low"] >= need)
    return out


def check_energy_goals(goals: Sequence[float] | None, valid: Sequence[float]) -> tuple[float, float]:
    """The energy row's (lowest, highest) goal: ``goals`` if given, else the env's range ``valid``; a
    pair that is not ordered or leaves the env's range is a ``ValueError`` naming it."""
    vlo, vhi = (float(x) for x in valid)
    if goals is None:
        return vlo, vhi
    lo, hi = (float(x) for x in goals)
    if not (vlo <= lo < hi <= vhi):
        raise ValueError(f"energy goals {lo:g} {hi:g}: need lowest < highest, both within the env's range "
                         f"[{vlo:g}, {vhi:g}] W/kg")
    return lo, hi


def _energy_row(env: gym.Env, ctrl: LatentController, episodes: int, seed: int, steps: int,
                goals: tuple[float, float]) -> dict[str, Any]:
    """The energy task: per seed, a walk at the lowest and one at the highest energy goal."""
    lo, hi = goals
    row: dict[str, Any] = {"speed": ENERGY_SPEED, "energy_goals": [lo, hi]}
    cots: dict[str, list[float]] = {}
    for label, energy in (("low", lo), ("high", hi)):
        eps = [run_episode(env, ctrl, {**STAND, "speed": ENERGY_SPEED, "energy": energy}, seed + i, steps)
               for i in range(episodes)]
        walked = [e.full and e.speed_error <= MAX_SPEED_ERROR and not math.isnan(e.net_cot) for e in eps]
        cots[label] = [e.net_cot if w else math.nan for e, w in zip(eps, walked)]
        row[label] = {"time_up_mean": float(np.mean([e.time_up for e in eps])), "walked": int(sum(walked)),
                      "speed_mean": _nanmean([e.speed if e.full else math.nan for e in eps]),
                      "energy_rate_mean": _nanmean([e.energy_rate if e.full else math.nan for e in eps]),
                      "net_cot": [None if math.isnan(c) else c for c in cots[label]]}
    pairs = [(a, b) for a, b in zip(cots["low"], cots["high"]) if not (math.isnan(a) or math.isnan(b))]
    row["pairs"] = len(pairs)
    row["cheaper_at_low"] = int(sum(a < b for a, b in pairs))
    row["net_cot_low_mean"] = float(np.mean([a for a, _ in pairs])) if pairs else None
    row["net_cot_high_mean"] = float(np.mean([b for _, b in pairs])) if pairs else None
    return row


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def _nanmean(xs: list[float]) -> float | None:
    finite = [x for x in xs if not math.isnan(x)]
    return float(np.mean(finite)) if finite else None


@cli_main
def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(prog="python -m latent_controller.milestones", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="a controller or training checkpoint (best.pt, latest.pt, ...)")
    src.add_argument("--character", help="measure the shipped controller of this character")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=20_000)
    p.add_argument("--latent-noise", type=float, default=None,
                   help="run-time latent: 0 = the mean latent, > 0 = sampled with this std, seeded per episode "
                        "(default: the checkpoint's latent_noise, i.e. the latent it was trained with)")
    p.add_argument("--max-goal-turn", type=max_goal_turn_arg, default=None,
                   help="rad: bound the goal turn the encoder is shown (0 = goals as they are; default: the checkpoint's)")
    p.add_argument("--tasks", default=None, metavar="NAME[,NAME...]",
                   help="measure only these tasks (M1 / M2 / Energy are reported only when all of theirs are): stand, walk_V, "
                        "any_V, switch, stop, energy; V = 0.5, 1.0, 1.5 (ostrich: 0.7, 1.4, 2.0)")
    p.add_argument("--energy-goals", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                   help="W/kg: the energy row's lowest and highest goal (default: the env's range, 0 and 30)")
    p.add_argument("--json", default=None, help="also write the results here")
    args = p.parse_args(argv)
    asked = None if args.tasks is None else [t.strip() for t in args.tasks.split(",") if t.strip()]
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.latent_noise is not None and not (math.isfinite(args.latent_noise) and args.latent_noise >= 0):
        p.error(f"--latent-noise must be a finite number >= 0, got {args.latent_noise}")
    from latent_controller.threads import limit_threads

    # one thread, as evaluate and play run: the controller's numpy fast path, and rows that do not
    # depend on the machine's core count (a 2-thread run of the same seeds differs by rounding)
    limit_threads(1)
    ctrl, _ = load_controller(args.character, args.checkpoint)
    try:
        tasks = check_tasks(asked, ctrl.character)
    except ValueError as e:
        p.error(f"--tasks: {e}")
    ctrl.set_latent_noise(args.latent_noise)
    ctrl.set_max_goal_turn(args.max_goal_turn)
    try:
        check_energy_goals(args.energy_goals, load_env_config(ctrl.character)["goal_ranges"]["energy"])
    except ValueError as e:
        p.error(f"--energy-goals: {e}")
    res = measure(ctrl, args.episodes, args.seconds, args.seed, tasks, args.energy_goals)
    print(f"latent: {'mean' if ctrl.latent_noise == 0 else f'sampled, std {ctrl.latent_noise:g}'}; goal turn shown: "
          f"{f'at most {ctrl.max_goal_turn:g} rad' if 0 < ctrl.max_goal_turn < math.pi else 'as asked'}")
    for name in tasks:
        r = res[name]
        if name == ENERGY_TASK:
            for label in ("low", "high"):
                c = r[label]
                print(f"energy {label:4s} goal {r['energy_goals'][label == 'high']:g} W/kg: up {c['time_up_mean']:5.2f} s  "
                      f"walked {c['walked']}/{args.episodes}  rate {_fmt(c['energy_rate_mean'])} W/kg")
            print(f"energy   net cost of transport at {ENERGY_SPEED:g} m/s, lowest / highest goal: {_fmt(r['net_cot_low_mean'])} / "
                  f"{_fmt(r['net_cot_high_mean'])} J/kg/m over {r['pairs']} pairs (cheaper at the lowest in "
                  f"{r['cheaper_at_low']})")
            continue
        err, speed = r["speed_error_mean"], r["speed_mean"]
        print(f"{name:8s} up {r['time_up_mean']:5.2f} s  full {r['full']}/{args.episodes}  "
              f"speed {_fmt(speed)} m/s  err {_fmt(err)} m/s  "
              f"passed {r['passed']}/{args.episodes}")
    verdict = {True: "pass", False: "fail", None: "not measured (--tasks)"}
    speeds = "/".join(f"{v:g}" for v in walk_speeds(ctrl.character))
    print(f"M1 (stand >= 9/10): {verdict[res['M1']]};  M2 (walk and any direction at {speeds} "
          f">= 9/10 with error <= {MAX_SPEED_ERROR}, switch and stop >= 9/10): {verdict[res['M2']]};  "
          f"Energy (>= 9/10 pairs walk and are cheaper per metre at the lowest goal): {verdict[res['Energy']]}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)
    return res


if __name__ == "__main__":
    main()
