"""Learned world model ``f(s, a) -> (s', energy)`` that integrates predicted velocity changes.

The network sees normalised heading-frame state features and the action, and predicts (all in the
heading frame of ``s``, normalised by running statistics of the recorded targets):

* per-body change of linear and angular velocity (``nb * 6``),
* change of muscle activation (``nm``),
* the step's metabolic energy, divided by ``energy_scale`` (the goal's unit).

The next state is then integrated like a physics step: ``v' = v + H dv``, ``w' = w + H dw``,
``p' = p + v' dt``, ``R' = exp([w' dt]x) R``. Activations are predicted as a residual,
``act' = clamp(act + dact, 0, 1)``: MuJoCo's activation dynamics is a first-order lag towards the
excitation, so the change is a smooth, nearly state-independent function of ``(act, u)`` that is
easy to fit; the residual makes "no change" the zero output (small error from the first update),
and the clamp enforces the muscles' ``actrange`` [0, 1] exactly.
"""

from __future__ import annotations

import torch
from torch import nn

from freemusco_envs.observation import StateLayout
from latent_controller import state_features as sf
from latent_controller.networks import RunningNorm, mlp

GROUPS = ("pos", "rot", "vel", "angvel", "root", "act", "energy")


def skew(w: torch.Tensor) -> torch.Tensor:
    """Cross-product matrices ``[w]x`` of vectors (..., 3) -> (..., 3, 3)."""
    x, y, z = w.unbind(-1)
    o = torch.zeros_like(x)
    return torch.stack(
        [torch.stack([o, -z, y], -1), torch.stack([z, o, -x], -1), torch.stack([-y, x, o], -1)], -2
    )


def exp_so3(w: torch.Tensor) -> torch.Tensor:
    """Rotation matrix ``exp([w]x)`` by Rodrigues' formula, (..., 3) -> (..., 3, 3).

    For angles below 1e-4 rad the coefficients use their Taylor series, and the angle that enters
    the exact branch is replaced there by 1, so neither the value nor the gradient is ever NaN
    (also at exactly w = 0).
    """
    theta2 = (w * w).sum(-1, keepdim=True).unsqueeze(-1)  # (..., 1, 1)
    small = theta2 < 1e-8
    theta2_safe = torch.where(small, torch.ones_like(theta2), theta2)
    theta = theta2_safe.sqrt()
    a = torch.where(small, 1 - theta2 / 6, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24, (1 - torch.cos(theta)) / theta2_safe)
    k = skew(w)
    eye = torch.eye(3, dtype=w.dtype, device=w.device).expand_as(k)
    return eye + a * k + b * (k @ k)


class WorldModel(nn.Module):
    """``f(s, a)``: 4 x hidden ELU MLP with LayerNorm predicting heading-frame velocity changes,
    activation changes and the step's scaled energy; positions/orientations are integrated."""

    def __init__(
        self,
        layout: StateLayout,
        dt: float,
        energy_scale: float,
        hidden: int = 256,
        layers: int = 4,
        min_std: float = 1e-2,
        delta_min_std: float = 1e-4,
    ) -> None:
        super().__init__()
        self.layout = layout
        nb, nm = layout.n_bodies, layout.n_muscles
        self.out_dim = nb * 6 + nm + 1
        self.dt = float(dt)
        self.energy_scale = float(energy_scale)
        self.state_norm = RunningNorm(layout.state_dim, min_std=min_std)
        self.delta_norm = RunningNorm(self.out_dim, min_std=delta_min_std, clip=0.0)
        self.net = mlp(layout.state_dim + nm, hidden, layers, self.out_dim, layer_norm=True)
        self.bf16 = False  # run the MLP (only) under bfloat16 autocast; geometry stays float32
        with torch.no_grad():  # start near "no change" (normalised output ~ 0)
            self.net[-1].weight.mul_(0.1)
            self.net[-1].bias.zero_()

    # --------------------------------------------------------------- targets
    def delta_targets(self, s: torch.Tensor, s_next: torch.Tensor, energy_scaled: torch.Tensor) -> torch.Tensor:
        """Un-normalised regression targets of one recorded step, (..., out_dim)."""
        lay = self.layout
        _, rot, lin, ang, act = sf.split(s, lay)
        _, _, lin2, ang2, act2 = sf.split(s_next, lay)
        c, si = sf.heading_cos_sin(rot[..., 0, :, :])
        ht = sf.heading_matrix(c, si).transpose(-1, -2).unsqueeze(-3)
        dv = (ht @ (lin2 - lin).unsqueeze(-1)).squeeze(-1)
        dw = (ht @ (ang2 - ang).unsqueeze(-1)).squeeze(-1)
        lead = s.shape[:-1]
        return torch.cat(
            [dv.reshape(*lead, -1), dw.reshape(*lead, -1), act2 - act, energy_scaled.unsqueeze(-1)], -1
        )

    @torch.no_grad()
    def update_normalizers(self, s: torch.Tensor, s_next: torch.Tensor, energy_scaled: torch.Tensor) -> None:
        """Fold recorded transitions into the input and target statistics."""
        self.state_norm.update(sf.state_features(s, self.layout))
        self.delta_norm.update(self.delta_targets(s, s_next, energy_scaled))

    # --------------------------------------------------------------- dynamics
    def integrate(self, s: torch.Tensor, delta: torch.Tensor) -> torch.Tensor:
        """Next simulation state from ``s`` and un-normalised heading-frame deltas."""
        lay = self.layout
        nb, nm = lay.n_bodies, lay.n_muscles
        pos, rot, lin, ang, act = sf.split(s, lay)
        lead = s.shape[:-1]
        c, si = sf.heading_cos_sin(rot[..., 0, :, :])
        h = sf.heading_matrix(c, si).unsqueeze(-3)  # (..., 1, 3, 3)
        dv = delta[..., : nb * 3].reshape(*lead, nb, 3, 1)
        dw = delta[..., nb * 3 : nb * 6].reshape(*lead, nb, 3, 1)
        dact = delta[..., nb * 6 : nb * 6 + nm]
        lin2 = lin + (h @ dv).squeeze(-1)
        ang2 = ang + (h @ dw).squeeze(-1)
        pos2 = pos + lin2 * self.dt
        rot2 = exp_so3(ang2 * self.dt) @ rot
        act2 = (act + dact).clamp(0.0, 1.0)
        return sf.join(pos2, rot2, lin2, ang2, act2)

    def forward(self, s: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One control step: ``(next sim_state, scaled energy of the step)``."""
        x = torch.cat([self.state_norm(sf.state_features(s, self.layout)), action.to(s.dtype)], -1)
        with torch.autocast(x.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            y = self.net(x)
        y = y.to(s.dtype)
        delta = self.delta_norm.denormalize(y)
        return self.integrate(s, delta), delta[..., -1]

    # --------------------------------------------------------------- training
    def rollout(self, s0: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Open-loop rollout: ``s0`` (B, S), ``actions`` (k, B, A) -> states (k, B, S), energies (k, B)."""
        states, energies = [], []
        s = s0
        for a in actions:
            s, e = self(s, a)
            states.append(s)
            energies.append(e)
        return torch.stack(states), torch.stack(energies)

    def rollout_loss(
        self,
        states: torch.Tensor,
        actions: torch.Tensor,
        energy_scaled: torch.Tensor,
        energy_weight: float = 1.0,
    ) -> tuple[torch.Tensor, dict[str, float]]:
        """k-step open-loop loss against recorded states.

        ``states`` (k+1, B, S) recorded sim states, ``actions`` (k, B, A), ``energy_scaled``
        (k, B). The loss is the mean L1 error of the heading-frame features of every predicted
        state, each feature divided by its data std, plus ``energy_weight`` times the energy's L1
        error in its std. Also returns the per-group error of the first step in std units
        (``err1_<group>``) and the whole-rollout error (``errk_<group>``).
        """
        pred, e_pred = self.rollout(states[0], actions)
        f_std = self.state_norm.std
        e_std = self.delta_norm.std[-1]
        f_err = (sf.state_features(pred, self.layout) - sf.state_features(states[1:], self.layout)).abs() / f_std
        e_err = (e_pred - energy_scaled).abs() / e_std
        loss = f_err.mean() + energy_weight * e_err.mean()
        metrics: dict[str, float] = {"loss": float(loss.detach())}
        with torch.no_grad():
            groups = sf.feature_groups(self.layout)
            for name, sl in groups.items():
                metrics[f"err1_{name}"] = float(f_err[0, :, sl].mean())
                metrics[f"errk_{name}"] = float(f_err[:, :, sl].mean())
            metrics["err1_energy"] = float(e_err[0].mean())
            metrics["errk_energy"] = float(e_err.mean())
        return loss, metrics
