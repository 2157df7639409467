"""Tasks on the latent action space: navigate, ribbon, PPO hyperparameters, SB3 and rl-zoo3 runs."""

import math
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
import torch
import yaml

import freemusco_envs  # noqa: F401
from freemusco_envs.locomotion import LocomotionEnv
from latent_controller import LatentController
from tasks import base, controllers, evaluation, hyperparams, load_policy, plots, policies, training
from tasks.ribbon import RibbonPath, lemniscate, resample_closed

ROOT = Path(__file__).resolve().parents[1]
SMALL = {"hidden": 32, "latent_dim": 8, "gate_hidden": 16}
NAV, RIB = "FreeMusco/ChimanoidNavigate-v0", "FreeMusco/ChimanoidRibbon-v0"
IDS = [f"FreeMusco/{c}{t}-v0" for c in ("Humanoid", "Chimanoid", "Ostrich") for t in ("Navigate", "Ribbon")]


@pytest.fixture(scope="module")
def ckpt_dir(tmp_path_factory):
    """An untrained (small) chimanoid controller saved as <dir>/chimanoid.pt."""
    d = tmp_path_factory.mktemp("ctrl")
    loco = LocomotionEnv(character="chimanoid")
    torch.manual_seed(0)
    LatentController.from_env(loco, SMALL).save(d / "chimanoid.pt")
    loco.close()
    return d


@pytest.fixture(scope="module")
def ckpt(ckpt_dir):
    return str(ckpt_dir / "chimanoid.pt")


def teleport(env, xy):
    """Put the character's root at world ``xy`` (upright rest pose, at rest)."""
    loco = env.unwrapped.locomotion
    d = loco.data
    d.qpos[:] = loco._rest_qpos
    d.qpos[0:2] = xy
    d.qvel[:] = 0.0
    mujoco.mj_forward(loco.model, d)


# ---------------------------------------------------------------------------------- navigate
def test_navigate_spaces_and_heading_frame_obs(ckpt):
    env = gym.make(NAV, checkpoint=ckpt)
    u = env.unwrapped
    assert env.action_space == gym.spaces.Box(-1, 1, (8,), np.float32)
    assert env.observation_space.shape == (u.state_dim + 3,)
    obs, info = env.reset(seed=1, options={"targets": [[2.0, 1.0]]})
    np.testing.assert_allclose(info["target"], [2.0, 1.0])
    rel = np.array([2.0, 1.0]) - info["root_xy"]
    c, s = math.cos(info["heading"]), math.sin(info["heading"])
    np.testing.assert_allclose(obs[-3:], [c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1], np.hypot(*rel)], atol=1e-5)
    assert info["distance"] == pytest.approx(np.hypot(*rel))
    env.close()


def test_navigate_fixed_targets_reached_by_teleport(ckpt):
    env = gym.make(NAV, checkpoint=ckpt)
    targets = [[1.5, 0.5], [-2.0, 3.0]]
    obs, info = env.reset(seed=0, options={"targets": targets})
    assert info["reached"] == 0 and info["target_index"] == 0
    teleport(env, targets[0])
    obs, r, term, trunc, info = env.step(np.zeros(8, np.float32))
    assert info["reached"] == 1 and info["reached_now"] and not term
    np.testing.assert_allclose(info["target"], targets[1])
    assert r > env.unwrapped.config["reach_bonus"] * 0.5
    teleport(env, targets[1])
    obs, r, term, trunc, info = env.step(np.zeros(8, np.float32))
    assert info["reached"] == 2 and info["targets_done"] and term  # list used up: episode over
    env.close()


def test_navigate_random_targets_3_to_8_m(ckpt):
    env = gym.make(NAV, checkpoint=ckpt)
    obs, info = env.reset(seed=2)
    for i in range(3):
        assert 3.0 <= info["distance"] <= 8.0
        teleport(env, info["target"])
        obs, r, term, trunc, info = env.step(np.zeros(8, np.float32))
        assert info["reached"] == i + 1 and not term
        assert 3.0 <= info["distance"] <= 8.0
        assert 3.0 - 1e-9 <= np.hypot(*(info["target"] - info["root_xy"])) <= 8.0 + 1e-9
    env.close()


def test_navigate_target_timeout_and_time_limit(ckpt):
    env = gym.make(NAV, checkpoint=ckpt, target_timeout_seconds=0.06, episode_seconds=0.15)
    obs, info = env.reset(seed=0)
    first = info["target"].copy()
    for _ in range(2):
        obs, r, term, trunc, info = env.step(np.zeros(8, np.float32))
    assert info["failed"] == 1 and info["failed_now"] and not np.allclose(info["target"], first)
    for _ in range(3):
        obs, r, term, trunc, info = env.step(np.zeros(8, np.float32))
    assert trunc and not term and info["time"] == pytest.approx(0.15)
    env.close()


def test_navigate_config_errors(ckpt):
    with pytest.raises(ValueError, match="unknown config key 'reach_radiuss'"):
        gym.make(NAV, checkpoint=ckpt, reach_radiuss=1.0)
    with pytest.raises(FileNotFoundError, match="nope.pt"):
        gym.make(NAV, checkpoint="/nonexistent/nope.pt")


def test_controller_from_env_var(ckpt_dir, monkeypatch):
    monkeypatch.setenv(controllers.CHECKPOINT_DIR_ENV, str(ckpt_dir))
    env = gym.make(NAV)
    assert env.unwrapped.controller_source == str(ckpt_dir / "chimanoid.pt")
    env.close()


# ---------------------------------------------------------------------------------- ribbon
@pytest.mark.parametrize("shape", ["bernoulli", "gerono"])
def test_ribbon_path_deviation_zero_on_path(shape):
    path = RibbonPath.figure_eight(shape, 4.0, np.array([1.0, -2.0]), 0.7, spacing=0.5)
    assert path.points[0] == pytest.approx([1.0, -2.0])
    assert math.atan2(*(path.points[1] - path.points[0])[::-1]) == pytest.approx(0.7, abs=1e-6)
    for p in path.points:
        assert path.distance(p) < 1e-9
    mids = 0.5 * (path.a + path.b)
    assert max(path.distance(m) for m in mids) < 1e-9
    # the smooth curve itself stays within a few cm of its 0.5 m polyline
    curve = lemniscate(shape, 4.0)
    plain = RibbonPath(resample_closed(curve, 0.5))
    assert max(plain.distance(p) for p in curve[::10]) < 0.05  # chord sag at the tight tips
    assert plain.length == pytest.approx(path.length)
    assert path.distance(np.array([1.0, -2.0]) + 10.0) > 4.0
    assert 15.0 < path.length < 30.0


def _walk(env, points):
    u = env.unwrapped
    out = []
    for p in points:
        u.root_xy = np.asarray(p, dtype=float)
        u._update_progress()
        out.append((u.progress / u.path.length, u.path.distance(u.root_xy)))
    return np.array(out)


def test_ribbon_lap_fraction_monotone_and_crossing(ckpt):
    env = gym.make(RIB, checkpoint=ckpt)
    u = env.unwrapped
    env.reset(seed=0, options={"shape": "bernoulli", "size": 3.0, "orientation": 0.0})
    path = u.path
    dense = [path.point_at(s) for s in np.linspace(0, path.length, 400)]
    res = _walk(env, dense)
    assert (np.diff(res[:, 0]) >= 0).all() and res[-1, 0] == pytest.approx(1.0)
    assert res[:, 1].max() < 1e-9
    # back at the start: standing on the crossing after half a lap does not jump to the end, nor back
    env.reset(seed=0, options={"shape": "gerono", "size": 3.0, "orientation": 0.0})
    path = u.path
    half = _walk(env, [path.point_at(s) for s in np.linspace(0, 0.49 * path.length, 100)])[-1, 0]
    at_cross = _walk(env, [path.points[0]])[-1, 0]
    assert 0.45 < half <= at_cross < 0.55
    env.close()


def test_ribbon_env_teleport_along_path(ckpt):
    env = gym.make(RIB, checkpoint=ckpt)
    obs, info = env.reset(seed=3)
    u = env.unwrapped
    assert env.observation_space.shape == (u.state_dim + 8,) and obs.shape == (u.state_dim + 8,)
    assert info["lap_fraction"] == 0.0 and info["lateral_deviation"] < 1e-6
    fr = [info["lap_fraction"]]
    for p in u.path.points[1:9]:
        teleport(env, p)
        obs, r, term, trunc, info = env.step(np.zeros(8, np.float32))
        assert info["lateral_deviation"] < 0.05 and not term
        fr.append(info["lap_fraction"])
    assert (np.diff(fr) > 0).all()
    # the observation holds the next four waypoints in the heading frame
    tg = u.targets()
    np.testing.assert_allclose(obs[-8:].reshape(4, 2), base.rotate_to_heading(tg - u.root_xy, u.yaw), atol=1e-5)
    env.close()


def test_ribbon_deviation_weight_charges_the_lateral_deviation(ckpt):
    rewards, devs = [], []
    for w in (0.0, 0.7):
        env = gym.make(RIB, checkpoint=ckpt, deviation_weight=w)
        env.reset(seed=3)
        p = env.unwrapped.path.points[2]
        teleport(env, p + np.array([0.0, 0.4]))  # off the path, the same for both
        _, r, _, _, info = env.step(np.zeros(8, np.float32))
        rewards.append(r)
        devs.append(info["lateral_deviation"])
        env.close()
    assert devs[0] == devs[1] and devs[0] > 0.1
    assert rewards[0] - rewards[1] == pytest.approx(0.7 * devs[0])


# ---------------------------------------------------------------------------------- hyperparameters
def test_ppo_yml_parses():
    path = ROOT / "configs" / "hyperparams" / "ppo.yml"
    data = yaml.safe_load(path.read_text())
    assert set(IDS) <= set(data)
    text = path.read_text()
    assert "!!float" in text
    for eid in IDS:
        hp = data[eid]
        for k in ("n_envs", "n_timesteps", "policy", "normalize", "n_steps", "batch_size", "gamma", "gae_lambda",
                  "ent_coef", "learning_rate", "clip_range", "policy_kwargs"):
            assert k in hp, (eid, k)
        assert isinstance(hp["n_timesteps"], float) and isinstance(hp["learning_rate"], float)
        assert 1 <= hp["n_envs"] <= 4 and 2e5 <= hp["n_timesteps"] <= 2e6 and hp["policy"] == "MlpPolicy"
        ppo, setup = hyperparams.prepare_hyperparams(hyperparams.read_hyperparams(path, eid))
        assert ppo["policy_kwargs"]["net_arch"] == {"pi": [256, 256], "vf": [256, 256]}
        assert ppo["policy_kwargs"]["activation_fn"] is torch.nn.ReLU
        assert setup["normalize"] and setup["n_envs"] == hp["n_envs"]
        assert (hp["n_steps"] * hp["n_envs"]) % hp["batch_size"] == 0


def test_safe_eval_whitelist():
    assert hyperparams.safe_eval("{'norm_obs': True, 'norm_reward': False}") == {"norm_obs": True, "norm_reward": False}
    assert hyperparams.safe_eval("dict(a=[1, -2.5], b=(3,), c=th.optim.Adam)")["c"] is torch.optim.Adam
    for bad in ("__import__('os').system('true')", "nn.Module", "open('x')", "dict(**x)", "[x for x in y]",
                "(1).__class__", "lambda: 0"):
        with pytest.raises(ValueError):
            hyperparams.safe_eval(bad)
    _, setup = hyperparams.prepare_hyperparams({"normalize": "dict(norm_obs=True, norm_reward=False)", "gamma": 0.9,
                                           "n_timesteps": 10})
    assert setup["normalize_kwargs"] == {"norm_obs": True, "norm_reward": False, "gamma": 0.9}
    ppo, _ = hyperparams.prepare_hyperparams({"learning_rate": "lin_1e-3", "n_timesteps": 10})
    assert ppo["learning_rate"](0.5) == pytest.approx(5e-4)


def test_exponent_numbers_are_numbers_in_files_and_on_the_command_line():
    # YAML 1.1 (PyYAML) reads 1e-4 as a string: in a hyperparameter file and after --hp alike
    ppo, setup = hyperparams.prepare_hyperparams(yaml.safe_load("learning_rate: 1e-4\ntarget_kl: 5e-2\nn_timesteps: 2e5"))
    assert ppo["learning_rate"] == pytest.approx(1e-4) and ppo["target_kl"] == pytest.approx(0.05)
    assert setup["n_timesteps"] == 200_000
    from freemusco_envs.config import ConfigError, parse_set

    assert parse_set(["learning_rate=1e-4", "policy=MlpPolicy", "n_epochs=5"], "--hp") == \
        {"learning_rate": pytest.approx(1e-4), "policy": "MlpPolicy", "n_epochs": 5}
    with pytest.raises(ConfigError, match="--hp expects KEY=VALUE, got 'learning_rate'"):
        parse_set(["learning_rate"], "--hp")
    from tasks import navigate

    with pytest.raises(SystemExit, match="--hp expects KEY=VALUE"):
        navigate.main(["--hp", "oops", "--eval-only"])


# ---------------------------------------------------------------------------------- SB3 / CLI / rl-zoo3
@pytest.fixture(scope="module")
def trained(ckpt, tmp_path_factory):
    out = tmp_path_factory.mktemp("nav")
    summary = training.train("navigate", "chimanoid", out=out, timesteps=64, seed=0, checkpoint=ckpt,
                           hyperparam_overrides={"n_steps": 32, "batch_size": 32, "n_epochs": 1, "n_envs": 1},
                           eval_freq=64, eval_episodes=1, save_freq=32, progress=False, verbose=0)
    return out, summary


def test_sb3_ppo_end_to_end_and_load_policy(trained, ckpt):
    out, summary = trained
    assert summary["timesteps"] == 64 and summary["env_steps_per_s"] > 0
    for f in ("model.zip", "vecnormalize.pkl", "hyperparams.yml", "train.json"):
        assert (out / f).is_file(), f
    assert (out / "best" / "best_model.zip").is_file() and list((out / "checkpoints").glob("*vecnormalize*.pkl"))
    assert list((out / "tb").iterdir()) and list((out / "monitor").glob("*.monitor.csv"))
    policy = load_policy(NAV, path=out)
    assert policy.vecnormalize is not None and policy.vecnormalize.training is False
    env = gym.make(NAV, checkpoint=ckpt)
    obs, _ = env.reset(seed=0)
    a = policy(obs)
    assert a.shape == (8,) and env.action_space.contains(a.astype(np.float32))
    assert policy(np.stack([obs, obs])).shape == (2, 8)
    np.testing.assert_allclose(policy.normalize(obs), np.clip(
        (obs - policy.vecnormalize.obs_rms.mean) / np.sqrt(policy.vecnormalize.obs_rms.var + policy.vecnormalize.epsilon),
        -policy.vecnormalize.clip_obs, policy.vecnormalize.clip_obs), rtol=1e-5, atol=1e-5)
    env.step(a)
    env.close()


def test_cli_eval_reports_and_plots(trained, ckpt, tmp_path, capsys):
    out, _ = trained
    from tasks import navigate, ribbon

    res = navigate.main(["--eval-only", "--policy", str(out / "model.zip"), "--checkpoint", ckpt, "--targets", "2",
                         "--out", str(tmp_path / "n")])
    m = res["eval"]
    assert m["targets"] == 2 and 0.0 <= m["success_rate"] <= 1.0
    assert (tmp_path / "n" / "navigate_trajectories.png").stat().st_size > 1000
    assert (tmp_path / "n" / "eval_navigate.json").is_file()
    # any policy with the right spaces works for the ribbon evaluation (here: the default behaviour)
    r = evaluation.evaluate_ribbon(lambda o: np.zeros(8, np.float32), RIB, episodes=1, env_kwargs={"checkpoint": ckpt})
    assert 0.0 <= r["metrics"]["mean_lap_fraction"] <= 1.0 and r["metrics"]["mean_lateral_deviation_m"] >= 0
    plots.plot_trajectories("ribbon", r, tmp_path / "r.png")
    assert (tmp_path / "r.png").is_file()
    with pytest.raises(SystemExit) as e:
        navigate.main(["--help"])
    assert e.value.code == 0
    assert "--eval-only" in capsys.readouterr().out


def test_task_action_mode_reaches_the_wrapper_and_eval_only_keeps_the_trained_one(trained, ckpt, tmp_path):
    env = gym.make(NAV, checkpoint=ckpt, action_mode="prior_offset", offset_scale=0.3)
    w = env.unwrapped.latent_env
    assert (w.action_mode, w.offset_scale) == ("prior_offset", 0.3)
    env.reset(seed=0)
    np.testing.assert_allclose(w.latent(np.zeros(8, np.float32) + 1.0),
                               (lambda v: v / np.linalg.norm(v))(w.prior_latent() + 0.3), rtol=1e-5)
    env.close()
    with pytest.raises(Exception, match="action_mode"):
        gym.make(NAV, checkpoint=ckpt, action_mode="absolute")
    from tasks.policies import trained_env_kwargs

    out, _ = trained
    assert trained_env_kwargs(out / "model.zip") == {}  # trained with the defaults: nothing to carry
    saved = yaml.safe_load((out / "hyperparams.yml").read_text())
    (tmp_path / "model.zip").write_bytes((out / "model.zip").read_bytes())
    (tmp_path / "hyperparams.yml").write_text(yaml.safe_dump(
        {**saved, "env_kwargs": {**saved["env_kwargs"], "action_mode": "prior_offset"}}))
    assert trained_env_kwargs(tmp_path / "model.zip") == {"action_mode": "prior_offset"}
    assert trained_env_kwargs(out / "best" / "best_model.zip") == {}
    (tmp_path / "Shipped-v0.zip").write_bytes((out / "model.zip").read_bytes())  # the shipped naming: <stem>.<record>
    (tmp_path / "Shipped-v0.hyperparams.yml").write_text(yaml.safe_dump({"env_kwargs": {"offset_scale": 0.3}}))
    assert trained_env_kwargs(tmp_path / "Shipped-v0.zip") == {"offset_scale": 0.3}


def test_learning_curves_of_a_training_run(trained, tmp_path, capsys):
    from tasks import curves

    out, _ = trained
    ep = plots.read_monitors(out)
    assert len(ep["r"]) >= 1 and {"reached", "failed"} <= set(ep) and (np.diff(ep["steps"]) > 0).all()
    assert ep["steps"][-1] <= 64 + 2000  # the episodes that ended within the 64 training steps
    kl = plots.read_scalars(out)["train/approx_kl"]
    assert len(kl[0]) >= 1 and np.isfinite(kl[1]).all()  # 64 steps / n_steps 32: updates logged as they end
    png = curves.main([str(out), "--labels", "tiny", "--out", str(tmp_path / "c.png")])
    assert png.stat().st_size > 5000
    printed = capsys.readouterr().out
    summary = plots.run_summary(out)
    assert summary["kl_median"] == pytest.approx(float(np.median(kl[1]))) and summary["updates"] == len(kl[1])
    assert summary["episodes"] == len(ep["r"]) and 0.0 <= summary["success_last"] <= 1.0
    assert "KL median" in printed and f"{summary['kl_median']:.3g}" in printed
    for argv, what in (([str(tmp_path)], "not a task training folder"), ([str(out), str(out), "--labels", "a", "a"], "distinct")):
        with pytest.raises(SystemExit):
            curves.main(argv + ["--out", str(tmp_path / "x.png")])
        assert what in capsys.readouterr().err


def test_cli_eval_only_without_shipped_policy(ckpt, tmp_path, monkeypatch):
    from tasks import ribbon

    monkeypatch.setattr(policies, "PRETRAINED_DIR", tmp_path)
    with pytest.raises(SystemExit) as e:
        ribbon.main(["--eval-only", "--checkpoint", ckpt, "--out", str(tmp_path / "r")])
    assert "python -m tasks.ribbon --character chimanoid" in str(e.value)
    with pytest.raises(FileNotFoundError, match="python -m tasks.navigate --character chimanoid"):
        load_policy(NAV)


def test_video(trained, ckpt, tmp_path):
    out, _ = trained
    policy = load_policy(NAV, path=out / "model.zip")
    v = evaluation.record_video(policy, NAV, tmp_path / "v.mp4", seconds=0.06, env_kwargs={"checkpoint": ckpt},
                            width=96, height=64)
    assert v.stat().st_size > 0


def test_rl_zoo3_train_subprocess(ckpt_dir, tmp_path):
    env = {**os.environ, controllers.CHECKPOINT_DIR_ENV: str(ckpt_dir), "MUJOCO_GL": "egl"}
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", NAV, "--gym-packages", "freemusco_envs",
           "--conf-file", str(ROOT / "configs" / "hyperparams" / "ppo.yml"), "-n", "64",
           "--hyperparams", "n_steps:32", "batch_size:32", "n_envs:1", "n_epochs:1",
           "-f", str(tmp_path), "--eval-freq", "-1", "--seed", "0", "--device", "cpu", "--num-threads", "1"]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    runs = list((tmp_path / "ppo").glob("FreeMusco-ChimanoidNavigate-v0_*"))
    assert len(runs) == 1
    model = runs[0] / "FreeMusco-ChimanoidNavigate-v0.zip"
    assert model.is_file() and (runs[0] / "FreeMusco-ChimanoidNavigate-v0" / "vecnormalize.pkl").is_file()
    policy = load_policy(NAV, path=model)  # rl-zoo3's layout is understood too
    assert policy.vecnormalize is not None


def test_controller_mismatch_warning(trained, ckpt, tmp_path):
    out, _ = trained
    assert policies.controller_mismatch(out / "model.zip", ckpt) is None
    loco = LocomotionEnv(character="chimanoid")
    torch.manual_seed(1)
    LatentController.from_env(loco, SMALL).save(tmp_path / "other.pt")
    loco.close()
    assert "another low-level controller" in policies.controller_mismatch(out / "model.zip", str(tmp_path / "other.pt"))
    (tmp_path / "Shipped-v0.zip").write_bytes((out / "model.zip").read_bytes())  # shipped: <stem>.train.json beside it
    (tmp_path / "Shipped-v0.train.json").write_text((out / "train.json").read_text())
    assert policies.controller_mismatch(tmp_path / "Shipped-v0.zip", ckpt) is None
    assert "another low-level controller" in policies.controller_mismatch(tmp_path / "Shipped-v0.zip", str(tmp_path / "other.pt"))
    policy = load_policy(NAV, path=out)
    with pytest.raises(ValueError, match="does not match"):  # a policy for another latent size
        policies.check_policy_spaces(policy, gym.make(NAV, checkpoint=ckpt, reach_radius=0.5).unwrapped.latent_env)


@pytest.mark.filterwarnings("ignore:.*infinity")
@pytest.mark.parametrize("eid", [NAV, RIB])
def test_gymnasium_env_checker(eid, ckpt):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(eid, checkpoint=ckpt)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()
