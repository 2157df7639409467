"""A network with a slowly updated copy for bootstrapped targets, and its optimiser.

The fall-risk value and the objective critic both fit targets that bootstrap from a Polyak-averaged
copy of themselves; this holds the three pieces and their checkpoint state once.
"""

from __future__ import annotations

import copy
from typing import Any, Mapping

import torch
from torch import nn


class TargetNetwork:
    """``net`` (online, trained), ``target`` (its Polyak copy, no gradient) and ``opt`` (RAdam).
    Only ``net.net`` (the MLP) is averaged; normaliser statistics are copied by their owner."""

    def __init__(self, net: nn.Module, lr: float, key: str) -> None:
        self.net = net
        self.target = copy.deepcopy(net).requires_grad_(False)
        self.opt = torch.optim.RAdam(net.parameters(), lr=lr)
        self.key = key  # the online network's name in checkpoints ("value", "critic")

    @torch.no_grad()
    def polyak(self, tau: float) -> None:
        for p, pt in zip(self.net.net.parameters(), self.target.net.parameters()):
            pt.lerp_(p, tau)

    def state_dict(self) -> dict[str, Any]:
        return {self.key: self.net.state_dict(), "target": self.target.state_dict(), "opt": self.opt.state_dict()}

    def load_state_dict(self, d: Mapping[str, Any]) -> None:
        self.net.load_state_dict(d[self.key])
        self.target.load_state_dict(d["target"])
        self.opt.load_state_dict(d["opt"])
