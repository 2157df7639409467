"""The registered locomotion environments: API checks, goals, reward identity, safety, rendering."""

import math

import gymnasium as gym
import numpy as np
import pytest

import freemusco_envs  # noqa: F401  (registers the ids)
from freemusco_envs.observation import goal_features, posture, state_features

CHARACTERS = ["humanoid", "chimanoid", "ostrich"]
IDS = {c: f"FreeMusco/{c.capitalize()}-v0" for c in CHARACTERS}


@pytest.fixture(scope="module", params=CHARACTERS)
def env(request):
    e = gym.make(IDS[request.param])
    yield e
    e.close()


def test_ids_registered():
    for eid in IDS.values():
        assert eid in gym.registry
    assert "FreeMusco/ChimanoidNavigate-v0" in gym.registry


@pytest.mark.parametrize("character", CHARACTERS)
def test_gymnasium_check_env(character):
    from gymnasium.utils.env_checker import check_env

    e = gym.make(IDS[character])
    check_env(e.unwrapped, skip_render_check=True)
    e.close()


@pytest.mark.parametrize("character", CHARACTERS)
def test_sb3_check_env(character):
    from stable_baselines3.common.env_checker import check_env

    e = gym.make(IDS[character])
    check_env(e, warn=True)
    e.close()


def test_spaces_and_layout(env):
    u = env.unwrapped
    assert env.action_space.shape == (u.n_muscles,)
    assert env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == 0) and np.all(env.action_space.high == 1)
    assert env.observation_space.shape == (u.state_dim + u.goal_dim,)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    assert info["sim_state"].shape == (u.layout.sim_state_dim,)
    assert math.isclose(u.dt, 0.03, rel_tol=1e-9)


def test_observation_is_features_of_sim_state(env):
    u = env.unwrapped
    obs, info = env.reset(seed=1)
    for _ in range(3):
        obs, _, _, _, info = env.step(env.action_space.sample())
    s = info["sim_state"]
    expected = np.concatenate([state_features(s, u.layout), goal_features(s, u.goal_vector, u.layout)])
    np.testing.assert_allclose(obs, expected.astype(np.float32), rtol=1e-5, atol=1e-5)


def test_features_invariant_to_heading_and_position(env):
    """The same pose facing another way somewhere else gives the same state features."""
    u = env.unwrapped
    env.reset(seed=2, options={"goal": {"speed": 1.0, "direction": 0.3}})
    env.step(np.full(u.n_muscles, 0.2, np.float32))
    s1 = u._sim_state.copy()
    pos, rot, lin, ang, act = u.layout.split(s1.copy())
    yaw = 0.9
    c, s = math.cos(yaw), math.sin(yaw)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    shifted = np.concatenate([
        ((pos @ rz.T) + [3.0, -2.0, 0.0]).ravel(), (rz @ rot).ravel(), (lin @ rz.T).ravel(), (ang @ rz.T).ravel(), act
    ])
    np.testing.assert_allclose(state_features(s1, u.layout), state_features(shifted, u.layout), atol=1e-9)
    np.testing.assert_allclose(posture(s1, u.layout), posture(shifted, u.layout), atol=1e-9)


def test_seeded_determinism(env):
    def rollout(seed):
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(5):
            obs, r, *_ = env.step(env.action_space.sample())
            out.append(obs)
        return np.array(out)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7), rollout(8))


def test_reward_equals_sum_of_terms(env):
    env.reset(seed=3)
    for _ in range(4):
        _, reward, _, _, info = env.step(env.action_space.sample())
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert set(terms) == {f"reward_{t}" for t in ("vel", "dir", "height", "up", "pose", "energy")}
        assert reward == pytest.approx(sum(terms.values()), abs=1e-9)
        assert reward <= 0.0


def test_info_keys(env):
    env.reset(seed=4)
    _, _, _, _, info = env.step(env.action_space.sample())
    for key in ("energy", "root_velocity", "root_speed", "facing", "root_height", "contacts", "fallen", "unstable"):
        assert key in info
    assert info["root_velocity"].shape == (2,)
    assert info["energy"] > 0  # at least the basal rate
    assert all(("foot" in n) or ("hand" in n) for n in info["contacts"])
    assert any("foot" in n for n in info["contacts"])


def test_rest_pose_stands_on_feet(env):
    """After reset the root is near its nominal height, and once weight settles on them (a few
    control steps) both feet touch the floor."""
    u = env.unwrapped
    env.reset(seed=5)
    assert u.data.qpos[2] == pytest.approx(u.root_height_nominal, abs=0.02)
    for _ in range(3):
        *_, info = env.step(np.full(u.n_muscles, 0.1, np.float32))
    contacts = info["contacts"]
    feet = [n for n in contacts if "foot" in n]
    assert all(contacts[f] for f in feet), contacts


def test_nan_action_raises(env):
    env.reset(seed=0)
    a = np.full(env.action_space.shape, 0.5, np.float32)
    a[3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        env.step(a)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))


def test_out_of_range_action_is_clipped(env):
    env.reset(seed=0)
    a = np.full(env.action_space.shape, 3.0, np.float32)
    a[0] = -2.0
    env.step(a)
    ctrl = env.unwrapped.data.ctrl
    assert ctrl.max() == 1.0 and ctrl.min() == 0.0


def test_fixed_goal_and_validation(env):
    u = env.unwrapped
    obs, info = env.reset(seed=0, options={"goal": {"speed": 1.2, "direction": 0.5}})
    assert u.goal.speed == 1.2 and u.goal.facing_angle == 0.5 and u.goal.energy == 0.0
    np.testing.assert_allclose(info["goal_vector"][:2], [1.2 * math.cos(0.5), 1.2 * math.sin(0.5)])
    np.testing.assert_allclose(info["goal_vector"][5:], u.rest_posture)
    for _ in range(200):  # longer than any resample interval
        _, _, term, trunc, info = env.step(env.action_space.sample())
        if term:
            break
    assert u.goal.speed == 1.2
    u.set_goal(energy=5.0)
    assert u.goal.speed == 0.0 and u.goal.energy == 5.0  # unspecified keys take defaults
    ranges = u.goal_ranges
    assert ranges["speed"] == (0.0, 4.5)
    with pytest.raises(ValueError, match="speed"):
        u.set_goal(speed=9.0)
    with pytest.raises(ValueError, match="energy"):
        u.set_goal(energy=-1.0)
    with pytest.raises(ValueError, match="unknown goal key"):
        u.set_goal(sped=1.0)
    joint = u.goal_ranges_obj.pose_joints[0]
    with pytest.raises(ValueError, match=joint):
        u.set_goal(pose={joint: 100.0})


def test_random_goals_resample(env):
    u = env.unwrapped
    env.reset(seed=11, options={"goal": None})
    seen = {round(u.goal.speed, 6)}
    for _ in range(400):
        _, _, term, _, _ = env.step(np.full(u.n_muscles, 0.1, np.float32))
        seen.add(round(u.goal.speed, 6))
        if term:
            env.reset()
    assert len(seen) >= 2


def test_instability_ends_episode_without_crash():
    e = gym.make(IDS["humanoid"]).unwrapped
    e.reset(seed=0)
    e.data.qvel[:] = 1e12  # blow the state up
    obs, reward, terminated, truncated, info = e.step(np.zeros(e.n_muscles, np.float32))
    assert terminated and info["unstable"]
    assert np.isfinite(obs).all()
    e.close()


def test_rendering_rgb_array():
    e = gym.make(IDS["chimanoid"], render_mode="rgb_array", width=64, height=48)
    e.reset(seed=0)
    frame = e.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    assert frame.std() > 1.0  # not a blank image
    e.close()


def test_show_cli(tmp_path):
    from freemusco_envs.show import main

    out = tmp_path / "h.png"
    main(["humanoid", "--out", str(out), "--width", "64", "--height", "48"])
    assert out.stat().st_size > 100


def test_timestep_override():
    e = gym.make(IDS["humanoid"], timestep=0.001, frame_skip=30)
    assert e.unwrapped.model.opt.timestep == 0.001
    assert math.isclose(e.unwrapped.dt, 0.03)
    with pytest.raises(ValueError, match="unknown config key 'frame_skp'"):
        gym.make(IDS["humanoid"], frame_skp=3)
    e.close()


def test_pose_joint_share_asks_a_few_joints_alone():
    """goal_sampling.pose_joint_share < 1 noises a random subset of the listed joints (never none);
    1 noises all of them; a share outside (0, 1] is an error naming the field."""
    rng = np.random.default_rng(0)
    e = gym.make(IDS["humanoid"], goal_sampling={"p_random_pose": 1.0, "pose_noise": 0.4,
                                                 "pose_noise_joints": ["hip", "knee", "ankle", "elbow"],
                                                 "pose_joint_share": 0.2})
    u = e.unwrapped
    listed = np.array([any(k in n for k in ("hip", "knee", "ankle", "elbow")) for n in u.goal_ranges_obj.pose_joints])
    counts = []
    for _ in range(200):
        moved = ~np.isclose(u.goal_sampler.sample(rng, u.rest_pose).pose, u.rest_pose)
        assert not (moved & ~listed).any() and moved.any()
        counts.append(int(moved.sum()))
    assert 1 <= np.mean(counts) <= 0.2 * listed.sum() + 1 and max(counts) < listed.sum()
    e.close()
    full = gym.make(IDS["humanoid"], goal_sampling={"p_random_pose": 1.0, "pose_noise": 0.4,
                                                    "pose_noise_joints": ["hip", "knee", "ankle", "elbow"]})
    moved = ~np.isclose(full.unwrapped.goal_sampler.sample(rng, full.unwrapped.rest_pose).pose, full.unwrapped.rest_pose)
    assert moved.sum() >= listed.sum() - 4  # every listed joint but those clipped at a limit
    full.close()
    with pytest.raises(ValueError, match="goal_sampling.pose_joint_share"):
        gym.make(IDS["humanoid"], goal_sampling={"pose_joint_share": 0.0})
