"""The posture that minimises cost of transport (issue 18, an open question of the paper): a CMA-ES
search over the target pose (hip / knee / ankle flexion, the same angle on both sides) and the
energy goal at a fixed speed, the controller fixed, for the lowest *measured* net cost of transport.

A candidate goal is scored by walking it in MuJoCo: ``settle_s`` standing from reset, then the
speed along the initial heading with the candidate's pose and energy goals for ``walk_s``; the net
cost of transport (J/kg/m, basal removed, per metre of path) and the speed along the heading are
read over the last ``window_s``. Every candidate walks the same reset seeds (common random
numbers). A candidate that falls in any episode, or whose mean speed along the heading misses the
goal by more than ``speed_tol``, ranks behind every one that does not: its value is ``PENALTY`` +
``FALL_COST`` per fall + its speed miss (m/s), so the search is still led back towards walks that
hold. CMA-ES runs in the unit box of the bounds; a point outside is walked clipped and told with
``BOUND_COST`` x its squared distance to the box added (Hansen's boundary penalty), so the mean is
pulled back in. The winner and the rest pose (energy goal at the bottom of its range) are then
walked again on held-out seeds, so the reported gain is not the search's own selection noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from latent_controller.evaluation.cmaes import CMAES
from latent_controller.evaluation.measures import settled_walk
from latent_controller.evaluation.plots import pyplot
from latent_controller.evaluation.runner import Policy, Runner, wrap_angle

PENALTY = 1000.0  # added to the value of a candidate that fell or missed the speed
FALL_COST = 10.0  # per episode that fell, on top of PENALTY
BOUND_COST = 10.0  # J/kg/m per squared unit-box distance of a point CMA-ES proposed outside the bounds
SEARCH_JOINTS = ("hip_flex", "knee", "ankle", "intertarsal")  # sagittal leg joints; those a character has
HELD_OUT_SEED_OFFSET = 100_000
SETTLE_S = 1.0  # standing from reset before the walk is asked


@dataclass(frozen=True)
class SearchSpace:
    """The searched goal values: one angle per joint group (``groups[i]``: the joints set to it,
    e.g. ``("hip_flex_r", "hip_flex_l")``) and, with ``energy``, the energy goal last. ``low`` /
    ``high`` bound each variable; the search runs in the unit box and :meth:`goal` maps back."""

    names: tuple[str, ...]
    groups: tuple[tuple[str, ...], ...]
    low: np.ndarray
    high: np.ndarray
    rest: np.ndarray  # the rest pose's value of each variable (energy: the bottom of its range)
    energy: bool
    energy_floor: float = 0.0  # the bottom of the energy goal's range (the goal when energy is not searched)

    def to_unit(self, values: np.ndarray) -> np.ndarray:
        """Unit-box coordinates of a point given in the variables' units."""
        return (np.asarray(values, float) - self.low) / (self.high - self.low)

    def values(self, unit: np.ndarray) -> np.ndarray:
        """Variables of a unit-box point, clipped into their bounds."""
        return self.low + np.clip(np.asarray(unit, float), 0.0, 1.0) * (self.high - self.low)

    def goal(self, values: np.ndarray) -> dict[str, Any]:
        """The goal keys (``pose`` as joint -> angle, ``energy``) of a point given in the variables' units;
        without a searched energy, the energy goal stays at ``energy_floor``."""
        values = np.asarray(values, float)
        pose = {j: float(v) for group, v in zip(self.groups, values) for j in group}
        return {"pose": pose, "energy": float(values[-1]) if self.energy else self.energy_floor}


def search_space(env_u: Any, joints: Sequence[str] | None = None, span: float = 0.5, energy: bool = True) -> SearchSpace:
    """The space over ``joints`` (names without side suffix; default: those of ``SEARCH_JOINTS`` the
    character has) within ``span`` rad of the rest pose and the joint's goal range, and the energy
    goal's range. An unknown joint raises ``ValueError`` naming it and the known ones."""
    pose_ranges = env_u.goal_ranges["pose"]
    known = list(pose_ranges)
    index = {n: i for i, n in enumerate(known)}
    rest_pose = np.asarray(env_u.rest_pose, float)
    if isinstance(span, bool) or not (isinstance(span, (int, float)) and math.isfinite(span) and span > 0):
        raise ValueError(f"span must be a finite number of radians > 0, got {span!r}")
    if isinstance(joints, str):
        raise ValueError(f"joints must be a list of joint names, got the string {joints!r}")

    def group(name: str) -> tuple[str, ...]:
        sides = tuple(n for n in (f"{name}_r", f"{name}_l") if n in index)
        return sides or ((name,) if name in index else ())

    if joints is None:
        joints = [j for j in SEARCH_JOINTS if group(j)]
    names, groups, low, high, rest = [], [], [], [], []
    taken: set[str] = set()
    for j in joints:
        g = group(j)
        if not g:
            raise ValueError(f"joint '{j}' is not a pose-goal joint of this character (known: {', '.join(known)}; "
                             f"a name without _r/_l sets both sides)")
        if taken & set(g):
            raise ValueError(f"joint '{j}' sets {', '.join(sorted(taken & set(g)))} a second time")
        taken |= set(g)
        r = float(np.mean([rest_pose[index[n]] for n in g]))
        lo = max(max(pose_ranges[n][0] for n in g), r - span)
        hi = min(min(pose_ranges[n][1] for n in g), r + span)
        if not lo < hi:
            raise ValueError(f"joint '{j}': the searched bound [{lo:.3f}, {hi:.3f}] rad is empty (rest {r:.3f} rad, "
                             f"span {span:g}, goal range of {g[0]} {pose_ranges[g[0]]})")
        names.append(j)
        groups.append(g)
        low.append(lo)
        high.append(hi)
        rest.append(min(max(r, lo), hi))
    if energy:
        lo, hi = (float(x) for x in env_u.goal_ranges["energy"])
        names.append("energy")
        low.append(lo)
        high.append(hi)
        rest.append(lo)
    if not names:
        raise ValueError("nothing to search: give joints or keep the energy goal")
    floor = float(env_u.goal_ranges["energy"][0])
    return SearchSpace(tuple(names), tuple(groups), np.array(low), np.array(high), np.array(rest), bool(energy), floor)


def walk_episode(r: Runner, seed: int, speed: float, goal: dict[str, Any], settle_s: float, walk_s: float,
                 window_s: float) -> dict[str, Any]:
    """One walk with ``goal`` (pose / energy keys) at ``speed``: fell, speed along the heading and net
    cost of transport over the last ``window_s``."""
    walk = settled_walk(r, seed, settle_s, walk_s, window_s, speed=float(speed), **goal)
    ok, ws, rates, (_, net) = walk["ok"], walk["ws"], walk["rates"], walk["cot"]
    along = ws["speed_disp"] * math.cos(float(wrap_angle(ws["travel_dir"] - r.yaw0)))  # veering off is no speed
    return {"seed": int(seed), "fell": not ok, "speed": along, "net_cot": net,
            "rate_wkg": float(np.mean(rates)) if rates.size else math.nan}


def _mean(xs: Sequence[float]) -> float:
    finite = [x for x in xs if math.isfinite(x)]
    return float(np.mean(finite)) if finite else math.nan


def score(episodes: Sequence[dict[str, Any]], speed: float, speed_tol: float) -> dict[str, Any]:
    """A candidate's value from its episodes: the mean net cost of transport when none fell and the
    mean speed along the heading is within ``speed_tol`` of ``speed``; else ``PENALTY`` + ``FALL_COST``
    per fall (or walk without a cost) + the speed miss in m/s (``speed`` when every walk fell)."""
    falls = sum(1 for e in episodes if e["fell"])
    bad = sum(1 for e in episodes if e["fell"] or not math.isfinite(e["net_cot"]))
    mean_speed = _mean([e["speed"] for e in episodes if not e["fell"]])
    miss = abs(mean_speed - speed) if math.isfinite(mean_speed) else float(speed)
    valid = bad == 0 and miss <= speed_tol
    value = _mean([e["net_cot"] for e in episodes]) if valid else PENALTY + FALL_COST * bad + miss
    return {"value": value, "valid": valid, "falls": falls, "speed": mean_speed,
            "net_cot": _mean([e["net_cot"] for e in episodes if not e["fell"]])}


def search(env: Any, policy: Policy, speed: float, space: SearchSpace, generations: int = 8,
           popsize: int | None = None, sigma0: float = 0.3, episodes: int = 2, check_episodes: int = 4,
           seed: int = 0, settle_s: float = SETTLE_S, walk_s: float = 8.0, window_s: float = 4.0,
           speed_tol: float = 0.2, progress: Any = None) -> dict[str, Any]:
    """CMA-ES from the rest pose for the goal with the lowest measured net cost of transport at
    ``speed``; returns the history, the best goal and the held-out comparison with the rest pose."""
    for key, v in (("generations", generations), ("episodes", episodes), ("check_episodes", check_episodes)):
        if isinstance(v, bool) or not (isinstance(v, int) and v >= 1):
            raise ValueError(f"{key} must be an integer >= 1, got {v!r}")
    for key, v in (("sigma0", sigma0), ("walk_s", walk_s), ("window_s", window_s), ("speed_tol", speed_tol)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{key} must be a finite number > 0, got {v!r}")
    if not (math.isfinite(settle_s) and settle_s >= 0):
        raise ValueError(f"settle_s must be a finite number >= 0, got {settle_s!r}")
    if window_s >= walk_s:
        raise ValueError(f"window_s {window_s:g} must be shorter than walk_s {walk_s:g} (the start of the walk is left out)")
    r = Runner(env, policy)
    seeds = [seed + i for i in range(episodes)]

    def evaluate(values: np.ndarray, which: Sequence[int]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        eps = [walk_episode(r, s, speed, space.goal(values), settle_s, walk_s, window_s) for s in which]
        return score(eps, speed, speed_tol), eps

    es = CMAES(space.to_unit(space.rest), sigma0, popsize=popsize, seed=seed)
    rest_score, _ = evaluate(space.rest, seeds)
    history, best = [], {"value": math.inf}
    for g in range(generations):
        units = es.ask()
        cands, told = [], []
        for u in units:
            values = space.values(u)
            s, _ = evaluate(values, seeds)
            cands.append({"values": values.tolist(), **s})
            told.append(s["value"] + BOUND_COST * float(np.sum((u - np.clip(u, 0.0, 1.0)) ** 2)))
            if s["value"] < best["value"]:
                best = {"values": values.tolist(), "generation": g, **s}
            if progress is not None:
                progress.update(1)
        es.tell(units, told)
        valid = [c["value"] for c in cands if c["valid"]]
        history.append({"generation": g, "best": min(c["value"] for c in cands), "valid": len(valid),
                        "median_valid": float(np.median(valid)) if valid else math.nan, "sigma": es.sigma,
                        "candidates": cands})
    held = [seed + HELD_OUT_SEED_OFFSET + i for i in range(check_episodes)]
    best_check, best_eps = evaluate(np.array(best["values"]), held)
    rest_check, rest_eps = evaluate(space.rest, held)
    return {"speed": float(speed), "names": list(space.names), "groups": [list(g) for g in space.groups],
            "low": space.low.tolist(), "high": space.high.tolist(), "rest": space.rest.tolist(),
            "search_seeds": seeds, "held_out_seeds": held, "settle_s": settle_s, "walk_s": walk_s,
            "window_s": window_s, "speed_tol": speed_tol, "popsize": es.lam, "sigma0": sigma0,
            "rest_search": rest_score, "best": best, "history": history,
            "held_out": {"best": {**best_check, "episodes": best_eps}, "rest": {**rest_check, "episodes": rest_eps}}}


def plot_search(results: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """PNG: per speed, the best and median valid net cost of transport per generation against the
    rest pose's, and the best goal's variables against the rest pose's (as a share of each bound)."""
    plt = pyplot()

    if not results:
        raise ValueError("plot_search needs at least one search result")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(results), 2, figsize=(11, 3.6 * len(results)), squeeze=False)
    for (a0, a1), res in zip(axes, results):
        gens = [h["generation"] for h in res["history"]]
        best = [h["best"] if h["best"] < PENALTY else np.nan for h in res["history"]]
        a0.plot(gens, np.fmin.accumulate(np.array(best, float)), "o-", label="best so far")  # fmin skips NaN
        a0.plot(gens, [h["median_valid"] for h in res["history"]], "s--", label="median of valid candidates")
        if res["rest_search"]["valid"]:
            a0.axhline(res["rest_search"]["value"], color="k", lw=1, label="rest pose, lowest energy goal")
        a0.set(xlabel="generation", ylabel="net cost of transport (J/kg/m)", title=f"{res['speed']:g} m/s: search seeds")
        a0.grid(alpha=0.3)
        a0.legend(fontsize=8)
        lo, hi = np.array(res["low"]), np.array(res["high"])
        x = np.arange(len(res["names"]))
        span = np.where(hi > lo, hi - lo, 1.0)
        a1.bar(x - 0.2, (np.array(res["rest"]) - lo) / span, 0.4, label="rest pose")
        if res["best"].get("values"):
            a1.bar(x + 0.2, (np.array(res["best"]["values"]) - lo) / span, 0.4, label="best found")
        a1.set_xticks(x, [f"{n}\n[{l:.2f}, {h:.2f}]" for n, l, h in zip(res["names"], lo, hi)], fontsize=8)
        a1.set(ylabel="share of the searched bound", ylim=(0, 1), title="goal values (rad; energy W/kg)")
        a1.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
