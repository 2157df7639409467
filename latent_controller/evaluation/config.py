"""What an evaluation runs: the sections (:data:`SECTIONS`) and the durations (s), counts and goals of
every test condition (:class:`EvalConfig`; ``EvalConfig.quick()`` for a fast smoke run), with the
default commanded speeds of a character (:func:`default_speeds`) and its runtime target postures
(:func:`posture_conditions`, from ``configs/evaluation/postures.yaml``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np


SECTIONS = ("speed", "direction", "robustness", "energy_gait", "posture", "latent", "throughput")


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
    posture_speeds: tuple[float, ...] = (0.0, 1.0)
    posture_s: float = 8.0  # the target posture (or the rest pose) asked this long after the settle
    posture_window_s: float = 4.0  # joint angles averaged over the last part of posture_s
    posture_episodes: int = 2  # per condition and speed, each with its own reset seed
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
            robust_episode_s=8.0, gait_s=6.0, gait_window_s=3.0, posture_speeds=(1.0,), posture_s=4.0,
            posture_window_s=2.0, posture_episodes=1, latent_n=5, latent_hold_s=3.0,
            throughput_steps=300, video_s=6.0,
        )
        return replace(base, **overrides)


def default_speeds(character: str, speed_max: float = float("inf")) -> tuple[float, ...]:
    """0.5, 1.0, ..., 3.0 m/s, and up to 4.5 for the ostrich, capped at the goal range."""
    from freemusco_envs.characters.morphology import base_character

    top = 4.5 if base_character(character) == "ostrich" else 3.0
    return tuple(v for v in np.round(np.arange(0.5, top + 1e-9, 0.5), 3).tolist() if v <= speed_max + 1e-9)


def posture_conditions(character: str, path: str | Path | None = None) -> dict[str, dict[str, float]]:
    """The character's named target postures (joint -> angle in rad) from ``path`` (default
    ``configs/evaluation/postures.yaml``); empty when the file has none for it."""
    from freemusco_envs.config import ConfigError, config_dir, load_yaml

    path = Path(path) if path is not None else config_dir() / "evaluation" / "postures.yaml"
    from freemusco_envs.characters.morphology import base_character

    data = load_yaml(path).get(base_character(character)) or {}
    out: dict[str, dict[str, float]] = {}
    for name, joints in data.items():
        if not isinstance(joints, dict) or not joints:
            raise ConfigError(f"{path}: {character}.{name} must map joint names to angles (rad)")
        try:
            out[str(name)] = {str(j): float(a) for j, a in joints.items()}
        except (TypeError, ValueError):
            raise ConfigError(f"{path}: {character}.{name} has a non-numeric angle") from None
    return out
