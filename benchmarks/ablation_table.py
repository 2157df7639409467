"""Per-step against averaged objective terms (issue 18's L_up / L_pose ablation): one table and one plot.

    python benchmarks/ablation_table.py --run ARM LABEL DIR [--run ...] [--plot out.png]

Each DIR holds a run's `milestones.json` (`latent_controller.milestones --json`) and one `metrics*.json`
per evaluation seed (`latent_controller.evaluate --sections energy_gait posture --seed E`). Prints one markdown row per run, then
one row per arm with the mean and the range over its runs. Gait columns are the 1.3 m/s walk at the
lowest energy goal; the rest-pose error is the mean joint-angle distance from the rest posture while
the rest posture is asked (at 0 and 1.0 m/s): what a per-step L_pose holds tight and an averaged one
lets swing.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Sequence

from latent_controller.evaluation.measures import spread
from latent_controller.milestones import m2_episodes
from table_cli import emit, parser, pyplot, save

COLUMNS = (  # key, header, digits
    ("m2", "M2 passed", 0), ("any", "any direction passed", 0), ("energy", "pairs cheaper at low goal", 0),
    ("cot_low", "net CoT low (J/kg/m)", 2), ("cot_high", "net CoT high", 2), ("walks", "1.3 m/s walks up", 0),
    ("stride_hz", "stride f (Hz)", 2),
    ("stride_m", "stride (m)", 2), ("stance_sym", "stance sym", 2), ("tilt", "root tilt (deg)", 1),
    ("tilt_std", "tilt std (deg)", 2), ("bob_cm", "root bob (cm)", 2), ("rest_err_0", "rest-pose error, stand (rad)", 3),
    ("rest_err_1", "rest-pose error, 1 m/s (rad)", 3),
)


def mean(values: list) -> float:
    """Mean of the values that are not None."""
    return spread([float(x) for x in values if x is not None])["mean"]


def low_walks(evals: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The 1.3 m/s walks at the lowest energy goal that stayed up, over ``evals`` (energy_gait metrics)."""
    return [c for m in evals for c in m["energy_gait"]["conditions"] if c["key"] == "v1.3_low" and not c["fell"]]


def evaluations(run_dir: Path) -> list[dict[str, Any]]:
    """A run folder's evaluations: its ``metrics*.json``, one per evaluation seed."""
    return [json.loads(f.read_text()) for f in sorted(run_dir.glob("metrics*.json"))]


def run_measures(run_dir: Path, evals: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """The table's numbers for one run folder: its milestones, and the walks of every evaluation in
    it (``metrics*.json``, one per evaluation seed; or ``evals``, already read) averaged over those that stayed up."""
    ms = json.loads((run_dir / "milestones.json").read_text())
    evals = evaluations(run_dir) if evals is None else evals
    nan = float("nan")
    m2, m2_of = m2_episodes(ms)
    anywhere = [t for t in ms if t.startswith("any_")]
    out: dict[str, Any] = {
        "m2": m2, "m2_of": m2_of,
        "any": sum(ms[t]["passed"] for t in anywhere), "any_of": ms["episodes"] * len(anywhere),
        "energy": ms["energy"]["cheaper_at_low"], "energy_of": ms["energy"]["pairs"],
        "cot_low": ms["energy"]["net_cot_low_mean"], "cot_high": ms["energy"]["net_cot_high_mean"],
        "M1": ms["M1"], "M2": ms["M2"], "Energy": ms["Energy"],
    }
    for k, v in out.items():  # no pair walked: the cost reads NaN
        if v is None:
            out[k] = nan
    walks = low_walks(evals)
    out["walks"], out["walks_of"] = len(walks), len(evals)
    out.update(stride_hz=mean([c["gait"]["stride_frequency_hz"] for c in walks]),
               stride_m=mean([c["gait"]["stride_length_m"] for c in walks]),
               stance_sym=mean([c["gait"]["stance_symmetry"] for c in walks]),
               tilt=mean([c.get("root_tilt_deg") for c in walks]), tilt_std=mean([c.get("root_tilt_std_deg") for c in walks]),
               bob_cm=100.0 * mean([c.get("root_bob_m") for c in walks]))
    for speed, key in ((0.0, "rest_err_0"), (1.0, "rest_err_1")):
        out[key] = mean([s["error_rest_goal_rad"]["mean"] for m in evals for s in (m.get("posture") or {}).get("summary", [])
                          if s["speed_goal"] == speed])
    return out


def fmt(v: Any, digits: int) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return "–"
    return f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def cell(row: dict[str, Any], key: str, digits: int) -> str:
    of = row.get(f"{key}_of")
    return f"{row[key]} / {of}" if of is not None else fmt(row[key], digits)


def mean_range(values: Sequence[float], digits: int) -> str:
    s = spread([float(x) for x in values])
    if not math.isfinite(s["mean"]):
        return "–"
    return fmt(s["mean"], digits) if s["min"] == s["max"] else f"{fmt(s['mean'], digits)} ({fmt(s['min'], digits)}–{fmt(s['max'], digits)})"


def table(runs: list[tuple[str, str, dict[str, Any]]]) -> str:
    head = "| arm | run | M1 / M2 / energy | " + " | ".join(h for _, h, _ in COLUMNS) + " |"
    lines = [head, "|" + "---|" * (3 + len(COLUMNS))]
    yn = {True: "pass", False: "fail"}
    for arm, label, r in runs:
        lines.append(f"| {arm} | {label} | {yn[r['M1']]} / {yn[r['M2']]} / {yn[r['Energy']]} | "
                     + " | ".join(cell(r, k, d) for k, _, d in COLUMNS) + " |")
    lines += ["", "| arm | runs | " + " | ".join(h for _, h, _ in COLUMNS) + " |", "|" + "---|" * (2 + len(COLUMNS))]
    for arm in dict.fromkeys(a for a, _, _ in runs):
        rs = [r for a, _, r in runs if a == arm]
        lines.append(f"| {arm} | {len(rs)} | " + " | ".join(mean_range([r[k] for r in rs], d) for k, _, d in COLUMNS) + " |")
    return "\n".join(lines)


def plot(runs: list[tuple[str, str, dict[str, Any]]], path: Path) -> None:
    plt = pyplot()

    keys = ("m2", "cot_low", "stride_hz", "stance_sym", "tilt_std", "bob_cm", "rest_err_0", "rest_err_1")
    heads = dict((k, h) for k, h, _ in COLUMNS)
    arms = list(dict.fromkeys(a for a, _, _ in runs))
    fig, axes = plt.subplots(2, 4, figsize=(14, 6))
    for ax, key in zip(axes.flat, keys):
        for i, arm in enumerate(arms):
            vals = [r[key] for a, _, r in runs if a == arm]
            ax.scatter([i] * len(vals), vals, s=40, zorder=3)
            finite = [v for v in vals if math.isfinite(v)]
            if finite:
                ax.hlines(sum(finite) / len(finite), i - 0.25, i + 0.25, color="k")
        ax.set_xticks(range(len(arms)), arms, rotation=15)
        ax.set_title(heads[key] + (" (of 80)" if key == "m2" else ""), fontsize=9)
        ax.grid(alpha=0.3)
    fig.suptitle("Per-step against averaged L_up / L_pose: each point a training seed, the bar their mean")
    save(fig, path)


def main(argv: Sequence[str] | None = None) -> str:
    p = parser(__doc__)
    p.add_argument("--run", nargs=3, action="append", metavar=("ARM", "LABEL", "DIR"), required=True,
                   help="an arm name, a run label and the folder with its milestones.json and metrics.json")
    p.add_argument("--plot", type=Path, help="also write this PNG")
    args = p.parse_args(argv)
    runs = []
    for arm, label, d in args.run:
        folder = Path(d)
        if not (folder / "milestones.json").is_file() or not any(folder.glob("metrics*.json")):
            p.error(f"{folder}: needs milestones.json and at least one metrics*.json")
        runs.append((arm, label, run_measures(folder)))
    return emit(table(runs), args.plot, lambda path: plot(runs, path))


if __name__ == "__main__":
    main()
