"""Loss formulas of latent_controller.objectives against hand-computed values."""

import math

import numpy as np
import pytest
import torch

from freemusco_envs.goals import ENERGY_INDEX

from freemusco_envs.observation import StateLayout
from latent_controller import objectives as ob
from latent_controller.synthetic import random_sim_states


def test_averaged_and_step_loss_hand_computed():
    # T=2, B=1, D=2; gamma = 0.5 -> weights 1, 0.5
    pred = torch.tensor([[[1.0, 2.0]], [[3.0, -1.0]]])
    target = torch.tensor([[[0.0, 0.0]], [[1.0, 1.0]]])
    # averaged: (1*[1,2] + .5*[3,-1])/2 = [1.25, 0.75]; target (0 + .5*[1,1])/2 = [.25,.25]; L1 = 1 + .5
    assert ob.averaged_loss(pred, target, 0.5).item() == pytest.approx(1.5)
    # step: (1*|[1,2]|_1 + .5*|[2,-2]|_1)/2 = (3 + 2)/2
    assert ob.step_loss(pred, target, 0.5).item() == pytest.approx(2.5)
    # gamma = 1 and batch mean
    p2 = torch.cat([pred, 2 * pred], 1)
    t2 = torch.cat([target, target], 1)
    s1 = (3 + 4) / 2
    s2 = (abs(2) + abs(4) + abs(6 - 1) + abs(-2 - 1)) / 2
    assert ob.step_loss(p2, t2, 1.0).item() == pytest.approx((s1 + s2) / 2)
    a1 = abs((1 + 3) / 2 - 0.5) + abs((2 - 1) / 2 - 0.5)
    a2 = abs((2 + 6) / 2 - 0.5) + abs((4 - 2) / 2 - 0.5)
    assert ob.averaged_loss(p2, t2, 1.0).item() == pytest.approx((a1 + a2) / 2)


def test_averaged_allows_oscillation_step_does_not():
    t = torch.arange(4.0)
    pred = (1.0 + torch.where(t % 2 == 0, 1.0, -1.0)).view(4, 1, 1)  # 2, 0, 2, 0: mean 1
    target = torch.ones(4, 1, 1)
    assert ob.averaged_loss(pred, target, 1.0).item() == pytest.approx(0.0)
    assert ob.step_loss(pred, target, 1.0).item() == pytest.approx(1.0)


def _upright_state(layout, T, B, height, vx=0.0):
    s = torch.from_numpy(random_sim_states(layout, T * B, np.random.default_rng(0))).float().view(T, B, -1)
    nb = layout.n_bodies
    rot = torch.eye(3).expand(T, B, nb, 3, 3)
    s[..., nb * 3 : nb * 12] = rot.reshape(T, B, -1)
    s[..., 2] = height
    s[..., nb * 12 : nb * 12 + 3] = torch.tensor([vx, 0.0, 0.0])
    return s


def test_locomotion_objective_terms():
    layout = StateLayout(n_bodies=3, n_muscles=4)
    T, B = 3, 2
    gamma = 0.9
    s = _upright_state(layout, T, B, height=0.7, vx=1.0)
    s[..., 2] = torch.tensor([0.7, 1.2, 0.5]).view(3, 1)  # heights over time
    energy = torch.full((T, B), 0.3)
    goal = torch.zeros(B, layout.goal_dim)
    goal[:, 0] = 2.0  # vx goal
    goal[:, 2] = 1.0  # facing +x
    goal[:, ENERGY_INDEX] = 0.1  # energy goal
    goal[:, 5:] = torch.tensor([1.0, 0, 0, 1, 0, 0] * (layout.n_bodies - 1))  # identity posture
    weights = {t: 1.0 for t in ob.TERMS}
    forms = {"vel": "averaged", "dir": "step", "height": "step", "up": "averaged", "pose": "averaged", "energy": "step"}
    total, terms = ob.locomotion_objective(ob.Trajectory(s, energy), goal, weights, forms, gamma,
                                           layout=layout, target_height=0.8)
    w = [gamma**t for t in range(T)]
    assert terms["vel"].item() == pytest.approx(abs(sum(w) * (1.0 - 2.0) / T), rel=1e-5)
    assert terms["dir"].item() == pytest.approx(0.0, abs=1e-6)
    # one-sided height: 0.7 -> 0.1 below, 1.2 above (0), 0.5 -> 0.3 below
    assert terms["height"].item() == pytest.approx((w[0] * 0.1 + w[2] * 0.3) / T, rel=1e-5)
    assert terms["up"].item() == pytest.approx(0.0, abs=1e-6)
    assert terms["pose"].item() == pytest.approx(0.0, abs=1e-6)
    assert terms["energy"].item() == pytest.approx(sum(w) * 0.2 / T, rel=1e-5)
    assert total.item() == pytest.approx(sum(v.item() for v in terms.values()), rel=1e-5)


def test_height_above_target_gives_zero_and_facing_error():
    layout = StateLayout(n_bodies=2, n_muscles=1)
    s = _upright_state(layout, 2, 1, height=1.0)
    goal = torch.zeros(1, layout.goal_dim)
    goal[:, 3] = 1.0  # facing +y, character faces +x -> |[1,0]-[0,1]|_1 = 2
    goal[:, 5:] = torch.tensor([1.0, 0, 0, 1, 0, 0])
    _, terms = ob.locomotion_objective(ob.Trajectory(s, torch.zeros(2, 1)), goal, {}, {}, 1.0,
                                       layout=layout, target_height=0.9)
    assert terms["height"].item() == 0.0
    assert terms["dir"].item() == pytest.approx(2.0)


def test_action_regularization_and_kl_weight():
    a = torch.tensor([[[0.5, 1.0]], [[0.0, 0.2]]])  # T=2, B=1
    expected = (0.001 * (0.25 + 1.0) + 0.01 * 1.5 + 0.001 * 0.04 + 0.01 * 0.2) / 2
    assert ob.action_regularization(a, 0.001, 0.01).item() == pytest.approx(expected)
    layout = StateLayout(n_bodies=2, n_muscles=2)
    s = _upright_state(layout, 2, 1, height=1.0)
    total, terms = ob.locomotion_objective(ob.Trajectory(s, torch.zeros(2, 1), a), torch.zeros(1, layout.goal_dim),
                                           {"action_l2": 0.001, "action_l1": 0.01}, {}, 0.9,
                                           layout=layout, target_height=0.5)
    assert terms["action"].item() == pytest.approx(expected)
    assert total.item() == pytest.approx(expected)
    assert ob.kl_weight(0, 0.009, 0.09, 100) == pytest.approx(0.009)
    assert ob.kl_weight(50, 0.009, 0.09, 100) == pytest.approx(0.0495)
    assert ob.kl_weight(1000, 0.009, 0.09, 100) == pytest.approx(0.09)


def test_unknown_form_or_weight_raises():
    layout = StateLayout(n_bodies=2, n_muscles=1)
    s = _upright_state(layout, 2, 1, height=1.0)
    traj = ob.Trajectory(s, torch.zeros(2, 1))
    with pytest.raises(ValueError, match="form"):
        ob.locomotion_objective(traj, torch.zeros(1, layout.goal_dim), {}, {"vel": "mean"}, 1.0, layout=layout, target_height=1)
    with pytest.raises(ValueError, match="unknown weight"):
        ob.locomotion_objective(traj, torch.zeros(1, layout.goal_dim), {"speed": 1.0}, {}, 1.0, layout=layout, target_height=1)


def test_unreduced_objective_is_the_per_sample_version():
    from freemusco_envs.observation import StateLayout

    layout = StateLayout(n_bodies=3, n_muscles=2)
    g = torch.Generator().manual_seed(0)
    s = torch.randn(5, 4, layout.sim_state_dim, generator=g)
    traj = ob.Trajectory(s, torch.rand(5, 4, generator=g), torch.rand(5, 4, 2, generator=g))
    goal = torch.randn(4, layout.goal_dim, generator=g)
    weights = {t: 1.0 for t in ob.TERMS} | {"action_l2": 0.1, "action_l1": 0.2}
    forms = {"vel": "averaged", "up": "averaged"}
    total, terms = ob.locomotion_objective(traj, goal, weights, forms, 0.9, layout=layout, target_height=0.5)
    per, per_terms = ob.locomotion_objective(traj, goal, weights, forms, 0.9, layout=layout, target_height=0.5,
                                             reduce=False)
    assert per.shape == (4,)
    assert per.mean().item() == pytest.approx(total.item(), rel=1e-5)
    for k in terms:
        assert per_terms[k].mean().item() == pytest.approx(terms[k].item(), rel=1e-5)


def test_logit_penalty_hand_computed_value_and_gradient():
    x = torch.tensor([[[-10.0, -3.0], [5.0, 0.0]]], requires_grad=True)  # (T=1, B=2, A=2)
    p = ob.logit_penalty(x, 4.0)
    assert p.item() == pytest.approx((36 + 0 + 1 + 0) / 4)
    p.backward()
    # d/dx relu(|x| - 4)^2 / 4 = 2 (|x| - 4) sign(x) / 4 beyond the margin, 0 inside it
    np.testing.assert_allclose(x.grad.numpy(), [[[-3.0, 0.0], [0.5, 0.0]]])
    np.testing.assert_allclose(ob.logit_penalty(x.detach(), 4.0, reduce=False).numpy(), [18.0, 0.5])


def test_saturated_share_counts_flat_sigmoids():
    # slopes a (1 - a): 2e-9, 0.25, 3.4e-4, 0.105
    assert ob.saturated_share(torch.tensor([-20.0, 0.0, 8.0, 2.0])) == pytest.approx(0.5)


def test_a_saturated_decoder_comes_back_only_with_the_logit_penalty():
    from latent_controller.networks import MoEDecoder

    def train(weight):
        torch.manual_seed(0)
        dec = MoEDecoder(6, 4, 5, hidden=16, layers=2, n_experts=2)
        with torch.no_grad():
            dec.out.bias.fill_(-20.0)  # every excitation ~2e-9: the sigmoid passes no gradient
        opt = torch.optim.Adam(dec.parameters(), lr=1e-2)
        s, z = torch.randn(64, 6), torch.nn.functional.normalize(torch.randn(64, 4), dim=-1)
        for _ in range(200):
            x = dec.logits(s, z)
            loss = (torch.sigmoid(x) - 0.3).square().mean() + weight * ob.logit_penalty(x[None], 4.0)
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            return ob.saturated_share(dec.logits(s, z)), float(dec(s, z).mean())

    stuck, back = train(0.0), train(0.01)
    assert stuck[0] == 1.0 and stuck[1] < 1e-6  # the objective alone cannot move it
    assert back[0] < 0.1 and 0.1 < back[1] < 0.5  # with the penalty it reaches the excitation asked
