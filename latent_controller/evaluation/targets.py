"""The project's targets for a controller: the thresholds and :func:`targets`, which turns measured
metrics into ``{"value", "target", "pass"}`` per target (pass None when not measured or not
applicable).
"""

from __future__ import annotations

import math

from freemusco_envs.characters.morphology import base_character
from latent_controller import gait


SPEED_ERROR_MAX = 0.15  # m/s, mean over commanded speeds in [0.5, 3.0]
FALL_RATE_MAX = 0.05
FACING_ERROR_MAX_DEG = 10.0
FLIGHT_PRESENT_MIN = 0.05  # "has a flight phase": >= 5 % of the time with no contact at all
FLIGHT_ABSENT_MAX = 0.01  # "no flight": <= 1 % (tolerates single-sample contact losses)
HANDS_MOST_MIN = 0.5  # chimanoid at the lowest energy: a hand on the ground most of the stride
HANDS_RARE_MAX = 0.2  # chimanoid at the highest energy: rarely
LATENT_UP_MIN = 0.8
THROUGHPUT_MIN = 500.0  # control steps/s, policy in the loop, humanoid and chimanoid
THROUGHPUT_CHARACTERS = ("humanoid", "chimanoid")


def _t(value, target: str, ok) -> dict:
    return {"value": value, "target": target, "pass": None if ok is None else bool(ok)}


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def targets(character: str, m: dict) -> dict[str, dict]:
    """The project's targets, each ``{"value", "target", "pass"}`` (pass None when not measured
    or not applicable)."""
    out: dict[str, dict] = {}
    sp = m.get("speed_tracking")
    if sp:
        v = sp["mean_abs_error_0.5_3.0"]
        out["speed_error"] = _t(v, f"<= {SPEED_ERROR_MAX} m/s (mean over 0.5-3.0 m/s)", v <= SPEED_ERROR_MAX if _finite(v) else None)
    rb = m.get("robustness")
    if rb:
        v = rb["fall_rate"]
        out["fall_rate"] = _t(v, f"<= {FALL_RATE_MAX:.0%}", v <= FALL_RATE_MAX if _finite(v) else None)
    dr = m.get("direction")
    if dr:
        v = dr["steady_facing_error_deg"]
        out["facing_error"] = _t(v, f"<= {FACING_ERROR_MAX_DEG} deg", v <= FACING_ERROR_MAX_DEG if _finite(v) else False)
    eg = m.get("energy_gait")
    if eg:
        mono = eg["energy_monotone"]
        out["energy_monotone"] = _t(mono, "higher energy goal -> higher measured rate at each speed", all(mono.values()))
        conds = eg["conditions"]
        by = {(c["speed_goal"], c["energy_level"]): c for c in conds}
        # gait targets count only for conditions the character got through without falling
        upright = lambda cs: all(not c["fell"] for c in cs)  # noqa: E731
        if base_character(character) == "humanoid":
            hw = max(c["gait"]["hand_weight_fraction"] for c in conds)
            if rb and _finite(rb.get("hand_weight_fraction")):
                hw = max(hw, rb["hand_weight_fraction"])
            if gait.classify_effectors(eg["effectors"])["hands"]:
                out["hands_never_bear_weight"] = _t(hw, "== 0 (fraction of time a hand touches the floor; no falls)",
                                                    hw == 0 and upright(conds))
            else:
                out["hands_never_bear_weight"] = _t(None, "== 0 (n/a: the character has no hand end effectors)", None)
            fast = [c for c in conds if c["speed_goal"] >= 2.5 - 1e-9 and c["energy_level"] == "high"]
            if fast:
                v = min(c["gait"]["flight_fraction"] for c in fast)
                out["flight_fast_high_energy"] = _t(v, f">= {FLIGHT_PRESENT_MIN} at >= 2.5 m/s, high energy",
                                                    v >= FLIGHT_PRESENT_MIN and upright(fast))
            slow = by.get((1.3, "low"))
            if slow:
                v = slow["gait"]["flight_fraction"]
                out["no_flight_walk_low_energy"] = _t(v, f"<= {FLIGHT_ABSENT_MAX} at 1.3 m/s, low energy",
                                                      v <= FLIGHT_ABSENT_MAX and upright([slow]))
        if base_character(character) == "chimanoid" and gait.classify_effectors(eg["effectors"])["hands"]:
            lo = [c for c in conds if c["energy_level"] == "low"]
            hi = [c for c in conds if c["energy_level"] == "high"]
            vlo = min(c["gait"]["hand_weight_fraction"] for c in lo)
            vhi = max(c["gait"]["hand_weight_fraction"] for c in hi)
            out["hands_most_low_energy"] = _t(vlo, f">= {HANDS_MOST_MIN} at the lowest energy goal", vlo >= HANDS_MOST_MIN and upright(lo))
            out["hands_rare_high_energy"] = _t(vhi, f"<= {HANDS_RARE_MAX} at the highest energy goal", vhi <= HANDS_RARE_MAX and upright(hi))
    ls = m.get("latent_space")
    if ls:
        v = ls["fraction_up"]
        out["latent_fraction_up"] = _t(v, f">= {LATENT_UP_MIN:.0%} of random unit latents stay up", v >= LATENT_UP_MIN)
    tp = m.get("throughput")
    if tp:
        v = tp["steps_per_s"]
        applies = character in THROUGHPUT_CHARACTERS
        out["throughput"] = _t(v, f">= {THROUGHPUT_MIN:g} control steps/s, policy in the loop" + ("" if applies else " (n/a)"),
                               v >= THROUGHPUT_MIN if applies else None)
    return out
