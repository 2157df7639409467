"""Gradient shaping for back-propagation through the world model.

:func:`clip_rows_backward` is the identity going forward; going backward it scales each sample's
(row's) incoming gradient down to at most ``max_norm``. In a policy rollout it sits on the state
handed to the next step, so a sample whose future went through a contact event, where the learned
dynamics' Jacobians blow up, cannot steer the whole update (on a trained checkpoint the 5 largest
of 512 samples carried 43 % of the squared horizon-12 gradient: training log §5b).
"""

from __future__ import annotations

import torch


class _ClipRowsBackward(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x: torch.Tensor, max_norm: float) -> torch.Tensor:  # noqa: D102
        ctx.max_norm = max_norm
        return x.view_as(x)

    @staticmethod
    def backward(ctx, g: torch.Tensor):  # noqa: D102
        norm = g.reshape(g.shape[0], -1).norm(dim=1).clamp_min(1e-12)
        scale = (ctx.max_norm / norm).clamp(max=1.0)
        return g * scale.view(-1, *([1] * (g.dim() - 1))), None


def clip_rows_backward(x: torch.Tensor, max_norm: float | None) -> torch.Tensor:
    """``x`` unchanged; its gradient clipped per row (first dimension) to ``max_norm`` (None: off)."""
    if max_norm is None or not x.requires_grad:
        return x
    if not max_norm > 0:
        raise ValueError(f"max_norm must be > 0 or None, got {max_norm!r}")
    return _ClipRowsBackward.apply(x, float(max_norm))
