"""Can anything the policy controls take an asked posture, through the world model? Three optimisers.

Issue 18's controllers do not take asked postures, in MuJoCo or in their own world model. This asks
where the posture is lost. From a state the controller reaches standing under the rest goal (reset
``--seed``, ``--settle`` seconds), each optimiser minimises, through the run's world model over
``--steps`` control steps, the L1 distance of the body orientations (the pose term's features) to the
asked posture's over the second half of the window, plus an uprightness cost (Adam, ``--iters``):

- ``excitations``: the muscle excitations of every step, free (open loop; start: the controller's own);
- ``latents``: a free latent offset per step, added to the controller's ``mu_prior + delta_mu`` and
  decoded by its decoder in closed loop (what a perfect encoder could ask of this decoder);
- ``offset``: one constant latent offset for the whole window (what a goal that shifts the latent does).

Per optimiser: the model's response (the share of the asked change realised along it, as
``posture_model_check`` measures; 1 reached, 0 ignored) at the middle and the end of the window, and
the latent offset's mean norm (the prior mean has norm 1). ``excitations`` are then played open loop
in MuJoCo from the same state, whose response and steps up are reported beside the model's.

    python benchmarks/posture_reach.py --checkpoint checkpoints/in_progress/humanoid.pt [--postures bent_elbows,crouch]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from freemusco_envs.goals import POSTURE_START  # noqa: E402
from latent_controller import state_features as sf  # noqa: E402
from latent_controller.controller import LatentController  # noqa: E402
from latent_controller.file_checks import cli_main  # noqa: E402
from latent_controller.posture_model_check import posture_response  # noqa: E402
from latent_controller.probe import run_episode  # noqa: E402
from latent_controller.world_model import WorldModel  # noqa: E402

OPTIMISERS = ("excitations", "latents", "offset")


def settle(env, ctrl: LatentController, seed: int, steps: int) -> np.ndarray:
    """Stand ``steps`` control steps from reset ``seed`` under the rest goal (:func:`probe.run_episode`); the
    env is left there. Returns the sim state."""
    ep = run_episode(env, ctrl, {"speed": 0.0, "direction": 0.0, "facing": 0.0}, seed, steps, record=steps)
    if not ep.full:
        raise RuntimeError(f"the controller fell within --settle from reset seed {seed}")
    return ep.states[-1]


def rollout(wm: WorldModel, ctrl: LatentController, s0: torch.Tensor, goal: torch.Tensor, T: int,
            excitations: torch.Tensor | None = None, latent_offset: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """World-model states (T + 1, S) and excitations (T, A): open loop on ``excitations`` (T, A), or
    closed loop through the controller's mean latent plus ``latent_offset`` (T or 1, latent_dim)."""
    lay = wm.layout
    s, states, acts = s0[None], [s0], []
    for t in range(T):
        if excitations is not None:
            a = excitations[t][None]
        else:  # the offset enters where the latent noise does: z = mu_prior + delta_mu + offset
            a, _ = ctrl.policy_step(sf.state_features(s, lay), sf.goal_features(s, goal[None], lay), sample=False,
                                    noise=latent_offset[min(t, len(latent_offset) - 1)])
        s, _ = wm(s, a)
        states.append(s[0])
        acts.append(a[0])
    return torch.stack(states), torch.stack(acts)


def reach(wm: WorldModel, ctrl: LatentController, s0: torch.Tensor, g_rest: torch.Tensor, g_asked: torch.Tensor,
          a0: torch.Tensor, optimiser: str, T: int, iters: int, lr: float, up_weight: float = 5.0) -> dict[str, Any]:
    """One optimiser's result (see the module docstring); ``a0`` (T, A) starts ``excitations``."""
    lay = wm.layout
    target = g_asked[POSTURE_START:]
    d_posture = target - g_rest[POSTURE_START:]
    if optimiser == "excitations":
        param = torch.logit(a0.clamp(1e-4, 1 - 1e-4)).clone().requires_grad_(True)
        run = lambda p: rollout(wm, ctrl, s0, g_rest, T, excitations=torch.sigmoid(p))  # noqa: E731
    elif optimiser in ("latents", "offset"):
        param = torch.zeros((T if optimiser == "latents" else 1, 1, ctrl.latent_dim), requires_grad=True)
        run = lambda p: rollout(wm, ctrl, s0, g_rest, T, latent_offset=p)  # noqa: E731
    else:
        raise ValueError(f"unknown optimiser {optimiser!r} (valid: {', '.join(OPTIMISERS)})")
    def loss_of(states: torch.Tensor) -> torch.Tensor:
        rot = sf.split(states, lay)[1]
        return (sf.posture(states, lay)[T // 2:] - target).abs().sum(-1).mean() + up_weight * (1 - rot[:, 0, 2, 2]).mean()

    with torch.no_grad():
        start_states, _ = run(param)  # excitations start at a0, latent offsets at 0: the controller's own rollout
        base = sf.posture(start_states, lay)
    opt = torch.optim.Adam([param], lr=lr)
    for _ in range(iters):
        loss = loss_of(run(param)[0])
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        states, acts = run(param)
        post = sf.posture(states, lay)
    out = {"loss_start": float(loss_of(start_states)), "loss": float(loss_of(states)),
           "response_model_mid": posture_response(post[T // 2], base[T // 2], d_posture),
           "response_model_end": posture_response(post[T], base[T], d_posture)}
    if optimiser == "excitations":
        out["excitation_change"] = float((acts - a0).abs().mean())
        out["excitations"] = acts.numpy()
    else:
        out["offset_norm"] = float(param.detach().norm(dim=-1).mean())
    return out


def play_open_loop(env, ctrl: LatentController, seed: int, settle_steps: int, excitations: np.ndarray) -> list[np.ndarray]:
    """MuJoCo sim states after ``settle`` (same seed: the same state), then ``excitations`` played open loop."""
    settle(env, ctrl, seed, settle_steps)
    states = []
    for a in excitations:
        _, _, terminated, _, info = env.step(a)
        states.append(np.array(info["sim_state"], dtype=np.float64))
        if terminated:
            break
    return states


@cli_main
def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", required=True, help="training checkpoint (carries the world model; read only)")
    p.add_argument("--postures", default="bent_elbows,crouch", help="comma-separated names from configs/evaluation/postures.yaml")
    p.add_argument("--optimisers", default=",".join(OPTIMISERS), help=f"comma-separated, of {', '.join(OPTIMISERS)}")
    p.add_argument("--seed", type=int, default=0, help="reset seed (default 0)")
    p.add_argument("--settle", type=float, default=2.0, help="seconds standing under the rest goal first (default 2)")
    p.add_argument("--steps", type=int, default=33, help="control steps of the window (default 33, ~1 s)")
    p.add_argument("--iters", type=int, default=150, help="Adam steps per optimiser (default 150)")
    p.add_argument("--lr", type=float, default=None, help="Adam learning rate (default 0.05 on logits, 0.02 on latents)")
    p.add_argument("--json", default=None, help="also write the results here")
    args = p.parse_args(argv)
    optimisers = args.optimisers.split(",")
    bad = [o for o in optimisers if o not in OPTIMISERS]
    if bad or args.steps < 2 or args.iters < 1:
        raise SystemExit(f"--optimisers takes {', '.join(OPTIMISERS)} (got {', '.join(bad)}); --steps >= 2, --iters >= 1"
                         if bad else "--steps must be >= 2 and --iters >= 1")

    import gymnasium as gym

    from latent_controller.evaluation.config import posture_conditions
    from latent_controller.trainer import Trainer

    trainer = Trainer.from_checkpoint(args.checkpoint)
    ctrl, wm = trainer.judged_controller, trainer.world_model
    ctrl.eval()
    wm.eval()
    for q in (*ctrl.parameters(), *wm.parameters()):
        q.requires_grad_(False)
    conditions = posture_conditions(trainer.config["env"]["character"], None)
    names = args.postures.split(",")
    unknown = [n for n in names if n not in conditions]
    if unknown:
        raise SystemExit(f"unknown posture(s) {', '.join(unknown)}; the {trainer.config['env']['character']}'s: {', '.join(conditions)}")
    env = gym.make(trainer.config["env"]["id"], **trainer.config["env"]["kwargs"])
    u = env.unwrapped
    k0 = int(round(args.settle / u.dt))
    results: list[dict[str, Any]] = []
    try:
        for name in names:
            s_np = settle(env, ctrl, args.seed, k0)
            s0 = sf.recenter(torch.tensor(s_np, dtype=torch.float32)[None], wm.layout)[0]
            g_rest = torch.tensor(u.goal_vector, dtype=torch.float32)
            u.set_goal(speed=0.0, pose=conditions[name])
            g_asked = torch.tensor(u.goal_vector, dtype=torch.float32)
            with torch.no_grad():  # the controller's own excitations under the rest goal: the open-loop start
                _, a0 = rollout(wm, ctrl, s0, g_rest, args.steps, latent_offset=torch.zeros(1, 1, ctrl.latent_dim))
            for o in optimisers:
                lr = args.lr if args.lr is not None else (0.05 if o == "excitations" else 0.02)
                r = reach(wm, ctrl, s0, g_rest, g_asked, a0, o, args.steps, args.iters, lr)
                row = {"posture": name, "optimiser": o, **{k: v for k, v in r.items() if k != "excitations"}}
                if o == "excitations":
                    rest_sim = play_open_loop(env, ctrl, args.seed, k0, a0.numpy())
                    asked_sim = play_open_loop(env, ctrl, args.seed, k0, r["excitations"])
                    n = min(len(rest_sim), len(asked_sim))
                    d_posture = g_asked[POSTURE_START:] - g_rest[POSTURE_START:]
                    sim = lambda st, k: sf.posture(torch.tensor(st[k - 1], dtype=torch.float32)[None], wm.layout)[0]  # noqa: E731
                    row["mujoco_steps_up"] = n
                    for key, k in (("mid", args.steps // 2), ("end", args.steps)):
                        row[f"response_mujoco_{key}"] = posture_response(sim(asked_sim, k), sim(rest_sim, k), d_posture) if k <= n else float("nan")
                results.append(row)
                print(json.dumps(row))
    finally:
        env.close()
        trainer.close()
    print("\n| posture | optimiser | model response, mid / end | MuJoCo response, mid / end (steps up) | latent offset norm |")
    print("|---|---|---|---|---|")
    for r in results:
        mj = (f"{r['response_mujoco_mid']:.2f} / {r['response_mujoco_end']:.2f} ({r['mujoco_steps_up']} of {args.steps})"
              if "mujoco_steps_up" in r else "–")
        off = f"{r['offset_norm']:.2f}" if "offset_norm" in r else "–"
        print(f"| {r['posture']} | {r['optimiser']} | {r['response_model_mid']:.2f} / {r['response_model_end']:.2f} | {mj} | {off} |")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"checkpoint": args.checkpoint, "seed": args.seed, "settle_s": args.settle,
                                               "steps": args.steps, "iters": args.iters, "results": results}, indent=1))


if __name__ == "__main__":
    main()
