"""Plot the in-MuJoCo probes of training runs against iterations.

    python benchmarks/plot_probes.py runs/h9-s0b runs/h9-s0d --labels "4b" "4d" --out docs/img/balance_probes.png

Reads each run's ``metrics.jsonl`` and draws, per run, the probe's stand time (solid) and walk
time (dashed) from reset, and the world model's on-policy up-axis error at the policy horizon.
Prints the probe rows as a markdown table too.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib
import yaml

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def probe_rows(run: Path) -> list[dict]:
    rows = [json.loads(line) for line in open(run / "metrics.jsonl")]
    return [r for r in rows if r.get("probe/stand_time_up") is not None]


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--labels", nargs="*", default=None)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    labels = args.labels or [r.name for r in args.runs]
    if len(labels) != len(args.runs):
        p.error(f"{len(labels)} labels for {len(args.runs)} runs")
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    print("| run | iteration | stand (s) | walk 1 m/s (s) | on-policy up error @horizon |")
    print("|---|---|---|---|---|")
    for run, label in zip(args.runs, labels):
        rows = probe_rows(run)
        if not rows:
            raise SystemExit(f"{run}: no probe rows in metrics.jsonl")
        it = [r["iteration"] for r in rows]
        horizon = yaml.safe_load(open(run / "config.yaml"))["policy"]["horizon"]
        up_key = f"wm/onpolicy_up_{horizon}"
        line, = ax.plot(it, [r["probe/stand_time_up"] for r in rows], "-o", ms=3, label=f"{label} stand")
        ax.plot(it, [r["probe/walk_time_up"] for r in rows], "--", color=line.get_color(), label=f"{label} walk")
        ax2.plot(it, [r[up_key] for r in rows], "-o", ms=3, color=line.get_color(), label=label)
        for r in rows:
            print(f"| {label} | {int(r['iteration'])} | {r['probe/stand_time_up']:.2f} | {r['probe/walk_time_up']:.2f} | "
                  f"{r[up_key]:.3f} |")
    ax.set(xlabel="iteration", ylabel="time up from reset (s)", title="in-MuJoCo probe (10 s episodes)")
    ax.axhline(10, color="k", lw=0.5)
    ax.legend(fontsize=7)
    ax2.set(xlabel="iteration", ylabel="|up_z model - up_z MuJoCo|", title="world model, on-policy, at the horizon")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
