"""The metrics as written: a JSON-safe copy (:func:`json_safe`: numpy to python, NaN/inf to None,
``_private`` keys dropped) and the markdown report (:func:`markdown_report`, ``metrics.md``).
"""

from __future__ import annotations

import math

import numpy as np


def json_safe(x):
    """JSON-safe copy: numpy -> python, NaN/inf -> None."""
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items() if not str(k).startswith("_")}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return json_safe(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    return x


def _fmt(v, nd: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "nan" if not math.isfinite(v) else f"{v:.{nd}g}" if abs(v) < 1e-3 and v else f"{v:.{nd}f}".rstrip("0").rstrip(".")
    if isinstance(v, dict):
        return ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items())
    return str(v)


def markdown_report(m: dict) -> str:
    L = [f"# Evaluation: {m['character']}", "", f"checkpoint: `{m['checkpoint']}`  ", f"seed: {m['seed']}, quick: {m['quick']}"
         + (f", goal-turn bound: {m['max_goal_turn']:g} rad" if m.get("max_goal_turn") is not None else ""), ""]
    L += ["## Targets", "", "| target | value | threshold | pass |", "|---|---|---|---|"]
    for k, t in m["targets"].items():
        p = "n/a" if t["pass"] is None else ("PASS" if t["pass"] else "FAIL")
        L.append(f"| {k} | {_fmt(t['value'])} | {t['target']} | {p} |")
    sp = m.get("speed_tracking")
    if sp:
        L += ["", "## Speed tracking", "", f"stand {sp['settle_s']} s, then {sp['track_s']} s at the speed; achieved over the last {sp['window_s']} s", "",
              "| commanded (m/s) | achieved, displacement (m/s) | achieved, mean instantaneous (m/s) | abs error | travel dir error (deg) | fell |",
              "|---|---|---|---|---|---|"]
        for r in sp["per_speed"]:
            L.append(f"| {_fmt(r['target'])} | {_fmt(r['achieved'])} | {_fmt(r['achieved_inst'])} | {_fmt(r['abs_error'])} | "
                     f"{_fmt(r['travel_dir_error_deg'], 2)} | {_fmt(r['fell'])} |")
        L.append(f"\nmean abs error: {_fmt(sp['mean_abs_error'])} m/s (0.5-3.0 m/s: {_fmt(sp['mean_abs_error_0.5_3.0'])})")
    dr = m.get("direction")
    if dr:
        L += ["", "## Direction", "", f"steady facing error at {dr['speed']} m/s: {_fmt(dr['steady_facing_error_deg'], 2)} deg "
              f"(mean |error|; bias {_fmt(dr.get('steady_facing_bias_deg'), 2)} deg)", "",
              f"| turn (deg) | time to within {dr['tolerance_deg']:g} deg (s) | final error (deg) | fell |", "|---|---|---|---|"]
        for k, t in dr["turns"].items():
            L.append(f"| {k} | {_fmt(t['time_s'], 2)} | {_fmt(t.get('final_error_deg'), 2)} | {_fmt(t['fell'])} |")
    rb = m.get("robustness")
    if rb:
        L += ["", "## Robustness", "", f"{rb['falls']} falls in {rb['episodes']} episodes of {rb['episode_s']} s with random goals "
              f"switched every {rb['switch_s'][0]:g}-{rb['switch_s'][1]:g} s: fall rate {_fmt(rb['fall_rate'])}"]
        fell = [(i, row["last_goal"]) for i, row in enumerate(rb["per_episode"]) if row["fell"] and "last_goal" in row]
        if fell:  # what each fall was asked
            L += ["", "| episode | goal speed (m/s) | goal turn (deg) | fell after the switch (s) |", "|---|---|---|---|"]
            L += [f"| {i} | {_fmt(g['speed'])} | {_fmt(g['turn_deg'], 1)} | {_fmt(g['after_switch_s'], 2)} |" for i, g in fell]
    eg = m.get("energy_gait")
    if eg:
        L += ["", "## Energy and gait", "", f"energy goals (low, high): {eg['energy_levels']} W/kg; measured over the last {eg['window_s']} s", "",
              "| condition | speed (m/s) | rate (W/kg) | CoT (J/kg/m) | net CoT | duty | stride f (Hz) | stride len (m) | "
              "stance sym | step sym | flight | hands | root tilt (deg) | root bob (m) | fell |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for c in eg["conditions"]:
            g = c["gait"]
            L.append(f"| {c['key']} | {_fmt(c['achieved_speed'])} | {_fmt(c['metabolic_rate_wkg'])} | {_fmt(c['cost_of_transport_jkgm'])} | "
                     f"{_fmt(c['net_cost_of_transport_jkgm'])} | {_fmt(g['duty_factor_mean'])} | {_fmt(g['stride_frequency_hz'])} | "
                     f"{_fmt(g['stride_length_m'])} | {_fmt(g['stance_symmetry'])} | {_fmt(g['step_length_symmetry'])} | "
                     f"{_fmt(g['flight_fraction'])} | {_fmt(g['hand_weight_fraction'])} | "
                     f"{_fmt(c.get('root_tilt_deg'), 2)} ± {_fmt(c.get('root_tilt_std_deg'), 2)} | {_fmt(c.get('root_bob_m'))} | {_fmt(c['fell'])} |")
    po = m.get("posture")
    if po:
        L += ["", "## Runtime target posture", "", f"stand {po['settle_s']} s, then the posture (or the rest pose) asked for "
              f"{po['hold_s']} s; targeted joints' angles over the last {po['window_s']} s. Error: mean |angle - target| (rad); "
              "response: the share of the asked change realised against the rest-goal episode (1: reached, 0: ignored)", "",
              "| condition | speed goal (m/s) | error asked | error, rest goal | response | speed asked (m/s) | falls (asked / rest goal) |",
              "|---|---|---|---|---|---|---|"]
        for c in po["summary"]:
            L.append(f"| {c['condition']} | {_fmt(c['speed_goal'])} | {_fmt(c['error_asked_rad']['mean'])} | "
                     f"{_fmt(c['error_rest_goal_rad']['mean'])} | {_fmt(c['response']['mean'])} | {_fmt(c['speed_asked']['mean'])} | "
                     f"{c['falls']} / {c['falls_rest_goal']} of {c['episodes']} |")
    ls = m.get("latent_space")
    if ls:
        L += ["", "## Latent space", "", f"{ls['n']} random unit latents, each held {ls['hold_s']} s: up {_fmt(ls['fraction_up'])}, "
              f"moving (mean speed > {ls['move_speed']} m/s) {_fmt(ls['fraction_moving'])}, both {_fmt(ls['fraction_up_and_moving'])}"]
    tp = m.get("throughput")
    if tp:
        L += ["", "## Throughput", "", f"{_fmt(tp['steps_per_s'], 1)} control steps/s with the policy in the loop "
              f"(env alone {_fmt(tp['env_only_steps_per_s'], 1)}; policy {_fmt(tp['policy_ms_per_step'], 3)} ms/step), one thread"]
    if m.get("video"):
        L += ["", "## Video", "", "![demo](demo.gif)"]
    L += ["", "Plots: " + ", ".join(f"`{p}`" for p in m.get("plots", [])), ""]
    return "\n".join(L)
