"""A rejected input leaves the env usable: after a ValueError for a goal (in ``reset`` or
``set_goal``), an action or a controller checkpoint, a valid reset and ten steps work, through
``gymnasium.make`` as a new user would call them."""

import gymnasium as gym
import numpy as np
import pytest
import torch

import freemusco_envs  # noqa: F401  (registers the ids)
from freemusco_envs.locomotion import LocomotionEnv

HUMANOID = "FreeMusco/Humanoid-v0"
SMALL = {"hidden": 32, "latent_dim": 8, "gate_hidden": 16}


def ten_steps(env, seed=0):
    """A valid reset and ten steps; returns the last observation."""
    obs, _ = env.reset(seed=seed)
    a = np.full(env.action_space.shape, 0.5, np.float32)
    for _ in range(10):
        obs, reward, _, _, info = env.step(a)
        assert np.isfinite(obs).all() and np.isfinite(reward) and not info["unstable"]
    return obs


def snapshot(u):
    """What a rejected call must not change."""
    d = u.data
    return (d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.time, u.goal_vector.copy(), u._steps,
            u._user_goal, u._next_resample, u.np_random.bit_generator.state)


def assert_same(a, b):
    for x, y in zip(a, b):
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y


BAD_GOALS = [
    {"speed": 10},  # out of range
    {"sped": 1.0},  # unknown key
    {"energy": float("nan")},
    {"pose": {"no_such_joint": 0.1}},
    [1.0, 2.0],  # not a mapping
]


@pytest.mark.parametrize("env_id", [HUMANOID, "FreeMusco/HumanoidTorque-v0"])
@pytest.mark.parametrize("goal", BAD_GOALS, ids=["speed", "key", "nan", "joint", "list"])
def test_rejected_reset_goal_on_first_reset(goal, env_id):
    """The issue's repro: the very first reset is the rejected one (muscle and torque envs)."""
    e = gym.make(env_id)
    with pytest.raises(ValueError):
        e.reset(options={"goal": goal})
    ten_steps(e)
    e.close()


def test_rejected_reset_goal_leaves_state_intact():
    e = gym.make(HUMANOID)
    u = e.unwrapped
    e.reset(seed=1, options={"goal": {"speed": 1.0}})
    for _ in range(3):
        e.step(np.full(u.n_muscles, 0.3, np.float32))
    before = snapshot(u)
    with pytest.raises(ValueError, match="speed"):
        e.reset(seed=5, options={"goal": {"speed": 10}})
    assert_same(before, snapshot(u))
    obs, _, _, _, _ = e.step(np.full(u.n_muscles, 0.3, np.float32))  # the episode goes on
    assert np.isfinite(obs).all()
    ten_steps(e)
    e.close()


def test_rejected_set_goal():
    e = gym.make(HUMANOID)
    u = e.unwrapped
    e.reset(seed=0)
    e.step(np.full(u.n_muscles, 0.3, np.float32))
    before = snapshot(u)
    for bad in ({"speed": -1.0}, {"facing": "north"}, {"pose": np.zeros(3)}):
        with pytest.raises(ValueError):
            u.set_goal(**bad)
        assert_same(before, snapshot(u))
    e.step(np.full(u.n_muscles, 0.3, np.float32))
    ten_steps(e)
    e.close()


@pytest.mark.filterwarnings("ignore:invalid value encountered")  # 0·inf in the finiteness check
@pytest.mark.parametrize("first", [True, False], ids=["first-step", "later-step"])
def test_rejected_action(first):
    e = gym.make(HUMANOID)
    u = e.unwrapped
    e.reset(seed=0)
    if not first:
        e.step(np.full(u.n_muscles, 0.3, np.float32))
    before = snapshot(u)
    nan = np.full(u.n_muscles, 0.5, np.float32)
    nan[7] = np.nan
    for bad in (nan, np.full(u.n_muscles, np.inf), np.zeros(3), np.zeros((2, u.n_muscles))):
        with pytest.raises(ValueError):
            e.step(bad)
        assert_same(before, snapshot(u))
    ten_steps(e)
    e.close()


def test_rejected_checkpoint(tmp_path):
    """A controller for another character is refused by LatentActionWrapper and by
    LatentController.load(env=...); the env it was offered keeps working."""
    from latent_controller import LatentController
    from latent_controller.wrappers import LatentActionWrapper

    torch.manual_seed(0)
    other = LocomotionEnv(character="ostrich")
    LatentController.from_env(other, SMALL).save(tmp_path / "ostrich.pt")
    other.close()
    e = gym.make("FreeMusco/Chimanoid-v0")
    e.reset(seed=0)
    e.step(np.full(e.action_space.shape, 0.3, np.float32))
    before = snapshot(e.unwrapped)
    with pytest.raises(ValueError, match="ostrich"):
        LatentActionWrapper(e, str(tmp_path / "ostrich.pt"))
    with pytest.raises(ValueError, match="ostrich"):
        LatentController.load(tmp_path / "ostrich.pt", env=e)
    assert_same(before, snapshot(e.unwrapped))
    ten_steps(e)
    e.close()


def test_rejected_task_targets(tmp_path):
    """A task env (Navigate) rejecting its reset option keeps working too."""
    from latent_controller import LatentController

    torch.manual_seed(0)
    loco = LocomotionEnv(character="chimanoid")
    LatentController.from_env(loco, SMALL).save(tmp_path / "chimanoid.pt")
    loco.close()
    e = gym.make("FreeMusco/ChimanoidNavigate-v0", checkpoint=str(tmp_path / "chimanoid.pt"))
    with pytest.raises(ValueError, match="targets"):
        e.reset(options={"targets": [[1.0, float("nan")]]})
    e.reset(seed=0)
    for _ in range(10):
        obs, _, _, _, _ = e.step(np.zeros(e.action_space.shape, np.float32))
        assert np.isfinite(obs).all()
    # rejected mid-episode: the episode goes on from where it was, not from a half-done reset
    before = e.unwrapped.root_xy.copy(), e.unwrapped.steps
    with pytest.raises(ValueError, match="targets"):
        e.reset(options={"targets": [[1.0, 2.0, 3.0]]})
    assert np.array_equal(e.unwrapped.root_xy, before[0]) and e.unwrapped.steps == before[1]
    e.close()
