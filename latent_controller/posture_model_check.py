"""Does a controller ask for a target posture, and does its world model think it gets it?

The runtime posture measure (``evaluate --sections posture``) finds the humanoid ignoring asked
postures. Two causes look the same there: the encoder does not hear the posture goal (the decoder's
excitations do not change), or it does and the world model, through which the policy was trained,
predicts a posture change that MuJoCo does not make. This tool tells them apart. For each named
posture of ``configs/evaluation/postures.yaml`` and each speed goal, an episode walks (or stands)
under the rest-posture goal for ``settle_s``; at that state the goal switches to the posture, and
from the same state the run goes on under the rest goal (the same reset seed: both runs are one
run up to the switch). Per branch and step k after the switch, in MuJoCo and in the world model
rolled out closed-loop with the controller from the switch's state (the same latent noise):

- ``response``: the share of the asked posture change realised, along its direction in the posture
  features (the body orientations L_pose compares): ``<p_asked - p_rest_goal, dP> / |dP|^2`` with
  dP the asked posture's features less the rest posture's (1: reached, 0: ignored);
- ``model_error``: mean |posture features, model - MuJoCo| under the asked goal;

and at the switch's state the encoder's answer (:meth:`LatentController.goal_change`): the decoded
excitations' relative change and the latent's angle, against a 0.5 m/s change of the speed goal at the
same states for scale.

    python -m latent_controller.posture_model_check --checkpoint runs/RUN/latest.pt --json out.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import torch

from freemusco_envs.goals import POSTURE_START
from latent_controller import state_features as sf
from latent_controller.controller import LatentController
from latent_controller.file_checks import cli_main
from latent_controller.probe import model_rollout, episode_noise, run_episode
from latent_controller.world_model import WorldModel


def posture_response(p: torch.Tensor, p_rest_goal: torch.Tensor, d_posture: torch.Tensor) -> float:
    """Share of the asked change ``d_posture`` that ``p`` realised from ``p_rest_goal`` (along it)."""
    den = float((d_posture * d_posture).sum())
    return float(((p - p_rest_goal) * d_posture).sum()) / den if den > 0 else math.nan


def check_condition(env, ctrl: LatentController, wm: WorldModel, targets: dict[str, float], speed: float,
                    seed: int, settle_s: float, steps: list[int]) -> dict[str, Any] | None:
    """One episode pair (rest goal, then ``targets`` asked at ``settle_s``) from reset ``seed``;
    ``None`` when either branch fell before the last of ``steps``."""
    u = env.unwrapped
    lay = wm.layout
    k0 = int(round(settle_s / u.dt))
    T = max(steps)
    base = {"speed": float(speed), "direction": 0.0, "facing": 0.0}
    rest = run_episode(env, ctrl, base, seed, k0 + T, k0 + T)
    asked = run_episode(env, ctrl, base, seed, k0 + T, k0 + T, switch=(k0, {**base, "pose": targets}))
    g_asked = np.array(u.goal_vector, dtype=np.float64)  # the goal in force at the end: the asked one
    if len(rest.states) < k0 + T + 1 or len(asked.states) < k0 + T + 1:
        return None
    if not np.allclose(rest.states[k0], asked.states[k0]):
        raise RuntimeError("the two branches differ before the switch: the episode is not deterministic")
    dev = next(wm.parameters()).device
    s0 = torch.tensor(rest.states[k0], dtype=torch.float32, device=dev)[None]
    s0 = sf.recenter(s0, lay)
    goals = {"rest": torch.tensor(rest.goal_vector, dtype=torch.float32, device=dev)[None],
             "asked": torch.tensor(g_asked, dtype=torch.float32, device=dev)[None]}
    noise = episode_noise(ctrl, [seed, seed], k0 + T)  # both branches replay the episode's latent noise
    noise = None if noise is None else noise[k0:k0 + T]
    traj = model_rollout(wm, ctrl, s0.expand(2, -1), torch.cat([goals["rest"], goals["asked"]]), T, noise)
    model = {"rest": sf.posture(traj[:, 0], lay), "asked": sf.posture(traj[:, 1], lay)}
    sim = {b: sf.posture(torch.tensor(np.stack(ep.states[k0:k0 + T + 1]), dtype=torch.float32, device=dev), lay)
           for b, ep in (("rest", rest), ("asked", asked))}
    d_post = goals["asked"][0, POSTURE_START:] - goals["rest"][0, POSTURE_START:]
    out: dict[str, Any] = {"seed": seed, "speed_goal": float(speed), "steps": {}}
    for k in steps:
        out["steps"][str(k)] = {
            "response_mujoco": posture_response(sim["asked"][k], sim["rest"][k], d_post),
            "response_model": posture_response(model["asked"][k], model["rest"][k], d_post),
            "model_error": float((model["asked"][k] - sim["asked"][k]).abs().mean()),
            "model_error_rest_goal": float((model["rest"][k] - sim["rest"][k]).abs().mean()),
        }
    with torch.no_grad():
        state_f = sf.state_features(s0, lay)
        ga, gb = (sf.goal_features(s0, goals[b], lay) for b in ("rest", "asked"))
        faster = goals["rest"].clone()
        faster[..., 0] += 0.5  # the goal's world-frame velocity; ``base``'s direction 0 is +x
        out["encoder"] = ctrl.goal_change(state_f, ga, gb)
        out["encoder_speed_plus_0_5"] = ctrl.goal_change(state_f, ga, sf.goal_features(s0, faster, lay))
    return out


def check(env, ctrl: LatentController, wm: WorldModel, conditions: dict[str, dict[str, float]],
          speeds: list[float], episodes: int, seed: int, settle_s: float, steps: list[int]) -> dict[str, Any]:
    """:func:`check_condition` for every condition, speed goal and episode; the per-condition means."""
    rows, summary = [], []
    for name, targets in conditions.items():
        for v in speeds:
            eps = [check_condition(env, ctrl, wm, targets, v, seed + e, settle_s, steps) for e in range(episodes)]
            up = [r for r in eps if r is not None]
            for r in up:
                rows.append({"condition": name, **r})
            mean = lambda f: float(np.mean([f(r) for r in up])) if up else math.nan  # noqa: E731
            summary.append({
                "condition": name, "speed_goal": float(v), "episodes": episodes, "fell": episodes - len(up),
                "encoder_effect": mean(lambda r: r["encoder"]["effect"]),
                "encoder_angle_deg": mean(lambda r: r["encoder"]["angle_deg"]),
                "speed_effect": mean(lambda r: r["encoder_speed_plus_0_5"]["effect"]),
                "speed_angle_deg": mean(lambda r: r["encoder_speed_plus_0_5"]["angle_deg"]),
                **{f"{q}_{k}": mean(lambda r, q=q, k=k: r["steps"][str(k)][q]) for k in steps
                   for q in ("response_mujoco", "response_model", "model_error")},
            })
    return {"conditions": conditions, "speeds": speeds, "settle_s": settle_s, "steps": steps,
            "summary": summary, "per_episode": rows}


def format_table(result: dict[str, Any]) -> str:
    """The summary as a Markdown table."""
    k = result["steps"]
    head = ["posture", "speed", "fell", "encoder effect / angle", "speed +0.5 effect / angle"]
    head += [f"response MuJoCo / model @{s}" for s in k] + [f"model error @{s}" for s in k]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in result["summary"]:
        cells = [r["condition"], f"{r['speed_goal']:g}", f"{r['fell']} of {r['episodes']}",
                 f"{r['encoder_effect']:.3f} / {r['encoder_angle_deg']:.1f}°",
                 f"{r['speed_effect']:.3f} / {r['speed_angle_deg']:.1f}°"]
        cells += [f"{r[f'response_mujoco_{s}']:.2f} / {r[f'response_model_{s}']:.2f}" for s in k]
        cells += [f"{r[f'model_error_{s}']:.3f}" for s in k]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


@cli_main
def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog="Example: python -m latent_controller.posture_model_check "
                                       "--checkpoint checkpoints/in_progress/humanoid.pt --json runs/pmc.json")
    p.add_argument("--checkpoint", required=True, help="training checkpoint (it carries the world model; read only)")
    p.add_argument("--speeds", default="0,1", help="comma-separated speed goals, m/s (default 0,1)")
    p.add_argument("--episodes", type=int, default=2, help="episode pairs per posture and speed (default 2)")
    p.add_argument("--seed", type=int, default=0, help="first reset seed (default 0)")
    p.add_argument("--settle", type=float, default=2.0, help="seconds under the rest goal before the switch")
    p.add_argument("--steps", default="8,12,33", help="control steps after the switch to report (default 8,12,33)")
    p.add_argument("--postures", default=None, help="postures YAML (default configs/evaluation/postures.yaml)")
    p.add_argument("--json", default=None, help="write the result here")
    args = p.parse_args(argv)
    try:
        speeds = [float(x) for x in args.speeds.split(",")]
        steps = sorted({int(x) for x in args.steps.split(",")})
    except ValueError:
        raise SystemExit("--speeds and --steps take comma-separated numbers") from None
    if args.episodes < 1 or any(s < 1 for s in steps) or any(v < 0 for v in speeds):
        raise SystemExit("--episodes and --steps must be >= 1, --speeds >= 0")

    import gymnasium as gym

    from latent_controller.evaluation.config import posture_conditions
    from latent_controller.trainer import Trainer

    trainer = Trainer.from_checkpoint(args.checkpoint)  # a bad file: one line, before the trainer is built
    conditions = posture_conditions(trainer.config["env"]["character"], args.postures)
    if not conditions:
        raise SystemExit(f"no postures for {trainer.config['env']['character']} in the postures file")
    env_cfg = trainer.config["env"]
    env = gym.make(env_cfg["id"], **env_cfg["kwargs"])
    try:
        result = check(env, trainer.judged_controller, trainer.world_model, conditions, speeds, args.episodes,
                       args.seed, args.settle, steps)
    finally:
        env.close()
        trainer.close()
    result["checkpoint"] = str(args.checkpoint)
    result["iteration"] = trainer.iteration
    print(format_table(result))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
