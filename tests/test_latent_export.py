"""Shipping export: float16 weights, float32 statistics, provenance, near-identical actions."""

import numpy as np
import pytest
import torch

from latent_controller.controller import LatentController
from latent_controller.export import export
from tests.test_latent_train import run


def test_export_half_and_provenance(tmp_path):
    out = tmp_path / "run"
    run(out, "--iterations", "1")
    dst = tmp_path / "shipped.pt"
    prov = export(out, dst, half=True, commands=["python -m latent_controller.train ..."])
    assert prov["iterations"] == 1 and prov["env_steps"] > 0 and prov["commands"]
    data = torch.load(dst, weights_only=True)
    assert "training" not in data and data["provenance"]["weights_dtype"] == "float16"
    nets = data["networks"]
    assert any(v.dtype == torch.float16 for v in nets.values())
    assert all(v.dtype != torch.float16 for k, v in nets.items() if k.startswith(("state_norm.", "goal_norm.")))
    full, small = LatentController.load(out / "latest.pt"), LatentController.load(dst)
    obs = np.random.default_rng(0).normal(size=(4, full.state_dim + full.goal_dim)).astype(np.float32)
    np.testing.assert_allclose(small.act(obs), full.act(obs), atol=5e-3)
    assert small.max_goal_turn == 0.0  # the run's: goals shown as they are
    export(out, tmp_path / "bounded.pt", max_goal_turn=1.2)
    assert LatentController.load(tmp_path / "bounded.pt").max_goal_turn == 1.2
    with pytest.raises(ValueError, match="max_goal_turn"):
        export(out, tmp_path / "bad.pt", max_goal_turn=-1)
    # the judged controller (the weight average of an averaging run) says where in the run it was taken
    judged = export(out, tmp_path / "judged.pt", checkpoint="controller.pt")
    assert judged["source"] == "controller.pt"
    assert (judged["iterations"], judged["env_steps"]) == (prov["iterations"], prov["env_steps"])
    assert judged["train_wall_clock_s"] > 0
    assert not (tmp_path / "bad.pt").exists()
    from latent_controller.export import main

    main([str(out), str(tmp_path / "cli.pt"), "--max-goal-turn", "0.5"])  # the CLI passes it on
    assert LatentController.load(tmp_path / "cli.pt").max_goal_turn == 0.5
    with pytest.raises(SystemExit) as e:
        main([str(out), str(tmp_path / "cli_bad.pt"), "--max-goal-turn", "nan"])
    assert e.value.code == 2 and not (tmp_path / "cli_bad.pt").exists()


def test_reexport_shipped_keeps_provenance(tmp_path):
    out = tmp_path / "run"
    run(out, "--iterations", "1")
    ship = tmp_path / "pretrained"
    first = export(out, ship / "c.pt", commands=["train A"], max_goal_turn=1.0)
    again = export(ship, ship / "c.pt", checkpoint="c.pt", commands=["bound 1.5"], max_goal_turn=1.5)
    assert again["iterations"] == first["iterations"] and again["env_steps"] == first["env_steps"]
    assert again["commands"] == ["train A", "bound 1.5"] and again["weights_dtype"] == "float16"
    before, after = torch.load(out / "latest.pt", weights_only=True), torch.load(ship / "c.pt", weights_only=True)
    assert after["provenance"] == again and after["max_goal_turn"] == 1.5
    full, small = LatentController.load(out / "latest.pt"), LatentController.load(ship / "c.pt")
    small.set_max_goal_turn(0.0)  # compare the weights alone
    obs = np.random.default_rng(1).normal(size=(4, full.state_dim + full.goal_dim)).astype(np.float32)
    np.testing.assert_allclose(small.act(obs), full.act(obs), atol=5e-3)  # the same weights, not halved twice
    assert before["networks"].keys() == after["networks"].keys()


def test_export_missing_run(tmp_path):
    with pytest.raises(FileNotFoundError, match="latest.pt"):
        export(tmp_path, tmp_path / "x.pt")


def test_export_best_by_probe(tmp_path):
    out = tmp_path / "run"
    run(out, "--iterations", "2")  # the first iteration of a run is probed, so best.pt exists
    assert (out / "best.pt").exists()
    prov = export(out, tmp_path / "best_shipped.pt", checkpoint="best.pt")
    assert prov["source"] == "best.pt" and prov["iterations"] == 1 and prov["env_steps"] > 0
    assert "probe/stand_time_up" in prov["probe"]
    LatentController.load(tmp_path / "best_shipped.pt")
    # the training state at the best probe resumes as a run of its own
    import torch

    state = torch.load(out / "best_state.pt", weights_only=True)
    assert state["training"]["iteration"] == 1
    summary = run(tmp_path / "from_best", "--iterations", "2", "--resume-from", str(out / "best_state.pt"))
    assert summary["iteration"] == 2 and summary["iterations"] == 1
