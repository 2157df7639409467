"""Metabolic-equivalent energy of joint torque motors, in pure numpy (no MuJoCo import).

The torque twin of a character (``FreeMusco/<Character>Torque-v0``) reports its energy in the
units of the muscle model (:mod:`freemusco_envs.energy`), so that goals, the energy objective and
the world model's energy head stay the same::

    rate (W/kg) = Σ_motors max(τ·ω, 0) / efficiency / body_mass + basal_rate

with ``τ`` the motor's joint torque (N·m; MuJoCo's ``actuator_force`` at gear 1) and ``ω`` its
joint velocity (rad/s; ``actuator_velocity``). Only positive mechanical power costs energy:
negative work is absorbed for free and holding a torque at rest costs nothing, the usual
idealisation of motors. ``efficiency`` 0.25 is the muscle's delta efficiency of positive work
(Margaria 1968), the same 1 : 0.25 ratio the Bhargava model puts between mechanical work and
shortening heat; ``basal_rate`` is the muscle model's (``energy_model.basal_rate``, 1.2 W/kg).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from freemusco_envs.energy import BASAL_RATE

__all__ = ["MOTOR_EFFICIENCY", "MotorEnergyModel"]

MOTOR_EFFICIENCY = 0.25


class MotorEnergyModel:
    """Energy rate of ``n_motors`` torque motors on a body of ``body_mass`` kg (see the module
    docstring). Arrays are shaped ``(..., n_motors)``: e.g. the ``(n_substeps, n_motors)`` stack
    of substep samples the env collects per control step."""

    def __init__(self, n_motors: int, body_mass: float, efficiency: float = MOTOR_EFFICIENCY,
                 basal: float = BASAL_RATE) -> None:
        if not (body_mass > 0):
            raise ValueError(f"body_mass must be > 0, got {body_mass!r}")
        if not (0 < efficiency <= 1):
            raise ValueError(f"efficiency must lie in (0, 1], got {efficiency!r}")
        self.n_motors = int(n_motors)
        self.body_mass = float(body_mass)
        self.efficiency = float(efficiency)
        self.basal = float(basal)
        self._coef = 1.0 / (self.efficiency * self.body_mass)

    def power(self, torque: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Per-motor metabolic power ``max(τ·ω, 0) / efficiency`` (W)."""
        p = np.asarray(torque, dtype=float) * np.asarray(velocity, dtype=float)
        return np.maximum(p, 0.0) / self.efficiency

    def rate(self, torque: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Whole-body rate (W/kg, basal included), shaped like the leading axes."""
        return self.power(torque, velocity).sum(-1) / self.body_mass + self.basal

    def rate_mean(self, torque: np.ndarray, velocity: np.ndarray) -> float:
        """Mean whole-body rate (W/kg, a float) over the samples of one control step."""
        return float(np.mean(self.rate(torque, velocity)))

    def bind(self, torque: np.ndarray, velocity: np.ndarray) -> Callable[[], float]:
        """A no-argument :meth:`rate_mean` of these ``(T, n_motors)`` arrays' contents at call
        time, with its scratch buffer made once (the env calls it every control step)."""
        if torque.shape != velocity.shape or torque.ndim != 2 or torque.shape[1] != self.n_motors:
            raise ValueError(f"need two (T, {self.n_motors}) arrays, got {torque.shape} and {velocity.shape}")
        scratch = np.empty_like(torque, dtype=float)
        coef, basal, rows = self._coef, self.basal, torque.shape[0]

        def rate() -> float:
            np.multiply(torque, velocity, out=scratch)
            np.maximum(scratch, 0.0, out=scratch)
            return float(scratch.sum()) * coef / rows + basal

        return rate

    def __repr__(self) -> str:
        return (f"MotorEnergyModel(n_motors={self.n_motors}, body_mass={self.body_mass:g} kg, "
                f"efficiency={self.efficiency:g}, basal={self.basal:g} W/kg)")
