"""Render a character: ``python -m freemusco_envs.show humanoid --out humanoid.png`` (rest pose) or
``--out clip.mp4`` (a short clip under constant random excitations, to see the body move)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m freemusco_envs.show", description=__doc__)
    parser.add_argument("character", help="character name (configs/characters/<name>.yaml) or a spec path")
    parser.add_argument("--out", required=True, help="output .png (rest pose) or .mp4/.gif (clip)")
    parser.add_argument("--seconds", type=float, default=3.0, help="clip length")
    parser.add_argument("--excitation", type=float, default=0.15, help="mean muscle excitation of the clip")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    import imageio.v2 as imageio
    import numpy as np

    from freemusco_envs.locomotion import LocomotionEnv

    env = LocomotionEnv(args.character, render_mode="rgb_array", width=args.width, height=args.height,
                        random_initial_heading=False, reset_noise_scale=0.0)
    env.reset(seed=args.seed)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".png":
        imageio.imwrite(out, env.render())
    else:
        rng = np.random.default_rng(args.seed)
        action = np.clip(rng.normal(args.excitation, 0.05, env.n_muscles), 0, 1)
        frames = [env.render()]
        for _ in range(int(args.seconds / env.dt)):
            _, _, terminated, _, _ = env.step(action)
            frames.append(env.render())
            if terminated:
                break
        fps = env.metadata["render_fps"]
        if out.suffix.lower() == ".gif":
            imageio.mimsave(out, frames, duration=1.0 / fps)
        else:
            imageio.mimsave(out, frames, fps=fps)
    env.close()
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
