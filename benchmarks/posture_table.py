"""Issue 18's runtime target posture, compared across controllers: one table and one plot.

    python benchmarks/posture_table.py --run LABEL METRICS [METRICS ...] [--run ...] [--plot out.png]

Each METRICS is a ``metrics.json`` of ``latent_controller.evaluate --sections posture`` (one per
evaluation seed). Per run and per asked posture and speed goal, over every episode of its files:
the error to the target (asked) and to the same target under the rest-pose goal, the response (the
share of the asked change the held angles realised; 1 reached, 0 ignored) as mean and range over the
episodes that stayed up, the speed reached, and the falls. The plot shows each episode's response.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Sequence

from latent_controller.evaluation.measures import spread
from ablation_table import fmt
from table_cli import emit, parser, pyplot, save

HEADER = ("| run | posture | speed goal | error asked (rad) | error, rest goal (rad) | response (mean, min–max) "
          "| speed asked / rest goal (m/s) | falls asked / rest goal |")


def episodes(files: Sequence[Path]) -> list[dict[str, Any]]:
    """Every posture episode of ``files``, each tagged with its file's evaluation seed."""
    out = []
    for f in files:
        m = json.loads(Path(f).read_text())
        if not (m.get("posture") or {}).get("per_episode"):
            raise SystemExit(f"{f}: no posture section (evaluate --sections posture)")
        out += [dict(e, seed=m.get("seed")) for e in m["posture"]["per_episode"]]
    return out


def rows(label: str, eps: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (posture, speed goal): the postures in the evaluation's order, each at its speed goals."""
    conds = list(dict.fromkeys(e["condition"] for e in eps))
    keys = sorted(dict.fromkeys((e["condition"], e["speed_goal"]) for e in eps), key=lambda k: (conds.index(k[0]), k[1]))
    out = []
    for cond, speed in keys:
        group = [e for e in eps if (e["condition"], e["speed_goal"]) == (cond, speed)]
        up = [e for e in group if not e["fell"]]
        out.append({
            "run": label, "condition": cond, "speed_goal": speed, "n": len(group),
            "falls": sum(e["fell"] for e in group), "falls_rest": sum(e["fell_rest_goal"] for e in group),
            "error_asked": spread([e["error_asked_rad"] for e in up]),
            "error_rest": spread([e["error_rest_goal_rad"] for e in group if not e["fell_rest_goal"]]),
            "response": spread([e["response"] for e in up]),
            "speed_asked": spread([e["speed_asked"] for e in up]),
            "speed_rest": spread([e["speed_rest_goal"] for e in group if not e["fell_rest_goal"]]),
            "responses": [e["response"] for e in up],
        })
    return out


def table(all_rows: list[dict[str, Any]]) -> str:
    lines = [HEADER, "|" + "---|" * 8]
    for r in all_rows:
        resp = r["response"]
        resp_cell = "–" if math.isnan(resp["mean"]) else f"{resp['mean']:.2f} ({resp['min']:.2f} … {resp['max']:.2f})"
        lines.append(f"| {r['run']} | {r['condition']} | {r['speed_goal']:g} | {fmt(r['error_asked']['mean'], 2)} | {fmt(r['error_rest']['mean'], 2)} "
                     f"| {resp_cell} | {fmt(r['speed_asked']['mean'], 2)} / {fmt(r['speed_rest']['mean'], 2)} | {r['falls']} / {r['falls_rest']} of {r['n']} |")
    return "\n".join(lines)


def plot(all_rows: list[dict[str, Any]], path: Path) -> None:
    plt = pyplot()

    runs = list(dict.fromkeys(r["run"] for r in all_rows))
    groups = list(dict.fromkeys((r["condition"], r["speed_goal"]) for r in all_rows))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.6 * len(groups)), 4))
    width = 0.8 / len(runs)
    for i, run in enumerate(runs):
        for j, g in enumerate(groups):
            r = next((r for r in all_rows if r["run"] == run and (r["condition"], r["speed_goal"]) == g), None)
            if r is None or not r["responses"]:
                continue
            x = j - 0.4 + width * (i + 0.5)
            ax.bar(x, r["response"]["mean"], width * 0.9, color=f"C{i}", alpha=0.5, label=run if j == 0 else None)
            ax.scatter([x] * len(r["responses"]), r["responses"], color=f"C{i}", s=14, zorder=3)
    ax.axhline(1.0, color="k", ls="--", lw=0.8)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xticks(range(len(groups)), [f"{c}\n{s:g} m/s" for c, s in groups], fontsize=8)
    ax.set_ylabel("response (1: target reached, 0: ignored)")
    ax.set_title("Runtime target posture: each dot an episode, the bar the mean")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    save(fig, path)


def main(argv: Sequence[str] | None = None) -> str:
    p = parser(__doc__)
    p.add_argument("--run", nargs="+", action="append", required=True, metavar="LABEL METRICS",
                   help="a label, then that controller's posture metrics.json files")
    p.add_argument("--plot", type=Path, help="also write this PNG")
    args = p.parse_args(argv)
    all_rows = []
    for label, *files in args.run:
        if not files:
            p.error(f"--run {label}: give at least one metrics.json after the label")
        missing = [f for f in files if not Path(f).is_file()]
        if missing:
            p.error(f"--run {label}: no such file {missing[0]}")
        all_rows += rows(label, episodes([Path(f) for f in files]))
    return emit(table(all_rows), args.plot, lambda path: plot(all_rows, path))


if __name__ == "__main__":
    main()
