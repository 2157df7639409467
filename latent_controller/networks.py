"""Networks of the latent controller: input normaliser, prior, posterior and the MoE decoder.

Shapes follow the published FreeMusco/ControlVAE design:

* prior ``p(z|s)``: MLP (ELU) on normalised state features -> ``mu_prior``;
* posterior ``q(z|s,g)``: MLP (ELU) on normalised state and goal features -> ``delta_mu``;
  ``z = mu_prior + delta_mu + sigma * eps`` and ``KL(q||p) = 0.5 |delta_mu|^2 / sigma^2``;
* decoder ``pi(a|s,z)``: mixture of experts; ``z`` is put on the unit sphere first and
  concatenated into the input of every expert layer; a gating network on ``(s, z)`` blends the
  experts' layer outputs (equivalent to blending their weights, as in MVAE/ControlVAE); the output
  goes through a sigmoid so excitations lie in [0, 1].
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F


class RunningNorm(nn.Module):
    """Running mean/std normaliser whose statistics live in buffers (saved in ``state_dict``).

    The statistics change only through :meth:`update` (no gradient ever reaches them), so during
    back-propagation the normaliser is a fixed affine map. ``min_std`` keeps near-constant
    features (the root's own heading-frame x/y, say) from being blown up.
    """

    def __init__(self, dim: int, min_std: float = 1e-2, clip: float = 10.0) -> None:
        super().__init__()
        self.dim = dim
        self.min_std = float(min_std)
        self.clip = float(clip)
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge the statistics of a batch ``x`` (..., dim) into the running ones (Chan et al.)."""
        x = x.detach().reshape(-1, self.dim).to(torch.float64)
        x = x[torch.isfinite(x).all(dim=1)]
        n = x.shape[0]
        if n == 0:
            return
        b_mean = x.mean(0)
        b_var = x.var(0, unbiased=False)
        c = float(self.count)
        tot = c + n
        mean = self.mean.double()
        delta = b_mean - mean
        new_mean = mean + delta * (n / tot)
        m2 = self.var.double() * c + b_var * n + delta.square() * (c * n / tot)
        self.mean.copy_(new_mean.to(self.mean.dtype))
        self.var.copy_((m2 / tot).to(self.var.dtype))
        self.count.fill_(tot)

    @property
    def std(self) -> torch.Tensor:
        """Standard deviation, clamped below at ``min_std``."""
        return self.var.clamp_min(0).sqrt().clamp_min(self.min_std)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = (x - self.mean) / self.std
        return y.clamp(-self.clip, self.clip) if self.clip > 0 else y

    def denormalize(self, y: torch.Tensor) -> torch.Tensor:
        return y * self.std + self.mean


def mlp(in_dim: int, hidden: int, layers: int, out_dim: int, layer_norm: bool = False) -> nn.Sequential:
    """``layers`` hidden layers of ``hidden`` units (Linear [-> LayerNorm] -> ELU), then a linear output."""
    mods: list[nn.Module] = []
    d = in_dim
    for _ in range(layers):
        mods.append(nn.Linear(d, hidden))
        if layer_norm:
            mods.append(nn.LayerNorm(hidden))
        mods.append(nn.ELU())
        d = hidden
    mods.append(nn.Linear(d, out_dim))
    return nn.Sequential(*mods)


class Prior(nn.Module):
    """Prior ``p(z|s)``: normalised state features -> mean of the latent. With ``unit`` the mean
    lies on the unit sphere, so the posterior offset and the sampling noise (sigma) keep their
    meaning; a free mean grew to norm ~44 in training, which made both irrelevant."""

    def __init__(self, state_dim: int, latent_dim: int, hidden: int, layers: int, unit: bool = False,
                 eps: float = 1e-6) -> None:
        super().__init__()
        self.net = mlp(state_dim, hidden, layers, latent_dim)
        self.unit, self.eps = bool(unit), float(eps)

    def forward(self, state_n: torch.Tensor) -> torch.Tensor:
        mu = self.net(state_n)
        return normalize_latent(mu, self.eps) if self.unit else mu


class Posterior(nn.Module):
    """Posterior ``q(z|s,g)``: normalised state and goal features -> offset ``delta_mu`` from the
    prior mean. The output layer starts at zero so that training begins at ``q = p``."""

    def __init__(self, state_dim: int, goal_dim: int, latent_dim: int, hidden: int, layers: int) -> None:
        super().__init__()
        self.net = mlp(state_dim + goal_dim, hidden, layers, latent_dim)
        nn.init.zeros_(self.net[-1].weight)
        nn.init.zeros_(self.net[-1].bias)

    def forward(self, state_n: torch.Tensor, goal_n: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([state_n, goal_n], dim=-1))


def sample_latent(mu_prior: torch.Tensor, delta_mu: torch.Tensor, sigma: float, sample: bool = True) -> torch.Tensor:
    """``z = mu_prior + delta_mu + sigma * eps`` (no noise when ``sample`` is False)."""
    z = mu_prior + delta_mu
    return z + sigma * torch.randn_like(z) if sample else z


def kl_divergence(delta_mu: torch.Tensor, sigma: float) -> torch.Tensor:
    """KL between posterior and prior Gaussians of equal std: ``0.5 |delta_mu|^2 / sigma^2`` (per sample)."""
    return 0.5 * delta_mu.square().sum(-1) / (sigma * sigma)


def normalize_latent(z: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """Project ``z`` onto the unit sphere. The norm is clamped at ``eps``: a latent of (near) zero
    norm maps to a short vector instead of NaN, and the gradient stays finite."""
    return z / z.norm(dim=-1, keepdim=True).clamp_min(eps)


def autocast_dtype(device_type: str) -> torch.dtype | None:
    """The dtype of the autocast region active for ``device_type`` (``"cpu"``, ``"cuda"``), or None."""
    try:
        on = torch.is_autocast_enabled(device_type)
    except TypeError:  # torch < 2.4: per-backend functions only
        if device_type == "cpu":
            return torch.get_autocast_cpu_dtype() if torch.is_autocast_cpu_enabled() else None
        return torch.get_autocast_gpu_dtype() if torch.is_autocast_enabled() else None
    return torch.get_autocast_dtype(device_type) if on else None


class ExpertLayer(nn.Module):
    """``n_experts`` parallel linear layers evaluated with one matmul, blended by gate weights."""

    def __init__(self, in_dim: int, out_dim: int, n_experts: int) -> None:
        super().__init__()
        self.in_dim, self.out_dim, self.n_experts = in_dim, out_dim, n_experts
        bound = 1.0 / math.sqrt(in_dim)  # nn.Linear's default init, per expert
        self.weight = nn.Parameter(torch.empty(in_dim, n_experts * out_dim).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(n_experts, out_dim).uniform_(-bound, bound))

    def forward(self, x: torch.Tensor, gate: torch.Tensor) -> torch.Tensor:
        # x (..., in), gate (..., E) -> (..., out) = sum_e gate_e (W_e x + b_e)
        if autocast_dtype(x.device.type) is not None:
            return self._blend_low_precision(x, gate)
        h = (x @ self.weight).unflatten(-1, (self.n_experts, self.out_dim)) + self.bias
        return (gate.unsqueeze(-1) * h).sum(-2)

    def _blend_low_precision(self, x: torch.Tensor, gate: torch.Tensor) -> torch.Tensor:
        """The same sum under autocast, with the blend as a batched matmul: ``h + bias`` in float32
        would promote the (B, E, out) tensor back to float32 and cost three passes over it (add,
        multiply, sum) plus casts; ``bmm`` reads it once and everything stays in bfloat16."""
        lead = x.shape[:-1]
        h = (x @ self.weight).reshape(-1, self.n_experts, self.out_dim)
        g = gate.reshape(-1, 1, self.n_experts)
        y = torch.bmm(g, h).squeeze(-2) + g.squeeze(-2) @ self.bias
        return y.reshape(*lead, self.out_dim)


class MoEDecoder(nn.Module):
    """Decoder ``pi(a|s,z)``: mixture of experts with ``z`` fed to every layer, sigmoid output."""

    def __init__(
        self,
        state_dim: int,
        latent_dim: int,
        action_dim: int,
        hidden: int,
        layers: int = 3,
        n_experts: int = 6,
        gate_hidden: int = 64,
        gate_layers: int = 2,
        initial_excitation: float | None = None,
    ) -> None:
        super().__init__()
        self.latent_dim = latent_dim
        self.gate = mlp(state_dim + latent_dim, gate_hidden, gate_layers, n_experts)
        dims = [state_dim] + [hidden] * layers
        self.layers = nn.ModuleList(ExpertLayer(d + latent_dim, hidden, n_experts) for d in dims[:-1])
        self.out = ExpertLayer(dims[-1] + latent_dim, action_dim, n_experts)
        if initial_excitation is not None:
            p = min(max(float(initial_excitation), 1e-3), 1 - 1e-3)
            with torch.no_grad():
                self.out.bias.fill_(math.log(p / (1 - p)))
                self.out.weight.mul_(0.1)

    def forward(self, state_n: torch.Tensor, z_unit: torch.Tensor) -> torch.Tensor:
        """``state_n``: normalised state features; ``z_unit``: latent already on the unit sphere."""
        return torch.sigmoid(self.logits(state_n, z_unit))

    def logits(self, state_n: torch.Tensor, z_unit: torch.Tensor) -> torch.Tensor:
        """The excitations before the sigmoid. Far from 0 the sigmoid is flat (slope < 1e-3 beyond
        |logit| 6.9): no gradient reaches the decoder, or through it the encoder and the goal."""
        dtype = autocast_dtype(state_n.device.type)
        if dtype is not None:
            # cast the inputs once: a float32 z in every cat would promote each layer's input back
            # to float32, and the next matmul would cast it down again
            state_n, z_unit = state_n.to(dtype), z_unit.to(dtype)
        gate = torch.softmax(self.gate(torch.cat([state_n, z_unit], -1)), dim=-1)
        h = state_n
        for layer in self.layers:
            h = F.elu(layer(torch.cat([h, z_unit], -1), gate))
        return self.out(torch.cat([h, z_unit], -1), gate)
