"""Issue 18's morphology sweep: gait and cost measures against one morphology parameter, as a table and a plot.

    python benchmarks/morphology_sweep.py --point VALUE LABEL DIR [--point ...] [--reference LABEL DIR] [--param "leg length scale"] [--plot out.png]

Each DIR is laid out as for `benchmarks/ablation_table.py`: a run's `milestones.json`
(`latent_controller.milestones --json`) and one `metrics*.json` per evaluation seed
(`latent_controller.evaluate --sections energy_gait --seed E`), of the controller trained on the
variant VALUE names (e.g. `humanoid@leg=0.9` for VALUE 0.9). Prints one row per run and one per
value (mean and range over its runs); the plot has one panel per measure against VALUE, each point a
run. Gait columns are the 1.3 m/s walk at the lowest energy goal, over the walks that stayed up.
A ``--reference`` (e.g. the controller the variants were transferred from, on its own body) is a row
of its own and a dashed line in every panel, outside the per-value means.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

from ablation_table import cell, evaluations, low_walks, mean, mean_range, run_measures
from table_cli import emit, parser, pyplot, save

COLUMNS = (  # key, header, digits
    ("m2", "M2 passed", 0), ("walks", "1.3 m/s walks up", 0), ("speed", "speed at 1.3 asked (m/s)", 2),
    ("stride_hz", "stride f (Hz)", 2), ("stride_m", "stride (m)", 2), ("duty", "duty factor", 2),
    ("hands", "hand contact", 2), ("net_cot", "net CoT at 1.3 (J/kg/m)", 2), ("cot_low", "net CoT, energy pairs low", 2),
)
PANELS = ("stride_hz", "stride_m", "duty", "net_cot", "m2", "speed")


def measures(run_dir: Path) -> dict[str, Any]:
    """The ablation table's measures of ``run_dir`` plus the duty factor, hand contact, speed and net
    cost of the 1.3 m/s low-energy walks."""
    evals = evaluations(run_dir)
    out = run_measures(run_dir, evals)
    walks = low_walks(evals)
    out.update(speed=mean([c["achieved_speed"] for c in walks]),
               duty=mean([c["gait"]["duty_factor_mean"] for c in walks]),
               hands=mean([c["gait"]["hand_weight_fraction"] for c in walks]),
               net_cot=mean([c["net_cost_of_transport_jkgm"] for c in walks]))
    return out


def table(points: list[tuple[float, str, dict[str, Any]]], param: str,
          references: Sequence[tuple[str, dict[str, Any]]] = ()) -> str:
    lines = [f"| {param} | run | " + " | ".join(h for _, h, _ in COLUMNS) + " |", "|" + "---|" * (2 + len(COLUMNS))]
    for label, r in references:
        lines.append(f"| reference | {label} | " + " | ".join(cell(r, k, d) for k, _, d in COLUMNS) + " |")
    for v, label, r in points:
        lines.append(f"| {v:g} | {label} | " + " | ".join(cell(r, k, d) for k, _, d in COLUMNS) + " |")
    lines += ["", f"| {param} | runs | " + " | ".join(h for _, h, _ in COLUMNS) + " |", "|" + "---|" * (2 + len(COLUMNS))]
    for v in sorted(dict.fromkeys(p for p, _, _ in points)):
        rs = [r for p, _, r in points if p == v]
        lines.append(f"| {v:g} | {len(rs)} | " + " | ".join(mean_range([r[k] for r in rs], d) for k, _, d in COLUMNS) + " |")
    return "\n".join(lines)


def plot(points: list[tuple[float, str, dict[str, Any]]], param: str, path: Path,
         references: Sequence[tuple[str, dict[str, Any]]] = ()) -> None:
    plt = pyplot()

    heads = {k: h for k, h, _ in COLUMNS}
    values = sorted(dict.fromkeys(p for p, _, _ in points))
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5))
    for ax, key in zip(axes.flat, PANELS):
        ax.scatter([p for p, _, _ in points], [r[key] for _, _, r in points], s=36, zorder=3)
        means = []
        for v in values:
            finite = [r[key] for p, _, r in points if p == v and math.isfinite(r[key])]
            means.append(sum(finite) / len(finite) if finite else math.nan)
        ax.plot(values, means, color="k", lw=1)
        for (label, r), color in zip(references, ("tab:gray", "tab:orange", "tab:green")):
            if math.isfinite(r[key]):
                ax.axhline(r[key], color=color, ls="--", lw=1, label=label)
        if references:
            ax.legend(fontsize=7)
        ax.set_xlabel(param)
        ax.set_title(heads[key] + (" (of 80)" if key == "m2" else ""), fontsize=9)
        ax.grid(alpha=0.3)
    fig.suptitle(f"Morphology sweep: each point a training seed, the line their mean ({param})")
    save(fig, path)


def main(argv: Sequence[str] | None = None) -> str:
    p = parser(__doc__)
    p.add_argument("--point", nargs=3, action="append", metavar=("VALUE", "LABEL", "DIR"), required=True,
                   help="the parameter's value, a run label and the folder with its milestones.json and metrics*.json")
    p.add_argument("--reference", nargs=2, action="append", default=[], metavar=("LABEL", "DIR"),
                   help="a reference run (a row and a dashed line), laid out as a point's DIR")
    p.add_argument("--param", default="leg length scale", help="the swept parameter's name (axis label)")
    p.add_argument("--plot", type=Path, help="also write this PNG")
    args = p.parse_args(argv)
    def folder_measures(d: str, flag: str) -> dict[str, Any]:
        folder = Path(d)
        if not (folder / "milestones.json").is_file() or not any(folder.glob("metrics*.json")):
            p.error(f"{flag} {folder}: needs milestones.json and at least one metrics*.json")
        return measures(folder)

    points = []
    for value, label, d in args.point:
        try:
            v = float(value)
        except ValueError:
            p.error(f"--point: VALUE must be a number, got {value!r}")
        points.append((v, label, folder_measures(d, "--point")))
    references = [(label, folder_measures(d, "--reference")) for label, d in args.reference]
    return emit(table(points, args.param, references), args.plot, lambda path: plot(points, args.param, path, references))


if __name__ == "__main__":
    main()
