"""Command line: render what random latents make a character do.

    python -m latent_controller.sample --character NAME --video out.mp4 [--checkpoint PATH]
        [--seconds-per-latent 3] [--n 6] [--seed 0]

Draws ``--n`` random unit latents (uniform on the sphere) and holds each for
``--seconds-per-latent`` seconds, decoding it into muscle excitations every control step
(``LatentActionWrapper``), and writes the rendered frames (tracking camera) to an MP4. A fall
resets the character and the next latent starts. Without ``--checkpoint`` the pretrained
controller of the character is used (``latent_controller.load_pretrained``).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from latent_controller.file_checks import cli_main


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m latent_controller.sample", description=__doc__.split("\n\n")[0])
    p.add_argument("--character", required=True, help="character name (configs/characters)")
    p.add_argument("--video", required=True, metavar="OUT.mp4", help="output video")
    p.add_argument("--checkpoint", default=None, help="LatentController .pt (default: the pretrained one)")
    p.add_argument("--seconds-per-latent", type=float, default=3.0)
    p.add_argument("--n", type=int, default=6, help="number of latents")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--width", type=int, default=480)
    p.add_argument("--height", type=int, default=360)
    return p


def random_unit_latents(n: int, dim: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` latents uniform on the unit sphere of ``dim`` dimensions."""
    z = rng.normal(size=(n, dim))
    return (z / np.linalg.norm(z, axis=1, keepdims=True)).astype(np.float32)


@cli_main
def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    args = build_parser().parse_args(argv)
    if args.n < 1 or args.seconds_per_latent <= 0:
        raise SystemExit("--n must be >= 1 and --seconds-per-latent > 0")
    os.environ.setdefault("MUJOCO_GL", "egl")
    import imageio.v2 as imageio

    import freemusco_envs  # noqa: F401
    from freemusco_envs.locomotion import LocomotionEnv
    from latent_controller import load_controller
    from latent_controller.threads import limit_threads
    from latent_controller.wrappers import LatentActionWrapper

    limit_threads(1)
    try:
        ctrl, _ = load_controller(args.character, args.checkpoint)
    except FileNotFoundError as e:
        raise SystemExit(f"{e}\n(or pass --checkpoint PATH)") from None
    loco = LocomotionEnv(character=args.character, render_mode="rgb_array", width=args.width, height=args.height)
    env = LatentActionWrapper(loco, ctrl)
    rng = np.random.default_rng(args.seed)
    latents = random_unit_latents(args.n, env.latent_dim, rng)
    steps = max(1, int(round(args.seconds_per_latent / loco.dt)))
    fps = int(round(1.0 / loco.dt))
    out = Path(args.video)
    out.parent.mkdir(parents=True, exist_ok=True)
    env.reset(seed=args.seed)
    falls, frames = 0, 0
    with imageio.get_writer(str(out), fps=fps, macro_block_size=1) as w:
        for i, z in enumerate(latents):
            for _ in range(steps):
                _, _, term, trunc, _ = env.step(z)
                w.append_data(loco.render())
                frames += 1
                if term or trunc:
                    falls += int(term)
                    env.reset()
                    break  # next latent from a fresh start
            print(f"latent {i + 1}/{args.n} done", file=sys.stderr)
    env.close()
    print(f"wrote {out} ({frames} frames at {fps} fps; {falls} falls)")
    return {"video": str(out), "frames": frames, "falls": falls, "latents": latents}


if __name__ == "__main__":
    main()
