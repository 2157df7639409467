"""Morphology variants (``humanoid@leg=0.9``): the scaled spec, the env built from it, the lookups by
the base character, and a training run transferred onto a variant."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest
import torch

import freemusco_envs  # noqa: F401
from freemusco_envs.characters import MorphologyError, build_model, load_character, lowest_point
from freemusco_envs.characters.morphology import base_character, parse_variant, variant_name
from freemusco_envs.config import load_env_config
from freemusco_envs.registration import make_character_env
from tests.test_latent_train import run


def test_names_round_trip_and_bad_names_name_the_bad_part():
    assert parse_variant("humanoid") == ("humanoid", {})
    assert parse_variant("humanoid@leg=0.90") == ("humanoid", {"leg": 0.9})
    assert variant_name("humanoid", {"shank_r": 1.1, "leg": 0.9}) == "humanoid@leg=0.9,shank_r=1.1"
    assert base_character("humanoid@leg=0.9") == "humanoid" == base_character("humanoid")
    for bad, part in (("humanoid@leg", "'leg' is not KEY=SCALE"), ("humanoid@leg=abc", "'abc'"),
                      ("humanoid@leg=3", "[0.5, 2]"), ("humanoid@leg=0.9,leg=1", "twice"), ("@leg=1", "no character")):
        with pytest.raises(MorphologyError, match=part.replace("[", r"\[").replace("]", r"\]")):
            parse_variant(bad)
    with pytest.raises(MorphologyError, match="'wing' is neither a segment group nor a bone of humanoid"):
        load_character("humanoid@wing=0.9")
    with pytest.raises(MorphologyError, match="mirror twin of 'shank_r'"):
        load_character("humanoid@shank_l=0.9")
    with pytest.raises(MorphologyError, match="'foot_r' has 0 child bones"):
        load_character("humanoid@foot_r=1.1")


def test_a_run_config_names_its_variant_as_the_env_does():
    from latent_controller.config import ConfigError, load_config

    cfg = load_config(overrides={"env.character": "humanoid@leg=1.0"})  # the env builds 'humanoid@leg=1'
    assert cfg["env"]["character"] == cfg["env"]["kwargs"]["character"] == "humanoid@leg=1"
    with pytest.raises(ConfigError, match="env.character: humanoid@leg=abc: scale of 'leg' must be a number, got 'abc'"):
        load_config(overrides={"env.character": "humanoid@leg=abc"})


@pytest.mark.parametrize("scale", [0.8, 1.15])
def test_leg_scale_stretches_both_legs_keeps_the_rest_and_stands_on_the_ground(scale):
    base, var = load_character("humanoid"), load_character(f"humanoid@leg={scale}")
    assert var.name == f"humanoid@leg={scale:g}" and var.content_hash != base.content_hash
    for side in ("r", "l"):
        for bone, child in ((f"thigh_{side}", f"shank_{side}"), (f"shank_{side}", f"foot_{side}")):
            np.testing.assert_allclose(var.bone(child).pos[2], scale * base.bone(child).pos[2])
            assert var.bone(bone).mass == pytest.approx(scale * base.bone(bone).mass)
        assert var.bone(f"foot_{side}").mass == base.bone(f"foot_{side}").mass
    assert var.bone("torso").pos == base.bone("torso").pos
    legs = 2 * (0.42 + 0.41)  # thigh + shank offsets of both legs (m)
    assert var.root_height == pytest.approx(base.root_height - (1 - scale) * legs / 2, abs=2e-3)
    assert var.muscle_names == base.muscle_names and var.pose_joints == base.pose_joints
    # muscle points on the shank moved with it, those on the pelvis did not
    pts = {(m.name, i): p for m in var.muscles for i, p in enumerate(m.path)}
    bpts = {(m.name, i): p for m in base.muscles for i, p in enumerate(m.path)}
    for k, p in pts.items():
        z, bz = p.pos[2], bpts[k].pos[2]
        assert z == pytest.approx(scale * bz if p.bone.startswith(("thigh", "shank")) else bz)
    model = build_model(var)
    data = mujoco.MjData(model)
    data.qpos[:] = var.rest_qpos(model)
    mujoco.mj_kinematics(model, data)
    bmodel = build_model(base)
    bdata = mujoco.MjData(bmodel)
    bdata.qpos[:] = base.rest_qpos(bmodel)
    mujoco.mj_kinematics(bmodel, bdata)
    assert lowest_point(model, data)[0] == pytest.approx(lowest_point(bmodel, bdata)[0], abs=1e-6)
    assert load_character("humanoid").content_hash == base.content_hash  # the base is untouched


def test_variant_env_steps_with_its_character_s_settings_and_layout():
    env = make_character_env("humanoid@leg=0.9")
    base = gym.make("FreeMusco/Humanoid-v0")
    try:
        u = env.unwrapped
        assert u.character_name == "humanoid@leg=0.9"
        assert env.observation_space.shape == base.observation_space.shape
        assert env.action_space.shape == base.action_space.shape
        assert u.root_height_nominal < base.unwrapped.root_height_nominal
        env.reset(seed=0)
        for _ in range(5):
            env.step(np.full(env.action_space.shape, 0.05, dtype=np.float32))
    finally:
        env.close()
        base.close()
    # a variant keeps its character's block of configs/env/locomotion.yaml
    assert load_env_config("chimanoid@leg=1.1")["fall_height_fraction"] == load_env_config("chimanoid")["fall_height_fraction"]
    assert load_env_config("chimanoid")["fall_height_fraction"] != load_env_config("humanoid")["fall_height_fraction"]


def test_a_run_transfers_onto_a_variant_without_the_other_body_s_buffer(tmp_path, capsys):
    src = tmp_path / "base"
    buf = ["--set", "logging.save_buffer=true", "--set", "collection.warmup_steps=96"]
    run(src, "--iterations", "1", *buf)
    dst = tmp_path / "leg09"
    variant = ["--set", "env.character=humanoid@leg=0.9"]
    with pytest.raises(SystemExit) as e:  # without --transfer: one line that names the way across
        run(dst, "--iterations", "2", "--resume-from", str(src / "latest.pt"), *variant, *buf)
    assert e.value.code == 2 and "--transfer" in capsys.readouterr().err
    frozen = ["--set", "policy.lr=0.0", "--set", "world_model.lr=0.0"]  # nothing learns: what carried over shows
    summary = run(dst, "--iterations", "2", "--resume-from", str(src / "latest.pt"), "--transfer", *variant, *buf, *frozen)
    assert summary["iteration"] == 2 and "transfer humanoid -> humanoid@leg=0.9" in capsys.readouterr().out
    ctrl = summary["controller"]
    assert ctrl.character == "humanoid@leg=0.9"
    assert ctrl.meta["spec_hash"] == load_character("humanoid@leg=0.9").content_hash
    a, b = (torch.load(d / "latest.pt", weights_only=True) for d in (src, dst))
    for k in a["networks"]:
        if k.startswith("decoder"):
            torch.testing.assert_close(a["networks"][k], b["networks"][k])  # the source's policy ...
    wm = a["training"]["world_model"]
    for k in wm:
        if wm[k].is_floating_point() and wm[k].ndim == 2:
            torch.testing.assert_close(wm[k], b["training"]["world_model"][k])  # ... and world model
    # the buffer did not: the warm-up (96) was collected again on the variant
    assert summary["last"]["collect/transitions"] >= 96
    with pytest.raises(SystemExit) as e:  # another character is no transfer
        run(tmp_path / "chim", "--iterations", "2", "--resume-from", str(src / "latest.pt"), "--transfer",
            "--set", "env.character=chimanoid", "--set", "env.id=FreeMusco/Chimanoid-v0")
    assert e.value.code == 2 and "not a variant of" in capsys.readouterr().err
