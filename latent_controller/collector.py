"""Experience collection from Gymnasium vector envs.

The vector env runs in Gymnasium 1.x's default ``NEXT_STEP`` autoreset mode: the step *after*
an episode ends resets that env, ignores its action and returns the reset observation (with the
reset info). Such a step is not a transition; the collector starts a new segment at the reset
state instead. A step that ends with ``info["unstable"]`` is dropped too (its ``sim_state`` is
the last finite state, not a result of the action).

Exploration follows the published recipe: each episode (and again whenever the goal changes)
uses the prior instead of the posterior with probability ``prior_prob``, and Gaussian noise
N(0, ``action_noise``) is added to the excitations, which are then clipped to [0, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, Sequence

import gymnasium as gym
import numpy as np

PolicyFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``policy_fn(obs (N, D) float32, use_prior (N,) bool) -> excitations (N, A)``."""


@dataclass
class Segment:
    """Consecutive transitions of one episode: ``states`` (L+1, S), ``actions`` (L, A),
    ``energy`` (L,) in W/kg, ``goals`` (L, G) (the goal in force during each step); ``fell``: the
    episode ended here in a fall (or an unstable simulation), not a time limit or a hand-over."""

    states: np.ndarray
    actions: np.ndarray
    energy: np.ndarray
    goals: np.ndarray
    fell: bool = False

    def __len__(self) -> int:
        return len(self.actions)


@dataclass
class CollectResult:
    """What one :meth:`Collector.collect` call gathered."""

    segments: list[Segment]
    n_transitions: int
    stats: dict[str, float] = field(default_factory=dict)


def merge_results(results: Sequence[CollectResult]) -> CollectResult:
    """One result from several collectors' (e.g. one per Ray worker): segments concatenated, counts
    summed, rates and means re-weighted by the episodes or transitions they were taken over."""
    n = sum(r.n_transitions for r in results)
    episodes = sum(r.stats.get("episodes", 0.0) for r in results)
    falls = sum(r.stats["fall_rate"] * r.stats["episodes"] for r in results if r.stats.get("episodes", 0.0) > 0)

    def mean(key: str, weight: str) -> float:
        pairs = [(r.stats[key], r.stats[weight]) for r in results if r.stats.get(weight, 0.0) > 0]
        total = sum(w for _, w in pairs)
        return sum(v * w for v, w in pairs) / total if total > 0 else float("nan")

    stats = {
        "transitions": float(n),
        "episodes": float(episodes),
        "fall_rate": falls / episodes if episodes else float("nan"),
        "falls_per_1k_steps": 1000.0 * falls / max(n, 1),
        "episode_length": mean("episode_length", "episodes"),
        "speed_error": mean("speed_error", "transitions"),
        "energy": mean("energy", "transitions"),
        "unstable": float(sum(r.stats.get("unstable", 0.0) for r in results)),
    }
    return CollectResult([seg for r in results for seg in r.segments], n, stats)


class Collector(Protocol):
    """Anything that runs a policy in simulation and returns trajectory segments."""

    rng: np.random.Generator  # its state is saved in training checkpoints

    def collect(self, policy_fn: PolicyFn, n_steps: int) -> CollectResult: ...

    def get_attr(self, name: str) -> Any: ...

    def set_env_attr(self, name: str, value: Any) -> None: ...

    def close(self) -> None: ...


class _Track:
    """Per-env segment under construction."""

    def __init__(self, state: np.ndarray) -> None:
        self.states = [np.array(state, dtype=np.float64)]
        self.actions: list[np.ndarray] = []
        self.energy: list[float] = []
        self.goals: list[np.ndarray] = []

    def add(self, action: np.ndarray, energy: float, goal: np.ndarray, next_state: np.ndarray) -> None:
        self.actions.append(np.array(action, dtype=np.float32))
        self.energy.append(float(energy))
        self.goals.append(np.array(goal, dtype=np.float64))
        self.states.append(np.array(next_state, dtype=np.float64))

    def segment(self) -> Segment | None:
        if not self.actions:
            return None
        return Segment(np.stack(self.states), np.stack(self.actions), np.asarray(self.energy), np.stack(self.goals))


class VectorEnvCollector:
    """:class:`Collector` over a Gymnasium vector env (``SyncVectorEnv`` for one worker,
    ``AsyncVectorEnv`` with one process per env for more)."""

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]],
        num_workers: int = 1,
        seed: int = 0,
        action_noise: float = 0.05,
        prior_prob: float = 0.4,
    ) -> None:
        if num_workers > 1:
            self.envs: gym.vector.VectorEnv = gym.vector.AsyncVectorEnv(list(env_fns), copy=True)
        else:
            self.envs = gym.vector.SyncVectorEnv(list(env_fns), copy=True)
        self.num_envs = self.envs.num_envs
        self.action_noise = float(action_noise)
        self.prior_prob = float(prior_prob)
        self.rng = np.random.default_rng(seed)
        self._seed = seed
        self._obs: np.ndarray | None = None
        self._tracks: list[_Track] = []
        self._pending_reset = np.zeros(self.num_envs, bool)
        self._use_prior = np.zeros(self.num_envs, bool)
        self._last_goal: np.ndarray | None = None
        self._ep_len = np.zeros(self.num_envs, int)

    @classmethod
    def from_id(
        cls, env_id: str, num_envs: int = 1, num_workers: int = 1, env_kwargs: dict[str, Any] | None = None, **kw: Any
    ) -> "VectorEnvCollector":
        """Build from a registered env id; with ``num_workers > 1`` there are ``num_workers`` envs."""
        n = num_workers if num_workers > 1 else num_envs
        kwargs = dict(env_kwargs or {})

        def make() -> gym.Env:
            import freemusco_envs  # noqa: F401  (registers the ids in subprocesses)
            from latent_controller.threads import limit_blas_threads

            limit_blas_threads(1)  # one core per env process

            return gym.make(env_id, **kwargs)

        return cls([make] * n, num_workers=num_workers, **kw)

    def _start(self) -> None:
        obs, info = self.envs.reset(seed=self._seed)
        self._obs = obs
        self._tracks = [_Track(info["sim_state"][j]) for j in range(self.num_envs)]
        self._last_goal = np.array(info["goal_vector"], dtype=np.float64)
        self._use_prior = self.rng.random(self.num_envs) < self.prior_prob
        self._ep_len[:] = 0

    def collect(self, policy_fn: PolicyFn, n_steps: int) -> CollectResult:
        """Step all envs until at least ``n_steps`` transitions are gathered."""
        if self._obs is None:
            self._start()
        segments: list[Segment] = []
        n = 0
        lengths: list[int] = []
        falls = 0
        unstable_count = 0
        speed_err: list[np.ndarray] = []
        energies: list[np.ndarray] = []
        while n < n_steps:
            actions = np.asarray(policy_fn(self._obs, self._use_prior), dtype=np.float32)
            if self.action_noise > 0:
                actions = actions + self.rng.normal(0.0, self.action_noise, actions.shape).astype(np.float32)
            np.clip(actions, 0.0, 1.0, out=actions)
            obs, _, term, trunc, info = self.envs.step(actions)
            sim = info["sim_state"]
            goal = info["goal_vector"]
            unstable = info.get("unstable", np.zeros(self.num_envs, bool)) & info.get("_unstable", True)
            fallen = info.get("fallen", np.zeros(self.num_envs, bool)) & info.get("_fallen", True)
            energy = info.get("energy", np.zeros(self.num_envs))
            speed = info.get("root_speed", np.zeros(self.num_envs))
            redraw = np.zeros(self.num_envs, bool)
            for j in range(self.num_envs):
                if self._pending_reset[j]:  # reset step: no transition, new segment from the reset state
                    self._tracks[j] = _Track(sim[j])
                    self._ep_len[j] = 0
                    redraw[j] = True
                    continue
                done = bool(term[j] or trunc[j])
                if unstable[j]:
                    unstable_count += 1
                else:
                    self._tracks[j].add(actions[j], energy[j], goal[j], sim[j])
                    n += 1
                    self._ep_len[j] += 1
                    speed_err.append(abs(speed[j] - math.hypot(goal[j][0], goal[j][1])))
                    energies.append(energy[j])
                if done:
                    seg = self._tracks[j].segment()
                    if seg is not None:
                        seg.fell = bool(fallen[j]) or bool(unstable[j])
                        segments.append(seg)
                    self._tracks[j] = _Track(sim[j])  # placeholder until the reset step
                    lengths.append(int(self._ep_len[j]))
                    falls += int(bool(fallen[j]) or bool(unstable[j]))
                elif not np.array_equal(goal[j], self._last_goal[j]):
                    redraw[j] = True
            # the env resamples its goal after a step, so a new goal shows up in the next step's
            # info (the mode is redrawn one step late, which does not matter for exploration)
            self._last_goal = np.array(goal, dtype=np.float64)
            if redraw.any():
                self._use_prior[redraw] = self.rng.random(int(redraw.sum())) < self.prior_prob
            self._pending_reset = np.logical_or(term, trunc)
            self._obs = obs
        for j in range(self.num_envs):  # hand over unfinished segments; continue from their last state
            seg = self._tracks[j].segment()
            if seg is not None:
                segments.append(seg)
                self._tracks[j] = _Track(seg.states[-1])
        stats = {
            "transitions": float(n),
            "episodes": float(len(lengths)),
            "fall_rate": falls / len(lengths) if lengths else float("nan"),
            "falls_per_1k_steps": 1000.0 * falls / max(n, 1),
            "episode_length": float(np.mean(lengths)) if lengths else float("nan"),
            "speed_error": float(np.mean(speed_err)) if speed_err else float("nan"),
            "energy": float(np.mean(energies)) if energies else float("nan"),
            "unstable": float(unstable_count),
        }
        return CollectResult(segments, n, stats)

    def get_attr(self, name: str) -> Any:
        """Attribute of the first env (works for sync and async vector envs)."""
        return self.envs.get_attr(name)[0]

    def set_env_attr(self, name: str, value: Any) -> None:
        """Set an attribute of every env (e.g. the curriculum's ``goal_sampler``)."""
        self.envs.set_attr(name, [value] * self.num_envs)

    def close(self) -> None:
        self.envs.close()
