"""The compiled kernels (``freemusco_envs.kernels``, numba) equal the pure-numpy path they
replace: the energy model's mean rate, the state read, the posture and the observation, and
whole env steps with ``kernels="numba"`` against ``kernels="numpy"``."""

import math
import sys

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import freemusco_envs  # noqa: F401  (registers the ids)
from freemusco_envs import energy as E
from freemusco_envs import kernels as K
from freemusco_envs.locomotion import LocomotionEnv
from freemusco_envs.observation import SingleStateFeatures, posture, read_sim_state
from tests.test_env_fast_path import _random_energy_model

CHARACTERS = ["humanoid", "chimanoid", "ostrich"]


def test_recruitment_equals_the_tangent_form():
    """The polynomial sin/cos form of the recruitment heat equals the numpy path's tan form."""
    x = np.concatenate([np.linspace(-0.2, 1.2, 2001), [0.0, 1.0, 0.5, 1e-12, 1 - 1e-12]])
    c_slow, c_fast = 7.3, 11.9
    tau = np.tan(0.25 * np.pi * np.clip(x, 0.0, 1.0))
    ref = c_fast + (c_slow * tau - c_fast) / (1.0 + tau * tau)
    got = np.array([K._recruitment(v, c_slow, c_fast) for v in x])
    np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-14)
    # and the textbook form: c_slow/2·sin(πx/2) + c_fast/2·(1 - cos(πx/2))
    h = 0.5 * np.pi * np.clip(x, 0.0, 1.0)
    np.testing.assert_allclose(got, 0.5 * c_slow * np.sin(h) + 0.5 * c_fast * (1 - np.cos(h)), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("options", [{}, {"lengthening_heat_coef": 0.157}, {"count_negative_work": True}])
@pytest.mark.parametrize("T", [1, 2, 15])
def test_energy_kernel_equals_numpy(options, T):
    rng = np.random.default_rng(T)
    n = 17
    model, lr = _random_energy_model(rng, n, **options)
    kernel = K.EnergyKernel(model)
    for _ in range(10):
        act = rng.uniform(-0.05, 1.05, (T, n))
        length = rng.uniform(lr[:, 0] - 0.1, lr[:, 1] + 0.1, (T, n))
        vel = rng.normal(0.0, 1.0, (T, n))
        for ctrl in (rng.uniform(-0.1, 1.1, n), rng.uniform(-0.1, 1.1, (T, n))):
            ref = model.rate_mean(ctrl, act, length, vel)
            got = kernel.rate_mean(ctrl, act, length, vel)
            assert isinstance(got, float)
            assert got == pytest.approx(ref, rel=1e-12)
            bound = kernel.bind(ctrl, act, length, vel)
            assert bound() == got
    # lists and float32 arrays take the numpy path, with the same result
    act32 = act.astype(np.float32)
    assert kernel.rate_mean(ctrl.tolist(), act, length, vel) == pytest.approx(model.rate_mean(ctrl, act, length, vel))
    assert kernel.rate_mean(ctrl, act32, length, vel) == model.rate_mean(ctrl, act32, length, vel)


def test_bound_energy_reads_the_arrays_at_call_time():
    rng = np.random.default_rng(0)
    model, lr = _random_energy_model(rng, 5)
    ctrl, act = np.zeros(5), np.zeros((3, 5))
    length, vel = np.tile(lr.mean(axis=1), (3, 1)), np.zeros((3, 5))
    rate = K.EnergyKernel(model).bind(ctrl, act, length, vel)
    assert rate() == pytest.approx(model.basal, abs=1e-12)  # nothing active: the basal rate
    ctrl[:] = 0.7
    act[:] = rng.uniform(0, 1, (3, 5))
    vel[:] = -0.3
    assert rate() == pytest.approx(model.rate_mean(ctrl, act, length, vel), rel=1e-12)


@pytest.mark.parametrize("character", CHARACTERS)
def test_feature_kernels_equal_numpy(character):
    env = LocomotionEnv(character=character, kernels="numpy")
    m, d = env.model, env.data
    fast = K.FeatureKernels(env.layout, m, d)
    ref = SingleStateFeatures(env.layout, m, d)
    rng = np.random.default_rng(1)
    for _ in range(20):
        d.qpos[:] = env._rest_qpos + rng.normal(0, 0.3, m.nq)
        d.qpos[3:7] /= np.linalg.norm(d.qpos[3:7])
        d.qvel[:] = rng.normal(0, 2.0, m.nv)
        d.act[:] = rng.uniform(0, 1, m.na)
        mujoco.mj_forward(m, d)
        sim = fast.read()
        np.testing.assert_array_equal(sim, read_sim_state(m, d))
        np.testing.assert_array_equal(sim, ref.read())
        np.testing.assert_allclose(fast.last_posture().reshape(-1), posture(sim, env.layout), rtol=0, atol=1e-15)
        goal = env.sample_goal_vector(rng)
        yaw = rng.uniform(-math.pi, math.pi)
        cs = (math.cos(yaw), math.sin(yaw))
        obs = fast.last_observation(goal, cs)
        assert obs.dtype == np.float32
        np.testing.assert_allclose(obs, ref.last_observation(goal, cs), rtol=1e-6, atol=1e-7)
        assert obs is not fast.last_observation(goal, cs)  # a new array every call
    env.close()


@pytest.mark.parametrize("character", CHARACTERS)
def test_env_steps_equal_with_either_kernels(character):
    eid = f"FreeMusco/{character.capitalize()}-v0"
    envs = [gym.make(eid, kernels=k).unwrapped for k in ("numba", "numpy")]
    assert isinstance(envs[0]._features, K.FeatureKernels)
    assert not isinstance(envs[1]._features, K.FeatureKernels)
    outs = [e.reset(seed=2) for e in envs]
    np.testing.assert_array_equal(outs[0][0], outs[1][0])
    rng = np.random.default_rng(2)
    for t in range(60):
        a = rng.uniform(0, 1, envs[0].n_muscles).astype(np.float32)
        (o1, r1, t1, _, i1), (o2, r2, t2, _, i2) = (e.step(a) for e in envs)
        np.testing.assert_array_equal(i1["sim_state"], i2["sim_state"])  # the same physics
        np.testing.assert_allclose(o1, o2, rtol=1e-6, atol=1e-7)
        assert i1["energy"] == pytest.approx(i2["energy"], rel=1e-12)
        assert r1 == pytest.approx(r2, rel=1e-12, abs=1e-12)
        assert t1 == t2
        if t1:
            for e in envs:
                e.reset()
    for e in envs:
        e.close()


def test_kernels_config():
    with pytest.raises(ValueError, match="kernels"):
        LocomotionEnv(kernels="fortran")


def test_numpy_fallback_without_numba(monkeypatch):
    monkeypatch.setitem(sys.modules, "freemusco_envs.kernels", None)  # import raises ImportError
    monkeypatch.delattr(freemusco_envs, "kernels")
    with pytest.warns(UserWarning, match="numba is not available"):
        env = LocomotionEnv(character="chimanoid")
    assert type(env._features) is SingleStateFeatures
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.full(env.n_muscles, 0.2, np.float32))
    assert info["energy"] > 0
    env.close()
