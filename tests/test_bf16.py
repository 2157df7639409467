"""``bf16: true`` (bfloat16 autocast of the MLPs) against float32, on the trainer's own code: the
policy gradient of one ``Trainer.train_policy`` minibatch points the same way, world-model
rollouts stay close, and the float32 path of the layers that have a bfloat16 branch is unchanged.

Measured when written: fresh nets of 128 units (batch 64, horizon 8, 3 world-model updates):
gradient cosine fp32 vs bf16 0.999 overall and per group (prior, posterior, decoder); the committed
humanoid checkpoint (batch 512, horizon 4): 0.998. 12-step world-model rollouts differ by 3e-4
(fresh) and 6e-4 (trained) feature std on average, at most 0.07 and 0.03.

Not tested, on purpose: the trained model at the training horizon (12). Its gradient is dominated
by a few samples whose gradient explodes through the rollout: fp32 itself drops to cosine ~0.5
when the start states move by 1e-4, and bf16 vs fp32 gives 0.4-0.9 depending on the batch (the
same before the bf16 speed-ups), while the per-sample median cosine stays ~0.99. A test there would
test that sensitivity, not the arithmetic."""

from pathlib import Path

import numpy as np
import pytest
import torch

from latent_controller import state_features as sf
from latent_controller.config import load_config
from latent_controller.networks import ExpertLayer
from latent_controller.trainer import Trainer

ROOT = Path(__file__).resolve().parents[1]
CFG = ROOT / "configs/latent/humanoid.yaml"
CHECKPOINT = ROOT / "checkpoints/in_progress/humanoid.pt"  # a resumable run (networks, world model, buffer)
SMALL = {
    "networks.hidden": 128, "networks.latent_dim": 32, "networks.gate_hidden": 32, "world_model.hidden": 128,
    "value.hidden": 128, "policy.batch": 64, "policy.horizon": 8, "policy.minibatches": 1,
    "policy.grad_clip": 0.0,  # the raw gradient (clipping rescales it)
    "policy.start_states.reset_pool": 8, "collection.num_envs": 2, "buffer.capacity": 2000,
}
GROUPS = ("prior", "posterior", "decoder")
MIN_COSINE = 0.98  # an 11 degree tilt; bf16 rounding alone gives ~0.999, a wrong branch far less


@pytest.fixture(scope="module")
def trainer():
    t = Trainer(load_config(CFG, SMALL))
    t.collect(256)
    for _ in range(3):  # a world model that has seen data, not its near-identity initialisation
        t.train_world_model()
    yield t
    t.close()


def _policy_grads(t: Trainer, bf16: bool) -> dict[str, torch.Tensor]:
    """Gradients of one ``train_policy`` minibatch (learning rate 0: the weights stay), with the
    start states, goals and latent noise of the same random states for either precision."""
    t.controller.bf16 = t.world_model.bf16 = bf16
    t.rng = np.random.default_rng(7)
    torch.manual_seed(7)  # bf16 randn_like draws the same numbers, rounded
    for group in t.opt_policy.param_groups:
        group["lr"] = 0.0
    try:
        m = t.train_policy()
    finally:
        t.controller.bf16 = t.world_model.bf16 = False
    assert np.isfinite(m["policy/loss"])
    return {g: torch.cat([p.grad.flatten() for p in getattr(t.controller, g).parameters()]) for g in GROUPS}


def _cosine(a: torch.Tensor, b: torch.Tensor) -> float:
    return float(torch.nn.functional.cosine_similarity(a.double(), b.double(), dim=0))


def test_policy_gradient_direction_agrees(trainer):
    skipped = trainer.skipped["policy"]
    g32, g16 = _policy_grads(trainer, False), _policy_grads(trainer, True)
    assert trainer.skipped["policy"] == skipped
    cos = {g: _cosine(g32[g], g16[g]) for g in GROUPS}
    cos["all"] = _cosine(torch.cat([g32[g] for g in GROUPS]), torch.cat([g16[g] for g in GROUPS]))
    print("gradient cosine fp32 vs bf16:", {k: round(v, 5) for k, v in cos.items()})
    assert min(cos.values()) > MIN_COSINE, cos
    for g in GROUPS:  # and about the same length
        assert 0.9 < float(g16[g].norm() / g32[g].norm()) < 1.1


@pytest.fixture(scope="module")
def trained():
    """A trainer resumed from the committed humanoid run (read only), horizon 4."""
    t = Trainer(load_config(CFG, {"policy.batch": 512, "policy.horizon": 4, "policy.minibatches": 1,
                                  "policy.grad_clip": 0.0, "policy.start_states.reset_pool": 8,
                                  "collection.num_envs": 2}))
    try:
        t.load(str(CHECKPOINT))  # the committed run must resume with humanoid.yaml's networks
    except BaseException:
        t.close()
        raise
    yield t
    t.close()


def test_policy_gradient_direction_agrees_on_trained_networks(trained):
    g32, g16 = _policy_grads(trained, False), _policy_grads(trained, True)
    cos = {g: _cosine(g32[g], g16[g]) for g in GROUPS}
    cos["all"] = _cosine(torch.cat([g32[g] for g in GROUPS]), torch.cat([g16[g] for g in GROUPS]))
    print("trained networks, horizon 4, gradient cosine fp32 vs bf16:", {k: round(v, 5) for k, v in cos.items()})
    assert min(cos.values()) > MIN_COSINE, cos


@pytest.mark.parametrize("which", ["trainer", "trained"])
def test_world_model_rollout_close(which, request):
    t = request.getfixturevalue(which)
    wm, lay = t.world_model, t.layout
    w = t.buffer.sample_windows(128, 12, np.random.default_rng(3))
    states, actions, _ = t._window_tensors(w)
    out = {}
    with torch.no_grad():
        for bf16 in (False, True):
            wm.bf16 = bf16
            out[bf16] = sf.state_features(wm.rollout(states[0], actions)[0], lay)
    wm.bf16 = False
    err = (out[True] - out[False]).abs() / wm.state_norm.std  # in feature std units
    model_err = (out[False] - sf.state_features(states[1:], lay)).abs() / wm.state_norm.std
    print(f"{which}: 12-step rollout bf16 vs fp32: mean {float(err.mean()):.4f} std, max {float(err.max()):.3f}; "
          f"fp32 model vs data: mean {float(model_err.mean()):.3f}")
    assert torch.isfinite(out[True]).all()
    assert float(err.mean()) < 0.01 and float(err.mean()) < 0.1 * float(model_err.mean())


def test_expert_layer_bf16_branch_matches_and_fp32_unchanged():
    torch.manual_seed(0)
    layer = ExpertLayer(40, 24, 6)
    x, gate = torch.randn(2, 16, 40), torch.softmax(torch.randn(2, 16, 6), -1)
    ref = sum(gate[..., e : e + 1] * (x @ layer.weight[:, e * 24 : (e + 1) * 24] + layer.bias[e]) for e in range(6))
    torch.testing.assert_close(layer(x, gate), ref, rtol=1e-5, atol=1e-6)
    h = (x @ layer.weight).unflatten(-1, (6, 24)) + layer.bias  # the float32 formula, bit for bit
    assert torch.equal(layer(x, gate), (gate.unsqueeze(-1) * h).sum(-2))
    with torch.autocast("cpu", dtype=torch.bfloat16):
        y = layer(x, gate)
    assert y.dtype == torch.bfloat16 and y.shape == ref.shape
    torch.testing.assert_close(y.float(), ref, rtol=0.05, atol=0.05)
