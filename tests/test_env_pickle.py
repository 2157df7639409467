"""Every registered id survives ``pickle`` and ``copy.deepcopy`` mid-episode: the copy and the
original, given the same actions, return identical observations, rewards, flags and info."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch

import freemusco_envs  # noqa: F401  (registers the ids)
from freemusco_envs.locomotion import LocomotionEnv

IDS = sorted(i for i in gym.registry if i.startswith("FreeMusco/"))
SMALL = {"hidden": 32, "latent_dim": 8, "gate_hidden": 16}


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    """Small untrained controllers, one per character, for the task ids (an ostrich has no
    shipped controller)."""
    from latent_controller import LatentController

    d = tmp_path_factory.mktemp("ctrl")
    out = {}
    for name in ("humanoid", "chimanoid", "ostrich"):
        loco = LocomotionEnv(character=name)
        torch.manual_seed(0)
        LatentController.from_env(loco, SMALL).save(d / f"{name}.pt")
        loco.close()
        out[name] = str(d / f"{name}.pt")
    return out


def make(eid, checkpoints):
    spec = gym.spec(eid)
    kwargs = {}
    if spec.entry_point.startswith("tasks."):
        kwargs["checkpoint"] = checkpoints[spec.kwargs["character"]]
    return gym.make(eid, **kwargs)


def assert_identical(a, b, where="info"):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            assert_identical(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=where)
    else:
        assert a == b or (a != a and b != b), f"{where}: {a!r} != {b!r}"  # NaN == NaN here


def actions(env, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = env.action_space.low, env.action_space.high
    return [rng.uniform(lo, hi).astype(np.float32) for _ in range(n)]


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
@pytest.mark.parametrize("eid", IDS)
def test_copy_steps_identically(eid, how, checkpoints):
    env = make(eid, checkpoints)
    env.reset(seed=3)
    for a in actions(env, 4, seed=0):
        env.step(a)
    twin = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    assert twin.unwrapped is not env.unwrapped
    for a in actions(env, 4, seed=1):
        out, twin_out = env.step(a), twin.step(a)
        for x, y, what in zip(out, twin_out, ("obs", "reward", "terminated", "truncated", "info")):
            assert_identical(x, y, what)
    # the random generators came along too: the next unseeded episode is the same
    assert_identical(env.reset()[1], twin.reset()[1], "reset info")
    twin.close()
    env.close()


def test_copy_is_independent():
    env = gym.make("FreeMusco/Humanoid-v0")
    env.reset(seed=0)
    twin = copy.deepcopy(env)
    qpos = twin.unwrapped.data.qpos.copy()
    for a in actions(env, 3, seed=2):
        env.step(a)
    np.testing.assert_array_equal(twin.unwrapped.data.qpos, qpos)  # the original moved alone
    # the copy's fast path writes its own MjData
    twin.step(np.ones(twin.action_space.shape, np.float32))
    np.testing.assert_array_equal(twin.unwrapped.data.ctrl, 1.0)
    assert not np.array_equal(env.unwrapped.data.ctrl, 1.0)
    twin.close()
    env.close()
