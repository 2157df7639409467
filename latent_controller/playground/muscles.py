"""Muscles coloured by activation: each muscle's tendon path goes from blue (0) to red (1).

MuJoCo's own ``mjVIS_ACTIVATION`` flag barely changes these thin via-point tendons, so the colour is
written into ``model.tendon_rgba`` and the paths drawn ``WIDEN`` times wider (``tendon_width``);
both are visual only (no physics reads them) and ``restore`` puts them back.
"""

from __future__ import annotations

import mujoco
import numpy as np

LOW = np.array([0.15, 0.3, 0.95, 1.0])   # activation 0
HIGH = np.array([1.0, 0.1, 0.05, 1.0])   # activation 1
WIDEN = 2.0


def activation_rgba(activation: np.ndarray) -> np.ndarray:
    """``(n, 4)`` colours of activations in [0, 1] (clipped), blue to red."""
    a = np.clip(np.asarray(activation, dtype=float), 0.0, 1.0)[:, None]
    return (1.0 - a) * LOW + a * HIGH


class MusclePainter:
    """Writes activation colours into a model's tendon colours, and puts the originals back."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.base_rgba = model.tendon_rgba.copy()
        self.base_width = model.tendon_width.copy()
        muscle = model.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON
        self.actuators = np.flatnonzero(muscle)
        self.tendons = model.actuator_trnid[self.actuators, 0]
        adr = model.actuator_actadr[self.actuators]
        self.act_adr = np.where(adr >= 0, adr, -1)

    def activations(self, data: mujoco.MjData) -> np.ndarray:
        """Activation of each tendon-driven actuator (its control where it has no activation state)."""
        has_act = self.act_adr >= 0
        out = data.ctrl[self.actuators].astype(float)
        out[has_act] = data.act[self.act_adr[has_act]]
        return out

    def paint(self, data: mujoco.MjData) -> None:
        self.model.tendon_rgba[self.tendons] = activation_rgba(self.activations(data))
        self.model.tendon_width[self.tendons] = WIDEN * self.base_width[self.tendons]

    def restore(self) -> None:
        self.model.tendon_rgba[:] = self.base_rgba
        self.model.tendon_width[:] = self.base_width
