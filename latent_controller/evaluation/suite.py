"""The whole evaluation of a controller (:func:`evaluate`): runs the selected sections with a progress
bar, draws their plots and writes ``metrics.json`` and ``metrics.md`` (plus the demo video with
``video=True``) to the output folder.
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any, Sequence

from latent_controller.evaluation.config import SECTIONS, EvalConfig, default_speeds, posture_conditions
from latent_controller.evaluation.measures import (
    measure_direction,
    measure_energy_gait,
    measure_latent_space,
    measure_posture,
    measure_robustness,
    measure_speed_tracking,
    measure_throughput,
)
from latent_controller.evaluation.plots import plot_direction, plot_energy, plot_gait_diagram, plot_posture, plot_speed_tracking
from latent_controller.evaluation.report import json_safe, markdown_report
from latent_controller.evaluation.runner import Decode, Policy, make_env
from latent_controller.evaluation.targets import targets
from latent_controller.evaluation.video import record_video


def evaluate(character: str, policy: Policy, out_dir: str | Path, *, config: EvalConfig | None = None,
             env=None, decode: Decode | None = None, state_dim: int | None = None, latent_dim: int | None = None,
             checkpoint: str | None = None, seed: int = 0, video: bool = False, quick: bool = False,
             sections: Sequence[str] = SECTIONS, progress: bool = True, max_goal_turn: float | None = None,
             postures_file: str | Path | None = None) -> dict:
    """Run the selected sections, write metrics.json, metrics.md and plots to ``out_dir``, and
    return the metrics. The latent-space section runs only with ``decode``, ``state_dim`` and
    ``latent_dim``. ``max_goal_turn`` (rad) is the policy's goal-turn bound, recorded in the metrics
    (the policy applies it; None: not a bounded controller). ``postures_file``: the runtime target postures
    (default ``configs/evaluation/postures.yaml``)."""
    from tqdm import tqdm

    cfg = config or (EvalConfig.quick() if quick else EvalConfig())
    bad = set(sections) - set(SECTIONS)
    if bad:
        raise ValueError(f"unknown section(s) {sorted(bad)}; valid: {list(SECTIONS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    own_env = env is None
    env = env if env is not None else make_env(character)
    u = env.unwrapped
    vmax = float(u.goal_ranges["speed"][1])
    speeds = tuple(cfg.speeds) if cfg.speeds is not None else default_speeds(character, vmax)
    has_latent = decode is not None and state_dim is not None and latent_dim is not None
    postures = posture_conditions(character, postures_file) if "posture" in sections else {}
    todo = {
        "speed": len(speeds), "direction": len(cfg.turn_angles_deg), "robustness": cfg.robust_episodes,
        "energy_gait": 2 * len(cfg.gait_speeds), "posture": len(postures) * len(cfg.posture_speeds) * cfg.posture_episodes,
        "latent": cfg.latent_n if has_latent else 0, "throughput": 1,
    }
    total = sum(todo[s] for s in sections) + (1 if video else 0)
    m: dict[str, Any] = {"character": character, "checkpoint": checkpoint, "seed": seed, "quick": quick,
                         "max_goal_turn": None if max_goal_turn is None else float(max_goal_turn),
                         "config": asdict(cfg) | {"speeds": list(speeds)}}
    plots: list[str] = []
    title = character
    with tqdm(total=total, desc=f"evaluate {character}", disable=not progress, file=sys.stderr) as bar:
        if "speed" in sections:
            bar.set_postfix_str("speed tracking")
            m["speed_tracking"] = measure_speed_tracking(env, policy, speeds, cfg, seed=seed * 1000 + 0,
                                                         energy=cfg.track_energy, progress=bar)
            plot_speed_tracking(m["speed_tracking"], out / "speed_tracking.png", title)
            plots.append("speed_tracking.png")
        if "direction" in sections:
            bar.set_postfix_str("direction")
            m["direction"] = measure_direction(env, policy, cfg, seed=seed * 1000 + 100, progress=bar)
            plot_direction(m["direction"], out / "direction.png", title)
            plots.append("direction.png")
        if "robustness" in sections:
            bar.set_postfix_str("robustness")
            sm = cfg.robust_speed_max if cfg.robust_speed_max is not None else max(speeds)
            m["robustness"] = measure_robustness(env, policy, cfg, min(sm, vmax), seed=seed * 1000 + 200, progress=bar)
        if "energy_gait" in sections:
            bar.set_postfix_str("energy and gait")
            eg = measure_energy_gait(env, policy, cfg, seed=seed * 1000 + 300, progress=bar)
            m["energy_gait"] = eg
            plot_energy(eg, out / "energy.png", title)
            plots.append("energy.png")
            for key, tr in eg["_traces"].items():
                name = f"gait_{key}.png"
                plot_gait_diagram(tr["contacts"], tr["names"], tr["dt"], out / name, f"{title}: {key}")
                plots.append(name)
        if "posture" in sections and postures:
            bar.set_postfix_str("target posture")
            m["posture"] = measure_posture(env, policy, cfg, postures, seed=seed * 1000 + 500, progress=bar)
            plot_posture(m["posture"], out / "posture.png", title)
            plots.append("posture.png")
        if "latent" in sections:
            if has_latent:
                bar.set_postfix_str("latent space")
                m["latent_space"] = measure_latent_space(env, decode, int(state_dim), int(latent_dim), cfg,
                                                         seed=seed * 1000 + 400, progress=bar)
            else:
                m["latent_space"] = None
        if "throughput" in sections:
            bar.set_postfix_str("throughput")
            m["throughput"] = measure_throughput(env, policy, cfg.throughput_steps, seed=seed)
            bar.update(1)
        if video:
            bar.set_postfix_str("video")
            m["video"] = record_video(character, policy, out, cfg, seed=seed)
            bar.update(1)
    if own_env:
        env.close()
    for key in ("speed_tracking", "direction", "robustness", "energy_gait", "posture", "latent_space", "throughput"):
        m.setdefault(key, None)
    m["targets"] = targets(character, m)
    m["plots"] = plots
    m = json_safe(m)
    (out / "metrics.json").write_text(json.dumps(m, indent=2, allow_nan=False))
    (out / "metrics.md").write_text(markdown_report(m))
    return m
