"""The world model learns real simulator dynamics: after 150 gradient steps on a small
recorded dataset its k-step error is well below that of predicting "no change"."""

import copy

import numpy as np
import pytest
import torch

from latent_controller import state_features as sf
from latent_controller.buffer import ReplayBuffer
from latent_controller.collector import VectorEnvCollector
from latent_controller.world_model import MuscleActivation, WorldModel


@pytest.fixture(scope="module")
def recorded():
    col = VectorEnvCollector.from_id("FreeMusco/Humanoid-v0", num_envs=2, seed=0, action_noise=0.0)
    env = col.envs.envs[0].unwrapped
    layout, dt, scale = env.layout, env.dt, env.energy_scale
    act_model = MuscleActivation.from_mujoco(env.model, env.frame_skip)
    rng = np.random.default_rng(0)
    res = col.collect(lambda obs, prior: rng.uniform(0, 0.6, (len(obs), layout.n_muscles)).astype(np.float32), 600)
    col.close()
    buf = ReplayBuffer(2000, layout.sim_state_dim, layout.n_muscles, layout.goal_dim)
    for seg in res.segments:
        buf.add_segment(seg.states, seg.actions, seg.energy, seg.goals)
    return buf, layout, dt, scale, act_model


def _tensors(w, layout, scale):
    s = torch.from_numpy(w["sim_state"]).float()
    s = sf.recenter(s, layout, sf.split(s[0], layout)[0][:, 0, :2])
    return s, torch.from_numpy(w["action"]).float(), torch.from_numpy(w["energy"]).float() / scale


def test_analytic_activation_matches_simulator(recorded):
    buf, layout, _, _, act_model = recorded
    assert act_model is not None
    i = buf.window_starts(1)
    s0, s1 = torch.from_numpy(buf.sim_state[i]).double(), torch.from_numpy(buf.sim_state[(i + 1) % buf.capacity]).double()
    pred = copy.deepcopy(act_model).double()(sf.split(s0, layout)[4], torch.from_numpy(buf.action[i]).double())
    true = sf.split(s1, layout)[4]
    assert (true - sf.split(s0, layout)[4]).abs().mean() > 0.05  # activations do move
    assert (pred - true).abs().max() < 1e-5  # float32 storage


@pytest.mark.parametrize("activation", ["analytic", pytest.param("learned", marks=pytest.mark.slow)])
def test_world_model_beats_no_change(recorded, activation):
    torch.manual_seed(0)
    buf, layout, dt, scale, act_model = recorded
    k = 8
    wm = WorldModel(layout, dt, scale, hidden=96, layers=2, activation=act_model if activation == "analytic" else None)
    starts = buf.window_starts(1)
    s_all = torch.from_numpy(buf.sim_state[starts]).float()
    s_next = torch.from_numpy(buf.sim_state[(starts + 1) % buf.capacity]).float()
    wm.update_normalizers(s_all, s_next, torch.from_numpy(buf.energy[starts]).float() / scale)
    opt = torch.optim.RAdam(wm.parameters(), lr=2e-3)
    rng = np.random.default_rng(1)
    eval_w = _tensors(buf.sample_windows(256, k, np.random.default_rng(2)), layout, scale)

    def errors():
        with torch.no_grad():
            _, m = wm.rollout_loss(*eval_w)
            s = eval_w[0]
            still = (sf.state_features(s[:1].expand_as(s[1:]), layout) - sf.state_features(s[1:], layout)).abs()
            still = still / wm.state_norm.std
            return m, float(still.mean()), {g: float(still[..., sl].mean()) for g, sl in sf.feature_groups(layout).items()}

    m0, still, still_g = errors()
    for _ in range(150):
        loss, _ = wm.rollout_loss(*_tensors(buf.sample_windows(64, k, rng), layout, scale))
        opt.zero_grad()
        loss.backward()
        opt.step()
    m1, _, _ = errors()
    feat_err = np.mean([m1[f"errk_{g}"] for g in ("pos", "rot", "vel", "angvel", "root", "act")])
    print(f"k-step error (std units): no change {still:.3f}, untrained {m0['loss']:.3f}, trained feature "
          f"{feat_err:.3f}, energy {m1['errk_energy']:.3f}; one-step " +
          ", ".join(f"{g} {m1[f'err1_{g}']:.3f}" for g in ("pos", "rot", "vel", "angvel", "act", "energy")))
    assert feat_err < 0.6 * still
    for g in ("vel", "angvel", "pos", "rot"):
        assert m1[f"errk_{g}"] < 0.75 * still_g[g], g
    assert m1["errk_energy"] < 0.5 * m0["errk_energy"]
    if activation == "analytic":
        assert m1["err1_act"] < 1e-4
    else:
        assert m1["err1_act"] < m0["err1_act"]


def _reference_muscle_steps(m: MuscleActivation, act: torch.Tensor, ctrl: torch.Tensor) -> torch.Tensor:
    """The plain hard-switch loop, differentiated by autograd."""
    u = ctrl.clamp(0.0, 1.0)
    for _ in range(m.substeps):
        g = 0.5 + 1.5 * act.clamp(0.0, 1.0)
        d = u - act
        tau = torch.where(d > 0, m.tau_act * g, m.tau_deact / g)
        act = torch.maximum(torch.minimum(act + m.timestep * d / tau, m.hi), m.lo)
    return act


@pytest.mark.parametrize("bounds", ["unit", "unlimited", "mixed"])
def test_hard_activation_values_exact_and_gradient_matches_autograd(bounds):
    """The where-free substeps give the loop's values bit for bit, and their hand-written
    derivatives autograd's (including its 1/2 at a tie with a bound: act = u = 1)."""
    torch.manual_seed(0)
    n, B = 12, 64
    lo, hi = {"unit": (0.0, 1.0), "unlimited": (0.0, 1.0), "mixed": (0.1, 0.9)}[bounds]
    limited = torch.ones(n, dtype=torch.bool) if bounds != "unlimited" else torch.zeros(n, dtype=torch.bool)
    if bounds == "mixed":
        limited[::2] = False
    m = MuscleActivation(torch.rand(n) * 0.02 + 0.005, torch.rand(n) * 0.05 + 0.02, torch.zeros(n), 0.002, 15,
                         torch.full((n,), lo), torch.full((n,), hi), limited)
    act0, ctrl0 = torch.rand(B, n) * 1.4 - 0.2, torch.rand(B, n) * 1.2 - 0.1
    act0[:4], ctrl0[:4] = 1.0, 1.0  # ties with the upper bound
    act0[4:8], ctrl0[4:8] = 0.0, 0.0
    w = torch.randn(B, n)
    with torch.no_grad():
        assert torch.equal(m(act0, ctrl0), _reference_muscle_steps(m, act0, ctrl0))
    out = []
    for f in (m, lambda a, c: _reference_muscle_steps(m, a, c)):
        a, c = act0.clone().requires_grad_(True), ctrl0.clone().requires_grad_(True)
        y = f(a, c)
        (y * w).sum().backward()
        out.append((y.detach(), a.grad, c.grad))
    assert torch.equal(out[0][0], out[1][0])
    for i in (1, 2):
        torch.testing.assert_close(out[0][i], out[1][i], rtol=1e-5, atol=1e-6)
