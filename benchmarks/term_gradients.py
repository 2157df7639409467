"""Which objective term steers the policy: per-term gradient norms and directions on a run's state.

Builds the trainer of a training checkpoint (its own config), optionally puts another controller on
it (``--init-controller``, as ``train`` does), draws one policy batch exactly as ``train_policy``
does (start states, goals, a sampled-latent rollout through the world model) and back-propagates
each weighted term of the loss alone: vel, dir, height, up, pose, energy, the excitation cost, the
logit penalty, KL, the fall-risk value (step and end) and the critic when enabled. Prints the
batch's saturated share, goal and latent effects and posterior offset, then per term its weighted
value, the norm of its gradient on the controller's parameters, the cosine of that gradient
with the velocity term's and with the total's, and the norm of its gradient on the posterior's
energy-goal input column and on its posture-goal input columns (the first layer's weights from those
features: what makes the encoder hear the energy and the posture goal). ``--goals forward`` asks every rollout for
``--speed`` m/s along the start heading (the walk probe's goal) instead of the run's goal mix.

Run: ``python benchmarks/term_gradients.py --checkpoint checkpoints/in_progress/humanoid.pt
[--init-controller latent_controller/pretrained/humanoid.pt] [--batch 512] [--goals forward]``
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from latent_controller import state_features as sf  # noqa: E402
from latent_controller.config import parse_set  # noqa: E402
from latent_controller.objectives import TERMS, kl_weight, locomotion_objective, logit_penalty  # noqa: E402
from latent_controller.trainer import Trainer  # noqa: E402
from freemusco_envs.goals import ENERGY_INDEX  # noqa: E402


def weighted_terms(trainer: Trainer, goals: str, speed: float) -> dict[str, torch.Tensor]:
    """The weighted loss terms of one policy batch, each still attached to the graph."""
    c = trainer.config["policy"]
    start, goal, noise = trainer.policy_batch(int(c["batch"]))
    if goals == "forward":
        yaw = sf.heading(sf.split(start, trainer.layout)[1][:, 0])
        goal[:, 0], goal[:, 1] = speed * torch.cos(yaw), speed * torch.sin(yaw)
        goal[:, 2], goal[:, 3] = torch.cos(yaw), torch.sin(yaw)
    traj, kl = trainer.policy_rollout(start, goal, bool(c["sample_latent"]), noise)
    weights = trainer.current_weights()
    _, terms = locomotion_objective(traj, goal, weights, trainer.forms, float(c["gamma"]),
                                    layout=trainer.layout, target_height=trainer.target_height)
    out = {k: float(weights.get(k, 0.0)) * terms[k] for k in TERMS if weights.get(k, 0.0)}
    if "action" in terms:
        out["action"] = terms["action"]
    lp = c["logit_penalty"]
    if float(lp["weight"]):
        out["logit"] = float(lp["weight"]) * logit_penalty(traj.logits, float(lp["margin"]))
    d = trainer.latent_diagnostics(start, goal, traj, 0)
    print(f"saturated excitations {d['saturated']:.3f}, goal effect {d['goal_effect']:.4f}, "
          f"latent effect {d['latent_effect']:.4f}, posterior offset {d['offset_norm']:.4f}")
    out["kl"] = kl_weight(trainer.iteration, float(c["kl"]["start"]), float(c["kl"]["end"]),
                          int(c["kl"]["ramp_iterations"])) * kl.mean()
    if trainer.value is not None:
        _, step_risk, end_risk = trainer.value.penalty(traj.sim_state)
        out["risk_step"] = float(trainer.value.cfg["weight_step"]) * step_risk
        out["risk_end"] = float(trainer.value.cfg["weight_end"]) * end_risk
    if trainer.critic is not None:
        out["critic_end"] = trainer.critic.terminal_cost(traj.sim_state[-1], goal, int(c["horizon"]))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", required=True, help="training checkpoint (read only)")
    p.add_argument("--init-controller", default=None, help="controller file to put on the run first")
    p.add_argument("--batch", type=int, default=512)
    p.add_argument("--goals", choices=("run", "forward"), default="run", help="the run's goal mix or forward walking")
    p.add_argument("--speed", type=float, default=1.0, help="--goals forward: m/s along the start heading")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    args = p.parse_args()

    overrides = {"policy.batch": args.batch, "seed": args.seed, **parse_set(args.set)}
    trainer = Trainer.from_checkpoint(args.checkpoint, overrides)
    try:
        if args.init_controller:
            trainer.adopt_controller(args.init_controller)
        trainer.rng = np.random.default_rng(args.seed)
        torch.manual_seed(args.seed)
        params = [q for q in trainer.controller.parameters() if q.requires_grad]
        for net in [trainer.world_model] + ([trainer.value.value] if trainer.value is not None else []):
            net.requires_grad_(False)
        terms = weighted_terms(trainer, args.goals, args.speed)
        # the posterior's first layer: its column for the energy input is what makes the encoder hear that goal
        first = next((i for i, q in enumerate(params) if q is trainer.controller.posterior.net[0].weight), None)
        if first is None:
            raise SystemExit("the posterior's first layer is frozen: no energy column to measure")
        col = trainer.controller.state_dim + ENERGY_INDEX
        posture_cols = slice(  # the posture follows the energy in the goal features
            trainer.controller.state_dim + ENERGY_INDEX + 1, None)
        grads, cols, pcols = {}, {}, {}
        for name, v in terms.items():
            g = [x if x is not None else torch.zeros_like(q)
                 for x, q in zip(torch.autograd.grad(v, params, retain_graph=True, allow_unused=True), params)]
            grads[name] = torch.cat([x.flatten() for x in g])
            cols[name] = g[first][:, col]
            pcols[name] = g[first][:, posture_cols]
        total = sum(grads.values())
        ref = grads.get("vel", total)
        print(f"iteration {trainer.iteration}, batch {args.batch}, goals {args.goals}"
              + (f" {args.speed} m/s" if args.goals == "forward" else ""))
        print(f"{'term':<11}{'weighted':>10}{'|grad|':>10}{'cos vel':>9}{'cos total':>11}{'|grad| energy col':>19}{'|grad| posture cols':>21}")
        cos = torch.nn.functional.cosine_similarity
        for name, g in grads.items():
            print(f"{name:<11}{float(terms[name].detach()):>10.4f}{float(g.norm()):>10.4f}"
                  f"{float(cos(g, ref, dim=0)):>9.3f}{float(cos(g, total, dim=0)):>11.3f}{float(cols[name].norm()):>19.3e}"
                  f"{float(pcols[name].norm()):>21.3e}")
        print(f"{'total':<11}{float(sum(terms.values()).detach()):>10.4f}{float(total.norm()):>10.4f}"
              f"{float(cos(total, ref, dim=0)):>9.3f}{1.0:>11.3f}{float(sum(cols.values()).norm()):>19.3e}"
              f"{float(sum(pcols.values()).norm()):>21.3e}")
    finally:
        trainer.close()


if __name__ == "__main__":
    main()
