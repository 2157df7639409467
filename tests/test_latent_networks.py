"""Networks, normaliser and world-model geometry."""

import numpy as np
import pytest
import torch

from freemusco_envs.observation import StateLayout
from latent_controller import state_features as sf
from latent_controller.networks import MoEDecoder, Posterior, RunningNorm, kl_divergence, normalize_latent
from latent_controller.synthetic import random_sim_states
from latent_controller.world_model import WorldModel, exp_so3


def test_running_norm_matches_numpy_and_is_frozen_in_backprop():
    rng = np.random.default_rng(0)
    x = rng.normal(3.0, 2.0, (1000, 5)).astype(np.float32)
    x[:, 4] = 7.0  # constant feature: std floored
    n = RunningNorm(5, min_std=0.01)
    for chunk in np.array_split(x, 7):
        n.update(torch.from_numpy(chunk))
    np.testing.assert_allclose(n.mean.numpy(), x.mean(0), rtol=1e-5)
    np.testing.assert_allclose(n.var.numpy(), x.var(0), rtol=1e-4, atol=1e-6)
    assert n.std[4].item() == pytest.approx(0.01)
    before = {k: v.clone() for k, v in n.state_dict().items()}
    inp = torch.from_numpy(x[:10]).requires_grad_(True)
    n(inp).sum().backward()
    assert inp.grad is not None and all(torch.equal(before[k], v) for k, v in n.state_dict().items())
    assert not any(b.requires_grad for b in n.buffers())
    assert set(n.state_dict()) == {"mean", "var", "count"}


def test_decoder_range_shapes_and_posterior_starts_at_prior():
    dec = MoEDecoder(10, 4, 7, hidden=16, layers=3, n_experts=6)
    s = torch.randn(5, 10)
    z = normalize_latent(torch.randn(5, 4))
    a = dec(s, z)
    assert a.shape == (5, 7) and (a >= 0).all() and (a <= 1).all()
    assert dec(s[0], z[0]).shape == (7,)  # unbatched works too
    post = Posterior(10, 3, 4, 16, 2)
    assert torch.equal(post(s, torch.randn(5, 3)), torch.zeros(5, 4))


def test_latent_normalisation_at_zero_and_kl():
    z = torch.zeros(2, 4, requires_grad=True)
    u = normalize_latent(z, eps=1e-6)
    u.sum().backward()
    assert torch.isfinite(u).all() and torch.isfinite(z.grad).all()
    v = normalize_latent(torch.tensor([[3.0, 4.0]]))
    assert torch.allclose(v, torch.tensor([[0.6, 0.8]]))
    dmu = torch.tensor([[0.3, 0.0], [0.6, 0.0]])
    assert torch.allclose(kl_divergence(dmu, 0.3), torch.tensor([0.5, 2.0]))


@pytest.mark.parametrize("scale", [0.0, 1e-7, 1e-3, 0.5, 3.0])
def test_exp_so3_matches_matrix_exp_with_finite_grad(scale):
    w = (torch.randn(16, 3, dtype=torch.float64) * scale).requires_grad_(True)
    r = exp_so3(w)
    k = torch.zeros(16, 3, 3, dtype=torch.float64)
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    k = k - k.transpose(1, 2)
    assert torch.allclose(r, torch.linalg.matrix_exp(k.detach()), atol=1e-10)
    r.sum().backward()
    assert torch.isfinite(w.grad).all()


def test_world_model_integration_of_zero_change():
    layout = StateLayout(n_bodies=3, n_muscles=4)
    wm = WorldModel(layout, dt=0.03, energy_scale=10.0, hidden=16, layers=2)
    s = torch.from_numpy(random_sim_states(layout, 8, np.random.default_rng(1)))
    nxt = wm.integrate(s, torch.zeros(8, wm.out_dim, dtype=s.dtype))
    pos, rot, lin, ang, act = sf.split(s, layout)
    pos2, rot2, lin2, ang2, act2 = sf.split(nxt, layout)
    assert torch.allclose(lin2, lin) and torch.allclose(ang2, ang) and torch.allclose(act2, act)
    assert torch.allclose(pos2, pos + 0.03 * lin)
    assert torch.allclose(rot2 @ rot2.transpose(-1, -2), torch.eye(3, dtype=s.dtype).expand_as(rot2), atol=1e-10)
    assert torch.allclose(rot2, exp_so3(ang * 0.03) @ rot)
    # a heading-frame delta is rotated into the world by the root heading
    delta = torch.zeros(8, wm.out_dim, dtype=s.dtype)
    delta[:, 0] = 1.0  # root dv_x in the heading frame
    d = sf.split(wm.integrate(s, delta), layout)[2][:, 0] - lin[:, 0]
    c, si = sf.heading_cos_sin(rot[:, 0])
    assert torch.allclose(d, torch.stack([c, si, torch.zeros_like(c)], -1))
    # targets invert the integration
    targets = wm.delta_targets(s, wm.integrate(s, delta), torch.zeros(8, dtype=s.dtype))
    assert torch.allclose(targets[:, : wm.out_dim - 1 - layout.n_muscles], delta[:, : wm.out_dim - 1 - layout.n_muscles], atol=1e-9)
    # activations stay in [0, 1]
    delta[:, layout.n_bodies * 6 : layout.n_bodies * 6 + 4] = 5.0
    assert (sf.split(wm.integrate(s, delta), layout)[4] == 1.0).all()


def test_world_model_forward_and_loss_are_differentiable():
    layout = StateLayout(n_bodies=3, n_muscles=4)
    wm = WorldModel(layout, dt=0.03, energy_scale=10.0, hidden=16, layers=2)
    s = torch.from_numpy(random_sim_states(layout, 3 * 4, np.random.default_rng(2))).float().view(3, 4, -1)
    a = torch.rand(2, 4, 4, requires_grad=True)
    loss, m = wm.rollout_loss(s, a, torch.rand(2, 4))
    loss.backward()
    assert torch.isfinite(a.grad).all() and a.grad.abs().sum() > 0
    assert {"err1_pos", "err1_rot", "err1_vel", "err1_act", "err1_energy", "errk_angvel"} <= set(m)
