"""Plot the in-MuJoCo probes of training runs against iterations or training hours.

    python benchmarks/plot_probes.py runs/h9-s0b runs/h9-s0d --labels "4b" "4d" --out docs/img/balance_probes.png
    python benchmarks/plot_probes.py runs/t18-s0 --x hours --logged docs/data/muscle_balance_probes.csv \
        --out docs/img/torque_vs_muscle_balance.png

Reads each run's ``metrics.jsonl`` and draws, per run, the probe's stand time (solid) and walk
time (dashed) from reset, the walk probe's speed error while up, and the world model's on-policy
up-axis error at the policy horizon.
Training hours are the cumulative ``time/total`` of the iterations (probes excluded).
``--logged`` adds rows of runs whose metrics are not on this machine (a CSV with columns
``label, iteration, hours, stand, walk``, taken from the training log; no model error).
Prints the probe rows as a markdown table too.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import yaml

from latent_controller.evaluation.plots import pyplot

plt = pyplot()


def probe_rows(run: Path) -> list[dict]:
    """The probe rows of a run, each with ``hours`` (cumulative training time up to it)."""
    rows, hours = [], 0.0
    for line in open(run / "metrics.jsonl"):
        r = json.loads(line)
        t = r.get("time/total")
        if t is not None and math.isfinite(t):
            hours += t / 3600.0
        if r.get("probe/stand_time_up") is not None:
            rows.append({**r, "hours": hours})
    return rows


def logged_rows(path: Path) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            out.setdefault(r["label"], []).append({"iteration": int(r["iteration"]), "hours": float(r["hours"]),
                                                   "probe/stand_time_up": float(r["stand"]),
                                                   "probe/walk_time_up": float(r["walk"])})
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="*", type=Path)
    p.add_argument("--labels", nargs="*", default=None)
    p.add_argument("--x", choices=("iteration", "hours"), default="iteration")
    p.add_argument("--logged", type=Path, default=None, help="CSV of logged probe rows (label,iteration,hours,stand,walk)")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    labels = args.labels or [r.name for r in args.runs]
    if len(labels) != len(args.runs):
        p.error(f"{len(labels)} labels for {len(args.runs)} runs")
    series: list[tuple[str, list[dict], str | None]] = []
    for run, label in zip(args.runs, labels):
        rows = probe_rows(run)
        if not rows:
            raise SystemExit(f"{run}: no probe rows in metrics.jsonl")
        horizon = yaml.safe_load(open(run / "config.yaml"))["policy"]["horizon"]
        series.append((label, rows, f"wm/onpolicy_up_{horizon}"))
    if args.logged is not None:
        series += [(label, rows, None) for label, rows in logged_rows(args.logged).items()]
    if not series:
        p.error("give at least one run or --logged")
    fig, (ax, ax_err, ax2) = plt.subplots(1, 3, figsize=(15, 4))
    print("| run | iteration | hours | stand (s) | walk 1 m/s (s) | walk speed error (m/s) | on-policy up error @horizon |")
    print("|---|---|---|---|---|---|---|")
    for label, rows, up_key in series:
        x = [r[args.x] for r in rows]
        line, = ax.plot(x, [r["probe/stand_time_up"] for r in rows], "-o", ms=3, label=f"{label} stand")
        ax.plot(x, [r["probe/walk_time_up"] for r in rows], "--", color=line.get_color(), label=f"{label} walk")
        speed_err = [r.get("probe/walk_speed_error") for r in rows]
        speed_err = [math.nan if v is None else v for v in speed_err]
        if not all(math.isnan(v) for v in speed_err):
            ax_err.plot(x, speed_err, "-o", ms=3, color=line.get_color(), label=label)
        if up_key is not None:
            ax2.plot(x, [r[up_key] for r in rows], "-o", ms=3, color=line.get_color(), label=label)
        for r, se in zip(rows, speed_err):
            err = "–" if up_key is None else f"{r[up_key]:.3f}"
            print(f"| {label} | {int(r['iteration'])} | {r['hours']:.2f} | {r['probe/stand_time_up']:.2f} | "
                  f"{r['probe/walk_time_up']:.2f} | {'–' if math.isnan(se) else f'{se:.2f}'} | {err} |")
    xlabel = "iteration" if args.x == "iteration" else "training time (h, probes excluded)"
    ax.set(xlabel=xlabel, ylabel="time up from reset (s)", title="in-MuJoCo probe (10 s episodes)")
    ax.axhline(10, color="k", lw=0.5)
    ax.legend(fontsize=7)
    ax_err.set(xlabel=xlabel, ylabel="|speed - 1 m/s| while up (m/s)", title="walk probe: speed error (M2: <= 0.2)")
    ax_err.axhline(0.2, color="k", lw=0.5)
    if ax_err.lines:
        ax_err.legend(fontsize=7)
    ax2.set(xlabel=xlabel, ylabel="|up_z model - up_z MuJoCo|", title="world model, on-policy, at the horizon")
    if ax2.lines:
        ax2.legend(fontsize=7)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
