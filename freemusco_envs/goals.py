"""Locomotion goals: what the character is asked to do, their valid ranges and random sampling.

A goal has five parts: target ``speed`` (m/s) along a travel ``direction`` (rad, world frame),
a ``facing`` direction (rad, world frame; defaults to the travel direction), a target metabolic
``energy`` rate (W/kg; default 0, i.e. "as cheap as you can") and a target ``pose`` (joint angles
of the non-root joints in radians; default the rest pose).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

GOAL_KEYS = ("speed", "direction", "facing", "energy", "pose")
ENERGY_INDEX = 4  # position of energy / energy_scale in the goal vector and the goal features
POSTURE_START = ENERGY_INDEX + 1  # the posture features fill the rest of both


@dataclass(frozen=True)
class Goal:
    """One locomotion goal (see the module docstring for units)."""

    speed: float = 0.0
    direction: float = 0.0
    facing: float | None = None
    energy: float = 0.0
    pose: np.ndarray | None = field(default=None, compare=False)

    @property
    def facing_angle(self) -> float:
        return self.direction if self.facing is None else self.facing

    def as_dict(self) -> dict[str, Any]:
        return {
            "speed": self.speed,
            "direction": self.direction,
            "facing": self.facing_angle,
            "energy": self.energy,
            "pose": None if self.pose is None else np.asarray(self.pose).copy(),
        }


@dataclass(frozen=True)
class GoalRanges:
    """Valid ranges of each goal key for one character."""

    speed: tuple[float, float]
    energy: tuple[float, float]
    pose_joints: tuple[str, ...]
    pose_low: np.ndarray
    pose_high: np.ndarray
    direction: tuple[float, float] = (-2 * math.pi, 2 * math.pi)
    facing: tuple[float, float] = (-2 * math.pi, 2 * math.pi)

    def as_dict(self) -> dict[str, Any]:
        return {
            "speed": self.speed,
            "direction": self.direction,
            "facing": self.facing,
            "energy": self.energy,
            "pose": {n: (float(lo), float(hi)) for n, lo, hi in zip(self.pose_joints, self.pose_low, self.pose_high)},
        }

    def _check_scalar(self, key: str, value: Any) -> float:
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"goal '{key}' must be a number, got {value!r}") from None
        lo, hi = getattr(self, key)
        if not math.isfinite(value) or not lo <= value <= hi:
            raise ValueError(f"goal '{key}' = {value} is outside its valid range [{lo}, {hi}]")
        return value

    def _check_pose(self, pose: Any, default: np.ndarray) -> np.ndarray:
        if isinstance(pose, Mapping):
            out = default.copy()
            index = {n: i for i, n in enumerate(self.pose_joints)}
            for name, angle in pose.items():
                if name not in index:
                    raise ValueError(f"goal 'pose' names unknown joint '{name}' (known: {', '.join(self.pose_joints)})")
                out[index[name]] = float(angle)
        else:
            out = np.asarray(pose, dtype=np.float64).reshape(-1)
            if out.shape != default.shape:
                raise ValueError(f"goal 'pose' must have {default.size} joint angles (one per pose joint), got {out.size}")
        bad = ~np.isfinite(out) | (out < self.pose_low - 1e-9) | (out > self.pose_high + 1e-9)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"goal 'pose' joint '{self.pose_joints[i]}' = {out[i]:.3f} rad is outside its range "
                f"[{self.pose_low[i]:.3f}, {self.pose_high[i]:.3f}]"
            )
        return out

    def make(self, values: Mapping[str, Any], default_pose: np.ndarray, base: Goal | None = None) -> Goal:
        """Validate ``values`` (any subset of GOAL_KEYS) into a Goal; missing keys come from
        ``base`` if given, else from the defaults."""
        unknown = set(values) - set(GOAL_KEYS)
        if unknown:
            raise ValueError(f"unknown goal key(s) {sorted(unknown)}; valid keys: {list(GOAL_KEYS)}")
        goal = base if base is not None else Goal(pose=default_pose.copy())
        kw: dict[str, Any] = {}
        for key in ("speed", "direction", "energy"):
            if key in values:
                kw[key] = self._check_scalar(key, values[key])
        if "facing" in values:
            kw["facing"] = None if values["facing"] is None else self._check_scalar("facing", values["facing"])
        elif "direction" in values and base is not None and base.facing is not None:
            kw["facing"] = None  # a new travel direction without a facing means "face where you go"
        if "pose" in values:
            kw["pose"] = default_pose.copy() if values["pose"] is None else self._check_pose(values["pose"], default_pose)
        return replace(goal, **kw)


@dataclass
class GoalSampler:
    """Random goals for training, configured by the env YAML's ``goal_sampling`` block."""

    ranges: GoalRanges
    p_stand: float = 0.1
    p_independent_facing: float = 0.2
    p_random_pose: float = 0.0
    pose_noise: float = 0.2
    pose_noise_joints: tuple[str, ...] = ()
    pose_joint_share: float = 1.0  # < 1: each listed joint is noised with this probability (at least one)

    def __post_init__(self) -> None:
        for name in ("p_stand", "p_independent_facing", "p_random_pose"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"goal_sampling.{name} must lie in [0, 1], got {v!r}")
        if not 0.0 < self.pose_joint_share <= 1.0:
            raise ValueError(f"goal_sampling.pose_joint_share must lie in (0, 1], got {self.pose_joint_share!r}")
        if self.pose_noise < 0:
            raise ValueError(f"goal_sampling.pose_noise must be >= 0, got {self.pose_noise!r}")

    def sample(self, rng: np.random.Generator, default_pose: np.ndarray) -> Goal:
        lo, hi = self.ranges.speed
        speed = 0.0 if rng.random() < self.p_stand else float(rng.uniform(lo, hi))
        direction = float(rng.uniform(-math.pi, math.pi))
        facing = float(rng.uniform(-math.pi, math.pi)) if rng.random() < self.p_independent_facing else None
        energy = float(rng.uniform(*self.ranges.energy))
        pose = default_pose.copy()
        if self.p_random_pose > 0 and rng.random() < self.p_random_pose:
            mask = np.array([any(k in n for k in self.pose_noise_joints) for n in self.ranges.pose_joints])
            if self.pose_joint_share < 1.0 and mask.any():  # a few joints asked alone, as an evaluation asks them
                listed = np.flatnonzero(mask)
                keep = listed[rng.random(listed.size) < self.pose_joint_share]
                mask = np.zeros_like(mask)
                mask[keep if keep.size else rng.choice(listed, 1)] = True
            pose = pose + mask * rng.normal(0.0, self.pose_noise, size=pose.shape)
            pose = np.clip(pose, self.ranges.pose_low, self.ranges.pose_high)
        return Goal(speed=speed, direction=direction, facing=facing, energy=energy, pose=pose)


def goal_vector(goal: Goal, energy_scale: float, posture: np.ndarray) -> np.ndarray:
    """World-frame goal vector ``[vx, vy, cos facing, sin facing, energy/energy_scale, posture...]``."""
    f = goal.facing_angle
    head = [goal.speed * math.cos(goal.direction), goal.speed * math.sin(goal.direction), math.cos(f), math.sin(f),
            goal.energy / energy_scale]
    return np.concatenate([np.asarray(head), posture])
