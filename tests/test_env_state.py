"""The state an env step records is one instant: the observation and ``info["sim_state"]`` are
what a fresh ``mj_forward`` on the step's final qpos, qvel and act gives."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import freemusco_envs  # noqa: F401  (registers the ids)
from freemusco_envs.observation import read_sim_state

CHARACTERS = ["humanoid", "chimanoid", "ostrich"]


@pytest.mark.parametrize("character", CHARACTERS)
def test_observation_equals_fresh_forward(character):
    env = gym.make(f"FreeMusco/{character.capitalize()}-v0").unwrapped
    env.reset(seed=4, options={"goal": {"speed": 1.0}})  # a fixed goal: no resampling
    m = env.model
    fresh = mujoco.MjData(m)
    rng = np.random.default_rng(4)
    for _ in range(20):
        obs, _, _, _, info = env.step(rng.uniform(0, 1, env.n_muscles).astype(np.float32))
        d = env.data
        fresh.qpos[:], fresh.qvel[:], fresh.act[:], fresh.ctrl[:] = d.qpos, d.qvel, d.act, d.ctrl
        mujoco.mj_forward(m, fresh)
        sim = read_sim_state(m, fresh)
        np.testing.assert_array_equal(info["sim_state"], sim)
        np.testing.assert_array_equal(obs, env._features.observation(sim, env.goal_vector))
    env.close()
