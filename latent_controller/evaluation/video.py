"""The demo video of a controller (:func:`record_video`): stand, speed ramps, a 90-degree turn, slow
down; written as ``demo.mp4``, ``demo.gif`` and a still ``demo.png``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from latent_controller.evaluation.config import EvalConfig
from latent_controller.evaluation.runner import Policy, Runner, make_env, wrap_angle


def mp4_writer(path: str | Path, fps: int, macro_block_size: int = 16) -> Any:
    """An imageio MP4 writer (``append_data(frame)``; use it as a context manager). Frames whose
    sides are not multiples of ``macro_block_size`` are resized to them (H.264 wants 16)."""
    import imageio.v2 as imageio

    return imageio.get_writer(str(path), fps=fps, macro_block_size=macro_block_size)


def record_video(character: str, policy: Policy, out_dir: Path, cfg: EvalConfig, seed: int = 0) -> dict:
    """A demo (stand, speed ramps, a 90-degree turn, slow down) to demo.mp4, demo.gif, demo.png."""
    import imageio.v2 as imageio

    w, h = cfg.video_size
    env = make_env(character, render_mode="rgb_array", width=w, height=h)
    r = Runner(env, policy)
    r.reset(seed)
    vmax = min(2.5, r.u.goal_ranges["speed"][1])
    T = cfg.video_s
    n = r.steps(T)

    def goal_at(t: float) -> dict:
        f = t / T
        if f < 0.1:
            return {"speed": 0.0, "direction": r.yaw0}
        if f < 0.35:
            return {"speed": 1.3 * (f - 0.1) / 0.25, "direction": r.yaw0}
        if f < 0.55:
            return {"speed": 1.3 + (vmax - 1.3) * (f - 0.35) / 0.2, "direction": r.yaw0}
        if f < 0.8:
            return {"speed": 1.3, "direction": float(wrap_angle(r.yaw0 + math.pi / 2))}
        return {"speed": max(0.0, 1.3 * (1.0 - (f - 0.8) / 0.15)), "direction": float(wrap_angle(r.yaw0 + math.pi / 2))}

    frames = []
    for k in range(n):
        r.set_goal(**goal_at(k * r.dt))
        if not r.run(1):
            break
        frames.append(np.asarray(r.u.render()).copy())
    env.close()
    fps = int(round(1.0 / r.dt))
    out = {"frames": len(frames), "fps": fps}
    if not frames:
        return out
    with mp4_writer(out_dir / "demo.mp4", fps) as w:
        for f in frames:
            w.append_data(f)
    step = 3
    imageio.mimwrite(out_dir / "demo.gif", [f[::2, ::2] for f in frames[::step]], duration=step / fps, loop=0)
    imageio.imwrite(out_dir / "demo.png", frames[min(len(frames) - 1, int(0.45 * len(frames)))])
    out.update({"mp4": "demo.mp4", "gif": "demo.gif", "still": "demo.png"})
    return out
