"""The torch state features equal the numpy ones of freemusco_envs.observation."""

import numpy as np
import pytest
import torch

from freemusco_envs import observation as obs_np
from latent_controller import state_features as sf
from latent_controller.synthetic import random_goal_vectors, random_sim_states

LAYOUTS = [obs_np.StateLayout(n_bodies=20, n_muscles=120), obs_np.StateLayout(n_bodies=3, n_muscles=5)]


@pytest.mark.parametrize("layout", LAYOUTS)
def test_features_match_numpy(layout):
    rng = np.random.default_rng(0)
    s = random_sim_states(layout, 64, rng)
    g = random_goal_vectors(layout, 64, rng)
    ts, tg = torch.from_numpy(s), torch.from_numpy(g)
    np.testing.assert_allclose(sf.state_features(ts, layout).numpy(), obs_np.state_features(s, layout), atol=1e-6)
    np.testing.assert_allclose(sf.posture(ts, layout).numpy(), obs_np.posture(s, layout), atol=1e-6)
    np.testing.assert_allclose(
        sf.goal_features(ts, tg, layout).numpy(), obs_np.goal_features(s, g, layout), atol=1e-6
    )
    rot_root = layout.split(s)[1][:, 0]
    np.testing.assert_allclose(sf.heading(torch.from_numpy(rot_root)).numpy(), obs_np.heading(rot_root), atol=1e-6)
    for a, b in zip(sf.split(ts, layout), layout.split(s)):
        np.testing.assert_array_equal(a.numpy(), b)
    np.testing.assert_array_equal(sf.join(*sf.split(ts, layout)).numpy(), s)


def test_features_batched_leading_dims():
    layout = LAYOUTS[1]
    s = random_sim_states(layout, 12, np.random.default_rng(1)).reshape(3, 4, -1)
    out = sf.state_features(torch.from_numpy(s), layout)
    assert out.shape == (3, 4, layout.state_dim)
    np.testing.assert_allclose(out.numpy(), obs_np.state_features(s, layout), atol=1e-6)


def test_features_differentiable_and_translation_invariant():
    layout = LAYOUTS[1]
    s = torch.from_numpy(random_sim_states(layout, 8, np.random.default_rng(2))).requires_grad_(True)
    f = sf.state_features(s, layout)
    (f.square().sum() + sf.goal_features(s, torch.ones(8, layout.goal_dim, dtype=s.dtype), layout).sum()).backward()
    assert torch.isfinite(s.grad).all()
    moved = sf.recenter(s.detach(), layout)
    np.testing.assert_allclose(sf.state_features(moved, layout).numpy(), f.detach().numpy(), atol=1e-9)
    assert torch.allclose(sf.split(moved, layout)[0][:, 0, :2], torch.zeros(8, 2, dtype=s.dtype))


def test_feature_groups_cover_state():
    layout = LAYOUTS[0]
    groups = sf.feature_groups(layout)
    assert sum(g.stop - g.start for g in groups.values()) == layout.state_dim


def test_features_match_real_env_observation():
    import gymnasium as gym

    import freemusco_envs  # noqa: F401

    env = gym.make("FreeMusco/Humanoid-v0")
    layout = env.unwrapped.layout
    obs, info = env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(5):
        obs, _, _, _, info = env.step(rng.uniform(0, 0.3, env.action_space.shape).astype(np.float32))
        s = torch.from_numpy(info["sim_state"])
        g = torch.from_numpy(env.unwrapped.goal_vector)
        expected = torch.cat([sf.state_features(s, layout), sf.goal_features(s, g, layout)]).float().numpy()
        np.testing.assert_allclose(obs, expected, atol=1e-5)
    env.close()
