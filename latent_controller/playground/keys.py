"""The playground's keys as a pure state machine: key name -> new :class:`PlayState` (no MuJoCo).

Key names are upper-case letters, ``SPACE``, ``LEFT`` and ``RIGHT`` (the names a key script uses);
:func:`glfw_key_name` turns the GLFW key codes the MuJoCo viewer reports into these names.

=====  ==============================================================================
key    effect
=====  ==============================================================================
R      reset the character (the goal stays)
SPACE  pause / resume
Q      low speed (``KeyConfig.speeds["low"]``); the key of the speed in force -> stand
Z      medium speed; again -> stand
E      high speed; again -> stand
LEFT   turn the travel direction left (counter-clockwise) by ``KeyConfig.turn``
RIGHT  turn it right
O      energy target down by ``KeyConfig.energy_step`` W/kg
L      energy target up
B      rest posture as the goal posture
N      a (new) recorded goal posture
V      latent from the posterior (goal-conditioned) <-> from the prior (goal ignored)
U      muscles coloured by activation on / off
=====  ==============================================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

SPEED_KEYS = {"Q": "low", "Z": "medium", "E": "high"}
KEY_NAMES = ("R", "SPACE", "Q", "Z", "E", "LEFT", "RIGHT", "O", "L", "B", "N", "V", "U")

# GLFW key codes (glfw.KEY_*): letters are their upper-case ASCII codes
_GLFW_SPECIAL = {32: "SPACE", 262: "RIGHT", 263: "LEFT"}


def glfw_key_name(code: int) -> str | None:
    """The playground name of a GLFW key code, or None for a key the playground does not use."""
    name = _GLFW_SPECIAL.get(code) or (chr(code) if 65 <= code <= 90 else None)
    return name if name in KEY_NAMES else None


@dataclass(frozen=True)
class KeyConfig:
    """What the keys set: speed levels (m/s), turn step (rad), energy step and range (W/kg)."""

    speeds: dict[str, float] = field(default_factory=lambda: {"low": 0.6, "medium": 1.3, "high": 2.5})
    turn: float = math.pi / 4
    energy_step: float = 2.0
    energy_range: tuple[float, float] = (0.0, 30.0)
    speed_max: float = math.inf  # the env's top goal speed: levels above it are cut to it

    @classmethod
    def for_env(cls, goal_ranges: dict[str, Any], **overrides: Any) -> "KeyConfig":
        """Levels cut to an env's ``goal_ranges`` (speed and energy)."""
        return cls(energy_range=tuple(map(float, goal_ranges["energy"])),
                   speed_max=float(goal_ranges["speed"][1]), **overrides)


@dataclass(frozen=True)
class PlayState:
    """Everything the keys control. ``speed_level`` None means standing; ``posture`` 0 is the rest
    posture and k > 0 the recorded posture of the k-th N press (every press asks for a new one)."""

    speed_level: str | None = None
    direction: float = 0.0
    energy: float = 0.0
    posture: int = 0
    posture_draws: int = 0
    prior: bool = False
    paused: bool = False
    muscles: bool = False

    def goal(self, cfg: KeyConfig) -> dict[str, float]:
        """The env goal (``set_goal`` keys) of this state, without the posture."""
        speed = 0.0 if self.speed_level is None else min(cfg.speeds[self.speed_level], cfg.speed_max)
        return {"speed": float(speed), "direction": float(self.direction), "energy": float(self.energy)}


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def press(state: PlayState, key: str, cfg: KeyConfig) -> tuple[PlayState, bool]:
    """Apply one key: ``(new state, reset wanted)``. An unknown key name raises ``ValueError``."""
    k = key.upper()
    if k == "R":
        return state, True
    if k in SPEED_KEYS:
        level = SPEED_KEYS[k]
        return replace(state, speed_level=None if state.speed_level == level else level), False
    lo, hi = cfg.energy_range
    changes: dict[str, Any] = {
        "SPACE": {"paused": not state.paused},
        "LEFT": {"direction": _wrap(state.direction + cfg.turn)},
        "RIGHT": {"direction": _wrap(state.direction - cfg.turn)},
        # rounded so that repeated steps land on the grid (0.1 + 0.2 drift would leave the range)
        "O": {"energy": round(max(lo, state.energy - cfg.energy_step), 6)},
        "L": {"energy": round(min(hi, state.energy + cfg.energy_step), 6)},
        "B": {"posture": 0},
        "N": {"posture": state.posture_draws + 1, "posture_draws": state.posture_draws + 1},
        "V": {"prior": not state.prior},
        "U": {"muscles": not state.muscles},
    }.get(k)  # type: ignore[assignment]
    if changes is None:
        raise ValueError(f"unknown key {key!r} (keys: {', '.join(KEY_NAMES)})")
    return replace(state, **changes), False
