"""The episode runner: the locomotion env with a fixed initial heading (:func:`make_env`), a
:class:`Runner` that steps it with a policy and applies goals through ``set_goal``, and the
per-step record of a rollout (:class:`Trace`), all read from MuJoCo and the env's ``info``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np


Policy = Callable[[np.ndarray], Any]
Decode = Callable[[np.ndarray, np.ndarray], Any]


def make_env(character: str, **kwargs: Any):
    """The registered locomotion env with a fixed initial heading (kwargs go to gymnasium.make)."""
    import freemusco_envs  # noqa: F401  (registers the ids)
    from freemusco_envs.registration import make_character_env

    kwargs.setdefault("random_initial_heading", False)
    return make_character_env(character, **kwargs)


def to_action(a: Any, n: int) -> np.ndarray:
    """A policy's output (numpy or torch) as the env's flat float32 action of ``n`` values (one
    per muscle; two per motor in a torque twin)."""
    if hasattr(a, "detach"):
        a = a.detach().cpu().numpy()
    a = np.asarray(a, dtype=np.float32).reshape(-1)
    if a.size != n:
        raise ValueError(f"policy returned {a.size} values, the env takes {n}")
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
    velocity: list = field(default_factory=list)  # root linear velocity, world xy (m/s)
    facing: list = field(default_factory=list)
    height: list = field(default_factory=list)
    up: list = field(default_factory=list)  # z of the root's z axis: 1 upright, 0 lying
    energy: list = field(default_factory=list)
    contacts: list = field(default_factory=list)
    effector_pos: list = field(default_factory=list)
    goal_dir: list = field(default_factory=list)
    fallen: bool = False
    unstable: bool = False

    def __len__(self) -> int:
        return len(self.velocity)

    @property
    def speed(self) -> np.ndarray:
        """Horizontal root speed per step (m/s): the norm of ``velocity``."""
        return np.hypot(*self.arr("velocity").T)

    @property
    def fell(self) -> bool:
        return self.fallen or self.unstable

    def arr(self, key: str) -> np.ndarray:
        a = np.asarray(getattr(self, key), dtype=bool if key == "contacts" else float)
        if a.size == 0:  # keep the per-step shape of an empty record
            tail = {"xy": (2,), "velocity": (2,), "contacts": (len(self.names),), "effector_pos": (len(self.names), 3)}.get(key, ())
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
        # a sampled run-time latent repeats with the episode's seed (as in the probe and milestones):
        # the controller's own generator is unseeded, so without this no evaluation would repeat
        owner = getattr(self.policy, "__self__", None)
        if hasattr(owner, "set_latent_noise"):
            owner.set_latent_noise(seed=int(seed))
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
        u, pol, nm = self.u, policy or self.policy, self.u.action_space.shape[0]
        for k in range(n_steps):
            if schedule and k in schedule:
                self.set_goal(**schedule[k])
            a = to_action(pol(self.obs), nm)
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
        tr.velocity.append(info["root_velocity"])
        tr.facing.append(info["facing"])
        tr.height.append(info["root_height"])
        tr.up.append(float(d.xmat[1][8]))
        tr.energy.append(info["energy"])
        c = info["contacts"]
        tr.contacts.append([bool(c[n]) for n in self.names])
        tr.effector_pos.append(d.geom_xpos[self._geom_ids].copy())
        gv = info["goal_vector"]
        tr.goal_dir.append(math.atan2(gv[3], gv[2]))

    def trace(self) -> Trace:
        return Trace(dt=self.dt, names=self.names)
