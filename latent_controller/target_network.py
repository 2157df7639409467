"""A network with a slowly updated copy for bootstrapped targets, and its optimiser.

The fall-risk value and the objective critic both fit targets that bootstrap from a Polyak-averaged
copy of themselves; this holds the three pieces and their checkpoint state once.
"""

from __future__ import annotations

import copy
from typing import Any, Iterable, Mapping

import torch
from torch import nn


@torch.no_grad()
def polyak_(target: Iterable[torch.Tensor], online: Iterable[torch.Tensor], tau: float) -> None:
    """``target <- (1 - tau) * target + tau * online``, tensor by tensor, in place."""
    for pt, p in zip(target, online, strict=True):
        pt.lerp_(p, tau)


class TargetNetwork:
    """``net`` (online, trained), ``target`` (its Polyak copy, no gradient) and ``opt`` (RAdam).
    Only ``net.net`` (the MLP) is averaged; normaliser statistics are copied by their owner."""

    def __init__(self, net: nn.Module, lr: float, key: str) -> None:
        self.net = net
        self.target = copy.deepcopy(net).requires_grad_(False)
        self.opt = torch.optim.RAdam(net.parameters(), lr=lr)
        self.key = key  # the online network's name in checkpoints ("value", "critic")

    def polyak(self, tau: float) -> None:
        polyak_(self.target.net.parameters(), self.net.net.parameters(), tau)

    def state_dict(self) -> dict[str, Any]:
        return {self.key: self.net.state_dict(), "target": self.target.state_dict(), "opt": self.opt.state_dict()}

    def load_state_dict(self, d: Mapping[str, Any]) -> None:
        self.net.load_state_dict(d[self.key])
        self.target.load_state_dict(d["target"])
        self.opt.load_state_dict(d["opt"])
