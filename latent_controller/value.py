"""Fall-risk value: how soon a state leads to a fall, learned from real (MuJoCo) segments.

``V(s) ~ gamma ** k`` where ``k`` is the number of control steps until the character falls (1 on a
fallen state, near 0 far from any fall). It is fitted on recorded segments only, never on
world-model predictions, so it stays grounded in the simulator: a segment that ended in a fall
gives the exact target ``gamma ** k``; one that ended otherwise (time limit, hand-over between
collection calls) bootstraps ``gamma ** k * V_target(s_end)`` from a slowly updated copy.

Differentiable in the state, it is added to the policy objective at every step of a world-model
rollout and at its end, which lets a short (honest) horizon see falls that happen after it.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from freemusco_envs.observation import StateLayout
from latent_controller import state_features as sf
from latent_controller.buffer import ReplayBuffer
from latent_controller.networks import RunningNorm, mlp
from latent_controller.target_network import TargetNetwork


class FallRiskValue(nn.Module):
    """``V(s)`` in [0, 1] from heading-frame state features (its own running normaliser)."""

    def __init__(self, state_dim: int, hidden: int = 256, layers: int = 3, min_std: float = 1e-2) -> None:
        super().__init__()
        self.norm = RunningNorm(state_dim, min_std=min_std)
        self.net = mlp(state_dim, hidden, layers, 1)

    def logits(self, state_f: torch.Tensor) -> torch.Tensor:
        return self.net(self.norm(state_f)).squeeze(-1)

    def forward(self, state_f: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.logits(state_f))


class FallRiskLearner:
    """The value, its target copy and optimiser; :meth:`update` fits it on buffer segments."""

    def __init__(self, layout: StateLayout, cfg: Mapping[str, Any], device: torch.device) -> None:
        self.layout = layout
        self.cfg = dict(cfg)
        self.gamma = float(cfg["gamma"])
        self.nets = TargetNetwork(FallRiskValue(layout.state_dim, int(cfg["hidden"]), int(cfg["layers"])).to(device),
                                  float(cfg["lr"]), "value")
        self.value, self.target, self.opt = self.nets.net, self.nets.target, self.nets.opt
        self.device = device

    def features(self, sim_state: np.ndarray) -> torch.Tensor:
        s = torch.from_numpy(np.asarray(sim_state, dtype=np.float32)).to(self.device)
        return sf.state_features(s, self.layout)

    def observe(self, sim_states: torch.Tensor) -> None:
        """Fold collected states (already as tensors) into the value's normaliser."""
        f = sf.state_features(sim_states, self.layout)
        self.value.norm.update(f)
        self.target.norm.load_state_dict(self.value.norm.state_dict())

    def update(self, buffer: ReplayBuffer, rng: np.random.Generator,
               step: Callable[[torch.Tensor, torch.optim.Optimizer, Any, float, str], float | None]) -> dict[str, float]:
        """``value.minibatches`` steps of binary cross-entropy against the (soft) targets, then a
        Polyak update of the target copy. ``step`` is the trainer's guarded optimiser step."""
        c = self.cfg
        n, B = int(c["minibatches"]), int(c["batch"])
        sums: dict[str, float] = {}
        self.value.train()
        for _ in range(n):
            b = buffer.sample_value_batch(B, rng)
            s, e = self.features(b["sim_state"]), self.features(b["end_state"])
            k = torch.from_numpy(b["k"].astype(np.float32)).to(self.device)
            fell = torch.from_numpy(b["fell"]).to(self.device)
            with torch.no_grad():
                boot = torch.where(fell, torch.ones_like(k), self.target(e))
                y = self.gamma ** k * boot
            logits = self.value.logits(s)
            loss = F.binary_cross_entropy_with_logits(logits, y)
            gn = step(loss, self.opt, self.value.parameters(), float(c["grad_clip"]), "value")
            if gn is None:
                continue
            with torch.no_grad():
                pred = torch.sigmoid(logits)
                m = {"loss": float(loss), "grad_norm": gn, "mean": float(pred.mean()), "target_mean": float(y.mean()),
                     "abs_err": float((pred - y).abs().mean()),
                     "fell_share": float(fell.float().mean())}
            for key, v in m.items():
                sums[key] = sums.get(key, 0.0) + v / n
        self.nets.polyak(float(c["tau"]))
        return {f"value/{k}": v for k, v in sums.items()}

    def penalty(self, states: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Weighted risk of a rollout ``states`` (T, B, S): ``(loss, mean step risk, end risk)``;
        the value's parameters get no gradient (only the states do)."""
        risk = self.value(sf.state_features(states, self.layout))  # (T, B)
        step_risk, end_risk = risk.mean(), risk[-1].mean()
        loss = float(self.cfg["weight_step"]) * step_risk + float(self.cfg["weight_end"]) * end_risk
        return loss, step_risk, end_risk

    def state_dict(self) -> dict[str, Any]:
        return self.nets.state_dict()

    def load_state_dict(self, d: Mapping[str, Any]) -> None:
        self.nets.load_state_dict(d)
