"""Command line: PPO learning curves of task training runs, side by side.

    python -m tasks.curves runs/navigate-humanoid runs/nav-h-offset --labels direction prior_offset --out curves.png

Each run is a ``python -m tasks.navigate|ribbon`` output folder (its ``monitor/`` and ``tb/``).
Also prints one line per run: success over the last ``--window`` episodes and the spread of PPO's
approx. KL and clip fraction, the numbers a settings comparison is read by.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

from tasks.plots import plot_learning_curves, run_summary


def main(argv: Sequence[str] | None = None) -> Path:
    p = argparse.ArgumentParser(prog="python -m tasks.curves", description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", help="training output folders")
    p.add_argument("--labels", nargs="+", help="one label per run (default: the folder names)")
    p.add_argument("--window", type=int, default=20, help="moving average over this many episodes")
    p.add_argument("--out", default="learning_curves.png", help="PNG to write")
    args = p.parse_args(argv)
    labels = args.labels or [Path(r).name for r in args.runs]
    if len(labels) != len(args.runs) or len(set(labels)) != len(labels):
        p.error(f"--labels: need {len(args.runs)} distinct labels, got {labels}")
    for r in args.runs:
        if not (Path(r) / "monitor").is_dir():
            p.error(f"{r}: not a task training folder (no monitor/ inside)")
    if args.window < 1:
        p.error(f"--window must be >= 1, got {args.window}")
    png = plot_learning_curves(dict(zip(labels, args.runs)), args.out, window=args.window)
    print(f"{'run':>20}  {'steps':>9}  {'episodes':>8}  {'success(last)':>13}  {'KL median':>9}  {'KL p90':>9}  "
          f"{'KL max':>9}  {'clip median':>11}")
    for label, run in zip(labels, args.runs):
        r = run_summary(run, window=args.window)
        print(f"{label:>20}  {r['steps']:9.0f}  {r['episodes']:8.0f}  {r['success_last']:13.3f}  {r['kl_median']:9.3g}  "
              f"{r['kl_p90']:9.3g}  {r['kl_max']:9.3g}  {r['clip_median']:11.3f}")
    print(f"learning curves: {png}")
    return png


if __name__ == "__main__":
    main()
