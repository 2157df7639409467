"""What the package ships: every pretrained controller and task policy loads, matches its env,
records how it was made, and stays small; the README's main job runs on them."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

import freemusco_envs  # noqa: F401
from latent_controller import PRETRAINED_DIR, load_pretrained

CONTROLLERS = sorted(p.stem for p in Path(PRETRAINED_DIR).glob("*.pt"))
TASK_DIR = Path(__file__).resolve().parents[1] / "tasks" / "pretrained"
POLICIES = sorted(p.stem.replace("FreeMusco-", "FreeMusco/") for p in TASK_DIR.glob("*.zip"))


def test_something_is_shipped():
    assert "chimanoid" in CONTROLLERS
    assert "FreeMusco/ChimanoidNavigate-v0" in POLICIES


@pytest.mark.parametrize("name", CONTROLLERS)
def test_shipped_controller(name):
    path = Path(PRETRAINED_DIR) / f"{name}.pt"
    assert path.stat().st_size < 8e6
    data = torch.load(path, weights_only=True)
    prov = data["provenance"]
    assert prov["iterations"] > 0 and prov["commands"]
    assert (Path(PRETRAINED_DIR) / f"{name}.config.yaml").is_file()
    assert (Path(PRETRAINED_DIR) / f"{name}.metrics.json").is_file()
    env = gym.make(f"FreeMusco/{name.capitalize()}-v0")
    ctrl = load_pretrained(name)
    ctrl.check_env(env)
    obs, _ = env.reset(seed=0)
    a = ctrl.act(obs)
    assert a.shape == env.action_space.shape and np.isfinite(a).all() and (a >= 0).all() and (a <= 1).all()
    env.close()


@pytest.mark.parametrize("env_id", POLICIES)
def test_shipped_task_policy(env_id):
    from tasks import load_policy

    policy = load_policy(env_id)
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    action = policy(obs)
    assert action.shape == env.action_space.shape and np.isfinite(action).all()
    env.step(action)
    env.close()


def test_main_job_runs(tmp_path):
    from tasks import navigate

    result = navigate.main(["--eval-only", "--targets", "2", "--out", str(tmp_path)])["eval"]
    assert result["targets"] == 2 and 0.0 <= result["success_rate"] <= 1.0
    assert (tmp_path / "navigate_trajectories.png").stat().st_size > 1000
