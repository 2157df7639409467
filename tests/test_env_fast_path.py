"""The env's fast single-step path equals the general (batched) functions it replaces.

``observation.SingleStateFeatures`` against ``read_sim_state`` / ``state_features`` /
``goal_features`` / ``posture``, ``MuscleEnergyModel.rate_mean`` against ``rate(...).mean()``
and the reference pipeline, and the env's reward terms, info and contacts against the formulas
written with the general functions.
"""

import math

import gymnasium as gym
import mujoco
import numpy as np

from freemusco_envs.goals import ENERGY_INDEX
import pytest

import freemusco_envs  # noqa: F401  (registers the ids)
from freemusco_envs import energy as E
from freemusco_envs.observation import (
    SingleStateFeatures,
    StateLayout,
    goal_features,
    heading,
    posture,
    read_sim_state,
    state_features,
)

CHARACTERS = ["humanoid", "chimanoid", "ostrich"]


def _random_rotations(rng, n):
    q, r = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    q *= np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]
    q[np.linalg.det(q) < 0, :, 0] *= -1.0
    return q


def _random_states(layout, n, rng):
    nb, nm = layout.n_bodies, layout.n_muscles
    pos = rng.normal(0.0, 2.0, (n, nb, 3))
    rot = _random_rotations(rng, n * nb).reshape(n, nb, 9)
    lin, ang = rng.normal(0.0, 3.0, (n, nb, 3)), rng.normal(0.0, 5.0, (n, nb, 3))
    act = rng.uniform(0.0, 1.0, (n, nm))
    return np.concatenate([pos.reshape(n, -1), rot.reshape(n, -1), lin.reshape(n, -1), ang.reshape(n, -1), act], 1)


def _random_goals(layout, n, rng):
    f = rng.uniform(-math.pi, math.pi, n)
    head = np.stack([rng.normal(size=n), rng.normal(size=n), np.cos(f), np.sin(f), rng.uniform(0, 3, n)], 1)
    return np.concatenate([head, rng.normal(size=(n, layout.posture_dim))], 1)


@pytest.mark.parametrize("layout", [StateLayout(12, 72), StateLayout(13, 46), StateLayout(1, 3), StateLayout(2, 0)])
def test_single_state_features_equal_general_functions(layout):
    rng = np.random.default_rng(0)
    fast = SingleStateFeatures(layout)
    states, goals = _random_states(layout, 50, rng), _random_goals(layout, 50, rng)
    # degenerate heading: the root's x axis vertical (atan2(0, 0) = 0)
    nb = layout.n_bodies
    states[0, 3 * nb: 3 * nb + 9] = [0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0]
    for s, g in zip(states, goals):
        ref = np.concatenate([state_features(s, layout), goal_features(s, g, layout)])
        out = fast.observation(s, g, dtype=np.float64)
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-9)
        assert fast.observation(s, g).dtype == np.float32
        np.testing.assert_allclose(fast.observation(s, g), ref.astype(np.float32), rtol=1e-6, atol=1e-6)
        yaw, c, si = fast.heading_cos_sin(s)
        assert yaw == float(heading(layout.split(s)[1][0]))
        np.testing.assert_allclose(fast.observation(s, g, (c, si), dtype=np.float64), out, atol=0)
        if nb > 1:
            np.testing.assert_allclose(fast.posture(s), posture(s, layout), rtol=0, atol=1e-9)


@pytest.mark.parametrize("character", CHARACTERS)
def test_fast_read_equals_read_sim_state(character):
    env = gym.make(f"FreeMusco/{character.capitalize()}-v0").unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        env.step(rng.uniform(0, 1, env.n_muscles).astype(np.float32))
        s = env._features.read()
        np.testing.assert_array_equal(s, read_sim_state(env.model, env.data))
        assert s is not env._features.read()  # a new array each call
    env.close()


def test_fast_read_with_several_kinematic_trees():
    xml = """<mujoco><worldbody><geom type="plane" size="5 5 .1"/>
      <body pos="0 0 1"><freejoint/><geom size=".1" mass="1"/>
        <body pos=".3 0 0"><joint type="hinge" axis="0 1 0"/><geom size=".1" mass="1"/></body></body>
      <body pos="2 0 1"><freejoint/><geom size=".2" mass="2"/></body>
    </worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qvel[:] = np.random.default_rng(1).normal(size=m.nv)
    mujoco.mj_forward(m, d)
    layout = StateLayout(m.nbody - 1, m.nu)
    assert len(set(m.body_rootid[1:])) == 2
    np.testing.assert_array_equal(SingleStateFeatures(layout, m, d).read(), read_sim_state(m, d))


def _random_energy_model(rng, n, **kw):
    lo = rng.uniform(0.1, 0.3, n)
    lr = np.stack([lo, lo + rng.uniform(0.05, 0.3, n)], axis=1)
    model = E.MuscleEnergyModel(
        fmax=rng.uniform(100.0, 4000.0, n), lengthrange=lr, body_mass=72.0,
        range_=np.stack([rng.uniform(0.6, 0.8, n), rng.uniform(1.0, 1.2, n)], axis=1),
        lmin=rng.uniform(0.4, 0.7, n), lmax=rng.uniform(1.3, 1.8, n), vmax=rng.uniform(1.0, 10.0, n),
        fvmax=rng.uniform(1.0, 1.6, n), slow_twitch=rng.uniform(0.0, 1.0, n), basal=1.3, **kw)
    return model, lr


@pytest.mark.parametrize("options", [{}, {"lengthening_heat_coef": 0.157}, {"count_negative_work": True}])
@pytest.mark.parametrize("T", [1, 2, 15])
def test_rate_mean_equals_rate(options, T):
    rng = np.random.default_rng(T)
    n = 17
    model, lr = _random_energy_model(rng, n, **options)
    for trial in range(10):
        act = rng.uniform(-0.05, 1.05, (T, n))
        length = rng.uniform(lr[:, 0] - 0.1, lr[:, 1] + 0.1, (T, n))
        vel = rng.normal(0.0, 1.0, (T, n))
        for ctrl in (rng.uniform(-0.1, 1.1, n), rng.uniform(-0.1, 1.1, (T, n))):
            full = np.broadcast_to(ctrl, (T, n))
            ref = float(model.rate(full, act, length, vel).mean())
            out = model.rate_mean(ctrl, act, length, vel)
            assert isinstance(out, float)
            assert out == pytest.approx(ref, rel=1e-12)
            # and against the public reference pipeline
            lnorm, L0, vnorm = E.normalized_fiber_state(length, vel, lr, model.range_)
            F = E.active_fiber_force(act, lnorm, vnorm, model.fmax, model.lmin, model.lmax, model.vmax, model.fvmax)
            pipe = E.metabolic_rate(full, act, lnorm, vel, F, E.muscle_mass(model.fmax, L0), 72.0,
                                    model.slow_twitch, 1.3, **options)
            assert out == pytest.approx(float(pipe.mean()), rel=1e-12)
    # the inputs are not modified
    act0 = act.copy()
    model.rate_mean(ctrl, act, length, vel)
    np.testing.assert_array_equal(act, act0)


def _reference_terms(u, sim, energy, goal):
    """The reward terms as first written, with the general functions."""
    _, rot, lin, _, _ = u.layout.split(sim)
    r0 = rot[0]
    fwd = r0[:2, 0] / max(np.linalg.norm(r0[:2, 0]), 1e-8)
    raw = {
        "vel": np.abs(lin[0, :2] - goal[:2]).sum(),
        "dir": np.abs(fwd - goal[2:4]).sum(),
        "height": max(0.0, u.target_height - sim[2]),
        "up": np.abs(r0[:, 2] - (0.0, 0.0, 1.0)).sum(),
        "pose": np.abs(posture(sim, u.layout) - goal[5:]).sum(),
        "energy": abs(energy / u.energy_scale - goal[ENERGY_INDEX]),
    }
    return {f"reward_{k}": -u.reward_weights[k] * float(v) for k, v in raw.items()}


def _reference_contacts(u):
    d = u.data
    out = {}
    pairs = d.contact.geom[: d.ncon]
    for name, g in zip(u.effector_names, u._effector_geoms):
        out[name] = bool(((pairs == u._floor_geom).any(axis=1) & (pairs == g).any(axis=1)).any())
    return out


@pytest.mark.parametrize("character", CHARACTERS)
def test_step_outputs_equal_general_formulas(character):
    env = gym.make(f"FreeMusco/{character.capitalize()}-v0").unwrapped
    u = env
    env.reset(seed=11)
    rng = np.random.default_rng(11)
    seen_contact = False
    for t in range(40):
        a = rng.uniform(0, 1, u.n_muscles).astype(np.float32) if t % 2 else np.full(u.n_muscles, 0.1, np.float32)
        goal_before = u.goal_vector.copy()
        obs, reward, term, trunc, info = env.step(a)
        s = info["sim_state"]
        np.testing.assert_array_equal(s, read_sim_state(u.model, u.data))
        ref_obs = np.concatenate([state_features(s, u.layout), goal_features(s, u.goal_vector, u.layout)])
        np.testing.assert_allclose(obs, ref_obs.astype(np.float32), rtol=1e-6, atol=1e-7)
        ctrl = np.broadcast_to(np.clip(a.astype(np.float64), 0, 1), u._act_buf.shape)
        energy = float(u.energy_model.rate(ctrl, u._act_buf, u._len_buf, u._vel_buf).mean())
        assert info["energy"] == pytest.approx(energy, rel=1e-12)
        terms = _reference_terms(u, s, info["energy"], goal_before)
        for k, v in terms.items():
            assert info[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
        _, rot, lin, _, _ = u.layout.split(s)
        np.testing.assert_array_equal(info["root_velocity"], lin[0, :2])
        assert info["root_speed"] == float(np.hypot(*lin[0, :2]))
        assert info["facing"] == float(heading(rot[0]))
        assert info["root_height"] == float(s[2])
        np.testing.assert_array_equal(info["goal_vector"], goal_before)
        assert info["contacts"] == _reference_contacts(u)
        seen_contact |= any(info["contacts"].values())
        if term:
            env.reset()
    assert seen_contact
    env.close()


def test_integrator_is_a_config_key():
    from freemusco_envs.config import load_env_config

    assert load_env_config("humanoid")["integrator"] == "Euler"
    names = {"Euler": mujoco.mjtIntegrator.mjINT_EULER, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
    e = gym.make("FreeMusco/Humanoid-v0").unwrapped
    assert e.model.opt.integrator == names[e.config["integrator"]]
    e.close()
    e = gym.make("FreeMusco/Humanoid-v0", integrator="implicitfast").unwrapped
    assert e.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    e.close()
    with pytest.raises(ValueError, match="integrator"):
        gym.make("FreeMusco/Humanoid-v0", integrator="Verlet")


@pytest.mark.parametrize("character", CHARACTERS)
def test_default_integrator_stable_under_random_excitation(character):
    """3 s of full random excitation (the character falls and keeps being shaken): no warning,
    no instability, finite outputs."""
    env = gym.make(f"FreeMusco/{character.capitalize()}-v0").unwrapped
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for t in range(100):
        a = rng.uniform(0, 1, env.n_muscles) if t % 3 else (rng.random(env.n_muscles) < 0.5).astype(float)
        obs, reward, _, _, info = env.step(a.astype(np.float32))
        assert not info["unstable"] and np.isfinite(obs).all() and math.isfinite(reward)
    assert env.data.warning.number.sum() == 0
    env.close()
