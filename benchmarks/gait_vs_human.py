"""The humanoid's gait against human walking, from `latent_controller.evaluate --sections energy_gait` runs.

    python benchmarks/gait_vs_human.py LABEL=runs/eval-a/metrics.json LABEL=runs/eval-b/metrics.json ...

Prints one markdown row per run and condition that stayed up (speed, stride frequency, stride
length, duty factor, stance and step-length symmetry, flight, net cost of transport), then each
human reference of issue 11 with the range over the runs and whether it holds. Episodes that fell
are listed but left out of the ranges (a falling stride is no gait).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

# Human walking references (issue 11): stance symmetry within 10 % (min/max >= 0.9); stride
# frequency 0.8-1.2 Hz at 1.3 m/s; net cost of transport within 2x of 2.0-2.5 J/kg/m; the walk ->
# run transition (duty factor below 0.5) between 1.5 and 3.0 m/s.
STANCE_SYMMETRY_MIN = 0.9
STRIDE_HZ = (0.8, 1.2)
NET_COT = (2.0 / 2, 2.5 * 2)
WALK_RUN = (1.5, 3.0)
JUDGED_SPEED = 1.3


def rows(label: str, metrics: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    for c in metrics["energy_gait"]["conditions"]:
        g = c["gait"]
        out.append({"run": label, "condition": c["key"], "goal": c["speed_goal"], "fell": c["fell"],
                    "speed": c["achieved_speed"], "stride_hz": g["stride_frequency_hz"],
                    "stride_m": g["stride_length_m"], "duty": g["duty_factor_mean"],
                    "stance_sym": g["stance_symmetry"], "step_sym": g["step_length_symmetry"],
                    "flight": g["flight_fraction"], "net_cot": c["net_cost_of_transport_jkgm"]})
    return out


def span(values: list[float]) -> str:
    return "–" if not values else f"{min(values):.2f}–{max(values):.2f}" if len(values) > 1 else f"{values[0]:.2f}"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", metavar="LABEL=METRICS_JSON", help="an evaluation's metrics.json, labelled")
    args = p.parse_args(argv)
    table: list[dict[str, Any]] = []
    for item in args.runs:
        label, _, path = item.rpartition("=")
        table += rows(label or Path(path).parent.name, json.loads(Path(path).read_text()))

    cols = ["run", "condition", "speed", "stride_hz", "stride_m", "duty", "stance_sym", "step_sym", "flight", "net_cot"]
    print("| " + " | ".join(cols) + " | fell |")
    print("|" + "---|" * (len(cols) + 1))
    for r in table:
        print("| " + " | ".join(str(r[c]) if isinstance(r[c], str) else f"{r[c]:.2f}" for c in cols)
              + f" | {'yes' if r['fell'] else 'no'} |")

    up = [r for r in table if not r["fell"]]
    walk = [r for r in up if r["goal"] == JUDGED_SPEED]
    sym, hz, cot = [r["stance_sym"] for r in walk], [r["stride_hz"] for r in walk], [r["net_cot"] for r in walk]
    running = sorted(r["speed"] for r in up if r["duty"] < 0.5)
    walking = sorted(r["speed"] for r in up if r["duty"] >= 0.5)
    print(f"\nover {len(walk)} episodes up at {JUDGED_SPEED} m/s ({len(table) - len(up)} of {len(table)} fell):")
    print(f"- stance symmetry {span(sym)} (human >= {STANCE_SYMMETRY_MIN}): "
          f"{'holds' if sym and min(sym) >= STANCE_SYMMETRY_MIN else 'misses'}")
    print(f"- stride frequency {span(hz)} Hz (human {STRIDE_HZ[0]}–{STRIDE_HZ[1]}): "
          f"{'holds' if hz and STRIDE_HZ[0] <= min(hz) and max(hz) <= STRIDE_HZ[1] else 'misses'}")
    print(f"- net cost of transport {span(cot)} J/kg/m (within 2x of 2.0–2.5: {NET_COT[0]}–{NET_COT[1]}): "
          f"{'holds' if cot and NET_COT[0] <= min(cot) and max(cot) <= NET_COT[1] else 'misses'}")
    print(f"- duty factor < 0.5 (running) at {span(running)} m/s, >= 0.5 (walking) at {span(walking)} m/s "
          f"(human transition {WALK_RUN[0]}–{WALK_RUN[1]} m/s)")


if __name__ == "__main__":
    main()
