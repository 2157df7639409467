"""LatentController: numpy API, fast path, checkpoints and env checks."""

from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
import torch

import freemusco_envs  # noqa: F401
from freemusco_envs.observation import StateLayout
from latent_controller.controller import LatentController
from latent_controller.threads import limit_threads

SMALL = {"hidden": 32, "latent_dim": 8, "gate_hidden": 16}


def fake_env(name="humanoid", nb=4, nm=6, spec_hash="abc123"):
    layout = StateLayout(n_bodies=nb, n_muscles=nm)
    u = SimpleNamespace(layout=layout, state_dim=layout.state_dim, goal_dim=layout.goal_dim, character_name=name,
                        spec_character=SimpleNamespace(content_hash=spec_hash), dt=0.03, energy_scale=10.0,
                        target_height=0.8, spec=None)
    env = SimpleNamespace(action_space=gym.spaces.Box(0, 1, (nm,)), unwrapped=u)
    u.unwrapped = u
    return env


def _ctrl(env=None, **cfg):
    torch.manual_seed(0)
    c = LatentController.from_env(env or fake_env(), {**SMALL, **cfg})
    # non-trivial statistics and posterior so the checks below mean something
    c.state_norm.update(torch.randn(100, c.state_dim) * 2 + 1)
    c.goal_norm.update(torch.randn(100, c.goal_dim))
    torch.nn.init.normal_(c.posterior.net[-1].weight, std=0.1)
    return c.eval()


def test_shapes_ranges_and_properties():
    c = _ctrl()
    obs = np.random.default_rng(0).normal(size=(5, c.state_dim + c.goal_dim)).astype(np.float32)
    a = c.act(obs)
    assert a.shape == (5, c.action_dim) and a.dtype == np.float32 and (a >= 0).all() and (a <= 1).all()
    assert c.act(obs[0]).shape == (c.action_dim,)
    z = c.encode(obs)
    np.testing.assert_allclose(np.linalg.norm(z, axis=1), 1.0, rtol=1e-5)
    np.testing.assert_allclose(c.decode(obs[:, : c.state_dim], z), a, atol=1e-6)
    np.testing.assert_allclose(c.decode(obs[0, : c.state_dim], 7.0 * z[0]), a[0], atol=1e-6)  # z projected
    assert (c.state_dim, c.goal_dim, c.latent_dim) == (4 * 15 + 4 + 6, 5 + 3 * 6, 8)
    with pytest.raises(ValueError, match="last dimension|shape"):
        c.act(obs[:, :-1])


@pytest.mark.parametrize("unit_prior", [False, True])
def test_numpy_fast_path_equals_torch_path(unit_prior):
    limit_threads(1)
    c = _ctrl(unit_prior=unit_prior)
    if unit_prior:
        with torch.no_grad():
            mu = c.prior(c.state_norm(torch.randn(7, c.state_dim)))
        np.testing.assert_allclose(mu.norm(dim=-1).numpy(), 1.0, rtol=1e-5)
    obs = np.random.default_rng(1).normal(size=(3, c.state_dim + c.goal_dim)).astype(np.float32)

    def both():
        c.numpy_max_batch = 4
        fast = c.act(obs), c.act(obs[0]), c.encode(obs), c.prior_mean(obs[:, : c.state_dim]), c.prior_mean(obs[0, : c.state_dim])
        c.numpy_max_batch = 0
        slow = c.act(obs), c.act(obs[0]), c.encode(obs), c.prior_mean(obs[:, : c.state_dim]), c.prior_mean(obs[0, : c.state_dim])
        assert slow[3].shape == (3, c.latent_dim) and slow[4].shape == (c.latent_dim,)
        if unit_prior:
            np.testing.assert_allclose(np.linalg.norm(slow[3], axis=1), 1.0, rtol=1e-5)
        for f, s in zip(fast, slow):
            np.testing.assert_allclose(f, s, atol=1e-5)
        return slow[0]

    before = both()
    with torch.no_grad():  # the numpy copy follows parameter (and statistics) updates
        c.decoder.out.bias.add_(1.0)
        c.state_norm.update(torch.randn(10, c.state_dim))
    after = both()
    assert not np.allclose(before, after)


def test_save_load_identical_and_atomic(tmp_path):
    c = _ctrl()
    obs = np.random.default_rng(2).normal(size=(6, c.state_dim + c.goal_dim)).astype(np.float32)
    path = tmp_path / "c.pt"
    c.save(path)
    assert not list(tmp_path.glob(".*tmp*"))
    d = LatentController.load(path)
    np.testing.assert_array_equal(d.act(obs), c.act(obs))
    np.testing.assert_array_equal(d.act(obs[0]), c.act(obs[0]))
    ck = torch.load(path, weights_only=True)
    assert ck["format_version"] == 1 and ck["character"] == "humanoid" and ck["spec_hash"] == "abc123"
    assert ck["layout"] == {"n_bodies": 4, "n_muscles": 6} and "networks" in ck and "network_config" in ck


def test_check_env_mismatches(tmp_path):
    c = _ctrl()
    c.check_env(fake_env())
    with pytest.raises(ValueError, match="character 'humanoid'.*'chimanoid'"):
        c.check_env(fake_env(name="chimanoid"))
    with pytest.raises(ValueError, match="spec hash"):
        c.check_env(fake_env(spec_hash="zzz999"))
    with pytest.raises(ValueError, match="layout"):
        c.check_env(fake_env(nb=5))
    c.save(tmp_path / "c.pt")
    with pytest.raises(ValueError, match="layout"):
        LatentController.load(tmp_path / "c.pt", env=fake_env(nm=7))
    ck = torch.load(tmp_path / "c.pt", weights_only=True)
    ck["format_version"] = 99
    torch.save(ck, tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="format_version"):
        LatentController.load(tmp_path / "bad.pt")


def test_real_env_roundtrip_and_other_character(tmp_path):
    env = gym.make("FreeMusco/Humanoid-v0")
    c = LatentController.from_env(env, SMALL)
    c.check_env(env)
    obs, _ = env.reset(seed=0)
    a = c.act(obs)
    assert env.action_space.contains(a)
    env.step(a)
    c.save(tmp_path / "h.pt")
    env.close()
    if "FreeMusco/Chimanoid-v0" not in gym.registry:
        pytest.skip("no chimanoid env")
    other = gym.make("FreeMusco/Chimanoid-v0")
    with pytest.raises(ValueError, match="humanoid.*chimanoid"):
        LatentController.load(tmp_path / "h.pt", env=other)
    other.close()


def test_single_observations_take_the_numpy_path():
    """act() on one observation runs the float32 numpy copy with BLAS on one thread (torch's per-op
    overhead dominates there; throughput: benchmarks/bench_inference.py), not torch."""
    limit_threads(1)
    env = fake_env(nb=20, nm=120)
    c = LatentController.from_env(env, {"hidden": 256}).eval()
    obs = np.random.default_rng(0).normal(size=c.state_dim + c.goal_dim).astype(np.float32)
    assert c._numpy_path(1) is not None and c._numpy_path(c.numpy_max_batch + 1) is None
    calls = []
    original = c.decoder.forward
    c.decoder.forward = lambda *a, **k: calls.append(1) or original(*a, **k)
    c.act(obs)
    c.prior_mean(obs[: c.state_dim])
    assert calls == []  # the torch decoder was not called


def test_latent_effect_is_zero_only_for_a_decoder_that_ignores_z():
    c = _ctrl()
    states = torch.randn(64, c.state_dim)
    fresh = c.latent_effect(states, torch.Generator().manual_seed(0))
    assert 0.01 < fresh < 10 and fresh == c.latent_effect(states, torch.Generator().manual_seed(0))

    class Blind(torch.nn.Module):  # the same decoder with z replaced by a constant
        def __init__(self, inner):
            super().__init__()
            self.inner = inner

        def forward(self, s, z):
            return self.inner(s, torch.nn.functional.normalize(torch.ones_like(z), dim=-1))

    c.decoder = Blind(c.decoder)
    assert c.latent_effect(states) == 0.0


def _with_goal(obs, sd, direction, facing, speed=1.0):
    o = obs.copy()
    o[sd:sd + 4] = (speed * np.cos(direction), speed * np.sin(direction), np.cos(facing), np.sin(facing))
    return o


def test_max_goal_turn_shows_a_goal_behind_as_the_bound_and_leaves_near_goals_alone(tmp_path):
    c = _ctrl()
    sd = c.state_dim
    obs = np.random.default_rng(0).standard_normal(sd + c.goal_dim).astype(np.float32)
    behind, at_bound, near = _with_goal(obs, sd, 3.0, -2.8), _with_goal(obs, sd, 1.0, -1.0), _with_goal(obs, sd, 0.4, -0.6)
    free = {k: c.act(o) for k, o in (("behind", behind), ("bound", at_bound), ("near", near))}
    assert not np.allclose(free["behind"], free["bound"], atol=1e-4)  # the bound changes what a goal behind asks
    c.set_max_goal_turn(1.0)
    np.testing.assert_allclose(c.act(behind), free["bound"], atol=1e-5)  # shown rotated to +-1 rad, same speed
    np.testing.assert_allclose(c.act(near), free["near"], atol=1e-6)     # within the bound: as asked
    np.testing.assert_allclose(c.encode(behind), c.encode(at_bound), atol=1e-5)
    batch = np.stack([behind, near])
    np.testing.assert_allclose(c.act(batch), np.stack([free["bound"], free["near"]]), atol=1e-5)
    c.save(tmp_path / "c.pt")
    back = LatentController.load(tmp_path / "c.pt")
    assert back.max_goal_turn == 1.0
    np.testing.assert_allclose(back.act(behind), free["bound"], atol=1e-5)
    with pytest.raises(ValueError, match="max_goal_turn"):
        c.set_max_goal_turn(-0.5)
    assert c.max_goal_turn == 1.0  # a rejected value leaves the controller as it was
    c.set_max_goal_turn(0)
    np.testing.assert_allclose(c.act(behind), free["behind"], atol=1e-6)


def test_goal_effect_is_zero_for_an_encoder_deaf_to_the_goal_and_positive_once_it_hears():
    c = _ctrl()
    states, goals = torch.randn(64, c.state_dim), torch.randn(64, c.goal_dim)
    with torch.no_grad():
        c.posterior.net[-1].weight.zero_()  # deaf: the offset no longer depends on state or goal
    assert c.goal_effect(states, goals, torch.Generator().manual_seed(0)) == 0.0
    with torch.no_grad():
        torch.nn.init.normal_(c.posterior.net[-1].weight, std=0.3)
    heard = c.goal_effect(states, goals, torch.Generator().manual_seed(0))
    assert heard > 0.01 and heard == c.goal_effect(states, goals, torch.Generator().manual_seed(0))
    # the same goal for every state: shuffling changes nothing, whatever the posterior does
    assert c.goal_effect(states, goals[:1].expand_as(goals), torch.Generator().manual_seed(0)) == 0.0


def test_energy_goal_effect_hears_only_the_energy_feature():
    from freemusco_envs.goals import ENERGY_INDEX, Goal, goal_vector

    # the index is the goal vector's energy slot (and the goal features pass it through)
    assert goal_vector(Goal(speed=1.0, energy=7.5), 10.0, np.zeros(3))[ENERGY_INDEX] == pytest.approx(0.75)

    c = _ctrl()
    states, goals = torch.randn(64, c.state_dim), torch.randn(64, c.goal_dim)
    with torch.no_grad():
        torch.nn.init.normal_(c.posterior.net[-1].weight, std=0.3)
    assert c.energy_goal_effect(states, goals, 0.0, 3.0) > 0.001
    # an encoder deaf to the energy input (its first layer's column zeroed) does the same at any energy goal
    with torch.no_grad():
        c.posterior.net[0].weight[:, c.state_dim + ENERGY_INDEX].zero_()
    assert c.energy_goal_effect(states, goals, 0.0, 3.0) < 1e-6 < c.goal_effect(states, goals, torch.Generator().manual_seed(0))


def test_posture_goal_change_hears_only_the_posture_features():
    from freemusco_envs.goals import POSTURE_START

    c = _ctrl()
    states, goals = torch.randn(64, c.state_dim), torch.randn(64, c.goal_dim)
    rest = torch.zeros(c.goal_dim - POSTURE_START)
    with torch.no_grad():
        torch.nn.init.normal_(c.posterior.net[-1].weight, std=0.3)
    heard = c.posture_goal_change(states, goals, rest)
    assert heard["effect"] > 0.001 and heard["angle_deg"] > 0.01
    # every goal asks the rest posture: nothing to measure
    at_rest = goals.clone()
    at_rest[:, POSTURE_START:] = rest
    assert np.isnan(c.posture_goal_change(states, at_rest, rest)["effect"])
    # rows at rest are left out, not counted as deaf: half at rest gives the other half's change
    half = goals.clone()
    half[32:, POSTURE_START:] = rest
    torch.testing.assert_close(torch.tensor(c.posture_goal_change(states, half, rest)["effect"]),
                               torch.tensor(c.posture_goal_change(states[:32], goals[:32], rest)["effect"]))
    # an encoder deaf to the posture inputs (their first-layer columns zeroed)
    with torch.no_grad():
        c.posterior.net[0].weight[:, c.state_dim + POSTURE_START:].zero_()
    assert c.posture_goal_change(states, goals, rest)["effect"] < 1e-6 < c.goal_effect(states, goals, torch.Generator().manual_seed(0))


def test_policy_step_logits_are_the_actions_before_the_sigmoid():
    c = _ctrl()
    s, g = torch.randn(8, c.state_dim), torch.randn(8, c.goal_dim)
    a, kl, x = c.policy_step(s, g, sample=False, logits=True)
    a2, kl2 = c.policy_step(s, g, sample=False)
    torch.testing.assert_close(torch.sigmoid(x), a)
    torch.testing.assert_close(a, a2)
    torch.testing.assert_close(kl, kl2)
