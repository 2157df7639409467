"""Evaluate a locomotion controller in the real simulator.

Usage::

    python -m latent_controller.evaluate --character humanoid --out runs/eval_humanoid [--checkpoint PATH]
        [--quick] [--video] [--seed 0] [--sections speed direction robustness energy_gait latent throughput]

Without ``--checkpoint`` the character's pretrained controller (``latent_controller.load_pretrained``)
is evaluated. Everything is measured from MuJoCo itself (``env.unwrapped.data`` and the env's
``info``: root positions and velocity, facing, ``info["contacts"]``, ``info["energy"]``), never from
a world model. Output in ``--out``: ``metrics.json``, ``metrics.md`` and PNG plots (plus
``demo.mp4``, ``demo.gif`` and ``demo.png`` with ``--video``).

The measurement functions take any ``policy(obs) -> excitations`` callable and an env, so they also
run without a checkpoint (the tests use a constant-excitation policy); the latent-space test takes
``decode(state_features, z) -> excitations`` and the state/latent sizes. Durations and counts live
in :class:`EvalConfig` (``EvalConfig.quick()`` for a fast smoke run).

Conventions: every condition starts from ``reset`` with a fixed initial heading (the env is made
with ``random_initial_heading=False``; "direction 0" is the root's heading after reset), then a
``settle_s`` stand (speed 0) before the commanded goal. A condition ends early on a fall
(``info["fallen"]``) or an unstable simulation; both count as a fall.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from latent_controller import gait  # noqa: E402

Policy = Callable[[np.ndarray], Any]
Decode = Callable[[np.ndarray, np.ndarray], Any]

# thresholds of the project's targets (see targets())
SPEED_ERROR_MAX = 0.15  # m/s, mean over commanded speeds in [0.5, 3.0]
FALL_RATE_MAX = 0.05
FACING_ERROR_MAX_DEG = 10.0
FLIGHT_PRESENT_MIN = 0.05  # "has a flight phase": >= 5 % of the time with no contact at all
FLIGHT_ABSENT_MAX = 0.01  # "no flight": <= 1 % (tolerates single-sample contact losses)
HANDS_MOST_MIN = 0.5  # chimanoid at the lowest energy: a hand on the ground most of the stride
HANDS_RARE_MAX = 0.2  # chimanoid at the highest energy: rarely
LATENT_UP_MIN = 0.8
THROUGHPUT_MIN = 500.0  # control steps/s, policy in the loop, humanoid and chimanoid
THROUGHPUT_CHARACTERS = ("humanoid", "chimanoid")
SECTIONS = ("speed", "direction", "robustness", "energy_gait", "latent", "throughput")


@dataclass
class EvalConfig:
    """Durations (s), counts and goals of every test condition."""

    speeds: tuple[float, ...] | None = None  # None: default_speeds(character)
    settle_s: float = 2.0  # standing (speed 0) before each commanded goal
    track_s: float = 10.0  # commanded speed held this long after the settle
    track_window_s: float = 5.0  # achieved speed over the last part of track_s
    track_energy: float | None = None  # energy goal while tracking speed (None: env default)
    facing_speed: float = 1.2
    facing_walk_s: float = 5.0  # walking before the facing window
    facing_window_s: float = 3.0
    turn_angles_deg: tuple[float, ...] = (90.0, 180.0)
    turn_tolerance_deg: float = 15.0
    turn_hold_s: float = 0.5  # facing must stay within tolerance this long to count as turned
    turn_timeout_s: float = 8.0
    robust_episodes: int = 20
    robust_episode_s: float = 20.0
    robust_switch_s: tuple[float, float] = (3.0, 5.0)
    robust_speed_max: float | None = None  # None: max(speeds)
    gait_speeds: tuple[float, ...] = (1.3, 2.5)
    energy_levels: tuple[float, float] | None = None  # (low, high) W/kg; None: goal_ranges ends
    gait_s: float = 10.0
    gait_window_s: float = 6.0
    contact_min_steps: int = 1  # chatter filter for stride events (1: none)
    latent_n: int = 20
    latent_hold_s: float = 5.0
    latent_move_speed: float = 0.2
    throughput_steps: int = 1000
    video_s: float = 14.0
    video_size: tuple[int, int] = (640, 480)

    @classmethod
    def quick(cls, **overrides: Any) -> "EvalConfig":
        """Fewer, shorter conditions (a smoke run of a few minutes at most)."""
        base = cls(
            speeds=(1.0, 2.0), settle_s=1.0, track_s=6.0, track_window_s=3.0, facing_walk_s=3.0,
            facing_window_s=2.0, turn_angles_deg=(90.0,), turn_timeout_s=5.0, robust_episodes=4,
            robust_episode_s=8.0, gait_s=6.0, gait_window_s=3.0, latent_n=5, latent_hold_s=3.0,
            throughput_steps=300, video_s=6.0,
        )
        return replace(base, **overrides)


def default_speeds(character: str, speed_max: float = float("inf")) -> tuple[float, ...]:
    """0.5, 1.0, ..., 3.0 m/s, and up to 4.5 for the ostrich, capped at the goal range."""
    top = 4.5 if character == "ostrich" else 3.0
    return tuple(v for v in np.round(np.arange(0.5, top + 1e-9, 0.5), 3).tolist() if v <= speed_max + 1e-9)


# ----------------------------------------------------------------------------- env + rollouts


def make_env(character: str, **kwargs: Any):
    """The registered locomotion env with a fixed initial heading (kwargs go to gymnasium.make)."""
    import gymnasium as gym

    import freemusco_envs  # noqa: F401  (registers the ids)
    from freemusco_envs.registration import env_id

    kwargs.setdefault("random_initial_heading", False)
    return gym.make(env_id(character), **kwargs)


def _to_action(a: Any, n: int) -> np.ndarray:
    if hasattr(a, "detach"):
        a = a.detach().cpu().numpy()
    a = np.asarray(a, dtype=np.float32).reshape(-1)
    if a.size != n:
        raise ValueError(f"policy returned {a.size} values, the env has {n} muscles")
    return a


def wrap_angle(x):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(x, dtype=float) + np.pi) % (2 * np.pi) - np.pi


@dataclass
class Trace:
    """Per-control-step record of one rollout (after each env.step)."""

    dt: float
    names: list[str]
    xy: list = field(default_factory=list)
    speed: list = field(default_factory=list)
    facing: list = field(default_factory=list)
    height: list = field(default_factory=list)
    energy: list = field(default_factory=list)
    contacts: list = field(default_factory=list)
    effector_pos: list = field(default_factory=list)
    goal_dir: list = field(default_factory=list)
    fallen: bool = False
    unstable: bool = False

    def __len__(self) -> int:
        return len(self.speed)

    @property
    def fell(self) -> bool:
        return self.fallen or self.unstable

    def arr(self, key: str) -> np.ndarray:
        a = np.asarray(getattr(self, key), dtype=bool if key == "contacts" else float)
        if a.size == 0:  # keep the per-step shape of an empty record
            tail = {"xy": (2,), "contacts": (len(self.names),), "effector_pos": (len(self.names), 3)}.get(key, ())
            a = a.reshape(0, *tail)
        return a

    def window(self, seconds: float) -> slice:
        n = max(1, int(round(seconds / self.dt)))
        return slice(max(0, len(self) - n), len(self))


class Runner:
    """Steps ``env.unwrapped`` with a policy, applying goals through ``set_goal`` (with the goal
    features of the observation refreshed at once) and recording :class:`Trace` s."""

    def __init__(self, env, policy: Policy):
        from freemusco_envs.observation import goal_features

        self.u = env.unwrapped
        self.policy = policy
        self._goal_features = goal_features
        m = self.u.model
        self.names = list(self.u.effector_names)
        self._geom_ids = np.array([m.geom(n).id for n in self.names], dtype=int)
        self.dt = float(self.u.dt)
        self.obs: np.ndarray | None = None
        self.sim_state: np.ndarray | None = None
        self.yaw0 = 0.0

    def steps(self, seconds: float) -> int:
        return max(1, int(round(seconds / self.dt)))

    def reset(self, seed: int, **goal: Any) -> None:
        self.obs, info = self.u.reset(seed=int(seed), options={"goal": {"speed": 0.0, **goal}})
        self.sim_state = info["sim_state"]
        rot = self.u.data.xmat[1].reshape(3, 3)
        self.yaw0 = float(math.atan2(rot[1, 0], rot[0, 0]))

    def set_goal(self, **goal: Any) -> None:
        self.u.set_goal(**goal)
        sd = self.u.state_dim
        gf = self._goal_features(self.sim_state, self.u.goal_vector, self.u.layout)
        self.obs = np.concatenate([self.obs[:sd], gf]).astype(np.float32)

    def run(self, n_steps: int, trace: Trace | None = None, schedule: dict[int, dict] | None = None,
            policy: Policy | None = None) -> bool:
        """Run ``n_steps`` control steps (``schedule``: step index -> goal set before that step).
        Returns False when the episode ended (fall or instability)."""
        u, pol, nm = self.u, policy or self.policy, self.u.n_muscles
        for k in range(n_steps):
            if schedule and k in schedule:
                self.set_goal(**schedule[k])
            a = _to_action(pol(self.obs), nm)
            self.obs, _, terminated, _, info = u.step(a)
            self.sim_state = info["sim_state"]
            if trace is not None:
                self._record(trace, info)
            if terminated:
                if trace is not None:
                    trace.fallen, trace.unstable = bool(info["fallen"]), bool(info["unstable"])
                return False
        return True

    def _record(self, tr: Trace, info: dict) -> None:
        d = self.u.data
        tr.xy.append(d.qpos[:2].copy())
        tr.speed.append(info["root_speed"])
        tr.facing.append(info["facing"])
        tr.height.append(info["root_height"])
        tr.energy.append(info["energy"])
        c = info["contacts"]
        tr.contacts.append([bool(c[n]) for n in self.names])
        tr.effector_pos.append(d.geom_xpos[self._geom_ids].copy())
        gv = info["goal_vector"]
        tr.goal_dir.append(math.atan2(gv[3], gv[2]))

    def trace(self) -> Trace:
        return Trace(dt=self.dt, names=self.names)


def _window_speeds(tr: Trace, seconds: float) -> dict[str, float]:
    """Displacement-based and mean instantaneous horizontal root speed over the last ``seconds``."""
    if len(tr) < 2:
        return {"speed_disp": float("nan"), "speed_inst": float("nan"), "travel_dir": float("nan"),
                "distance": 0.0, "window_s": 0.0}
    w = tr.window(seconds)
    xy = tr.arr("xy")
    i0 = max(w.start - 1, 0)
    disp = xy[w.stop - 1] - xy[i0]
    t = (w.stop - 1 - i0) * tr.dt
    dist = float(np.linalg.norm(disp))
    return {
        "speed_disp": dist / t if t > 0 else float("nan"),
        "speed_inst": float(np.mean(tr.arr("speed")[w])),
        "travel_dir": float(math.atan2(disp[1], disp[0])),
        "distance": dist,
        "window_s": t,
    }


# ----------------------------------------------------------------------------- measurements


def measure_speed_tracking(env, policy: Policy, speeds: Sequence[float], cfg: EvalConfig, seed: int = 0,
                           energy: float | None = None, progress=None) -> dict:
    """Straight runs at each commanded speed: stand ``settle_s``, then ``track_s`` at the speed
    along the initial heading; achieved speed over the last ``track_window_s``.

    ``achieved`` is displacement / time of the root xy over the window (used for the error);
    ``achieved_inst`` the mean instantaneous root speed. A fall counts as an error equal to the
    commanded speed.
    """
    r = Runner(env, policy)
    rows = []
    for i, v in enumerate(speeds):
        r.reset(seed + i)
        settled = r.run(r.steps(cfg.settle_s))
        goal = {"speed": float(v), "direction": r.yaw0}
        if energy is not None:
            goal["energy"] = float(energy)
        r.set_goal(**goal)
        tr = r.trace()
        ok = settled and r.run(r.steps(cfg.track_s), tr)
        fell = (not ok) or tr.fell
        ws = _window_speeds(tr, cfg.track_window_s)
        err = abs(v - ws["speed_disp"]) if not fell and math.isfinite(ws["speed_disp"]) else float(v)
        rows.append({
            "target": float(v), "achieved": ws["speed_disp"], "achieved_inst": ws["speed_inst"],
            "abs_error": err, "travel_dir_error_deg": math.degrees(abs(float(wrap_angle(ws["travel_dir"] - r.yaw0))))
            if ws["distance"] > 0.05 else float("nan"),
            "fell": bool(fell), "time_s": len(tr) * tr.dt,
        })
        if progress is not None:
            progress.update(1)
    in_range = [row["abs_error"] for row in rows if 0.5 - 1e-9 <= row["target"] <= 3.0 + 1e-9]
    return {
        "per_speed": rows,
        "mean_abs_error": float(np.mean([row["abs_error"] for row in rows])) if rows else float("nan"),
        "mean_abs_error_0.5_3.0": float(np.mean(in_range)) if in_range else float("nan"),
        "falls": int(sum(row["fell"] for row in rows)),
        "energy_goal": energy,
        "settle_s": cfg.settle_s, "track_s": cfg.track_s, "window_s": cfg.track_window_s,
    }


def _turn_time(facing: np.ndarray, target: float, dt: float, tol_deg: float, hold_s: float) -> float:
    """Seconds until the facing enters ``tol_deg`` of ``target`` and stays there ``hold_s`` (or to
    the end of the record); NaN if never."""
    inside = np.abs(wrap_angle(facing - target)) <= math.radians(tol_deg)
    hold = max(1, int(round(hold_s / dt)))
    for i in np.flatnonzero(inside):
        j = min(i + hold, inside.size)
        if inside[i:j].all():
            return float((i + 1) * dt)
    return float("nan")


def measure_direction(env, policy: Policy, cfg: EvalConfig, seed: int = 0, progress=None) -> dict:
    """Steady facing error while walking straight at ``facing_speed`` and the time to turn by each
    of ``turn_angles_deg`` (goal direction switched after ``facing_walk_s`` of straight walking)."""
    r = Runner(env, policy)
    out: dict[str, Any] = {"speed": cfg.facing_speed, "tolerance_deg": cfg.turn_tolerance_deg,
                           "hold_s": cfg.turn_hold_s, "timeout_s": cfg.turn_timeout_s, "turns": {}, "traces": {}}
    for k, angle in enumerate(cfg.turn_angles_deg):
        r.reset(seed + k)
        settled = r.run(r.steps(cfg.settle_s))
        r.set_goal(speed=cfg.facing_speed, direction=r.yaw0)
        tr = r.trace()
        ok = settled and r.run(r.steps(cfg.facing_walk_s + (cfg.facing_window_s if k == 0 else 0.0)), tr)
        if k == 0:
            if ok and len(tr):
                w = tr.window(cfg.facing_window_s)
                e = wrap_angle(tr.arr("facing")[w] - r.yaw0)
                out["steady_facing_error_deg"] = math.degrees(float(np.mean(np.abs(e))))
                out["steady_facing_bias_deg"] = math.degrees(float(math.atan2(np.mean(np.sin(e)), np.mean(np.cos(e)))))
            else:
                out["steady_facing_error_deg"] = float("nan")
                out["steady_facing_bias_deg"] = float("nan")
            out["steady_fell"] = not ok
        n_before = len(tr)
        turn: dict[str, Any] = {"fell": not ok, "time_s": float("nan")}
        if ok:
            target = float(wrap_angle(r.yaw0 + math.radians(angle)))
            r.set_goal(speed=cfg.facing_speed, direction=target)
            ok = r.run(r.steps(cfg.turn_timeout_s), tr)
            after = tr.arr("facing")[n_before:]
            turn["time_s"] = _turn_time(after, target, tr.dt, cfg.turn_tolerance_deg, cfg.turn_hold_s)
            turn["fell"] = not ok
            turn["final_error_deg"] = math.degrees(abs(float(wrap_angle(after[-1] - target)))) if after.size else float("nan")
        out["turns"][f"{angle:g}"] = turn
        out["traces"][f"{angle:g}"] = {"dt": tr.dt, "switch_step": n_before, "yaw0": r.yaw0,
                                       "facing": tr.arr("facing").tolist(), "goal": tr.arr("goal_dir").tolist()}
        if progress is not None:
            progress.update(1)
    out.setdefault("steady_facing_error_deg", float("nan"))
    return out


def measure_robustness(env, policy: Policy, cfg: EvalConfig, speed_max: float, seed: int = 0,
                       progress=None) -> dict:
    """Fall rate over ``robust_episodes`` episodes of ``robust_episode_s`` with random goals (speed
    in [0, speed_max], any direction, energy over its goal range) switched every
    ``robust_switch_s`` seconds."""
    r = Runner(env, policy)
    rng = np.random.default_rng(seed)
    e_lo, e_hi = r.u.goal_ranges["energy"]
    rows, hand_steps, steps_total = [], 0, 0
    for ep in range(cfg.robust_episodes):
        r.reset(seed + ep)
        n = r.steps(cfg.robust_episode_s)
        schedule, k = {}, 0
        while k < n:
            schedule[k] = {"speed": float(rng.uniform(0.0, speed_max)), "direction": float(rng.uniform(-math.pi, math.pi)),
                           "energy": float(rng.uniform(e_lo, e_hi))}
            k += r.steps(float(rng.uniform(*cfg.robust_switch_s)))
        tr = r.trace()
        ok = r.run(n, tr, schedule)
        c = tr.arr("contacts")
        hands = gait.classify_effectors(tr.names)["hands"]
        if c.size and hands:
            hand_steps += int(c[:, hands].any(1).sum())
        steps_total += len(tr)
        rows.append({"fell": not ok, "fallen": tr.fallen, "unstable": tr.unstable, "time_s": len(tr) * tr.dt,
                     "goal_switches": len(schedule)})
        if progress is not None:
            progress.update(1)
    falls = sum(row["fell"] for row in rows)
    return {
        "episodes": len(rows), "falls": int(falls), "fall_rate": falls / len(rows) if rows else float("nan"),
        "episode_s": cfg.robust_episode_s, "switch_s": list(cfg.robust_switch_s), "speed_max": speed_max,
        "hand_weight_fraction": hand_steps / steps_total if steps_total else float("nan"),
        "per_episode": rows,
    }


def _cost_of_transport(rates: np.ndarray, dt: float, distance: float) -> tuple[float, float]:
    """(gross, net) J/kg/m; NaN when the character barely moved."""
    if distance < 0.05 or rates.size == 0 or not np.isfinite(rates).all():
        return float("nan"), float("nan")
    try:
        from freemusco_envs.energy import BASAL_RATE, cost_of_transport
    except ImportError:  # TODO: drop once freemusco_envs.energy.cost_of_transport is always present
        gross = float(rates.sum() * dt / distance)
        return gross, float((rates - 1.2).sum() * dt / distance)
    return (float(cost_of_transport(rates, dt, distance)),
            float(cost_of_transport(rates, dt, distance, net=True, basal_rate=BASAL_RATE)))


def measure_energy_gait(env, policy: Policy, cfg: EvalConfig, seed: int = 0, progress=None) -> dict:
    """At each of ``gait_speeds`` with a low and a high energy goal: measured metabolic rate, cost
    of transport and gait measures over the last ``gait_window_s`` of ``gait_s``."""
    r = Runner(env, policy)
    ranges = r.u.goal_ranges
    levels = cfg.energy_levels or tuple(ranges["energy"])
    vmax = ranges["speed"][1]
    conds, traces = [], {}
    i = 0
    for v in cfg.gait_speeds:
        for label, e in zip(("low", "high"), levels):
            v_cmd = min(float(v), vmax)
            r.reset(seed + i)
            i += 1
            settled = r.run(r.steps(cfg.settle_s))
            r.set_goal(speed=v_cmd, direction=r.yaw0, energy=float(e))
            tr = r.trace()
            ok = settled and r.run(r.steps(cfg.gait_s), tr)
            w = tr.window(cfg.gait_window_s)
            ws = _window_speeds(tr, cfg.gait_window_s)
            rates = tr.arr("energy")[w]
            gross, net = _cost_of_transport(rates, tr.dt, ws["distance"])
            g = gait.gait_summary(tr.arr("contacts")[w], tr.names, tr.dt, speed=ws["speed_disp"],
                                  foot_positions=tr.arr("effector_pos")[w], min_steps=cfg.contact_min_steps)
            key = f"v{v_cmd:g}_{label}"
            conds.append({
                "key": key, "speed_goal": v_cmd, "energy_level": label, "energy_goal": float(e),
                "fell": not ok, "achieved_speed": ws["speed_disp"], "achieved_speed_inst": ws["speed_inst"],
                "metabolic_rate_wkg": float(np.nanmean(rates)) if rates.size else float("nan"),
                "cost_of_transport_jkgm": gross, "net_cost_of_transport_jkgm": net, "gait": g,
            })
            traces[key] = {"dt": tr.dt, "names": tr.names, "contacts": tr.arr("contacts")[w]}
            if progress is not None:
                progress.update(1)
    monotone = {}
    for v in cfg.gait_speeds:
        v_cmd = min(float(v), vmax)
        lo = next(c for c in conds if c["speed_goal"] == v_cmd and c["energy_level"] == "low")
        hi = next(c for c in conds if c["speed_goal"] == v_cmd and c["energy_level"] == "high")
        # a fall in either condition makes the comparison meaningless: counted as not monotone
        monotone[f"{v_cmd:g}"] = bool(not lo["fell"] and not hi["fell"]
                                      and hi["metabolic_rate_wkg"] > lo["metabolic_rate_wkg"])
    return {"energy_levels": list(levels), "window_s": cfg.gait_window_s, "effectors": list(r.names), "conditions": conds,
            "energy_monotone": monotone, "_traces": traces}


def measure_latent_space(env, decode: Decode, state_dim: int, latent_dim: int, cfg: EvalConfig,
                         seed: int = 0, progress=None) -> dict:
    """Hold each of ``latent_n`` random unit latents for ``latent_hold_s`` from reset, acting with
    ``decode(state_features, z)``: fraction that stays up (no fall) and that moves (mean
    instantaneous root speed > ``latent_move_speed``)."""
    r = Runner(env, lambda obs: obs)
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(cfg.latent_n):
        z = rng.standard_normal(latent_dim)
        z = (z / np.linalg.norm(z)).astype(np.float32)
        r.reset(seed + i)
        tr = r.trace()
        ok = r.run(r.steps(cfg.latent_hold_s), tr, policy=lambda obs, z=z: decode(obs[:state_dim], z))
        sp = tr.arr("speed")
        mean_speed = float(sp.mean()) if sp.size else 0.0
        ws = _window_speeds(tr, cfg.latent_hold_s)
        rows.append({"up": bool(ok), "mean_speed": mean_speed, "displacement_speed": ws["speed_disp"],
                     "moves": bool(mean_speed > cfg.latent_move_speed), "time_s": len(tr) * tr.dt})
        if progress is not None:
            progress.update(1)
    n = max(len(rows), 1)
    return {
        "n": len(rows), "hold_s": cfg.latent_hold_s, "move_speed": cfg.latent_move_speed,
        "fraction_up": sum(x["up"] for x in rows) / n,
        "fraction_moving": sum(x["moves"] for x in rows) / n,
        "fraction_up_and_moving": sum(x["up"] and x["moves"] for x in rows) / n,
        "per_latent": rows,
    }


def measure_throughput(env, policy: Policy, n_steps: int, seed: int = 0) -> dict:
    """Control steps per second with the policy in the loop (env.step + policy), one thread; also
    the env alone and the policy alone for reference."""
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    u = env.unwrapped
    nm = u.n_muscles
    obs, _ = u.reset(seed=seed, options={"goal": {"speed": 1.0}})
    t_pol = 0.0
    t0 = time.perf_counter()
    for _ in range(n_steps):
        t1 = time.perf_counter()
        a = _to_action(policy(obs), nm)
        t_pol += time.perf_counter() - t1
        obs, _, term, _, _ = u.step(a)
        if term:
            obs, _ = u.reset()
    loop = time.perf_counter() - t0
    u.reset(seed=seed)
    a = np.full(nm, 0.05, np.float32)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        _, _, term, _, _ = u.step(a)
        if term:
            u.reset()
    env_only = time.perf_counter() - t0
    return {
        "steps": n_steps, "steps_per_s": n_steps / loop, "env_only_steps_per_s": n_steps / env_only,
        "policy_ms_per_step": 1e3 * t_pol / n_steps, "threads": 1,
    }


# ----------------------------------------------------------------------------- video


def record_video(character: str, policy: Policy, out_dir: Path, cfg: EvalConfig, seed: int = 0) -> dict:
    """A demo (stand, speed ramps, a 90-degree turn, slow down) to demo.mp4, demo.gif, demo.png."""
    import imageio.v2 as imageio

    w, h = cfg.video_size
    env = make_env(character, render_mode="rgb_array", width=w, height=h)
    r = Runner(env, policy)
    r.reset(seed)
    vmax = min(2.5, r.u.goal_ranges["speed"][1])
    T = cfg.video_s
    n = r.steps(T)

    def goal_at(t: float) -> dict:
        f = t / T
        if f < 0.1:
            return {"speed": 0.0, "direction": r.yaw0}
        if f < 0.35:
            return {"speed": 1.3 * (f - 0.1) / 0.25, "direction": r.yaw0}
        if f < 0.55:
            return {"speed": 1.3 + (vmax - 1.3) * (f - 0.35) / 0.2, "direction": r.yaw0}
        if f < 0.8:
            return {"speed": 1.3, "direction": float(wrap_angle(r.yaw0 + math.pi / 2))}
        return {"speed": max(0.0, 1.3 * (1.0 - (f - 0.8) / 0.15)), "direction": float(wrap_angle(r.yaw0 + math.pi / 2))}

    frames = []
    for k in range(n):
        r.set_goal(**goal_at(k * r.dt))
        if not r.run(1):
            break
        frames.append(np.asarray(r.u.render()).copy())
    env.close()
    fps = int(round(1.0 / r.dt))
    out = {"frames": len(frames), "fps": fps}
    if not frames:
        return out
    imageio.mimwrite(out_dir / "demo.mp4", frames, fps=fps, macro_block_size=16)
    step = 3
    imageio.mimwrite(out_dir / "demo.gif", [f[::2, ::2] for f in frames[::step]], duration=step / fps, loop=0)
    imageio.imwrite(out_dir / "demo.png", frames[min(len(frames) - 1, int(0.45 * len(frames)))])
    out.update({"mp4": "demo.mp4", "gif": "demo.gif", "still": "demo.png"})
    return out


# ----------------------------------------------------------------------------- plots


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_speed_tracking(res: dict, path: Path, title: str) -> None:
    plt = _plt()
    rows = res["per_speed"]
    tgt = [r["target"] for r in rows]
    fig, ax = plt.subplots(figsize=(4.5, 4))
    hi = max(tgt + [x["achieved"] for x in rows if math.isfinite(x["achieved"])] + [0.5]) * 1.1
    ax.plot([0, hi], [0, hi], "k--", lw=0.8, label="ideal")
    ax.fill_between([0, hi], [-SPEED_ERROR_MAX, hi - SPEED_ERROR_MAX], [SPEED_ERROR_MAX, hi + SPEED_ERROR_MAX],
                    color="0.9", label=f"±{SPEED_ERROR_MAX} m/s")
    ax.plot(tgt, [r["achieved"] for r in rows], "o-", label="displacement / time")
    ax.plot(tgt, [r["achieved_inst"] for r in rows], "s", mfc="none", label="mean instantaneous")
    for r in rows:
        if r["fell"]:
            ax.plot(r["target"], 0, "rx", ms=9)
    ax.set(xlabel="commanded speed (m/s)", ylabel="achieved speed (m/s)", xlim=(0, hi), ylim=(0, hi),
           title=f"{title}: speed tracking")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_direction(res: dict, path: Path, title: str) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for key, tr in res["traces"].items():
        t = np.arange(len(tr["facing"])) * tr["dt"]
        f = np.degrees(np.unwrap(np.asarray(tr["facing"]) - tr["yaw0"]))
        g = np.degrees(np.unwrap(np.asarray(tr["goal"]) - tr["yaw0"]))
        (line,) = ax.plot(t, f, label=f"turn {key}°: facing")
        ax.plot(t, g, "--", color=line.get_color(), lw=0.8, label=f"turn {key}°: goal")
    ax.set(xlabel="time since walking started (s)", ylabel="angle (deg)", title=f"{title}: facing")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_gait_diagram(contacts: np.ndarray, names: Sequence[str], dt: float, path: Path, title: str) -> None:
    plt = _plt()
    c = np.asarray(contacts, bool)
    fig, ax = plt.subplots(figsize=(6, 0.5 + 0.4 * max(len(names), 1)))
    for k, n in enumerate(names):
        on = np.flatnonzero(c[:, k]) if c.size else []
        runs = []
        if len(on):
            breaks = np.flatnonzero(np.diff(on) > 1)
            starts = np.concatenate([[on[0]], on[breaks + 1]])
            stops = np.concatenate([on[breaks], [on[-1]]]) + 1
            runs = [(s * dt, (e - s) * dt) for s, e in zip(starts, stops)]
        ax.broken_barh(runs, (k - 0.4, 0.8), color="C0" if "foot" in n else "C3")
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set(xlabel="time (s)", xlim=(0, max(c.shape[0], 1) * dt), title=title)
    ax.invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_energy(res: dict, path: Path, title: str) -> None:
    plt = _plt()
    conds = res["conditions"]
    x = np.arange(len(conds))
    fig, axes = plt.subplots(1, 2, figsize=(7, 3))
    axes[0].bar(x, [c["metabolic_rate_wkg"] for c in conds], color=["C0" if c["energy_level"] == "low" else "C3" for c in conds])
    axes[0].set(ylabel="metabolic rate (W/kg)")
    axes[1].bar(x, [c["cost_of_transport_jkgm"] for c in conds], color=["C0" if c["energy_level"] == "low" else "C3" for c in conds])
    axes[1].set(ylabel="cost of transport (J/kg/m)")
    for ax in axes:
        ax.set_xticks(x, [c["key"] for c in conds], rotation=30, fontsize=7)
    fig.suptitle(f"{title}: energy (blue: low goal, red: high goal)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------- targets + report


def _t(value, target: str, ok) -> dict:
    return {"value": value, "target": target, "pass": None if ok is None else bool(ok)}


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def targets(character: str, m: dict) -> dict[str, dict]:
    """The project's targets, each ``{"value", "target", "pass"}`` (pass None when not measured
    or not applicable)."""
    out: dict[str, dict] = {}
    sp = m.get("speed_tracking")
    if sp:
        v = sp["mean_abs_error_0.5_3.0"]
        out["speed_error"] = _t(v, f"<= {SPEED_ERROR_MAX} m/s (mean over 0.5-3.0 m/s)", v <= SPEED_ERROR_MAX if _finite(v) else None)
    rb = m.get("robustness")
    if rb:
        v = rb["fall_rate"]
        out["fall_rate"] = _t(v, f"<= {FALL_RATE_MAX:.0%}", v <= FALL_RATE_MAX if _finite(v) else None)
    dr = m.get("direction")
    if dr:
        v = dr["steady_facing_error_deg"]
        out["facing_error"] = _t(v, f"<= {FACING_ERROR_MAX_DEG} deg", v <= FACING_ERROR_MAX_DEG if _finite(v) else False)
    eg = m.get("energy_gait")
    if eg:
        mono = eg["energy_monotone"]
        out["energy_monotone"] = _t(mono, "higher energy goal -> higher measured rate at each speed", all(mono.values()))
        conds = eg["conditions"]
        by = {(c["speed_goal"], c["energy_level"]): c for c in conds}
        # gait targets count only for conditions the character got through without falling
        upright = lambda cs: all(not c["fell"] for c in cs)  # noqa: E731
        if character == "humanoid":
            hw = max(c["gait"]["hand_weight_fraction"] for c in conds)
            if rb and _finite(rb.get("hand_weight_fraction")):
                hw = max(hw, rb["hand_weight_fraction"])
            if gait.classify_effectors(eg["effectors"])["hands"]:
                out["hands_never_bear_weight"] = _t(hw, "== 0 (fraction of time a hand touches the floor; no falls)",
                                                    hw == 0 and upright(conds))
            else:
                out["hands_never_bear_weight"] = _t(None, "== 0 (n/a: the character has no hand end effectors)", None)
            fast = [c for c in conds if c["speed_goal"] >= 2.5 - 1e-9 and c["energy_level"] == "high"]
            if fast:
                v = min(c["gait"]["flight_fraction"] for c in fast)
                out["flight_fast_high_energy"] = _t(v, f">= {FLIGHT_PRESENT_MIN} at >= 2.5 m/s, high energy",
                                                    v >= FLIGHT_PRESENT_MIN and upright(fast))
            slow = by.get((1.3, "low"))
            if slow:
                v = slow["gait"]["flight_fraction"]
                out["no_flight_walk_low_energy"] = _t(v, f"<= {FLIGHT_ABSENT_MAX} at 1.3 m/s, low energy",
                                                      v <= FLIGHT_ABSENT_MAX and upright([slow]))
        if character == "chimanoid" and gait.classify_effectors(eg["effectors"])["hands"]:
            lo = [c for c in conds if c["energy_level"] == "low"]
            hi = [c for c in conds if c["energy_level"] == "high"]
            vlo = min(c["gait"]["hand_weight_fraction"] for c in lo)
            vhi = max(c["gait"]["hand_weight_fraction"] for c in hi)
            out["hands_most_low_energy"] = _t(vlo, f">= {HANDS_MOST_MIN} at the lowest energy goal", vlo >= HANDS_MOST_MIN and upright(lo))
            out["hands_rare_high_energy"] = _t(vhi, f"<= {HANDS_RARE_MAX} at the highest energy goal", vhi <= HANDS_RARE_MAX and upright(hi))
    ls = m.get("latent_space")
    if ls:
        v = ls["fraction_up"]
        out["latent_fraction_up"] = _t(v, f">= {LATENT_UP_MIN:.0%} of random unit latents stay up", v >= LATENT_UP_MIN)
    tp = m.get("throughput")
    if tp:
        v = tp["steps_per_s"]
        applies = character in THROUGHPUT_CHARACTERS
        out["throughput"] = _t(v, f">= {THROUGHPUT_MIN:g} control steps/s, policy in the loop" + ("" if applies else " (n/a)"),
                               v >= THROUGHPUT_MIN if applies else None)
    return out


def _clean(x):
    """JSON-safe copy: numpy -> python, NaN/inf -> None."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items() if not str(k).startswith("_")}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    return x


def _fmt(v, nd: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "nan" if not math.isfinite(v) else f"{v:.{nd}g}" if abs(v) < 1e-3 and v else f"{v:.{nd}f}".rstrip("0").rstrip(".")
    if isinstance(v, dict):
        return ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items())
    return str(v)


def markdown_report(m: dict) -> str:
    L = [f"# Evaluation: {m['character']}", "", f"checkpoint: `{m['checkpoint']}`  ", f"seed: {m['seed']}, quick: {m['quick']}", ""]
    L += ["## Targets", "", "| target | value | threshold | pass |", "|---|---|---|---|"]
    for k, t in m["targets"].items():
        p = "n/a" if t["pass"] is None else ("PASS" if t["pass"] else "FAIL")
        L.append(f"| {k} | {_fmt(t['value'])} | {t['target']} | {p} |")
    sp = m.get("speed_tracking")
    if sp:
        L += ["", "## Speed tracking", "", f"stand {sp['settle_s']} s, then {sp['track_s']} s at the speed; achieved over the last {sp['window_s']} s", "",
              "| commanded (m/s) | achieved, displacement (m/s) | achieved, mean instantaneous (m/s) | abs error | travel dir error (deg) | fell |",
              "|---|---|---|---|---|---|"]
        for r in sp["per_speed"]:
            L.append(f"| {_fmt(r['target'])} | {_fmt(r['achieved'])} | {_fmt(r['achieved_inst'])} | {_fmt(r['abs_error'])} | "
                     f"{_fmt(r['travel_dir_error_deg'], 2)} | {_fmt(r['fell'])} |")
        L.append(f"\nmean abs error: {_fmt(sp['mean_abs_error'])} m/s (0.5-3.0 m/s: {_fmt(sp['mean_abs_error_0.5_3.0'])})")
    dr = m.get("direction")
    if dr:
        L += ["", "## Direction", "", f"steady facing error at {dr['speed']} m/s: {_fmt(dr['steady_facing_error_deg'], 2)} deg "
              f"(mean |error|; bias {_fmt(dr.get('steady_facing_bias_deg'), 2)} deg)", "",
              f"| turn (deg) | time to within {dr['tolerance_deg']:g} deg (s) | final error (deg) | fell |", "|---|---|---|---|"]
        for k, t in dr["turns"].items():
            L.append(f"| {k} | {_fmt(t['time_s'], 2)} | {_fmt(t.get('final_error_deg'), 2)} | {_fmt(t['fell'])} |")
    rb = m.get("robustness")
    if rb:
        L += ["", "## Robustness", "", f"{rb['falls']} falls in {rb['episodes']} episodes of {rb['episode_s']} s with random goals "
              f"switched every {rb['switch_s'][0]:g}-{rb['switch_s'][1]:g} s: fall rate {_fmt(rb['fall_rate'])}"]
    eg = m.get("energy_gait")
    if eg:
        L += ["", "## Energy and gait", "", f"energy goals (low, high): {eg['energy_levels']} W/kg; measured over the last {eg['window_s']} s", "",
              "| condition | speed (m/s) | rate (W/kg) | CoT (J/kg/m) | net CoT | duty | stride f (Hz) | stride len (m) | "
              "stance sym | step sym | flight | hands | fell |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for c in eg["conditions"]:
            g = c["gait"]
            L.append(f"| {c['key']} | {_fmt(c['achieved_speed'])} | {_fmt(c['metabolic_rate_wkg'])} | {_fmt(c['cost_of_transport_jkgm'])} | "
                     f"{_fmt(c['net_cost_of_transport_jkgm'])} | {_fmt(g['duty_factor_mean'])} | {_fmt(g['stride_frequency_hz'])} | "
                     f"{_fmt(g['stride_length_m'])} | {_fmt(g['stance_symmetry'])} | {_fmt(g['step_length_symmetry'])} | "
                     f"{_fmt(g['flight_fraction'])} | {_fmt(g['hand_weight_fraction'])} | {_fmt(c['fell'])} |")
    ls = m.get("latent_space")
    if ls:
        L += ["", "## Latent space", "", f"{ls['n']} random unit latents, each held {ls['hold_s']} s: up {_fmt(ls['fraction_up'])}, "
              f"moving (mean speed > {ls['move_speed']} m/s) {_fmt(ls['fraction_moving'])}, both {_fmt(ls['fraction_up_and_moving'])}"]
    tp = m.get("throughput")
    if tp:
        L += ["", "## Throughput", "", f"{_fmt(tp['steps_per_s'], 1)} control steps/s with the policy in the loop "
              f"(env alone {_fmt(tp['env_only_steps_per_s'], 1)}; policy {_fmt(tp['policy_ms_per_step'], 3)} ms/step), one thread"]
    if m.get("video"):
        L += ["", "## Video", "", "![demo](demo.gif)"]
    L += ["", "Plots: " + ", ".join(f"`{p}`" for p in m.get("plots", [])), ""]
    return "\n".join(L)


# ----------------------------------------------------------------------------- driver


def evaluate(character: str, policy: Policy, out_dir: str | Path, *, config: EvalConfig | None = None,
             env=None, decode: Decode | None = None, state_dim: int | None = None, latent_dim: int | None = None,
             checkpoint: str | None = None, seed: int = 0, video: bool = False, quick: bool = False,
             sections: Sequence[str] = SECTIONS, progress: bool = True) -> dict:
    """Run the selected sections, write metrics.json, metrics.md and plots to ``out_dir``, and
    return the metrics. The latent-space section runs only with ``decode``, ``state_dim`` and
    ``latent_dim``."""
    from tqdm import tqdm

    cfg = config or (EvalConfig.quick() if quick else EvalConfig())
    bad = set(sections) - set(SECTIONS)
    if bad:
        raise ValueError(f"unknown section(s) {sorted(bad)}; valid: {list(SECTIONS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    own_env = env is None
    env = env if env is not None else make_env(character)
    u = env.unwrapped
    vmax = float(u.goal_ranges["speed"][1])
    speeds = tuple(cfg.speeds) if cfg.speeds is not None else default_speeds(character, vmax)
    has_latent = decode is not None and state_dim is not None and latent_dim is not None
    todo = {
        "speed": len(speeds), "direction": len(cfg.turn_angles_deg), "robustness": cfg.robust_episodes,
        "energy_gait": 2 * len(cfg.gait_speeds), "latent": cfg.latent_n if has_latent else 0, "throughput": 1,
    }
    total = sum(todo[s] for s in sections) + (1 if video else 0)
    m: dict[str, Any] = {"character": character, "checkpoint": checkpoint, "seed": seed, "quick": quick,
                         "config": asdict(cfg) | {"speeds": list(speeds)}}
    plots: list[str] = []
    title = character
    with tqdm(total=total, desc=f"evaluate {character}", disable=not progress, file=sys.stderr) as bar:
        if "speed" in sections:
            bar.set_postfix_str("speed tracking")
            m["speed_tracking"] = measure_speed_tracking(env, policy, speeds, cfg, seed=seed * 1000 + 0,
                                                         energy=cfg.track_energy, progress=bar)
            plot_speed_tracking(m["speed_tracking"], out / "speed_tracking.png", title)
            plots.append("speed_tracking.png")
        if "direction" in sections:
            bar.set_postfix_str("direction")
            m["direction"] = measure_direction(env, policy, cfg, seed=seed * 1000 + 100, progress=bar)
            plot_direction(m["direction"], out / "direction.png", title)
            plots.append("direction.png")
        if "robustness" in sections:
            bar.set_postfix_str("robustness")
            sm = cfg.robust_speed_max if cfg.robust_speed_max is not None else max(speeds)
            m["robustness"] = measure_robustness(env, policy, cfg, min(sm, vmax), seed=seed * 1000 + 200, progress=bar)
        if "energy_gait" in sections:
            bar.set_postfix_str("energy and gait")
            eg = measure_energy_gait(env, policy, cfg, seed=seed * 1000 + 300, progress=bar)
            m["energy_gait"] = eg
            plot_energy(eg, out / "energy.png", title)
            plots.append("energy.png")
            for key, tr in eg["_traces"].items():
                name = f"gait_{key}.png"
                plot_gait_diagram(tr["contacts"], tr["names"], tr["dt"], out / name, f"{title}: {key}")
                plots.append(name)
        if "latent" in sections:
            if has_latent:
                bar.set_postfix_str("latent space")
                m["latent_space"] = measure_latent_space(env, decode, int(state_dim), int(latent_dim), cfg,
                                                         seed=seed * 1000 + 400, progress=bar)
            else:
                m["latent_space"] = None
        if "throughput" in sections:
            bar.set_postfix_str("throughput")
            m["throughput"] = measure_throughput(env, policy, cfg.throughput_steps, seed=seed)
            bar.update(1)
        if video:
            bar.set_postfix_str("video")
            m["video"] = record_video(character, policy, out, cfg, seed=seed)
            bar.update(1)
    if own_env:
        env.close()
    for key in ("speed_tracking", "direction", "robustness", "energy_gait", "latent_space", "throughput"):
        m.setdefault(key, None)
    m["targets"] = targets(character, m)
    m["plots"] = plots
    m = _clean(m)
    (out / "metrics.json").write_text(json.dumps(m, indent=2, allow_nan=False))
    (out / "metrics.md").write_text(markdown_report(m))
    return m


def _load_controller(character: str, checkpoint: str | None):
    if checkpoint:
        from latent_controller.controller import LatentController

        return LatentController.load(checkpoint), str(checkpoint)
    try:
        from latent_controller import load_pretrained
    except ImportError:  # older package without the helper: same file layout
        from latent_controller.controller import LatentController

        path = Path(__file__).resolve().parent / "pretrained" / f"{character}.pt"
        if not path.is_file():
            raise FileNotFoundError(f"no pretrained controller at {path}; pass --checkpoint") from None
        return LatentController.load(path), str(path)
    return load_pretrained(character), f"pretrained:{character}"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m latent_controller.evaluate",
        description="Evaluate a FreeMusco controller in the real simulator: speed tracking, direction and "
                    "turning, robustness to goal switches, energy and gait, latent space, throughput.",
    )
    p.add_argument("--character", required=True, help="character name (humanoid, chimanoid, ostrich, ...)")
    p.add_argument("--checkpoint", default=None, help="LatentController checkpoint (.pt); default: the pretrained one")
    p.add_argument("--out", required=True, help="output folder for metrics.json, metrics.md and plots")
    p.add_argument("--video", action="store_true", help="also record demo.mp4, demo.gif and demo.png")
    p.add_argument("--quick", action="store_true", help="fewer and shorter conditions (smoke run)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS), help="run only these sections")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)

    import torch

    from latent_controller.threads import limit_threads

    limit_threads(1)  # torch and numpy's BLAS: one thread (enables the controller's numpy fast path)
    torch.manual_seed(args.seed)
    try:
        ctrl, ckpt = _load_controller(args.character, args.checkpoint)
    except (FileNotFoundError, ImportError) as e:
        print(f"error: cannot load a controller for '{args.character}': {e}", file=sys.stderr)
        return 2
    env = make_env(args.character)
    if hasattr(ctrl, "check_env"):
        ctrl.check_env(env)
    m = evaluate(
        args.character, ctrl.act, args.out, env=env, decode=getattr(ctrl, "decode", None),
        state_dim=getattr(ctrl, "state_dim", None), latent_dim=getattr(ctrl, "latent_dim", None),
        checkpoint=ckpt, seed=args.seed, video=args.video, quick=args.quick, sections=args.sections,
        progress=not args.no_progress,
    )
    env.close()
    print(markdown_report(m).split("\n## Speed")[0])
    print(f"wrote {Path(args.out) / 'metrics.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
