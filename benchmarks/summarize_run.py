"""Summarise a training run's ``metrics.jsonl`` as a markdown table of windowed means.

``python benchmarks/summarize_run.py runs/chimanoid [--window 50]``: per window of iterations the
collected fall rate, episode length (control steps), |speed error| (m/s) and metabolic rate
(W/kg) measured in the simulator, the world model's 8-step velocity error (data std units), the
policy objective and its vel / height / up terms, and seconds per iteration.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

COLUMNS = [
    ("collect/fall_rate", "fall rate"), ("collect/episode_length", "ep. length"),
    ("collect/speed_error", "speed err"), ("collect/energy", "W/kg"), ("wm/errk_vel", "WM vel err (8-step)"),
    ("policy/objective", "objective"), ("policy/term_vel", "vel"), ("policy/term_height", "height"),
    ("policy/term_up", "up"), ("time/total", "s/iter"),
]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir")
    p.add_argument("--window", type=int, default=50)
    args = p.parse_args()
    rows = [json.loads(line) for line in open(Path(args.run_dir) / "metrics.jsonl")]
    print("| iterations | " + " | ".join(name for _, name in COLUMNS) + " |")
    print("|---" * (len(COLUMNS) + 1) + "|")
    for start in range(0, len(rows), args.window):
        chunk = rows[start:start + args.window]
        cells = []
        for key, _ in COLUMNS:
            vals = [r[key] for r in chunk if r.get(key) is not None and not math.isnan(r[key])]
            cells.append(f"{sum(vals) / len(vals):.3f}" if vals else "–")
        first, last = int(chunk[0]["iteration"]), int(chunk[-1]["iteration"])
        print(f"| {first}–{last} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
