"""In-simulator probes of a controller during training, and the world model's on-policy error.

A run is judged by what the character does in MuJoCo, not by the world model's objective:
:func:`run_probe` plays a few episodes from reset (standing at 0 m/s, walking at ``walk_speed``)
with the controller's run-time latent (``ctrl.latent_noise``: the mean one, or a sampled one seeded
per episode) and reports how long the character stays up and how well it
tracks the speed (``probe/*``). The same episodes' first steps, rolled out closed-loop through the
world model from the same start states and goals, give the model's *on-policy* divergence in root
height, up axis and speed at steps 8, 16 and the policy horizon (``wm/onpolicy_*``): the number
that says whether the policy horizon is one the model can be trusted over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch

from freemusco_envs.energy import measured_cost_of_transport
from latent_controller import state_features as sf
from latent_controller.controller import LatentController, draw_latent_noise
from latent_controller.world_model import WorldModel

SETTLE_S = 2.0  # speed error is measured after this much time


def probe_steps(horizon: int) -> list[int]:
    """The rollout steps at which the on-policy divergence is reported."""
    return sorted({8, 16, int(horizon)})


def probe_direction(seed: int, turn_range: float) -> float:
    """The travel direction (rad from the start heading) of a walk probe episode with
    ``probe.turn_range`` > 0, drawn by its seed."""
    return float(turn_range * np.random.default_rng([seed, 11]).uniform(-1.0, 1.0))


# stand_drift_weight: a config without it scored without the stand's drift (0 keeps that measure);
# walk_error_weight: a config without it scored the walk's speed error at 0.5
PROBE_MEASURE_DEFAULTS = {"episodes": 4, "seconds": 10.0, "walk_speed": 1.0, "turn_range": 0.0,
                          "stand_drift_weight": 0.0, "walk_error_weight": 0.5}


def probe_measure(probe_config: dict) -> dict[str, float]:
    """The ``probe.*`` keys that define what a probe score measures (not how often it runs):
    scores under two different measures do not compare."""
    return {k: float(probe_config.get(k, d)) for k, d in PROBE_MEASURE_DEFAULTS.items()}


def probe_keys(horizon: int) -> list[str]:
    """Every metric :func:`run_probe` returns, in a fixed order."""
    keys = [f"probe/{t}_{m}" for t in ("stand", "walk") for m in ("time_up", "full_share", "speed_error")]
    keys += ["probe/score"]
    keys += [f"wm/onpolicy_{q}_{k}" for k in probe_steps(horizon) for q in ("height", "up", "speed")]
    return keys


def probe_score(out: dict[str, float], seconds: float, stand_drift_weight: float = 0.0,
                walk_error_weight: float = 0.5) -> float:
    """Time up over both tasks (share of ``seconds``, 0-2) less ``walk_error_weight`` x the walk's
    speed error and ``stand_drift_weight`` x the stand's drift (m/s; each capped at 1, a NaN error
    counts 1)."""
    def capped(x: float) -> float:
        return 1.0 if math.isnan(x) else min(1.0, x)
    return ((out["probe/stand_time_up"] + out["probe/walk_time_up"]) / seconds
            - float(walk_error_weight) * capped(out["probe/walk_speed_error"])
            - float(stand_drift_weight) * capped(out["probe/stand_speed_error"]))


@dataclass
class Episode:
    """One deterministic episode from reset: ``time_up`` (s), ``full`` (up for every control
    step), ``speed_error`` (m/s, |mean root speed - goal speed| after the settle following the
    last goal change; NaN if it fell before), the first ``record + 1`` sim states, the initial goal
    vector, and over the same measured steps the mean root ``speed``, ``along_error`` (|mean
    velocity along the goal's travel direction - goal speed|: walking the wrong way counts), the
    mean metabolic ``energy_rate`` (W/kg, basal included), the root's net ``distance`` (m) and the
    ``net_cot``, net cost of transport (J/kg/m, basal removed; NaN under 0.05 m)."""

    time_up: float
    full: bool
    speed_error: float
    states: list[np.ndarray]
    goal_vector: np.ndarray
    speed: float = math.nan
    along_error: float = math.nan
    energy_rate: float = math.nan
    distance: float = math.nan
    net_cot: float = math.nan


def run_episode(env: gym.Env, ctrl: LatentController, goal: dict[str, float], seed: int, steps: int,
                record: int = 0, switch: tuple[int, dict[str, float]] | None = None) -> Episode:
    """Play ``steps`` control steps of ``ctrl.act`` from reset under ``goal``; ``switch = (step,
    goal2)`` sets ``goal2`` at that step (the controller sees it from the next observation on, one
    control step later, as in collection)."""
    if hasattr(ctrl, "set_latent_noise"):  # a sampled run-time latent repeats with the episode
        ctrl.set_latent_noise(seed=seed)
    obs, info = env.reset(seed=seed, options={"goal": goal})
    goal_vec = np.array(info["goal_vector"], dtype=np.float64)
    states = [np.array(info["sim_state"], dtype=np.float64)]
    dt = env.unwrapped.dt
    settle = int(round(SETTLE_S / dt))
    target, heading = _speed_and_heading(env)
    velocities: list[np.ndarray] = []
    rates: list[float] = []
    t = up = 0
    for t in range(1, steps + 1):
        if switch is not None and t == switch[0]:
            env.unwrapped.set_goal(**switch[1])
            (target, heading), settle, velocities, rates = _speed_and_heading(env), t + settle, [], []
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs))
        if t <= record:
            states.append(np.array(info["sim_state"], dtype=np.float64))
        if t > settle:
            velocities.append(np.asarray(info["root_velocity"], dtype=np.float64))
            rates.append(float(info["energy"]))
        up = t - int(terminated)  # the fall step does not count as time up
        if terminated or truncated:
            break
    if not velocities:
        return Episode(up * dt, up == steps, math.nan, states, goal_vec)
    v = np.stack(velocities)
    speed = float(np.linalg.norm(v, axis=1).mean())
    distance = float(np.linalg.norm(v.sum(0)) * dt)
    return Episode(up * dt, up == steps, abs(speed - target), states, goal_vec, speed,
                   abs(float(v.mean(0) @ heading) - target), float(np.mean(rates)), distance,
                   measured_cost_of_transport(rates, dt, distance)[1])


def _speed_and_heading(env: gym.Env) -> tuple[float, np.ndarray]:
    """The goal in force (the env's own, defaults filled in): target speed and travel direction
    (world frame) as a unit vector."""
    g = env.unwrapped.goal
    return float(g.speed), np.array((math.cos(g.direction), math.sin(g.direction)))


def episode_noise(ctrl: LatentController, seeds: list[int], T: int) -> np.ndarray | None:
    """The run-time latent noise :func:`run_episode` draws in its first ``T`` steps for each seed,
    (T, B, latent_dim); ``None`` for the mean latent."""
    if ctrl.latent_noise <= 0:
        return None
    rngs = [np.random.default_rng(s) for s in seeds]
    return np.stack([np.concatenate([draw_latent_noise(r, ctrl.latent_noise, 1, ctrl.latent_dim) for r in rngs])
                     for _ in range(T)])


@torch.no_grad()
def model_rollout(wm: WorldModel, ctrl: LatentController, s0: torch.Tensor, goal: torch.Tensor, T: int,
                   noise: np.ndarray | None = None) -> torch.Tensor:
    """Closed-loop world-model rollout with the controller (and, when given, the same latent
    noise as the real episodes): (T + 1, B, S)."""
    lay = wm.layout
    s = s0
    out = [s]
    for t in range(T):
        eps = None if noise is None else torch.from_numpy(noise[t]).to(s.device)
        a, _ = ctrl.policy_step(sf.state_features(s, lay), sf.goal_features(s, goal, lay), sample=False, noise=eps)
        s, _ = wm(s, a)
        out.append(s)
    return torch.stack(out)


def _root_quantities(states: torch.Tensor, lay) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    pos, rot, lin, _, _ = sf.split(states, lay)
    return pos[..., 0, 2], rot[..., 0, 2, 2], lin[..., 0, :2].norm(dim=-1)


def run_probe(env: gym.Env, ctrl: LatentController, wm: WorldModel, horizon: int, episodes: int = 4,
              seconds: float = 10.0, walk_speed: float = 1.0, seed: int = 10_000,
              turn_range: float = 0.0, stand_drift_weight: float = 0.0,
              walk_error_weight: float = 0.5) -> dict[str, float]:
    """Stand and walk probes from reset plus the world model's on-policy divergence (see the
    module docstring). ``env`` is a locomotion env; episodes use seeds ``seed + i``. With
    ``turn_range`` > 0 each walk episode asks for a travel direction (faced) of U(-r, r) rad from
    the start heading, drawn by its seed, and its error is the velocity along that direction's
    (:attr:`Episode.along_error`: walking straight on when asked to turn counts). ``probe/score``
    is :func:`probe_score`."""
    was_training = ctrl.training
    ctrl.eval()
    wm.eval()
    lay = wm.layout
    steps = int(round(seconds / env.unwrapped.dt))
    T = max(probe_steps(horizon))
    out: dict[str, float] = {}
    starts, goals, real, seeds = [], [], [], []
    try:
        for task, speed in (("stand", 0.0), ("walk", float(walk_speed))):
            ups, fulls, errs = [], [], []
            for i in range(episodes):
                turn = task == "walk" and turn_range > 0
                direction = probe_direction(seed + i, turn_range) if turn else 0.0
                goal = {"speed": speed, "direction": direction, "facing": direction}
                ep = run_episode(env, ctrl, goal, seed + i, steps, T)
                seeds.append(seed + i)
                ups.append(ep.time_up)
                fulls.append(ep.full)
                errs.append(ep.along_error if turn else ep.speed_error)
                states = ep.states
                starts.append(states[0])
                goals.append(ep.goal_vector)
                padded = np.full((T + 1, states[0].size), np.nan)
                padded[: len(states)] = np.stack(states)
                real.append(padded)
            out[f"probe/{task}_time_up"] = float(np.mean(ups))
            out[f"probe/{task}_full_share"] = float(np.mean(fulls))
            finite = [e for e in errs if not math.isnan(e)]
            out[f"probe/{task}_speed_error"] = float(np.mean(finite)) if finite else math.nan
        out["probe/score"] = probe_score(out, seconds, stand_drift_weight, walk_error_weight)

        device = next(wm.parameters()).device
        s0 = torch.tensor(np.stack(starts), dtype=torch.float32, device=device)
        origin = sf.split(s0, lay)[0][:, 0, :2]
        s0 = sf.recenter(s0, lay, origin)
        g = torch.tensor(np.stack(goals), dtype=torch.float32, device=device)
        model = _root_quantities(model_rollout(wm, ctrl, s0, g, T, episode_noise(ctrl, seeds, T)), lay)
        mj = torch.tensor(np.stack(real, 1), dtype=torch.float32, device=device)  # (T+1, B, S), NaN after a fall
        sim = _root_quantities(mj, lay)
        for k in probe_steps(horizon):
            for name, a, b in zip(("height", "up", "speed"), model, sim):
                d = (a[k] - b[k]).abs()
                d = d[torch.isfinite(d)]
                out[f"wm/onpolicy_{name}_{k}"] = float(d.mean()) if d.numel() else math.nan
    finally:
        ctrl.train(was_training)
        wm.train()
    return out
