"""The run-time latent: mean vs sampled (``latent_noise``) in LatentController, LatentActionWrapper
and the probe, and the checkpoint that keeps the trained choice."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import freemusco_envs  # noqa: F401
from freemusco_envs.locomotion import LocomotionEnv
from latent_controller.config import load_config
from latent_controller.controller import LatentController
from latent_controller.probe import episode_noise, run_episode
from latent_controller.threads import limit_threads
from latent_controller.wrappers import LatentActionWrapper
from tests.test_latent_controller import _ctrl

SMALL = {"hidden": 32, "latent_dim": 8, "gate_hidden": 16}


def _obs(c, n=1, seed=0):
    return np.random.default_rng(seed).normal(size=(n, c.state_dim + c.goal_dim)).astype(np.float32)


def test_mean_latent_is_deterministic_and_sampled_latent_is_seeded():
    c = _ctrl(unit_prior=True)
    obs = _obs(c)[0]
    assert c.latent_noise == 0.0  # built without a training config: the mean latent
    np.testing.assert_array_equal(c.act(obs), c.act(obs))
    mean_z = c.encode(obs)
    c.set_latent_noise(0.3, seed=7)
    z1 = [c.encode(obs) for _ in range(3)]
    c.set_latent_noise(seed=7)
    z2 = [c.encode(obs) for _ in range(3)]
    for a, b in zip(z1, z2):
        np.testing.assert_array_equal(a, b)  # same seed, same draws
        assert abs(np.linalg.norm(a) - 1) < 1e-5
    assert not np.allclose(z1[0], z1[1])  # a fresh draw each call
    assert not np.allclose(z1[0], mean_z)
    # the sampled latent is normalize(mu + dmu + noise * eps) with the generator's eps
    c.set_latent_noise(seed=7)
    eps = np.random.default_rng(7).standard_normal((1, c.latent_dim)).astype(np.float32)[0]
    with torch.no_grad():
        t = torch.from_numpy(obs[None])
        s, g = c.normalize_inputs(t[:, : c.state_dim], t[:, c.state_dim:])
        raw = (c.prior(s) + c.posterior(s, g))[0].numpy() + 0.3 * eps
    np.testing.assert_allclose(c.encode(obs), raw / np.linalg.norm(raw), atol=1e-5)


def test_numpy_and_torch_paths_draw_the_same_sampled_latent():
    c = _ctrl(unit_prior=True)
    obs = _obs(c, 3)
    limit_threads(1)
    c.set_latent_noise(0.3, seed=3)
    fast = c.act(obs)  # batch 3: the numpy path
    c.numpy_max_batch = 0
    try:
        c.set_latent_noise(seed=3)
        slow = c.act(obs)
    finally:
        c.numpy_max_batch = 4
    np.testing.assert_allclose(fast, slow, atol=1e-5)


def test_bad_latent_noise_is_refused_and_the_choice_kept():
    c = _ctrl()
    c.set_latent_noise(0.2)
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="latent_noise"):
            c.set_latent_noise(bad)
        assert c.latent_noise == 0.2


def test_training_config_sets_the_trained_latent_and_the_checkpoint_keeps_it(tmp_path):
    env = LocomotionEnv(character="humanoid")
    try:
        cfg = load_config("configs/latent/humanoid.yaml", {"networks.hidden": 32, "networks.latent_dim": 8,
                                                           "networks.gate_hidden": 16})
        c = LatentController.from_env(env, cfg)
        assert cfg["policy"]["sample_latent"] and c.latent_noise == pytest.approx(cfg["networks"]["sigma"])
        cfg["policy"]["sample_latent"] = False
        assert LatentController.from_env(env, cfg).latent_noise == 0.0
    finally:
        env.close()
    c.save(tmp_path / "c.pt")
    assert LatentController.load(tmp_path / "c.pt").latent_noise == pytest.approx(0.3)
    # a checkpoint written before the choice was recorded runs the mean latent it was probed with
    data = torch.load(tmp_path / "c.pt", weights_only=True)
    del data["latent_noise"]
    torch.save(data, tmp_path / "old.pt")
    assert LatentController.load(tmp_path / "old.pt").latent_noise == 0.0


def test_probe_episode_repeats_and_the_model_rollout_replays_its_noise():
    env = gym.make("FreeMusco/Humanoid-v0", random_initial_heading=False)
    try:
        torch.manual_seed(0)
        c = LatentController.from_env(env, {**SMALL, "unit_prior": True}).eval()
        c.set_latent_noise(0.3)
        goal = {"speed": 0.0, "direction": 0.0, "facing": 0.0}
        a = run_episode(env, c, goal, seed=5, steps=6, record=6)
        b = run_episode(env, c, goal, seed=5, steps=6, record=6)
        for x, y in zip(a.states, b.states):
            np.testing.assert_array_equal(x, y)
        c.set_latent_noise(0.0)
        m = run_episode(env, c, goal, seed=5, steps=6, record=6)
        assert not np.allclose(m.states[-1], a.states[-1])  # the mean latent acts differently
    finally:
        env.close()
    c.set_latent_noise(0.3, seed=11)
    drawn = np.stack([c._noise(1)[0] for _ in range(4)])
    np.testing.assert_array_equal(episode_noise(c, [11, 12], 4)[:, 0], drawn)
    assert episode_noise(LatentController.from_env(env, SMALL), [1], 4) is None


def test_wrapper_noise_is_the_controllers_by_default_seeded_and_checked():
    loco = LocomotionEnv(character="chimanoid")
    try:
        torch.manual_seed(0)
        c = LatentController.from_env(loco, SMALL).eval()
        a = np.ones(c.latent_dim, np.float32)
        w = LatentActionWrapper(loco, c)
        assert w.latent_noise == 0.0
        np.testing.assert_allclose(w.latent(a), a / np.linalg.norm(a), atol=1e-6)
        c.set_latent_noise(0.3)
        w = LatentActionWrapper(loco, c)
        w.reset(seed=4)
        z1 = w.latent(a)
        w.reset(seed=4)
        z2 = w.latent(a)
        np.testing.assert_array_equal(z1, z2)
        assert abs(np.linalg.norm(z1) - 1) < 1e-5 and not np.allclose(z1, a / np.linalg.norm(a))
        assert np.all(np.isfinite(w.latent(np.zeros_like(a))))  # zero action: a sampled prior latent
        assert LatentActionWrapper(loco, c, latent_noise=0.0).latent_noise == 0.0
        with pytest.raises(ValueError, match="latent_noise"):
            LatentActionWrapper(loco, c, latent_noise=-1.0)
    finally:
        loco.close()
