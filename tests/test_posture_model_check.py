"""The posture model check: the response measure, and one real run of its command line on a tiny
trained checkpoint (real MuJoCo, the real world model and controller)."""

import json
import math

import pytest
import torch

from latent_controller.config import load_config
from latent_controller.posture_model_check import main, posture_response
from latent_controller.trainer import Trainer
from tests.test_balance import TINY


def test_response_is_the_share_of_the_asked_change_along_it():
    d = torch.tensor([0.2, -0.4, 0.0])
    rest = torch.tensor([1.0, 1.0, 1.0])
    assert posture_response(rest + d, rest, d) == pytest.approx(1.0)
    assert posture_response(rest, rest, d) == pytest.approx(0.0)
    assert posture_response(rest + 0.5 * d, rest, d) == pytest.approx(0.5)
    assert posture_response(rest - d, rest, d) == pytest.approx(-1.0)
    assert posture_response(rest + torch.tensor([0.0, 0.0, 3.0]), rest, d) == pytest.approx(0.0)  # off the asked direction
    assert math.isnan(posture_response(rest, rest, torch.zeros(3)))


def test_command_line_on_a_trained_checkpoint(tmp_path, capsys):
    t = Trainer(load_config("configs/latent/humanoid.yaml", TINY))
    try:
        t.train_iteration()
        t.save(str(tmp_path / "latest.pt"))
    finally:
        t.close()
    out = tmp_path / "pmc.json"
    main(["--checkpoint", str(tmp_path / "latest.pt"), "--episodes", "1", "--speeds", "0", "--settle", "0.1",
          "--steps", "2,3", "--json", str(out)])
    table = capsys.readouterr().out
    r = json.loads(out.read_text())
    assert [s["condition"] for s in r["summary"]] == ["crouch", "right_leg_bent", "bent_elbows"]
    assert r["steps"] == [2, 3] and r["iteration"] == 1
    for s in r["summary"]:
        assert s["fell"] == 0
        assert s["encoder_effect"] >= 0 and 0 <= s["encoder_angle_deg"] <= 180
        for k in (2, 3):
            assert math.isfinite(s[f"response_mujoco_{k}"]) and math.isfinite(s[f"response_model_{k}"])
            assert s[f"model_error_{k}"] >= 0
    assert "| crouch | 0 | 0 of 1 |" in table
    with pytest.raises(SystemExit, match="--episodes"):
        main(["--checkpoint", str(tmp_path / "latest.pt"), "--episodes", "0"])
