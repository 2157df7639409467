"""Differentiable training objectives over time-major tensors (T, B, D).

Two forms compare a predicted sequence with a target sequence under a discount ``gamma``
(``w_t = gamma**t``, t = 0..T-1):

* ``averaged``: ``mean_b | (1/T) sum_t w_t pred_t - (1/T) sum_t w_t target_t |_1`` -- only the
  (discounted) time average must match, so e.g. the speed may oscillate within a gait cycle;
* ``step``: ``mean_b (1/T) sum_t w_t | pred_t - target_t |_1`` -- every step must match.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import torch
from torch.nn import functional as F

from freemusco_envs.goals import ENERGY_INDEX, POSTURE_START
from freemusco_envs.observation import StateLayout
from latent_controller import state_features as sf

TERMS = ("vel", "dir", "height", "up", "pose", "energy")
FORMS = ("averaged", "step")


def discount(T: int, gamma: float, like: torch.Tensor) -> torch.Tensor:
    """``gamma ** arange(T)`` with the dtype and device of ``like``."""
    return gamma ** torch.arange(T, dtype=like.dtype, device=like.device)


def _as_3d(x: torch.Tensor) -> torch.Tensor:
    return x.unsqueeze(-1) if x.dim() == 2 else x


def averaged_loss(pred: torch.Tensor, target: torch.Tensor, gamma: float, reduce: bool = True) -> torch.Tensor:
    """``mean_b || (1/T) sum_t gamma^t pred_t - (1/T) sum_t gamma^t target_t ||_1``; (T, B[, D]).
    ``reduce=False``: the per-sample values (B,)."""
    pred, target = _as_3d(pred), _as_3d(target).expand_as(_as_3d(pred))
    T = pred.shape[0]
    w = discount(T, gamma, pred).view(T, 1, 1)
    diff = (w * pred).sum(0) / T - (w * target).sum(0) / T
    per = diff.abs().sum(-1)
    return per.mean() if reduce else per


def step_loss(pred: torch.Tensor, target: torch.Tensor, gamma: float, reduce: bool = True) -> torch.Tensor:
    """``mean_b (1/T) sum_t gamma^t || pred_t - target_t ||_1``; (T, B[, D]).
    ``reduce=False``: the per-sample values (B,)."""
    pred, target = _as_3d(pred), _as_3d(target).expand_as(_as_3d(pred))
    T = pred.shape[0]
    w = discount(T, gamma, pred).view(T, 1)
    per = (w * (pred - target).abs().sum(-1)).sum(0) / T
    return per.mean() if reduce else per


LOSS_FORMS = {"averaged": averaged_loss, "step": step_loss}


def action_regularization(actions: torch.Tensor, l2: float, l1: float, reduce: bool = True) -> torch.Tensor:
    """ControlVAE's excitation cost ``l2 * sum_d a_d^2 + l1 * sum_d |a_d|``, averaged over (T, B)
    (``reduce=False``: over T only, (B,))."""
    per = l2 * actions.square().sum(-1) + l1 * actions.abs().sum(-1)
    return per.mean() if reduce else per.mean(0)


def logit_penalty(logits: torch.Tensor, margin: float, reduce: bool = True) -> torch.Tensor:
    """``mean relu(|logit| - margin)^2`` over (T, B, A) (``reduce=False``: over T and A, (B,)).
    Keeps the decoder's pre-sigmoid outputs where the sigmoid has a slope: a decoder whose logits
    sit at -20 passes no gradient, so neither the objective nor the goal can move it."""
    per = F.relu(logits.abs() - float(margin)).square()
    return per.mean() if reduce else per.mean(dim=(0, 2))


def saturated_share(logits: torch.Tensor, slope: float = 1e-3) -> float:
    """Share of the excitations whose sigmoid slope ``a (1 - a)`` is below ``slope``."""
    a = torch.sigmoid(logits.detach().float())
    return float((a * (1 - a) < slope).float().mean())


def kl_weight(iteration: int, start: float, end: float, ramp_iterations: int) -> float:
    """KL weight ramped linearly from ``start`` to ``end`` over ``ramp_iterations``, then ``end``."""
    if ramp_iterations <= 0:
        return float(end)
    frac = min(max(iteration / ramp_iterations, 0.0), 1.0)
    return float(start + (end - start) * frac)


@dataclass
class Trajectory:
    """A predicted rollout: ``sim_state`` (T, B, S) = states after each step, ``energy`` (T, B) =
    scaled energy of each step, ``action`` (T, B, A) or None, ``logits`` (T, B, A): the decoder's
    pre-sigmoid outputs, or None."""

    sim_state: torch.Tensor
    energy: torch.Tensor
    action: torch.Tensor | None = None
    logits: torch.Tensor | None = None


def locomotion_objective(
    traj: Trajectory,
    goal: torch.Tensor,
    weights: Mapping[str, float],
    forms: Mapping[str, str],
    gamma: float,
    *,
    layout: StateLayout,
    target_height: float,
    reduce: bool = True,
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Weighted locomotion objective and its (unweighted) terms.

    ``goal``: world-frame goal vectors ``[vx, vy, cos f, sin f, energy_scaled, posture...]``,
    (B, G) or (T, B, G). ``weights`` has one entry per term of :data:`TERMS` (missing = 0) and
    optionally ``action_l2`` / ``action_l1``; ``forms`` maps a term to ``averaged`` or ``step``.
    Terms: vel (root horizontal velocity vs goal velocity), dir (root facing unit vector vs goal
    facing), height (one-sided ``relu(target_height - root height)``), up (root z axis vs world
    up), pose (posture vs goal posture), energy (scaled energy vs goal), and ``action``
    (excitation cost, when the trajectory carries actions). ``reduce=False`` returns per-sample
    values (B,) instead of batch means.
    """
    s = traj.sim_state
    T = s.shape[0]
    g = goal if goal.dim() == 3 else goal.unsqueeze(0).expand(T, *goal.shape)
    pos, rot, lin, _, _ = sf.split(s, layout)
    root_rot = rot[..., 0, :, :]
    preds = {
        "vel": (lin[..., 0, :2], g[..., 0:2]),
        "dir": (F.normalize(root_rot[..., :2, 0], dim=-1, eps=1e-8), g[..., 2:4]),
        "height": (F.relu(target_height - pos[..., 0, 2]), torch.zeros_like(pos[..., 0, 2])),
        "up": (root_rot[..., :, 2], torch.tensor([0.0, 0.0, 1.0], dtype=s.dtype, device=s.device).expand_as(root_rot[..., :, 2])),
        "pose": (sf.posture(s, layout), g[..., POSTURE_START:]),
        "energy": (traj.energy, g[..., ENERGY_INDEX]),
    }
    terms: dict[str, torch.Tensor] = {}
    total = s.new_zeros(()) if reduce else s.new_zeros(s.shape[1])
    for name in TERMS:
        form = forms.get(name, "step")
        if form not in LOSS_FORMS:
            raise ValueError(f"objective term '{name}': unknown form '{form}' (valid: {FORMS})")
        w = float(weights.get(name, 0.0))
        pred, target = preds[name]
        value = LOSS_FORMS[form](pred, target, gamma, reduce)
        terms[name] = value
        if w:
            total = total + w * value
    l2, l1 = float(weights.get("action_l2", 0.0)), float(weights.get("action_l1", 0.0))
    if traj.action is not None and (l2 or l1):
        terms["action"] = action_regularization(traj.action, l2, l1, reduce)
        total = total + terms["action"]
    unknown = set(weights) - set(TERMS) - {"action_l2", "action_l1"}
    if unknown:
        raise ValueError(f"objective: unknown weight(s) {sorted(unknown)} (valid: {list(TERMS)} + action_l2, action_l1)")
    return total, terms
