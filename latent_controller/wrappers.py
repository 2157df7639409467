"""The trained decoder as an action space: ``LatentActionWrapper``.

A high-level policy (a task, SB3 PPO, a hand-written script) picks a latent ``z`` every control step;
the decoder ``pi(a | s, z)`` turns it, with the current character state, into muscle excitations
for the wrapped locomotion env.

Action space
    ``Box(-1, 1, (latent_dim,), float32)``. The action is projected onto the unit sphere
    (``z = a / |a|``), so only its direction matters; values outside [-1, 1] are accepted as they
    are (the projection makes the bound irrelevant) and NaN/inf raises ``ValueError``.

Zero action (documented choice)
    A (near-)zero action, ``|a| < zero_tol`` (1e-6), has no direction. It means "default
    behaviour": the prior's mean latent ``mu_prior(s)`` for the current state (projected onto the
    sphere), i.e. what the controller itself would most likely do in this state. Never NaN.

Observation space
    ``Box(-inf, inf, (state_dim,), float32)``: the character state features only (the first
    ``state_dim`` entries of the locomotion observation). The locomotion env's goal features are
    dropped, since a latent-space policy does not follow the low-level goal. Implemented as a
    ``gym.ActionWrapper`` (``action`` = projection + decoding) whose ``reset``/``step`` also slice
    the observation, because the decoder needs the state of the *unsliced* observation the step
    returned (a separate ObservationWrapper would run after the state was already dropped, so the
    two parts must live in one wrapper anyway).

Action modes (documented choice, ``action_mode``)
    ``"direction"`` (default): the action's direction is the latent, ``z = a / |a|`` (the zero
    action: the prior's mean, above). ``"prior_offset"``: the action steers the prior's mean,
    ``z = normalize(mu_prior(s) / |mu_prior(s)| + offset_scale * a)``, as the trained encoder steers
    it with its posterior offset ``delta_mu``; a policy that outputs zeros then does what the
    controller does by itself, and its exploration noise moves the latent by about
    ``offset_scale * std * sqrt(latent_dim)`` instead of over the whole sphere.

Latent noise (documented choice)
    ``latent_noise`` (default: the controller's own, i.e. the latent it was trained with) is the
    std of Gaussian noise added to the unit latent before it is put back on the sphere:
    ``z = normalize(a / |a| + latent_noise * eps)``, as training decodes
    ``normalize(mu + delta_mu + sigma * eps)`` around a unit prior mean. ``0`` decodes the chosen
    direction as it is. The noise comes from the wrapper's own generator, seeded by ``seed`` and
    reseeded by ``reset(seed=...)``.

``info["latent"]`` holds the unit latent used for the step. Decoding uses the controller's numpy
fast path (no autograd) when numpy's BLAS runs one thread (``latent_controller.threads.limit_threads(1)``,
which the task CLIs call), and torch under ``inference_mode`` otherwise.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from latent_controller.controller import LatentController

ZERO_TOL = 1e-6
ACTION_MODES = ("direction", "prior_offset")


def as_controller(controller: LatentController | str | os.PathLike) -> LatentController:
    """A LatentController, loading it when given a checkpoint path."""
    if isinstance(controller, LatentController):
        return controller
    if isinstance(controller, (str, os.PathLike)):
        return LatentController.load(controller)
    raise TypeError(f"controller must be a LatentController or a checkpoint path, got {type(controller).__name__}")


class LatentActionWrapper(gym.ActionWrapper):
    """Latent ``z`` in, muscle excitations out; observation = character state (see module doc)."""

    def __init__(self, env: gym.Env, controller: LatentController | str | os.PathLike,
                 zero_tol: float = ZERO_TOL, latent_noise: float | None = None, seed: int | None = None,
                 action_mode: str = "direction", offset_scale: float = 0.1) -> None:
        super().__init__(env)
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {', '.join(ACTION_MODES)}, got {action_mode!r}")
        if not (isinstance(offset_scale, (int, float)) and np.isfinite(offset_scale) and offset_scale > 0):
            raise ValueError(f"offset_scale must be a finite number > 0, got {offset_scale!r}")
        self.action_mode = action_mode
        self.offset_scale = float(offset_scale)
        self.controller = as_controller(controller)
        self.controller.check_env(env)
        self.controller.eval()
        noise = self.controller.latent_noise if latent_noise is None else latent_noise
        if not (isinstance(noise, (int, float)) and np.isfinite(noise) and noise >= 0):
            raise ValueError(f"latent_noise must be a finite number >= 0, got {latent_noise!r}")
        self.latent_noise = float(noise)
        self._latent_rng = np.random.default_rng(seed)
        self.state_dim = int(self.controller.state_dim)
        self.latent_dim = int(self.controller.latent_dim)
        self.zero_tol = float(zero_tol)
        obs_shape = env.observation_space.shape
        if obs_shape is None or obs_shape[0] < self.state_dim:
            raise ValueError(f"env observation {obs_shape} is shorter than the controller's state_dim {self.state_dim}")
        self.action_space = spaces.Box(-1.0, 1.0, (self.latent_dim,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.state_dim,), np.float32)
        self._state: np.ndarray | None = None
        self.last_latent = np.zeros(self.latent_dim, np.float32)
        self.last_excitation: np.ndarray | None = None

    # ------------------------------------------------------------------ latents
    @property
    def state(self) -> np.ndarray:
        """Current character state features (float32, ``(state_dim,)``)."""
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        return self._state

    def prior_latent(self, state: np.ndarray | None = None) -> np.ndarray:
        """Unit-norm prior mean latent ``mu_prior(s) / |mu_prior(s)|`` (the zero-action default)."""
        s = self.state if state is None else np.asarray(state, np.float32)
        mu = np.asarray(self.controller.prior_mean(s), np.float32)
        n = float(np.linalg.norm(mu))
        if not np.isfinite(n) or n < self.zero_tol:  # degenerate prior: any fixed direction will do
            mu = np.zeros(self.latent_dim, np.float32)
            mu[0], n = 1.0, 1.0
        return mu / n

    def latent(self, action: Any) -> np.ndarray:
        """The unit latent an action stands for (the action mode, zero-action rule, NaN check)."""
        a = np.asarray(action, dtype=np.float32)
        if a.shape != (self.latent_dim,):
            if a.size != self.latent_dim:
                raise ValueError(f"latent action must have shape ({self.latent_dim},), got {np.shape(action)}")
            a = a.reshape(self.latent_dim)  # e.g. (1, latent_dim) from a batched policy
        if not np.isfinite(a).all():
            bad = np.flatnonzero(~np.isfinite(a))
            raise ValueError(f"latent action contains NaN/inf at index {bad.tolist()[:5]}")
        if self.action_mode == "prior_offset":
            z = self.prior_latent() + self.offset_scale * a
            z = z / max(float(np.linalg.norm(z)), self.zero_tol)
        else:
            n = float(np.sqrt(np.dot(a, a)))
            z = self.prior_latent() if n < self.zero_tol else a / n
        if self.latent_noise > 0:
            z = z + (self.latent_noise * self._latent_rng.standard_normal(self.latent_dim)).astype(np.float32)
            z = z / max(float(np.linalg.norm(z)), self.zero_tol)
        return z.astype(np.float32, copy=False)

    def action(self, action: Any) -> np.ndarray:
        z = self.latent(action)
        self.last_latent = z
        exc = self.controller.decode(self.state, z)
        self.last_excitation = exc
        return exc

    # ------------------------------------------------------------------ gym API
    def _keep(self, obs: np.ndarray) -> np.ndarray:
        self._state = np.asarray(obs[: self.state_dim], dtype=np.float32)
        return self._state.copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None:
            self._latent_rng = np.random.default_rng(seed)
        return self._keep(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        info["latent"] = self.last_latent.copy()
        return self._keep(obs), reward, terminated, truncated, info
