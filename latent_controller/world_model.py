"""Learned world model ``f(s, a) -> (s', energy)`` that integrates predicted velocity changes.

The network sees normalised heading-frame state features and the action, and predicts (all in the
heading frame of ``s``, normalised by running statistics of the recorded targets):

* per-body change of linear and angular velocity (``nb * 6``),
* change of muscle activation (``nm``),
* the step's metabolic energy, divided by ``energy_scale`` (the goal's unit).

The next state is then integrated like a physics step: ``v' = v + H dv``, ``w' = w + H dw``,
``p' = p + v' dt``, ``R' = exp([w' dt]x) R``.

Activations: by default (``activation="analytic"``) the next activation is *computed*, not
learned: MuJoCo's muscle activation dynamics (``dyntype muscle``: a first-order lag with
activation-dependent time constants, Euler-integrated over the physics substeps and clamped to
``actrange``) is known exactly from the model, costs a few element-wise ops, and gives the policy
exact gradients through the one path by which excitations act on the body. A learned residual on
(act, u) needs thousands of updates to get close (0.5 std one-step error after 1500 updates in a
test on recorded humanoid data). The computed next activation is also fed to the network, which
then only has to learn the body's response. ``activation="learned"`` (used when the model's
actuators are not all MuJoCo muscles) predicts a residual, ``act' = clamp(act + dact, 0, 1)``:
"no change" is then the zero output and the clamp enforces the [0, 1] range. A torque twin
(``FreeMusco/<Character>Torque-v0``) has no activation states (``layout.n_muscles == 0``): there
is nothing to compute or learn, and its actions (``action_dim``, two per motor) only enter the
network's input.
"""

from __future__ import annotations

from typing import Any

import numpy as np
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


def _smoothstep5(x: torch.Tensor) -> torch.Tensor:
    """MuJoCo's ``mju_sigmoid``: quintic smooth step from 0 (x <= 0) to 1 (x >= 1)."""
    x = x.clamp(0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


def _hard_substeps(act: torch.Tensor, u: torch.Tensor, tau_act: torch.Tensor, tau_deact: torch.Tensor,
                   lo: torch.Tensor, hi: torch.Tensor, timestep: float, substeps: int,
                   jacobians: tuple[list, list] | None = None) -> torch.Tensor:
    """Hard-switch muscle activation substeps (:class:`MuscleActivation`), values as
    ``act <- clamp(act + dt (u - act) / tau, lo, hi)`` with ``tau = where(d > 0, tau_act g,
    tau_deact / g)``, written without ``where`` and comparisons: those run as scalar loops on the
    CPU (~150 us for a (512, 72) ``where`` against ~5 us for a multiply), so ``where(d > 0, a, b)``
    is the exact ``lerp(b, a, [d > 0])`` and masks come from ``sign``. With ``jacobians`` (two
    lists) the diagonal Jacobians ``d act'/d act`` and ``d act'/d u`` of every substep, as
    autograd would give them (1/2 at a tie with a bound), are appended there."""
    in_unit = jacobians is not None and bool((lo >= 0).all() and (hi <= 1).all())  # act stays in [0, 1]
    tau_act, tau_deact, lo, hi = (t.expand_as(act).contiguous() for t in (tau_act, tau_deact, lo, hi))  # same-shape ops
    if jacobians is not None:
        jac_act, jac_u = jacobians
        ta15, ntd15 = 1.5 * tau_act, -1.5 * tau_deact
    for k in range(substeps):
        c = act.clamp(0.0, 1.0)
        g = 0.5 + 1.5 * c
        d = u - act
        up = d.sign().clamp_(min=0.0)  # 1 where d > 0, else 0
        tau = torch.lerp(tau_deact / g, tau_act * g, up)  # exact at weights 0 and 1
        step = timestep * d / tau
        y = act + step
        lower = torch.minimum(y, hi)
        new = torch.maximum(lower, lo)
        if jacobians is not None:
            # tau(act) = tau_act g up, tau_deact / g down; g' = 1.5 where the clamp passes (inclusive)
            dtau = torch.lerp(ntd15 / (g * g), ta15, up)
            if k == 0 or not in_unit:
                dtau.mul_((c - act).sign_().abs_().neg_().add_(1.0))
            ju = tau.reciprocal().mul_(timestep)
            # minimum/maximum pass 1 inside, 1/2 at a tie, 0 beyond: (1 + sign)(1 + sign) / 4
            mask = torch.sign(hi - y).add_(1.0).mul_(torch.sign(lower - lo).add_(1.0)).mul_(0.25)
            jac_act.append((1.0 - ju).sub_(step.div_(tau).mul_(dtau)).mul_(mask))
            jac_u.append(ju.mul_(mask))
        act = new
    return act


class _HardMuscleSteps(torch.autograd.Function):
    """:func:`_hard_substeps` with hand-written derivatives. Autograd of the loop would record
    ~13 element-wise ops per substep and replay ~25 in backward (several ``where``/``masked_fill``)
    for 15 substeps per control step of every policy rollout; here each substep stores its two
    diagonal Jacobians and backward is 2 ops per substep."""

    @staticmethod
    def forward(ctx, act, u, tau_act, tau_deact, lo, hi, timestep: float, substeps: int):  # noqa: D102
        jac_act, jac_u = [], []
        out = _hard_substeps(act, u, tau_act, tau_deact, lo, hi, timestep, substeps, (jac_act, jac_u))
        ctx.save_for_backward(*jac_act, *jac_u)
        ctx.substeps = substeps
        return out

    @staticmethod
    def backward(ctx, grad):  # noqa: D102
        saved = ctx.saved_tensors
        jac_act, jac_u = saved[: ctx.substeps], saved[ctx.substeps :]
        grad_u = torch.zeros_like(grad)
        for k in reversed(range(ctx.substeps)):
            grad_u = grad_u.addcmul_(grad, jac_u[k])
            grad = grad * jac_act[k]
        return grad, grad_u, None, None, None, None, None, None


class MuscleActivation(nn.Module):
    """MuJoCo muscle activation dynamics (``mju_muscleDynamics``) over one control step:
    ``substeps`` explicit Euler steps of ``timestep`` with the excitation held constant, each
    followed by the clamp of limited actuators to their ``actrange``."""

    def __init__(self, tau_act, tau_deact, smooth, timestep: float, substeps: int, act_lo, act_hi, limited) -> None:
        super().__init__()
        f = lambda x: torch.as_tensor(np.asarray(x, dtype=np.float32))  # noqa: E731
        self.register_buffer("tau_act", f(tau_act))
        self.register_buffer("tau_deact", f(tau_deact))
        self.register_buffer("smooth", f(smooth))
        lim = np.asarray(limited, bool)
        self.register_buffer("lo", f(np.where(lim, act_lo, -np.inf)))
        self.register_buffer("hi", f(np.where(lim, act_hi, np.inf)))
        self.timestep = float(timestep)
        self.substeps = int(substeps)
        self.all_hard = bool((self.smooth < 1e-15).all())

    @classmethod
    def from_mujoco(cls, model: Any, substeps: int) -> "MuscleActivation | None":
        """Parameters of a MuJoCo model whose actuators all have ``dyntype muscle``; else None."""
        import mujoco

        if model.nu == 0 or model.na != model.nu or not (model.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE).all():
            return None
        prm = model.actuator_dynprm
        return cls(prm[:, 0], prm[:, 1], prm[:, 2], float(model.opt.timestep), substeps,
                   model.actuator_actrange[:, 0], model.actuator_actrange[:, 1], model.actuator_actlimited.astype(bool))

    def forward(self, act: torch.Tensor, ctrl: torch.Tensor) -> torch.Tensor:
        u = ctrl.clamp(0.0, 1.0)
        if self.all_hard and torch.is_grad_enabled() and (act.requires_grad or u.requires_grad) and act.shape == u.shape:
            return _HardMuscleSteps.apply(act, u, self.tau_act, self.tau_deact, self.lo, self.hi,
                                          self.timestep, self.substeps)
        if self.all_hard:  # the common case (no smoothing): fewer ops
            return _hard_substeps(act, u, self.tau_act, self.tau_deact, self.lo, self.hi, self.timestep, self.substeps)
        hard = self.smooth < 1e-15
        for _ in range(self.substeps):
            a = act.clamp(0.0, 1.0)
            tau_a = self.tau_act * (0.5 + 1.5 * a)
            tau_d = self.tau_deact / (0.5 + 1.5 * a)
            d = u - act
            soft = tau_d + (tau_a - tau_d) * _smoothstep5(d / torch.where(hard, 1.0, self.smooth) + 0.5)
            tau = torch.where(hard, torch.where(d > 0, tau_a, tau_d), soft)
            act = act + self.timestep * d / tau.clamp_min(1e-15)
            act = torch.maximum(torch.minimum(act, self.hi), self.lo)
        return act


class WorldModel(nn.Module):
    """``f(s, a)``: 4 x hidden ELU MLP with LayerNorm predicting heading-frame velocity changes
    (and, without an activation model, activation changes) plus the step's scaled energy;
    positions and orientations are integrated (see the module docstring)."""

    def __init__(
        self,
        layout: StateLayout,
        dt: float,
        energy_scale: float,
        hidden: int = 256,
        layers: int = 4,
        min_std: float = 1e-2,
        delta_min_std: float = 1e-4,
        activation: MuscleActivation | None = None,
        action_dim: int | None = None,
    ) -> None:
        super().__init__()
        self.layout = layout
        nb, nm = layout.n_bodies, layout.n_muscles
        # one action per muscle by default; a torque twin has actions but no activation states
        self.action_dim = nm if action_dim is None else int(action_dim)
        self.activation = activation
        self.learned_act = activation is None
        self.out_dim = nb * 6 + (nm if self.learned_act else 0) + 1
        self.dt = float(dt)
        self.energy_scale = float(energy_scale)
        self.state_norm = RunningNorm(layout.state_dim, min_std=min_std)
        self.delta_norm = RunningNorm(self.out_dim, min_std=delta_min_std, clip=0.0)
        in_dim = layout.state_dim + self.action_dim + (0 if self.learned_act else nm)
        self.net = mlp(in_dim, hidden, layers, self.out_dim, layer_norm=True)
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
        parts = [dv.reshape(*lead, -1), dw.reshape(*lead, -1)]
        if self.learned_act:
            parts.append(act2 - act)
        return torch.cat([*parts, energy_scaled.unsqueeze(-1)], -1)

    @torch.no_grad()
    def update_normalizers(self, s: torch.Tensor, s_next: torch.Tensor, energy_scaled: torch.Tensor) -> None:
        """Fold recorded transitions into the input and target statistics."""
        self.state_norm.update(sf.state_features(s, self.layout))
        self.delta_norm.update(self.delta_targets(s, s_next, energy_scaled))

    # --------------------------------------------------------------- dynamics
    def integrate(self, s: torch.Tensor, delta: torch.Tensor, next_act: torch.Tensor | None = None) -> torch.Tensor:
        """Next simulation state from ``s`` and un-normalised heading-frame deltas; the next
        activations are ``next_act`` when given, else ``clamp(act + dact, 0, 1)``."""
        lay = self.layout
        nb, nm = lay.n_bodies, lay.n_muscles
        pos, rot, lin, ang, act = sf.split(s, lay)
        lead = s.shape[:-1]
        c, si = sf.heading_cos_sin(rot[..., 0, :, :])
        h = sf.heading_matrix(c, si).unsqueeze(-3)  # (..., 1, 3, 3)
        dv = delta[..., : nb * 3].reshape(*lead, nb, 3, 1)
        dw = delta[..., nb * 3 : nb * 6].reshape(*lead, nb, 3, 1)
        lin2 = lin + (h @ dv).squeeze(-1)
        ang2 = ang + (h @ dw).squeeze(-1)
        pos2 = pos + lin2 * self.dt
        rot2 = exp_so3(ang2 * self.dt) @ rot
        act2 = next_act if next_act is not None else (act + delta[..., nb * 6 : nb * 6 + nm]).clamp(0.0, 1.0)
        return sf.join(pos2, rot2, lin2, ang2, act2)

    def forward(
        self, s: torch.Tensor, action: torch.Tensor, data_activations: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """One control step: ``(next sim_state, scaled energy of the step)``.

        ``data_activations``: the activations in ``s`` and ``action`` come from recorded data (world
        model training), so the analytic activation step needs no gradient; this skips recording
        it (the policy stage must leave it False)."""
        action = action.to(s.dtype)
        parts = [self.state_norm(sf.state_features(s, self.layout)), action]
        next_act = None
        if not self.learned_act:
            act = sf.split(s, self.layout)[4]
            if data_activations:
                with torch.no_grad():
                    next_act = self.activation(act.detach(), action.detach())
            else:
                next_act = self.activation(act, action)
            parts.append(next_act)
        x = torch.cat(parts, -1)
        with torch.autocast(x.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            y = self.net(x)
        delta = self.delta_norm.denormalize(y.to(s.dtype))
        return self.integrate(s, delta, next_act), delta[..., -1]

    # --------------------------------------------------------------- training
    def rollout(
        self, s0: torch.Tensor, actions: torch.Tensor, data_activations: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Open-loop rollout: ``s0`` (B, S), ``actions`` (k, B, A) -> states (k, B, S), energies (k, B)."""
        states, energies = [], []
        s = s0
        for a in actions:
            s, e = self(s, a, data_activations)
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
        pred, e_pred = self.rollout(states[0], actions, data_activations=True)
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
