"""``LatentController``: prior, posterior and decoder with their normalisers, plus checkpoints.

Numpy API (inference, no grad, float32 out; single ``(D,)`` or batched ``(B, D)`` inputs):

* ``encode(obs) -> z`` unit-norm latent ``normalize(mu_prior + delta_mu + latent_noise * eps)``;
* ``decode(state, z) -> excitations`` (``state`` = the observation's state features);
* ``act(obs) -> excitations`` = ``decode(state, encode(obs))``.

The latent the controller runs with (``latent_noise``, documented choice): ``0`` runs the *mean*
latent ``normalize(mu_prior + delta_mu)``; ``> 0`` runs a *sampled* one, with ``eps ~ N(0, I)``
drawn from the controller's own seeded generator (:meth:`set_latent_noise`). Training sets it to
the latent its policy rollouts optimise (``networks.sigma`` when ``policy.sample_latent``, as the
FreeMusco release and ControlVAE run their controllers) and the checkpoint keeps it, so probes,
evaluation and tasks run the latent that was trained; checkpoints written before this was recorded
load with ``0`` (the mean latent they were probed with).

Goal turns (``max_goal_turn``, documented choice, off by default): a goal whose travel direction or
facing lies more than ``max_goal_turn`` rad from the character's heading is shown to the encoder
rotated to that bound (same speed), so a goal behind the character is approached by turning
toward it at the controller's own pace instead of being asked in one step for a turn it was not
trained on (training asks travel directions within ``goals.direction_range`` of the heading).
:meth:`set_max_goal_turn`; the checkpoint keeps it.

Single observations and batches of up to ``numpy_max_batch`` run on a numpy copy of the weights
(torch's per-op overhead dominates there) when numpy's OpenBLAS uses one thread: call
``latent_controller.threads.limit_threads(1)`` first (~1.5-2k ``act`` calls/s with 256-unit nets
on one core, vs ~1k through torch).

Torch API (training): :meth:`policy_step` (posterior + decoder, differentiable) and
:meth:`explore` (stochastic latent from the prior or posterior, used for collection).

A checkpoint records ``format_version``, the character name, the spec's content hash, the
layout, the config and the network states; :meth:`check_env` refuses an env of another character,
spec or layout with a ``ValueError`` that names the mismatch.
"""

from __future__ import annotations

import argparse
import copy
import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch
from torch import nn

from freemusco_envs.goals import ENERGY_INDEX, POSTURE_START
from freemusco_envs.observation import StateLayout
from latent_controller.file_checks import BadFileError, about_file, read_torch_file
from latent_controller.threads import blas_threads
from latent_controller.networks import MoEDecoder, Posterior, Prior, RunningNorm, kl_divergence, normalize_latent

FORMAT_VERSION = 1

NETWORK_DEFAULTS: dict[str, Any] = {
    "latent_dim": 64,
    "sigma": 0.3,
    "hidden": 256,
    "prior_layers": 3,
    "posterior_layers": 3,
    "decoder_layers": 3,
    "experts": 6,
    "gate_hidden": 64,
    "gate_layers": 2,
    "min_std": 0.01,
    "goal_min_std": 0.1,
    "latent_eps": 1e-6,
    "initial_excitation": None,
    "unit_prior": False,
}


def character_spec(env: Any) -> Any:
    """The env's CharacterSpec (``spec_character``, or ``spec`` when that has a content hash)."""
    u = env.unwrapped
    spec = getattr(u, "spec_character", None)
    if spec is None and hasattr(getattr(u, "spec", None), "content_hash"):
        spec = u.spec
    return spec


def env_metadata(env: Any) -> dict[str, Any]:
    """What a controller must agree on with an env (name, spec hash, layout, dims, timing)."""
    u = env.unwrapped
    spec = character_spec(env)
    layout: StateLayout = u.layout
    return {
        "character": str(u.character_name),
        "spec_hash": None if spec is None else str(spec.content_hash),
        "layout": {"n_bodies": int(layout.n_bodies), "n_muscles": int(layout.n_muscles)},
        "state_dim": int(u.state_dim),
        "goal_dim": int(u.goal_dim),
        "action_dim": int(np.prod(env.action_space.shape)),
        "dt": float(u.dt),
        "energy_scale": float(u.energy_scale),
        "target_height": float(u.target_height),
    }


def _np_elu(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0, x, np.expm1(np.minimum(x, 0.0)))


class _NumpyInference:
    """Float32 numpy copy of the inference path for single observations and small batches:
    torch's per-op overhead dominates there, numpy's GEMV does not have it (~3x faster)."""

    def __init__(self, ctrl: "LatentController") -> None:
        f = lambda t: t.detach().cpu().numpy().astype(np.float32, copy=True)  # noqa: E731
        self.sd = ctrl.state_dim
        self.eps = ctrl.latent_eps
        self.s_mean, self.s_std, self.s_clip = f(ctrl.state_norm.mean), f(ctrl.state_norm.std), ctrl.state_norm.clip
        self.g_mean, self.g_std, self.g_clip = f(ctrl.goal_norm.mean), f(ctrl.goal_norm.std), ctrl.goal_norm.clip

        def seq(net: nn.Sequential) -> list[tuple[np.ndarray, np.ndarray]]:
            return [(f(m.weight).T.copy(), f(m.bias)) for m in net if isinstance(m, nn.Linear)]

        self.prior = seq(ctrl.prior.net)
        self.unit_prior = ctrl.prior.unit
        self.post = seq(ctrl.posterior.net)
        self.gate = seq(ctrl.decoder.gate)
        self.experts = [(f(l.weight), f(l.bias), l.n_experts, l.out_dim) for l in [*ctrl.decoder.layers, ctrl.decoder.out]]

    @staticmethod
    def _mlp(x: np.ndarray, layers: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        for i, (w, b) in enumerate(layers):
            x = x @ w + b
            if i < len(layers) - 1:
                x = _np_elu(x)
        return x

    def norm_state(self, s: np.ndarray) -> np.ndarray:
        return np.clip((s - self.s_mean) / self.s_std, -self.s_clip, self.s_clip)

    def prior_mean(self, s: np.ndarray) -> np.ndarray:
        mu = self._mlp(s, self.prior)
        if self.unit_prior:
            mu = mu / np.maximum(np.linalg.norm(mu, axis=1, keepdims=True), self.eps)
        return mu

    def encode(self, obs: np.ndarray, noise: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        s = self.norm_state(obs[:, : self.sd])
        g = np.clip((obs[:, self.sd :] - self.g_mean) / self.g_std, -self.g_clip, self.g_clip)
        z = self.prior_mean(s) + self._mlp(np.concatenate([s, g], 1), self.post)
        if noise is not None:
            z = z + noise
        z = z / np.maximum(np.linalg.norm(z, axis=1, keepdims=True), self.eps)
        return s, z

    def decode(self, s: np.ndarray, z: np.ndarray) -> np.ndarray:
        gate = self._mlp(np.concatenate([s, z], 1), self.gate)
        gate = np.exp(gate - gate.max(1, keepdims=True))
        gate /= gate.sum(1, keepdims=True)
        h = s
        last = len(self.experts) - 1
        for i, (w, b, ne, od) in enumerate(self.experts):
            y = (np.concatenate([h, z], 1) @ w).reshape(-1, ne, od) + b
            h = np.einsum("be,beo->bo", gate, y)
            h = _np_elu(h) if i < last else 0.5 * (1.0 + np.tanh(0.5 * h))  # sigmoid without exp overflow
        return h.astype(np.float32, copy=False)


class LatentController(nn.Module):
    """Latent skill controller (prior ``p(z|s)``, posterior ``q(z|s,g)``, MoE decoder ``pi(a|s,z)``)
    for one character; see the module docstring for the API."""

    def __init__(self, meta: Mapping[str, Any], network_config: Mapping[str, Any] | None = None,
                 config: Mapping[str, Any] | None = None) -> None:
        super().__init__()
        cfg = dict(NETWORK_DEFAULTS)
        unknown = set(network_config or {}) - set(cfg)
        if unknown:
            raise ValueError(f"networks config: unknown key(s) {sorted(unknown)} (valid: {sorted(cfg)})")
        cfg.update(network_config or {})
        self.meta = dict(meta)
        self.network_config = cfg
        self.config = copy.deepcopy(dict(config)) if config is not None else {}
        self.layout = StateLayout(**self.meta["layout"])
        if self.layout.state_dim != self.meta["state_dim"] or self.layout.goal_dim != self.meta["goal_dim"]:
            raise ValueError(
                f"layout {self.meta['layout']} implies state_dim {self.layout.state_dim} / goal_dim "
                f"{self.layout.goal_dim}, metadata says {self.meta['state_dim']} / {self.meta['goal_dim']}"
            )
        sd, gd, ad = self.layout.state_dim, self.layout.goal_dim, int(self.meta["action_dim"])
        ld, h = int(cfg["latent_dim"]), int(cfg["hidden"])
        self.sigma = float(cfg["sigma"])
        self.latent_eps = float(cfg["latent_eps"])
        self.state_norm = RunningNorm(sd, min_std=cfg["min_std"])
        self.goal_norm = RunningNorm(gd, min_std=cfg["goal_min_std"])
        self.prior = Prior(sd, ld, h, int(cfg["prior_layers"]), unit=bool(cfg["unit_prior"]), eps=self.latent_eps)
        self.posterior = Posterior(sd, gd, ld, h, int(cfg["posterior_layers"]))
        self.decoder = MoEDecoder(sd, ld, ad, h, int(cfg["decoder_layers"]), int(cfg["experts"]),
                                  int(cfg["gate_hidden"]), int(cfg["gate_layers"]), cfg["initial_excitation"])
        self.bf16 = False  # bfloat16 autocast of the MLPs in policy_step (training only)
        self.latent_noise = 0.0  # std of the run-time latent noise (0: the mean latent); see the module doc
        self._latent_rng = np.random.default_rng()
        self.max_goal_turn = 0.0  # rad; 0 = goals shown as they are (see the module doc)
        self.numpy_max_batch = 4  # numpy inference path for CPU batches up to this size (faster below ~8)
        self._np: _NumpyInference | None = None
        self._np_key: tuple[int, ...] | None = None

    # ------------------------------------------------------------------ properties
    @property
    def state_dim(self) -> int:
        return self.layout.state_dim

    @property
    def goal_dim(self) -> int:
        return self.layout.goal_dim

    @property
    def latent_dim(self) -> int:
        return int(self.network_config["latent_dim"])

    @property
    def action_dim(self) -> int:
        return int(self.meta["action_dim"])

    @property
    def character(self) -> str:
        return str(self.meta["character"])

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_env(cls, env: Any, config: Mapping[str, Any] | None = None) -> "LatentController":
        """Build for ``env``; ``config`` is a full training config (its ``networks`` block is used)
        or just a networks block."""
        config = dict(config or {})
        full = "networks" in config
        meta = env_metadata(env)
        meta["env_id"] = getattr(getattr(env.unwrapped, "spec", None), "id", None)
        ctrl = cls(meta, config["networks"] if full else config, config if full else None)
        if full and config.get("policy", {}).get("sample_latent"):
            ctrl.set_latent_noise(ctrl.sigma)  # run the latent the policy rollouts optimise
        return ctrl

    def set_latent_noise(self, noise: float | None = None, seed: int | None = None) -> None:
        """Choose the run-time latent: ``noise`` 0 = the mean latent, > 0 = sampled with that std
        (``None`` keeps the current choice); ``seed`` reseeds the noise generator."""
        if noise is not None:
            n = float(noise)
            if not np.isfinite(n) or n < 0:
                raise ValueError(f"latent_noise must be a finite number >= 0, got {noise!r}")
            self.latent_noise = n
        if seed is not None:
            self._latent_rng = np.random.default_rng(seed)

    def set_max_goal_turn(self, max_turn: float | None = None) -> None:
        """Bound the goal turn the encoder is shown: ``max_turn`` rad > 0 rotates a goal's travel
        direction and facing to at most that far from the heading; 0 shows goals as they are
        (``None`` keeps the current choice)."""
        if max_turn is not None:
            self.max_goal_turn = check_max_goal_turn(max_turn)

    def _limit_turn(self, x: np.ndarray) -> np.ndarray:
        """``x`` (B, state + goal features) with the heading-frame travel direction (goal features
        0-1, a velocity) and facing (2-3, a unit vector) rotated to within ``max_goal_turn``."""
        m = self.max_goal_turn
        if m <= 0 or m >= np.pi:
            return x
        x = x.copy()
        sd = self.state_dim
        for i in (sd, sd + 2):
            u, v = x[:, i].astype(np.float64), x[:, i + 1].astype(np.float64)
            angle, norm = np.arctan2(v, u), np.hypot(u, v)
            over = np.abs(angle) > m
            if over.any():
                a = np.sign(angle[over]) * m
                x[over, i], x[over, i + 1] = norm[over] * np.cos(a), norm[over] * np.sin(a)
        return x

    def _noise(self, batch: int) -> np.ndarray | None:
        return draw_latent_noise(self._latent_rng, self.latent_noise, batch, self.latent_dim)

    def check_env(self, env: Any) -> None:
        """Raise ``ValueError`` naming the first mismatch between this controller and ``env``; for a
        controller read from a file (:meth:`load`) a ``BadFileError`` that also names the file."""
        source = getattr(self, "source", None)  # set by load(): the file a user handed over
        if source is None:
            return self._check_env(env)
        with about_file(source, "controller checkpoint"):
            return self._check_env(env)

    def _check_env(self, env: Any) -> None:
        other = env_metadata(env)
        me = self.meta
        if other["character"] != me["character"]:
            raise ValueError(
                f"controller was trained for character '{me['character']}' but the env is '{other['character']}'"
            )
        if me.get("spec_hash") and other["spec_hash"] and other["spec_hash"] != me["spec_hash"]:
            raise ValueError(
                f"character '{me['character']}' spec changed: controller has spec hash {me['spec_hash'][:12]}…, "
                f"env has {other['spec_hash'][:12]}…"
            )
        for key in ("layout", "state_dim", "goal_dim", "action_dim"):
            if other[key] != me[key]:
                raise ValueError(f"controller {key} {me[key]} does not match the env's {other[key]}")

    # ------------------------------------------------------------------ torch API
    def normalize_inputs(self, state_f: torch.Tensor, goal_f: torch.Tensor | None = None):
        s = self.state_norm(state_f)
        return s, (None if goal_f is None else self.goal_norm(goal_f))

    def policy_step(self, state_f: torch.Tensor, goal_f: torch.Tensor, sample: bool = True,
                    noise: torch.Tensor | None = None, logits: bool = False):
        """Differentiable posterior + decoder step: returns ``(action, kl per sample)``, with
        ``logits`` ``(action, kl, the decoder's pre-sigmoid logits)``. ``sample`` adds
        ``sigma * eps``; ``noise`` (B, latent_dim), if given, is added instead."""
        with torch.autocast(state_f.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            s, g = self.normalize_inputs(state_f, goal_f)
            mu = self.prior(s)
            dmu = self.posterior(s, g)
            z = mu + dmu
            if noise is not None:
                z = z + noise.to(z.dtype)
            elif sample:
                z = z + self.sigma * torch.randn_like(z)
            x = self.decoder.logits(s, normalize_latent(z, self.latent_eps))
        x = x.float()
        a, kl = torch.sigmoid(x), kl_divergence(dmu.float(), self.sigma)
        return (a, kl, x) if logits else (a, kl)

    @torch.no_grad()
    def latent_effect(self, state_f: torch.Tensor, generator: torch.Generator | None = None) -> float:
        """How much the latent moves the decoder at states ``state_f``: mean |a(s, z1) - a(s, z2)|
        for two random unit latents per state over mean |a(s, z1)|. Near 0, the decoder ignores z,
        so neither the goal nor a task's latent can steer the character."""
        s = self.state_norm(state_f)
        z = torch.randn((2, *s.shape[:-1], self.latent_dim), generator=generator).to(s)
        a1, a2 = (self.decoder(s, normalize_latent(zi, self.latent_eps)).float() for zi in z)
        return float((a1 - a2).abs().mean() / a1.abs().mean().clamp_min(1e-8))

    @torch.no_grad()
    def goal_change(self, state_f: torch.Tensor, goal_a: torch.Tensor, goal_b: torch.Tensor) -> dict[str, float]:
        """What replacing the goal features ``goal_a`` by ``goal_b`` (heading frame, one row per state
        of ``state_f``) does to the controller's mean latents: ``effect`` = mean |a(s, b) - a(s, a)|
        of the decoded excitations over mean |a(s, a)|, ``angle_deg`` = the mean angle between the
        two unit latents, ``excitation_a`` / ``excitation_b`` = the mean excitations."""
        s = self.state_norm(state_f)
        mu = self.prior(s)
        za, zb = (normalize_latent(mu + self.posterior(s, self.goal_norm(g)), self.latent_eps) for g in (goal_a, goal_b))
        ea, eb = self.decoder(s, za).float(), self.decoder(s, zb).float()
        angle = torch.rad2deg(torch.arccos((za * zb).sum(-1).clamp(-1.0, 1.0))).mean()
        return {"effect": float((eb - ea).abs().mean() / ea.abs().mean().clamp_min(1e-8)), "angle_deg": float(angle),
                "excitation_a": float(ea.mean()), "excitation_b": float(eb.mean())}

    def goal_effect(self, state_f: torch.Tensor, goal_f: torch.Tensor, generator: torch.Generator | None = None) -> float:
        """How much the goal moves the decoder at states ``state_f``: the goal features ``goal_f``
        (already in each state's heading frame) are shuffled among the states, and the mean
        |a(s, g') - a(s, g)| of the mean latents is taken over mean |a(s, g)| (:meth:`goal_change`).
        Near 0 the controller does the same whatever it is asked (an encoder deaf to the goal, or a
        decoder saturated where the posterior's offset cannot reach it)."""
        perm = torch.randperm(goal_f.shape[0], generator=generator).to(goal_f.device)
        return self.goal_change(state_f, goal_f, goal_f[perm])["effect"]

    def energy_goal_effect(self, state_f: torch.Tensor, goal_f: torch.Tensor, low: float, high: float) -> float:
        """How much the energy goal alone moves the decoder at states ``state_f``: :meth:`goal_change`'s
        effect between the goals ``goal_f`` with their energy feature (scaled units) set to ``low`` and
        to ``high``. Near 0 the controller walks the same whatever energy it is asked."""
        return self.goal_change(state_f, *(with_energy(goal_f, e) for e in (low, high)))["effect"]

    def posture_goal_change(self, state_f: torch.Tensor, goal_f: torch.Tensor, rest_posture: torch.Tensor) -> dict[str, float]:
        """What the posture goals alone do: :meth:`goal_change` between the goals ``goal_f`` with their
        posture features set to ``rest_posture`` and as asked, over the rows whose asked posture is not
        the rest posture (all NaN when none is). Near 0 the encoder is deaf to the posture."""
        asked = (goal_f[..., POSTURE_START:] - rest_posture).abs().amax(-1) > 1e-6
        if not bool(asked.any()):
            return dict.fromkeys(("effect", "angle_deg", "excitation_a", "excitation_b"), math.nan)
        g = goal_f[asked]
        rest = g.clone()
        rest[..., POSTURE_START:] = rest_posture
        return self.goal_change(state_f[asked], rest, g)

    @torch.no_grad()
    def explore(self, state_f: torch.Tensor, goal_f: torch.Tensor, use_prior: torch.Tensor) -> torch.Tensor:
        """Stochastic excitations for collection: ``z ~ p(z|s)`` where ``use_prior`` else ``q(z|s,g)``."""
        s, g = self.normalize_inputs(state_f, goal_f)
        mu = self.prior(s)
        dmu = self.posterior(s, g) * (~use_prior).unsqueeze(-1).to(mu.dtype)
        z = mu + dmu + self.sigma * torch.randn_like(mu)
        return self.decoder(s, normalize_latent(z, self.latent_eps))

    # ------------------------------------------------------------------ numpy API
    def _numpy_path(self, batch: int) -> _NumpyInference | None:
        """The numpy inference copy, rebuilt whenever a parameter or statistic changed."""
        if batch > self.numpy_max_batch or self.state_norm.mean.device.type != "cpu" or blas_threads() != 1:
            return None  # multi-threaded OpenBLAS is slower than torch here: see threads.limit_threads
        key = tuple(t._version for t in (*self.parameters(), *self.buffers()))
        if self._np is None or key != self._np_key:
            self._np = _NumpyInference(self)
            self._np_key = key
        return self._np

    def _array(self, x: np.ndarray, dim: int, what: str) -> tuple[np.ndarray, bool]:
        x = np.asarray(x, dtype=np.float32)
        if x.ndim not in (1, 2) or x.shape[-1] != dim:
            raise ValueError(f"{what} must have shape ({dim},) or (B, {dim}), got {x.shape}")
        return (x[None] if x.ndim == 1 else x), x.ndim == 1

    def _tensor(self, x: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.ascontiguousarray(x)).to(self.state_norm.mean.device)

    @staticmethod
    def _out(a: np.ndarray | torch.Tensor, single: bool) -> np.ndarray:
        if isinstance(a, torch.Tensor):
            a = a.detach().cpu().numpy()
        return a[0] if single else a

    def _encode_t(self, obs: torch.Tensor, noise: np.ndarray | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        sd = self.state_dim
        s, g = self.normalize_inputs(obs[:, :sd], obs[:, sd:])
        z = self.prior(s) + self.posterior(s, g)
        if noise is not None:
            z = z + self._tensor(noise)
        return s, normalize_latent(z, self.latent_eps)

    @torch.inference_mode()
    def encode(self, obs: np.ndarray) -> np.ndarray:
        """Observation(s) (state + goal features) -> unit-norm latent(s): the mean latent, or a
        sampled one when ``latent_noise > 0``."""
        x, single = self._array(obs, self.state_dim + self.goal_dim, "obs")
        x = self._limit_turn(x)
        fast = self._numpy_path(len(x))
        noise = self._noise(len(x))
        z = fast.encode(x, noise)[1] if fast is not None else self._encode_t(self._tensor(x), noise)[1]
        return self._out(z, single)

    @torch.inference_mode()
    def prior_mean(self, state: np.ndarray) -> np.ndarray:
        """State features -> the prior's mean latent(s) ``mu_prior(s)``: what the controller does
        without a goal (unit norm when the prior is on the sphere, ``networks.unit_prior``)."""
        s, single = self._array(state, self.state_dim, "state")
        fast = self._numpy_path(len(s))
        if fast is not None:
            return self._out(fast.prior_mean(fast.norm_state(s)), single)
        return self._out(self.prior(self.state_norm(self._tensor(s))), single)

    @torch.inference_mode()
    def decode(self, state: np.ndarray, z: np.ndarray) -> np.ndarray:
        """State features and latent(s) -> excitations in [0, 1]. ``z`` is projected onto the unit
        sphere here, so any non-zero latent (e.g. from a task policy) is valid."""
        s, single = self._array(state, self.state_dim, "state")
        zz, zsingle = self._array(z, self.latent_dim, "z")
        if single != zsingle:
            raise ValueError("state and z must both be single vectors or both be batches")
        fast = self._numpy_path(len(s))
        if fast is not None:
            zz = zz / np.maximum(np.linalg.norm(zz, axis=1, keepdims=True), self.latent_eps)
            return self._out(fast.decode(fast.norm_state(s), zz), single)
        a = self.decoder(self.state_norm(self._tensor(s)), normalize_latent(self._tensor(zz), self.latent_eps))
        return self._out(a, single)

    @torch.inference_mode()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Observation(s) -> excitations in [0, 1] (:meth:`encode`'s latent, then the decoder)."""
        x, single = self._array(obs, self.state_dim + self.goal_dim, "obs")
        x = self._limit_turn(x)
        fast = self._numpy_path(len(x))
        noise = self._noise(len(x))
        if fast is not None:
            return self._out(fast.decode(*fast.encode(x, noise)), single)
        s, z = self._encode_t(self._tensor(x), noise)
        return self._out(self.decoder(s, z), single)

    # ------------------------------------------------------------------ checkpoints
    def checkpoint(self) -> dict[str, Any]:
        """Everything needed to rebuild this controller (plain types + tensors only)."""
        return {
            "format_version": FORMAT_VERSION,
            "kind": "freemusco.latent_controller",
            "character": self.meta["character"],
            "spec_hash": self.meta.get("spec_hash"),
            "layout": dict(self.meta["layout"]),
            "meta": dict(self.meta),
            "network_config": dict(self.network_config),
            "config": copy.deepcopy(self.config),
            "latent_noise": float(self.latent_noise),
            "max_goal_turn": float(self.max_goal_turn),
            "networks": {k: v.detach().cpu().clone() for k, v in self.state_dict().items()},
        }

    def save(self, path: str | os.PathLike, extra: Mapping[str, Any] | None = None) -> None:
        """Write the checkpoint atomically (temporary file, then ``os.replace``)."""
        data = self.checkpoint()
        if extra:
            data.update(extra)
        atomic_save(data, path)

    @classmethod
    def from_checkpoint(cls, data: Mapping[str, Any], map_location: str | torch.device = "cpu") -> "LatentController":
        """Rebuild from :meth:`checkpoint`'s dict; ``ValueError`` (or ``KeyError``) when it is not one."""
        if not isinstance(data, Mapping) or data.get("kind") != "freemusco.latent_controller":
            held = (f"its keys: {', '.join(map(str, list(data)[:4])) or 'none'}" if isinstance(data, Mapping)
                    else f"it holds a {type(data).__name__}")
            raise ValueError(f"a torch file but not a FreeMusco latent controller checkpoint ({held})")
        if data.get("format_version") != FORMAT_VERSION:
            raise ValueError(
                f"a checkpoint of another format version: format_version {data.get('format_version')} is not "
                f"supported (this code reads {FORMAT_VERSION})"
            )
        ctrl = cls(data["meta"], data["network_config"], data.get("config"))
        try:
            ctrl.load_state_dict(data["networks"])
        except RuntimeError as e:  # torch lists every key on many lines: the first says enough
            raise ValueError(f"a damaged checkpoint: its weights do not fit its network config "
                             f"({str(e).splitlines()[0]})") from None
        ctrl.set_latent_noise(float(data.get("latent_noise", 0.0)))  # older files: the mean latent
        ctrl.set_max_goal_turn(float(data.get("max_goal_turn", 0.0)))  # older files: goals as they are
        ctrl.to(map_location)
        ctrl.eval()
        return ctrl

    @classmethod
    def load(cls, path: str | os.PathLike, map_location: str | torch.device = "cpu", env: Any = None) -> "LatentController":
        """Load a controller (or training) checkpoint; with ``env``, also :meth:`check_env` it. A
        file that is not one (text, truncated, another format version or character, ...) raises
        :class:`~latent_controller.file_checks.BadFileError` naming it; the file is only read."""
        ctrl = cls.read_checkpoint(path, map_location=map_location)[1]
        if env is not None:
            ctrl.check_env(env)
        return ctrl

    @classmethod
    def read_checkpoint(cls, path: str | os.PathLike, training: bool = False,
                        map_location: str | torch.device = "cpu") -> tuple[dict[str, Any], "LatentController"]:
        """The checked checkpoint dict in ``path`` and its controller (which remembers the file
        as ``source``); ``training``: it must also hold training state (a run to resume or
        compact). Every problem raises a ``BadFileError`` naming the file; the file is only read."""
        what = "training checkpoint" if training else "controller checkpoint"
        data = read_torch_file(path, what)
        with about_file(path, what):
            ctrl = cls.from_checkpoint(data, map_location)
        if training and not isinstance(data.get("training"), Mapping):
            raise BadFileError(path, "a controller checkpoint without training state (a shipped controller?), "
                                     "not a training checkpoint")
        ctrl.source = str(path)
        return data, ctrl


def with_energy(goal_f: torch.Tensor, energy_scaled: float | torch.Tensor) -> torch.Tensor:
    """A copy of goal vectors or features with their energy slot set to ``energy_scaled`` (a number,
    or one per row)."""
    g = goal_f.clone()
    g[..., ENERGY_INDEX] = energy_scaled
    return g


def check_max_goal_turn(value: Any) -> float:
    """``value`` as a goal-turn bound in rad (finite, >= 0); ``ValueError`` naming it otherwise."""
    m = float(value)
    if not np.isfinite(m) or m < 0:
        raise ValueError(f"max_goal_turn must be a finite number of radians >= 0, got {value!r}")
    return m


def max_goal_turn_arg(text: str) -> float:
    """``argparse`` type of the CLIs' ``--max-goal-turn``: a bad value is a usage error (exit 2)."""
    try:
        return check_max_goal_turn(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def draw_latent_noise(rng: np.random.Generator, noise: float, batch: int, dim: int) -> np.ndarray | None:
    """The run-time latent noise of one call, ``noise * eps`` of shape (batch, dim), float32; None
    for the mean latent. The one place it is drawn, so a probe can replay an episode's draws."""
    if noise <= 0:
        return None
    return (noise * rng.standard_normal((batch, dim))).astype(np.float32)


def atomic_save(obj: Any, path: str | os.PathLike) -> None:
    """``torch.save`` to a temporary file beside ``path``, then atomically replace ``path``;
    ``bytes`` (an already serialised object) are written as they are."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        if isinstance(obj, bytes):
            tmp.write_bytes(obj)
        else:
            torch.save(obj, tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
