"""FreeMusco/HumanoidTorque-v0: the torque twin of the humanoid. Its model (same bodies, masses,
joints and contacts; one motor per DoF), the muscle-derived limits, the motor energy, the muscle
envs' checks (check_env, bad input; pickle is in test_env_pickle.py, which takes every registered
id) and a tiny training run."""

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest
import torch

import freemusco_envs  # noqa: F401  (registers the ids)
from freemusco_envs.characters import build_model, load_character
from freemusco_envs.characters.torque_limits import FALLBACK_FRACTION, MIN_TORQUE, limits_from_moments
from freemusco_envs.motor_energy import MotorEnergyModel
from tests.test_env_reliability import assert_same, snapshot, ten_steps

TORQUE = "FreeMusco/HumanoidTorque-v0"
SMALL = {"hidden": 32, "latent_dim": 8, "gate_hidden": 16}


@pytest.fixture(scope="module")
def env():
    e = gym.make(TORQUE)
    yield e
    e.close()


@pytest.fixture(scope="module")
def muscle_model():
    return build_model("humanoid")


def test_registered_with_torque_scale_kwarg():
    spec = gym.spec(TORQUE)
    assert spec.entry_point == "freemusco_envs.torque:TorqueLocomotionEnv"
    assert spec.kwargs == {"character": "humanoid", "torque_scale": 1.0}
    assert spec.max_episode_steps == gym.spec("FreeMusco/Humanoid-v0").max_episode_steps


def test_gymnasium_check_env():
    from gymnasium.utils.env_checker import check_env

    e = gym.make(TORQUE)
    check_env(e.unwrapped, skip_render_check=True)
    e.close()


def test_sb3_check_env():
    from stable_baselines3.common.env_checker import check_env

    e = gym.make(TORQUE)
    check_env(e, warn=True)
    e.close()


def test_spaces_and_layout(env):
    u = env.unwrapped
    assert u.n_muscles == 0 and u.n_motors == 23 and u.layout.n_muscles == 0
    assert env.action_space.shape == (2 * u.n_motors,) and env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == 0) and np.all(env.action_space.high == 1)
    assert u.motor_joints == u.spec_character.pose_joints
    obs, info = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape == (u.state_dim + u.goal_dim,)
    assert info["sim_state"].shape == (u.layout.sim_state_dim,) and u.model.na == 0
    assert math.isclose(u.dt, 0.03, rel_tol=1e-9)


def test_same_body_as_the_muscle_model(env, muscle_model):
    """Same bodies, masses, inertias, joints and contact geoms; motors instead of muscles."""
    m, mm = env.unwrapped.model, muscle_model
    for field in ("body_mass", "body_inertia", "body_ipos", "body_pos", "jnt_range", "jnt_axis",
                  "dof_damping", "dof_armature", "jnt_stiffness", "qpos0"):
        np.testing.assert_allclose(getattr(m, field), getattr(mm, field), err_msg=field)
    contact = lambda model: sorted(  # noqa: E731
        (model.geom(g).name, tuple(model.geom_size[g]), tuple(model.geom_friction[g]))
        for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g])
    assert contact(m) == contact(mm)
    assert m.ntendon == 0 and m.nu == m.njnt - 1
    assert (m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT).all() and (m.actuator_gear[:, 0] == 1).all()
    assert env.unwrapped.body_mass == pytest.approx(75.0, abs=1e-4)


def test_limits_positive_and_no_fallback(env):
    lim = env.unwrapped.derived_limits
    assert (lim.positive > 0).all() and (lim.negative > 0).all()
    assert lim.fallback == ()  # every humanoid DoF has a muscle each way
    m = env.unwrapped.model
    np.testing.assert_allclose(m.actuator_ctrlrange, m.actuator_forcerange)
    np.testing.assert_allclose(m.actuator_ctrlrange[:, 1], lim.positive, rtol=1e-7)
    np.testing.assert_allclose(-m.actuator_ctrlrange[:, 0], lim.negative, rtol=1e-7)
    # mirrored sides are identical
    d = lim.as_dict()
    for j in lim.joints:
        if j.endswith("_r"):
            assert d[j] == pytest.approx(d[j[:-2] + "_l"])


def test_knee_limit_matches_a_direct_computation(env, muscle_model):
    """Knee: moment arms by central differences of the tendon lengths at the rest pose (not
    through actuator_moment), times each muscle's peak force, summed per direction."""
    spec = load_character("humanoid")
    m = muscle_model
    d = mujoco.MjData(m)
    adr = m.joint("knee_r").qposadr[0]
    h = 1e-5
    lengths = []
    for sign in (1, -1):
        d.qpos[:] = spec.rest_qpos(m)
        d.qpos[adr] += sign * h
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        lengths.append(d.ten_length.copy())
    r = -(lengths[0] - lengths[1]) / (2 * h)  # tendon i is muscle i
    fmax = np.array([mu.force for mu in spec.muscles])
    pos, neg = float((np.clip(r, 0, None) * fmax).sum()), float((np.clip(-r, 0, None) * fmax).sum())
    lim = env.unwrapped.derived_limits.as_dict()["knee_r"]
    assert lim == pytest.approx((neg, pos), rel=1e-5)
    assert 250 < pos < 400 and 300 < neg < 500  # flexion / extension, N·m


def test_torque_scale_scales_the_limits(env):
    e = gym.make(TORQUE, torque_scale=0.5)
    u, base = e.unwrapped, env.unwrapped
    np.testing.assert_allclose(u.torque_limits.positive, 0.5 * base.derived_limits.positive)
    np.testing.assert_allclose(u.model.actuator_ctrlrange, 0.5 * base.model.actuator_ctrlrange, rtol=1e-7)
    e.reset(seed=0)
    e.step(np.ones(e.action_space.shape, np.float32) * np.r_[np.ones(u.n_motors), np.zeros(u.n_motors)])
    np.testing.assert_allclose(u.data.ctrl, u.model.actuator_ctrlrange[:, 1])
    e.close()


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_torque_scale_rejected(bad):
    with pytest.raises(ValueError, match="torque_scale"):
        gym.make(TORQUE, torque_scale=bad)


def test_action_maps_to_signed_torque(env):
    u = env.unwrapped
    n = u.n_motors
    rng = np.random.default_rng(0)
    a = rng.uniform(-0.2, 1.2, 2 * n).astype(np.float32)  # clipped to [0, 1]
    env.reset(seed=0)
    env.step(a)
    c = np.clip(a.astype(np.float64), 0, 1)
    expected = c[:n] * u.torque_limits.positive - c[n:] * u.torque_limits.negative
    np.testing.assert_allclose(u.data.ctrl, expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(u.motor_torque(a), expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(u.data.actuator_force, expected, rtol=1e-9, atol=1e-9)  # gear 1, in range


def test_energy_is_basal_at_zero_action(env):
    u = env.unwrapped
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert info["energy"] == pytest.approx(u.config["energy_model"]["basal_rate"], abs=1e-12)


def test_energy_counts_positive_power_only(env):
    u = env.unwrapped
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(3):
        _, _, _, _, info = env.step(rng.uniform(0, 0.4, env.action_space.shape).astype(np.float32))
        power = u._torque_buf * u._omega_buf  # the step's substep samples
        assert (power < 0).any() and (power > 0).any()
        expected = np.maximum(power, 0).sum() / power.shape[0] / 0.25 / u.body_mass + 1.2
        assert info["energy"] == pytest.approx(expected, rel=1e-12)
        assert info["energy"] > 1.2


def test_motor_energy_model():
    em = MotorEnergyModel(2, body_mass=50.0, basal=1.2)
    torque = np.array([[10.0, -10.0], [10.0, 10.0]])
    omega = np.array([[2.0, 2.0], [-1.0, 0.0]])  # +20 W, -20 W (free), -10 W (free), 0
    assert em.rate(torque, omega) == pytest.approx([20 / 0.25 / 50 + 1.2, 1.2])
    assert em.rate_mean(torque, omega) == pytest.approx((20 / 0.25 / 50 + 2.4) / 2)
    t, w = torque.copy(), omega.copy()
    bound = em.bind(t, w)
    assert bound() == pytest.approx(em.rate_mean(torque, omega))
    w[:] = -w  # the bound rate reads the arrays at call time
    assert bound() == pytest.approx(em.rate_mean(torque, -omega))
    with pytest.raises(ValueError):
        MotorEnergyModel(2, body_mass=0.0)


def test_fallback_for_dofs_without_muscles():
    r = np.array([[0.05, 0.0, 0.0], [0.02, 0.0, 0.0]])  # DoF a: one way only; b, c: no muscle
    r[1, 1] = -1e-12  # below the crossing threshold
    lim = limits_from_moments(r, [1000.0, 500.0], ["a", "b", "c"])
    assert lim.positive[0] == pytest.approx(60.0)
    assert lim.negative[0] == pytest.approx(FALLBACK_FRACTION * 60.0)
    assert lim.positive[1] == lim.negative[1] == MIN_TORQUE
    assert lim.fallback == ("a-", "b+", "b-", "c+", "c-")


# ---------------------------------------------------------------------------- bad input
# (a rejected reset goal: test_env_reliability.py runs its goal checks on this id too)
@pytest.mark.filterwarnings("ignore:invalid value encountered")  # 0·inf in the finiteness check
def test_rejected_action_leaves_env_usable():
    e = gym.make(TORQUE)
    u = e.unwrapped
    n = e.action_space.shape[0]
    e.reset(seed=0)
    e.step(np.full(n, 0.3, np.float32))
    before = snapshot(u) + (u.data.ctrl.copy(),)
    nan = np.full(n, 0.5, np.float32)
    nan[30] = np.nan
    for bad in (nan, np.full(n, np.inf), np.zeros(u.n_motors), np.zeros((2, n))):
        with pytest.raises(ValueError):
            e.step(bad)
        assert_same(before, snapshot(u) + (u.data.ctrl.copy(),))
    with pytest.raises(ValueError, match=u.motor_joints[30 - u.n_motors]):
        e.step(nan)
    ten_steps(e)
    e.close()


def test_muscle_controller_refused(tmp_path):
    """A controller trained on the muscle humanoid does not load for its torque twin."""
    from latent_controller import LatentController

    torch.manual_seed(0)
    muscle = gym.make("FreeMusco/Humanoid-v0")
    LatentController.from_env(muscle, SMALL).save(tmp_path / "muscle.pt")
    muscle.close()
    e = gym.make(TORQUE)
    e.reset(seed=0)
    with pytest.raises(ValueError, match="layout"):
        LatentController.load(tmp_path / "muscle.pt", env=e)
    ten_steps(e)
    e.close()


# ---------------------------------------------------------------------------- training
def test_tiny_training_run(tmp_path):
    """The torque config trains end to end (collector, buffer, world model without activation
    states, value, probe) and its controller drives the env."""
    import json

    from latent_controller import LatentController
    from latent_controller.train import main
    from tests.test_latent_train import ROOT, TINY

    args = ["--config", str(ROOT / "configs/latent/humanoid_torque.yaml"), "--out", str(tmp_path / "run"),
            "--no-progress", "--iterations", "2", "--set", "logging.tensorboard=false",
            "--set", "env.kwargs.torque_scale=0.5"]
    for s in TINY:
        args += ["--set", s]
    summary = main(args)
    assert summary["iteration"] == 2
    rows = [json.loads(line) for line in open(tmp_path / "run" / "metrics.jsonl")]
    assert rows[-1]["policy/objective"] is not None and rows[-1]["wm/err1_vel"] is not None
    assert rows[0]["probe/stand_time_up"] is not None  # the first iteration probes in MuJoCo
    e = gym.make(TORQUE, torque_scale=0.5)
    ctrl = LatentController.load(tmp_path / "run" / "controller.pt", env=e)
    assert ctrl.meta["env_id"] == TORQUE and ctrl.action_dim == 46
    obs, _ = e.reset(seed=0)
    a = ctrl.act(obs)
    assert a.shape == e.action_space.shape and ((a >= 0) & (a <= 1)).all()
    e.step(a)
    e.close()
