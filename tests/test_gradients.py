"""Per-sample gradient clipping through the rollout states (policy.state_grad_clip)."""

import pytest
import torch

from latent_controller.config import ConfigError, load_config
from latent_controller.gradients import clip_rows_backward


def test_identity_forward_and_rows_clipped_backward():
    x = torch.randn(4, 3, 5, requires_grad=True)
    y = clip_rows_backward(x, 1.0)
    assert torch.equal(y, x)
    w = torch.zeros(4, 3, 5)
    w[0] = 10.0    # a row whose gradient is far above the bound
    w[1] = 0.01    # one below it: untouched
    (y * w).sum().backward()
    norms = x.grad.flatten(1).norm(dim=1)
    assert norms[0] == pytest.approx(1.0, rel=1e-5)
    torch.testing.assert_close(x.grad[1], w[1])
    assert torch.all(x.grad[2:] == 0)
    # the direction of a clipped row is kept
    torch.testing.assert_close(x.grad[0] / norms[0], w[0] / w[0].norm())


def test_off_and_bad_values():
    x = torch.randn(2, 3, requires_grad=True)
    assert clip_rows_backward(x, None) is x
    with pytest.raises(ValueError, match="max_norm"):
        clip_rows_backward(x, 0.0)
    with pytest.raises(ConfigError, match="state_grad_clip"):
        load_config(None, {"policy.state_grad_clip": -1.0})


def test_trainer_rollout_with_the_clip_trains():
    from latent_controller.trainer import Trainer
    from tests.test_balance import TINY

    t = Trainer(load_config("configs/latent/humanoid.yaml", TINY | {"policy.state_grad_clip": 0.1}))
    try:
        t.train_iteration()
        out = t.train_iteration()
    finally:
        t.close()
    assert out["policy/grad_norm"] > 0 and out["skipped/policy"] == 0
