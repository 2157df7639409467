"""What an env step records is consistent: the observation and ``info["sim_state"]`` are what a
fresh ``mj_forward`` on the step's final qpos, qvel and act gives, and the energy model sees each
substep's muscle state as MuJoCo used it."""

import copy

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import freemusco_envs  # noqa: F401  (registers the ids)
from freemusco_envs.energy import passive_fiber_force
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
        ref = env._features.observation(sim, env.goal_vector)  # the numpy path (float32)
        np.testing.assert_allclose(obs, ref, rtol=1e-6, atol=1e-7)
    env.close()


@pytest.mark.parametrize("character", CHARACTERS)
def test_energy_samples_are_the_substeps_muscle_state(character):
    """The energy model sees, per substep, the activation, length and velocity that made that
    substep's muscle force (MuJoCo's actuator_force), and info["energy"] is their mean rate."""
    env = gym.make(f"FreeMusco/{character.capitalize()}-v0").unwrapped
    env.reset(seed=5)
    m, em = env.model, env.energy_model
    rng = np.random.default_rng(5)
    for _ in range(3):
        env.step(rng.uniform(0, 1, env.n_muscles).astype(np.float32))
    for _ in range(5):
        a = rng.uniform(0, 1, env.n_muscles).astype(np.float32)
        d = copy.copy(env.data)  # replay the step by hand on a copy
        d.ctrl[:] = np.clip(a, 0, 1)
        rows = []
        for _ in range(env.frame_skip):
            act = d.act[em.act_ids].copy()
            mujoco.mj_step(m, d)
            length, vel = d.actuator_length[em.actuator_ids], d.actuator_velocity[em.actuator_ids]
            lnorm, _ = em.fiber_state(length, vel)
            tension = em.active_force(act, length, vel) + passive_fiber_force(lnorm, em.fmax, em.lmax)
            np.testing.assert_allclose(-d.actuator_force[em.actuator_ids], tension, rtol=1e-9, atol=1e-9)
            rows.append((act, length.copy(), vel.copy()))
        acts, lengths, vels = (np.array(x) for x in zip(*rows))
        _, _, _, _, info = env.step(a)
        np.testing.assert_array_equal(env.data.qpos, d.qpos)  # the replay is the same physics
        assert info["energy"] == pytest.approx(em.rate_mean(d.ctrl[em.actuator_ids], acts, lengths, vels), rel=1e-12)
    env.close()
