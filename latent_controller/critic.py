"""Objective critic: the locomotion objective still to come after a rollout's horizon.

``Q(s, g) ~ sum_k gamma^k c(s_k, g)``, the discounted per-step locomotion cost (the objective's
terms evaluated on single steps, same weights) from state ``s`` under goal ``g``. As SHAC puts a
critic at the end of its short window, the policy objective adds ``gamma^T Q(s_T, g) / T`` at the
last predicted state, so a 12-step horizon is charged for where it leaves the character.

Fitted on *recorded* windows only (n-step returns of the real costs, bootstrapped from a slowly
updated copy), never on world-model rollouts. A window that reaches a fall ends there, and the
fallen state is absorbing: its cost ``c(s_fall) / (1 - gamma)``, so a fall is never a way out of
paying the objective.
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
from latent_controller.objectives import Trajectory, locomotion_objective
from latent_controller.target_network import TargetNetwork


class ObjectiveCritic(nn.Module):
    """``(1 - gamma) Q(s, g)``, the cost to go in per-step units, from heading-frame state and goal
    features (own normalisers). A linear output: a softplus died on out-of-range fallen states."""

    def __init__(self, state_dim: int, goal_dim: int, hidden: int = 256, layers: int = 3) -> None:
        super().__init__()
        self.state_norm = RunningNorm(state_dim)
        self.goal_norm = RunningNorm(goal_dim, min_std=0.1)
        self.net = mlp(state_dim + goal_dim, hidden, layers, 1)

    def forward(self, state_f: torch.Tensor, goal_f: torch.Tensor) -> torch.Tensor:
        x = torch.cat([self.state_norm(state_f), self.goal_norm(goal_f)], -1)
        return self.net(x).squeeze(-1)


class CriticLearner:
    """The critic, its target copy and optimiser; :meth:`update` fits it on recorded windows."""

    def __init__(self, layout: StateLayout, cfg: Mapping[str, Any], weights: Mapping[str, float],
                 gamma: float, target_height: float, energy_scale: float, device: torch.device) -> None:
        self.layout, self.cfg, self.gamma = layout, dict(cfg), float(gamma)
        self.weights = {k: v for k, v in weights.items() if k not in ("action_l2", "action_l1")}
        self.target_height, self.energy_scale, self.device = target_height, energy_scale, device
        self.nets = TargetNetwork(ObjectiveCritic(layout.state_dim, layout.goal_dim, int(cfg["hidden"]),
                                                  int(cfg["layers"])).to(device), float(cfg["lr"]), "critic")
        self.critic, self.target, self.opt = self.nets.net, self.nets.target, self.nets.opt
        self.fit_steps = 0  # update() calls so far: the warm-up and ramp of its weight count these

    def weight_now(self) -> float:
        """``critic.weight`` after the warm-up: 0 for the first ``warmup_iterations`` fits (the critic
        learns from real windows before it steers the policy), then ramped in linearly over
        ``ramp_iterations``."""
        c = self.cfg
        warm, ramp = int(c["warmup_iterations"]), int(c["ramp_iterations"])
        done = self.fit_steps - warm
        if done <= 0:
            return 0.0
        return float(c["weight"]) * (1.0 if ramp <= 0 else min(1.0, done / ramp))

    def q(self, sim_state: torch.Tensor, goal: torch.Tensor, target: bool = False) -> torch.Tensor:
        """``Q(s, g)`` in objective units (discounted sum of per-step costs)."""
        net = self.target if target else self.critic
        qn = net(sf.state_features(sim_state, self.layout), sf.goal_features(sim_state, goal, self.layout))
        return qn / (1 - self.gamma)

    def step_costs(self, states: torch.Tensor, energy_scaled: torch.Tensor, goals: torch.Tensor,
                   weights: Mapping[str, float] | None = None) -> torch.Tensor:
        """Per-step cost of recorded steps: ``states`` (n+1, B, S) -> (n, B)."""
        n, B = goals.shape[:2]
        traj = Trajectory(states[1:].reshape(1, n * B, -1), energy_scaled.reshape(1, n * B))
        per, _ = locomotion_objective(traj, goals.reshape(n * B, -1), weights or self.weights, {}, 1.0,
                                      layout=self.layout, target_height=self.target_height, reduce=False)
        return per.view(n, B)

    def observe(self, sim_states: torch.Tensor, goals: torch.Tensor) -> None:
        """Fold collected states and their goals into the critic's normalisers."""
        for net in (self.critic, self.target):
            net.state_norm.update(sf.state_features(sim_states, self.layout))
            net.goal_norm.update(sf.goal_features(sim_states, goals, self.layout))

    def update(self, buffer: ReplayBuffer, rng: np.random.Generator, weights: Mapping[str, float],
               step: Callable[[torch.Tensor, torch.optim.Optimizer, Any, float, str], float | None]) -> dict[str, float]:
        """``critic.minibatches`` regression steps on n-step returns, then a Polyak update."""
        c = self.cfg
        n, B = int(c["nstep"]), int(c["batch"])
        sums: dict[str, float] = {}
        self.critic.train()
        for _ in range(int(c["minibatches"])):
            w = buffer.sample_windows_upto(B, n, rng)
            s = torch.from_numpy(w["sim_state"]).to(self.device, torch.float32)
            s = sf.recenter(s, self.layout, sf.split(s[0], self.layout)[0][:, 0, :2])
            g = torch.from_numpy(w["goal"]).to(self.device, torch.float32)
            e = torch.from_numpy(w["energy"]).to(self.device, torch.float32) / self.energy_scale
            length = torch.from_numpy(w["length"]).to(self.device)
            fell = torch.from_numpy(w["fell"]).to(self.device)
            with torch.no_grad():
                cost = self.step_costs(s, e, g, {k: v for k, v in weights.items() if k in self.weights})
                steps = torch.arange(n, device=cost.device)[:, None]
                disc = torch.where(steps < length[None, :], self.gamma ** steps.to(cost.dtype), 0.0)
                gl = self.gamma ** length.to(cost.dtype)
                absorbing = cost.gather(0, (length - 1).clamp_min(0)[None]).squeeze(0) / (1 - self.gamma)
                boot = torch.where(fell, absorbing, self.q(s[-1], g[-1], target=True))
                y = (disc * cost).sum(0) + gl * boot
            pred = self.q(s[0], g[0])
            loss = F.smooth_l1_loss(pred * (1 - self.gamma), y * (1 - self.gamma))  # per-step units
            gn = step(loss, self.opt, self.critic.parameters(), float(c["grad_clip"]), "critic")
            if gn is None:
                continue
            m = {"loss": float(loss.detach()), "mean": float(pred.detach().mean()), "target_mean": float(y.mean()),
                 "grad_norm": gn}
            for key, v in m.items():
                sums[key] = sums.get(key, 0.0) + v / int(c["minibatches"])
        self.nets.polyak(float(c["tau"]))
        self.fit_steps += 1
        sums["weight"] = self.weight_now()
        return {f"critic/{k}": v for k, v in sums.items()}

    def terminal_cost(self, last_state: torch.Tensor, goal: torch.Tensor, horizon: int) -> torch.Tensor:
        """``weight_now() * gamma^T * Q(s_T, g) / T`` averaged over the batch (the critic gets no gradient)."""
        return self.weight_now() * self.gamma ** horizon * self.q(last_state, goal).mean() / horizon

    def state_dict(self) -> dict[str, Any]:
        return {**self.nets.state_dict(), "fit_steps": self.fit_steps}

    def load_state_dict(self, d: Mapping[str, Any]) -> None:
        self.nets.load_state_dict(d)
        self.fit_steps = int(d.get("fit_steps", 0))  # older files: the warm-up starts again
