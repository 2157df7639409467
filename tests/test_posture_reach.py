"""benchmarks/posture_reach.py's optimisers on a tiny untrained trainer: real env, world model and controller."""

import sys
from pathlib import Path

import gymnasium as gym
import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import posture_reach  # noqa: E402
from latent_controller import state_features as sf  # noqa: E402
from latent_controller.config import load_config, parse_set  # noqa: E402
from latent_controller.evaluation.config import posture_conditions  # noqa: E402
from latent_controller.trainer import Trainer  # noqa: E402
from tests.test_latent_train import CFG, TINY  # noqa: E402


@pytest.fixture(scope="module")
def setup():
    trainer = Trainer(load_config(CFG, parse_set(TINY)))
    ctrl, wm = trainer.controller, trainer.world_model
    for q in (*ctrl.parameters(), *wm.parameters()):
        q.requires_grad_(False)
    env = gym.make(trainer.config["env"]["id"], **trainer.config["env"]["kwargs"])
    s_np = posture_reach.settle(env, ctrl, seed=0, steps=3)
    s0 = sf.recenter(torch.tensor(s_np, dtype=torch.float32)[None], wm.layout)[0]
    g_rest = torch.tensor(env.unwrapped.goal_vector, dtype=torch.float32)
    env.unwrapped.set_goal(speed=0.0, pose=posture_conditions("humanoid", None)["bent_elbows"])
    g_asked = torch.tensor(env.unwrapped.goal_vector, dtype=torch.float32)
    with torch.no_grad():
        _, a0 = posture_reach.rollout(wm, ctrl, s0, g_rest, 6, latent_offset=torch.zeros(1, 1, ctrl.latent_dim))
    yield trainer, env, ctrl, wm, s0, g_rest, g_asked, a0
    env.close()
    trainer.close()


def test_each_optimiser_lowers_its_loss_and_reports_a_response(setup):
    _, env, ctrl, wm, s0, g_rest, g_asked, a0 = setup
    assert a0.shape == (6, *env.action_space.shape)
    for o in posture_reach.OPTIMISERS:
        r = posture_reach.reach(wm, ctrl, s0, g_rest, g_asked, a0, o, T=6, iters=20, lr=0.05)
        assert r["loss"] < r["loss_start"], o
        assert all(torch.isfinite(torch.tensor(r[k])) for k in ("response_model_mid", "response_model_end"))
        if o == "excitations":
            assert r["excitations"].shape == tuple(a0.shape) and r["excitation_change"] > 0
        else:
            assert r["offset_norm"] > 0


def test_no_steps_leaves_the_controllers_own_rollout(setup):
    _, _, ctrl, wm, s0, g_rest, g_asked, a0 = setup
    r = posture_reach.reach(wm, ctrl, s0, g_rest, g_asked, a0, "latents", T=6, iters=0, lr=0.05)
    assert r["loss"] == pytest.approx(r["loss_start"]) and r["response_model_end"] == pytest.approx(0.0, abs=1e-6)
    assert r["offset_norm"] == 0.0


def test_an_unknown_optimiser_is_named(setup):
    _, _, ctrl, wm, s0, g_rest, g_asked, a0 = setup
    with pytest.raises(ValueError, match="'torques'"):
        posture_reach.reach(wm, ctrl, s0, g_rest, g_asked, a0, "torques", T=6, iters=1, lr=0.05)
