"""Issue 18's posture model check compared across controllers: one table and one plot.

    python benchmarks/posture_model_table.py --run LABEL CHECK [--run ...] [--steps 12 33] [--plot out.png]

Each CHECK is the ``--json`` of ``python -m latent_controller.posture_model_check``. Per run and speed
goal, over its postures, grouped as the legs' (every posture asking no elbow) and the elbows': how far
the asked posture turns the encoder's latent (degrees) against a 0.5 m/s change of the speed goal at
the same states, and after the switch the response (the share of the asked posture change realised;
1 reached, 0 ignored) in MuJoCo and in the world model, and the model's posture error. The plot shows
each posture's latent angle per run, with the speed change's angle as the scale.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ablation_table import fmt
from table_cli import emit, parser, pyplot, save


def load(path: Path) -> dict[str, Any]:
    data = json.loads(Path(path).read_text())
    if not isinstance(data, dict) or "summary" not in data or "steps" not in data:
        raise SystemExit(f"{path}: not a posture_model_check result (python -m latent_controller.posture_model_check --json)")
    return data


def group_of(joints: Sequence[str]) -> str:
    return "elbows" if any("elbow" in j for j in joints) else "legs"


def rows(label: str, check: dict[str, Any], steps: Sequence[int]) -> list[dict[str, Any]]:
    """One row per (speed goal, posture group): means over the group's postures."""
    missing = [k for k in steps if k not in check["steps"]]
    if missing:
        raise SystemExit(f"--run {label}: the check reports steps {check['steps']}, not {missing}")
    out = []
    for v in check["speeds"]:
        for group in ("legs", "elbows"):
            rs = [r for r in check["summary"] if r["speed_goal"] == v
                  and group_of(check["conditions"][r["condition"]]) == group]
            if not rs:
                continue
            mean = lambda key: float(np.mean([r[key] for r in rs]))  # noqa: E731
            row = {"run": label, "speed_goal": v, "group": group, "postures": [r["condition"] for r in rs],
                   "fell": sum(r["fell"] for r in rs), "episodes": sum(r["episodes"] for r in rs),
                   "angle": mean("encoder_angle_deg"), "speed_angle": mean("speed_angle_deg"),
                   "angles": {r["condition"]: r["encoder_angle_deg"] for r in rs}}
            for k in steps:
                for q in ("response_mujoco", "response_model", "model_error"):
                    row[f"{q}_{k}"] = mean(f"{q}_{k}")
            out.append(row)
    return out


def table(all_rows: list[dict[str, Any]], steps: Sequence[int]) -> str:
    head = ["run", "speed goal", "postures", "latent angle, posture asked", "latent angle, speed +0.5 m/s"]
    head += [f"response MuJoCo / model, step {k}" for k in steps] + [f"model posture error, step {k}" for k in steps]
    head += ["fell"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in all_rows:
        cells = [r["run"], f"{r['speed_goal']:g}", r["group"], f"{r['angle']:.1f}°", f"{r['speed_angle']:.1f}°"]
        cells += [f"{fmt(r[f'response_mujoco_{k}'], 2)} / {fmt(r[f'response_model_{k}'], 2)}" for k in steps]
        cells += [fmt(r[f"model_error_{k}"], 3) for k in steps]
        cells.append(f"{r['fell']} of {r['episodes']}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(all_rows: list[dict[str, Any]], path: Path) -> None:
    plt = pyplot()
    runs = list(dict.fromkeys(r["run"] for r in all_rows))
    groups = list(dict.fromkeys((p, r["speed_goal"]) for r in all_rows for p in r["angles"]))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.3 * len(groups)), 4))
    width = 0.8 / len(runs)
    for i, run in enumerate(runs):
        mine = [r for r in all_rows if r["run"] == run]
        for j, (posture, v) in enumerate(groups):
            r = next((r for r in mine if r["speed_goal"] == v and posture in r["angles"]), None)
            if r is None:
                continue
            x = j - 0.4 + width * (i + 0.5)
            ax.bar(x, r["angles"][posture], width * 0.9, color=f"C{i}", label=run if j == 0 else None)
            ax.plot([x - width / 2, x + width / 2], [r["speed_angle"]] * 2, color="k", lw=1.2)
    ax.set_xticks(range(len(groups)), [f"{p}\n{v:g} m/s" for p, v in groups], fontsize=8)
    ax.set_ylabel("latent angle (deg), posture asked vs rest")
    ax.set_title("Does the encoder hear the posture goal? (black: a 0.5 m/s speed change)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    save(fig, path)


def main(argv: Sequence[str] | None = None) -> str:
    p = parser(__doc__)
    p.add_argument("--run", nargs=2, action="append", required=True, metavar=("LABEL", "CHECK"),
                   help="a label and that controller's posture_model_check JSON")
    p.add_argument("--steps", nargs="+", type=int, default=[12, 33], help="steps after the switch to show (default 12 33)")
    p.add_argument("--plot", type=Path, help="also write this PNG")
    args = p.parse_args(argv)
    all_rows = []
    for label, f in args.run:
        if not Path(f).is_file():
            p.error(f"--run {label}: no such file {f}")
        all_rows += rows(label, load(Path(f)), args.steps)
    return emit(table(all_rows, args.steps), args.plot, lambda path: plot(all_rows, path))


if __name__ == "__main__":
    main()
