"""A Polyak average of the controller's weights: the controller a run judges and ships.

Every probe-best since the chimanoid's and the ostrich's walks began is followed by a swing (the
next probes fall or walk slow, training log §16a on): the online weights move too far between two
probes. With ``policy.average_tau`` > 0 the trainer keeps ``average <- (1 - tau) average + tau online``
after each policy update. Collection and the policy gradient use the online controller; the probe,
``best.pt`` and ``controller.pt`` use the average. Normaliser statistics are copied, not averaged
(they are running statistics of the same data already).
"""

from __future__ import annotations

import copy
from typing import Any, Mapping

import torch

from latent_controller.config import check_average_tau
from latent_controller.controller import LatentController
from latent_controller.target_network import polyak_


class WeightAverage:
    """``average``: a gradient-free copy of ``online`` that follows it by ``tau`` per :meth:`update`."""

    def __init__(self, online: LatentController, tau: float) -> None:
        self.tau = check_average_tau(tau)
        if self.tau == 0.0:
            raise ValueError("WeightAverage needs policy.average_tau > 0 (0 turns the average off)")
        self.online = online
        self.average = copy.deepcopy(online).requires_grad_(False)

    @torch.no_grad()
    def update(self) -> None:
        """One Polyak step of the weights; the normalisers are copied."""
        polyak_(self.average.parameters(), self.online.parameters(), self.tau)
        self._copy_buffers()

    @torch.no_grad()
    def reset(self) -> None:
        """Restart the average at the online weights (a run without a saved average, an adopted controller)."""
        self.average.load_state_dict(self.online.state_dict())

    @torch.no_grad()
    def _copy_buffers(self) -> None:
        for b_avg, b in zip(self.average.buffers(), self.online.buffers(), strict=True):
            b_avg.copy_(b)

    def judged(self) -> LatentController:
        """The average, with the online controller's normalisers and run-time settings (latent
        noise, goal-turn bound), in eval mode: what the probe measures and the run ships."""
        self._copy_buffers()
        avg = self.average
        avg.set_latent_noise(self.online.latent_noise)
        avg.set_max_goal_turn(self.online.max_goal_turn)
        avg.eval()
        return avg

    def state_dict(self) -> dict[str, Any]:
        """The averaged parameters only: the normalisers are the online controller's (copied)."""
        return {"tau": self.tau, "networks": {k: v.detach().cpu().clone() for k, v in self.average.named_parameters()}}

    @torch.no_grad()
    def load_state_dict(self, d: Mapping[str, Any]) -> None:
        params = dict(self.average.named_parameters())
        if set(d["networks"]) - set(params) - {k for k, _ in self.average.named_buffers()}:
            raise KeyError(f"average: unknown keys {sorted(set(d['networks']) - set(params))[:3]}")
        for k, v in d["networks"].items():
            if k in params:  # older states also saved the buffers: they are copied from the online controller
                params[k].copy_(v)
        self._copy_buffers()  # the config's tau wins (change it on resume)
