"""LatentActionWrapper: spaces, unit-sphere projection, zero/NaN actions, observation, speed;
and the latent_controller.sample CLI."""


import gymnasium as gym
import numpy as np
import pytest
import torch

import freemusco_envs  # noqa: F401
from freemusco_envs.locomotion import LocomotionEnv
from latent_controller import LatentController
from latent_controller.threads import limit_threads
from latent_controller.wrappers import LatentActionWrapper

SMALL = {"hidden": 32, "latent_dim": 8, "gate_hidden": 16}


@pytest.fixture(scope="module")
def loco():
    env = LocomotionEnv(character="chimanoid")
    yield env
    env.close()


@pytest.fixture(scope="module")
def ctrl(loco):
    torch.manual_seed(0)
    c = LatentController.from_env(loco, SMALL)
    torch.nn.init.normal_(c.prior.net[-1].weight, std=0.5)  # a non-trivial prior mean
    return c.eval()


@pytest.fixture
def wrapped(loco, ctrl):
    w = LatentActionWrapper(loco, ctrl)
    w.reset(seed=0)
    return w


def test_spaces_and_observation_drops_goal_features(loco, ctrl):
    w = LatentActionWrapper(loco, ctrl)
    assert w.action_space == gym.spaces.Box(-1, 1, (8,), np.float32)
    assert w.observation_space.shape == (loco.state_dim,) and w.observation_space.dtype == np.float32
    obs, _ = w.reset(seed=3)
    full, _ = loco.reset(seed=3)  # same seed: same start; the wrapper keeps only the state part
    assert obs.shape == (loco.state_dim,) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs, full[: loco.state_dim])
    obs2, _, _, _, info = w.step(w.action_space.sample())
    assert w.observation_space.contains(obs2) and info["latent"].shape == (8,)


def test_unit_sphere_projection(wrapped, ctrl):
    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, 8).astype(np.float32)
    z = wrapped.latent(a)
    np.testing.assert_allclose(np.linalg.norm(z), 1.0, rtol=1e-6)
    np.testing.assert_allclose(z, a / np.linalg.norm(a), rtol=1e-6)
    exc = wrapped.action(a)
    np.testing.assert_allclose(exc, wrapped.action(0.3 * a), atol=1e-6)  # only the direction matters
    np.testing.assert_allclose(exc, ctrl.decode(wrapped.state, z), atol=1e-6)
    assert exc.shape == (ctrl.action_dim,) and (exc >= 0).all() and (exc <= 1).all()
    _, _, _, _, info = wrapped.step(a)
    np.testing.assert_allclose(info["latent"], z, rtol=1e-6)


def test_zero_action_uses_prior_mean_and_is_finite(wrapped):
    for zero in (np.zeros(8, np.float32), np.full(8, 1e-9, np.float32)):
        z = wrapped.latent(zero)
        assert np.isfinite(z).all()
        np.testing.assert_allclose(np.linalg.norm(z), 1.0, rtol=1e-5)
        np.testing.assert_allclose(z, wrapped.prior_latent(), atol=1e-6)
        obs, r, term, trunc, info = wrapped.step(zero)
        assert np.isfinite(obs).all() and np.isfinite(wrapped.last_excitation).all()


def test_prior_offset_mode_steers_the_prior_mean(loco, ctrl):
    w = LatentActionWrapper(loco, ctrl, action_mode="prior_offset", offset_scale=0.2, latent_noise=0.0)
    w.reset(seed=0)
    prior = w.prior_latent()
    np.testing.assert_allclose(w.latent(np.zeros(8, np.float32)), prior, atol=1e-6)  # zero: the prior's own latent
    a = np.random.default_rng(1).uniform(-1, 1, 8).astype(np.float32)
    z = w.latent(a)
    want = prior + 0.2 * a
    np.testing.assert_allclose(z, want / np.linalg.norm(want), rtol=1e-5)
    assert not np.allclose(w.latent(0.3 * a), z)  # the size of the action matters, unlike "direction"
    _, _, _, _, info = w.step(a)
    np.testing.assert_allclose(info["latent"], z, rtol=1e-5)
    for bad in ({"action_mode": "offset"}, {"offset_scale": 0.0}, {"offset_scale": float("nan")}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            LatentActionWrapper(loco, ctrl, **bad)


def test_nan_inf_and_bad_shape_raise(wrapped):
    a = np.zeros(8, np.float32)
    a[2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        wrapped.step(a)
    a[2] = np.inf
    with pytest.raises(ValueError, match="NaN/inf"):
        wrapped.step(a)
    with pytest.raises(ValueError, match="shape"):
        wrapped.step(np.ones(5, np.float32))
    wrapped.step(np.ones((1, 8), np.float32))  # a batch of one is accepted


def test_check_env_on_construction(ctrl):
    other = LocomotionEnv(character="humanoid")
    with pytest.raises(ValueError, match="chimanoid.*humanoid"):
        LatentActionWrapper(other, ctrl)
    other.close()


def test_checkpoint_path_accepted(loco, ctrl, tmp_path):
    ctrl.save(tmp_path / "c.pt")
    w = LatentActionWrapper(loco, tmp_path / "c.pt")
    obs, _ = w.reset(seed=0)
    assert w.latent_dim == 8 and obs.shape == (loco.state_dim,)


def test_full_size_decoder_steps_in_both_action_modes(loco):
    """The full-size decoder in the loop, both action modes (throughput: benchmarks/bench_inference.py)."""
    limit_threads(1)
    c = LatentController.from_env(loco, {}).eval()
    for mode in ("direction", "prior_offset"):
        w = LatentActionWrapper(loco, c, action_mode=mode)
        w.reset(seed=0)
        for a in np.random.default_rng(0).uniform(-1, 1, (20, c.latent_dim)).astype(np.float32):
            obs, _, term, trunc, info = w.step(a)
            assert np.isfinite(obs).all() and abs(np.linalg.norm(info["latent"]) - 1) < 1e-5
            if term or trunc:
                w.reset()


def test_sample_cli_writes_video(loco, ctrl, tmp_path):
    from latent_controller import sample

    ctrl.save(tmp_path / "c.pt")
    out = tmp_path / "s.mp4"
    res = sample.main(["--character", "chimanoid", "--checkpoint", str(tmp_path / "c.pt"), "--video", str(out),
                       "--n", "2", "--seconds-per-latent", "0.06", "--width", "96", "--height", "64"])
    assert out.is_file() and out.stat().st_size > 0 and res["frames"] == 4
    np.testing.assert_allclose(np.linalg.norm(res["latents"], axis=1), 1.0, rtol=1e-5)


def test_load_pretrained_missing_names_path_and_command(monkeypatch, tmp_path):
    import latent_controller

    monkeypatch.setattr(latent_controller, "PRETRAINED_DIR", tmp_path)
    with pytest.raises(FileNotFoundError) as e:
        latent_controller.load_pretrained("chimanoid")
    msg = str(e.value)
    assert str(tmp_path / "chimanoid.pt") in msg
    assert "python -m latent_controller.train --config configs/latent/chimanoid.yaml --out runs/chimanoid" in msg
