"""Gait measures from recorded contact sequences: pure numpy, no simulator.

Inputs are boolean contact arrays sampled every ``dt`` seconds, shaped ``(T,)`` for one end
effector or ``(T, E)`` for several (one column per effector, in the order of ``names``), as the
evaluation harness records them from ``info["contacts"]`` of the locomotion env.

Definitions used throughout:

* *touchdown*: a step where a contact starts (off at ``t-1``, on at ``t``).
* *stride*: the interval between two successive touchdowns of the same foot.
* *stance fraction*: fraction of samples in contact. *Duty factor*: the stance fraction over the
  complete strides of a foot (first to last touchdown), which is the textbook stance time /
  stride time; with fewer than two touchdowns it falls back to the stance fraction.
* *flight fraction*: fraction of samples with no foot and no hand on the ground.
* *hand weight-bearing fraction*: fraction of samples with any hand on the ground.
* *symmetry ratio* of two positive numbers: ``min / max`` (1 = perfectly symmetric).
"""

from __future__ import annotations

import math
import re
from typing import Iterable, Sequence

import numpy as np

__all__ = [
    "clean_contact",
    "touchdowns",
    "stance_fraction",
    "duty_factor",
    "stride_frequency",
    "stride_length",
    "symmetry_ratio",
    "flight_fraction",
    "hand_weight_fraction",
    "step_lengths",
    "classify_effectors",
    "gait_summary",
    "contacts_matrix",
]


def _bool1d(contact) -> np.ndarray:
    c = np.asarray(contact).astype(bool)
    if c.ndim != 1:
        raise ValueError(f"expected a 1-D contact sequence, got shape {c.shape}")
    return c


def _runs(c: np.ndarray) -> list[tuple[bool, int, int]]:
    """Runs of equal values as (value, start, stop)."""
    if c.size == 0:
        return []
    edges = np.flatnonzero(c[1:] != c[:-1]) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [c.size]])
    return [(bool(c[a]), int(a), int(b)) for a, b in zip(starts, stops)]


def clean_contact(contact, min_steps: int = 1) -> np.ndarray:
    """Remove contact chatter: interior runs (on or off) shorter than ``min_steps`` samples take
    the value of their neighbours. ``min_steps <= 1`` returns the sequence unchanged."""
    c = _bool1d(contact).copy()
    if min_steps <= 1:
        return c
    # fill short gaps first (a foot bouncing during stance), then drop short blips
    for value in (False, True):
        for v, a, b in _runs(c):
            if v == value and a > 0 and b < c.size and b - a < min_steps:
                c[a:b] = not value
    return c


def touchdowns(contact) -> np.ndarray:
    """Indices ``t`` where contact starts (``c[t-1]`` off, ``c[t]`` on). A contact already on at
    ``t = 0`` is not a touchdown."""
    c = _bool1d(contact)
    return np.flatnonzero(~c[:-1] & c[1:]) + 1


def stance_fraction(contact) -> float:
    """Fraction of samples in contact (NaN for an empty sequence)."""
    c = _bool1d(contact)
    return float(c.mean()) if c.size else float("nan")


def duty_factor(contact) -> float:
    """Stance time / stride time over the complete strides (first to last touchdown); the plain
    stance fraction when the foot touches down fewer than twice."""
    c = _bool1d(contact)
    td = touchdowns(c)
    if td.size >= 2:
        return float(c[td[0] : td[-1]].mean())
    return stance_fraction(c)


def stride_frequency(contact, dt: float) -> float:
    """Strides per second from the touchdowns of one foot: ``1 / mean stride period``.
    NaN with fewer than two touchdowns."""
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt!r}")
    td = touchdowns(contact)
    if td.size < 2:
        return float("nan")
    return float((td.size - 1) / ((td[-1] - td[0]) * dt))


def stride_length(speed: float, frequency: float) -> float:
    """Distance per stride (m) = speed (m/s) / stride frequency (Hz); NaN if undefined."""
    if not (frequency > 0) or not math.isfinite(frequency) or not math.isfinite(speed):
        return float("nan")
    return float(speed / frequency)


def symmetry_ratio(a: float, b: float) -> float:
    """``min(a, b) / max(a, b)``: 1 for equal values, 0 when one is zero; 1 when both are zero;
    NaN when either is NaN."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return float("nan")
    a, b = abs(a), abs(b)
    hi = max(a, b)
    return 1.0 if hi == 0 else float(min(a, b) / hi)


def _as2d(contacts) -> np.ndarray:
    c = np.asarray(contacts).astype(bool)
    if c.ndim == 1:
        c = c[:, None]
    if c.ndim != 2:
        raise ValueError(f"expected contacts shaped (T, E), got {c.shape}")
    return c


def flight_fraction(foot_contacts, hand_contacts=None) -> float:
    """Fraction of samples with every foot (and every hand, if given) off the ground."""
    feet = _as2d(foot_contacts)
    on = feet.any(axis=1)
    if hand_contacts is not None:
        hands = _as2d(hand_contacts)
        if hands.shape[1]:
            on = on | hands.any(axis=1)
    return float((~on).mean()) if on.size else float("nan")


def hand_weight_fraction(hand_contacts) -> float:
    """Fraction of samples with any hand on the ground (0 for a character without hands)."""
    hands = _as2d(hand_contacts)
    if hands.shape[1] == 0:
        return 0.0
    return float(hands.any(axis=1).mean()) if hands.shape[0] else float("nan")


def step_lengths(contact_a, contact_b, pos_a, pos_b, direction=None) -> tuple[np.ndarray, np.ndarray]:
    """Step lengths (m) at the touchdowns of foot a and of foot b.

    The step length at a touchdown of foot a is the distance from foot b to foot a along the
    travel ``direction`` (a unit xy vector; default: the mean displacement of the two feet over
    the recording). ``pos_a``/``pos_b`` are (T, 2) or (T, 3) foot positions.
    """
    ca, cb = _bool1d(contact_a), _bool1d(contact_b)
    pa, pb = np.asarray(pos_a, float)[:, :2], np.asarray(pos_b, float)[:, :2]
    if len(pa) < 2:  # nothing recorded (e.g. the character fell before the window)
        return np.zeros(0), np.zeros(0)
    if direction is None:
        d = (pa[-1] - pa[0]) + (pb[-1] - pb[0])
    else:
        d = np.asarray(direction, float)[:2]
    n = np.linalg.norm(d)
    if n < 1e-9:
        return np.zeros(0), np.zeros(0)
    d = d / n
    ta, tb = touchdowns(ca), touchdowns(cb)
    return (pa[ta] - pb[ta]) @ d, (pb[tb] - pa[tb]) @ d


_LEFT = re.compile(r"(^|[_\-. ])(l|left)($|[_\-. ])|^left|left$", re.I)
_RIGHT = re.compile(r"(^|[_\-. ])(r|right)($|[_\-. ])|^right|right$", re.I)


def _side(name: str) -> str | None:
    if _LEFT.search(name):
        return "left"
    if _RIGHT.search(name):
        return "right"
    return None


def classify_effectors(names: Sequence[str]) -> dict[str, list[int]]:
    """Column indices of ``feet`` and ``hands`` (by name), and of the ``left_foot`` /
    ``right_foot`` (empty lists when the side cannot be told from the names; then the first two
    feet are taken as a pair)."""
    feet = [i for i, n in enumerate(names) if "foot" in n.lower()]
    hands = [i for i, n in enumerate(names) if "hand" in n.lower()]
    left = [i for i in feet if _side(names[i]) == "left"]
    right = [i for i in feet if _side(names[i]) == "right"]
    if not (left and right) and len(feet) >= 2:
        left, right = [feet[0]], [feet[1]]
    return {"feet": feet, "hands": hands, "left_foot": left, "right_foot": right}


def gait_summary(
    contacts,
    names: Sequence[str],
    dt: float,
    speed: float | None = None,
    foot_positions=None,
    min_steps: int = 1,
) -> dict:
    """All gait measures of one recording.

    ``contacts``: (T, E) booleans, one column per end effector named in ``names``; ``speed``: the
    mean forward speed over the recording (for the stride length); ``foot_positions``: optional
    (T, E, 2|3) effector positions (for step lengths); ``min_steps``: chatter filter (see
    :func:`clean_contact`) applied to every column before measuring.
    """
    c = _as2d(contacts)
    if c.shape[1] != len(names):
        raise ValueError(f"{c.shape[1]} contact columns but {len(names)} names")
    c = np.stack([clean_contact(c[:, k], min_steps) for k in range(c.shape[1])], 1) if c.size else c
    groups = classify_effectors(names)
    feet, hands = groups["feet"], groups["hands"]
    per = {}
    for k in feet + hands:
        col = c[:, k]
        per[names[k]] = {
            "stance_fraction": stance_fraction(col),
            "duty_factor": duty_factor(col),
            "stride_frequency_hz": stride_frequency(col, dt),
            "touchdowns": int(touchdowns(col).size),
        }
    out: dict = {"effectors": per}
    out["flight_fraction"] = flight_fraction(c[:, feet], c[:, hands])
    out["hand_weight_fraction"] = hand_weight_fraction(c[:, hands])
    out["double_support_fraction"] = float((c[:, feet].sum(1) >= 2).mean()) if feet and c.shape[0] else float("nan")
    duty = [per[names[k]]["duty_factor"] for k in feet]
    out["duty_factor_mean"] = float(np.nanmean(duty)) if duty and np.isfinite(duty).any() else float("nan")
    freqs = [per[names[k]]["stride_frequency_hz"] for k in feet]
    out["stride_frequency_hz"] = float(np.nanmean(freqs)) if np.isfinite(freqs).any() else float("nan")
    out["stride_length_m"] = stride_length(float(speed), out["stride_frequency_hz"]) if speed is not None else float("nan")
    left, right = groups["left_foot"], groups["right_foot"]
    if left and right:
        l, r = names[left[0]], names[right[0]]
        out["stance_symmetry"] = symmetry_ratio(per[l]["stance_fraction"], per[r]["stance_fraction"])
        out["step_length_symmetry"] = float("nan")
        if foot_positions is not None:
            fp = np.asarray(foot_positions, float)
            sa, sb = step_lengths(c[:, left[0]], c[:, right[0]], fp[:, left[0]], fp[:, right[0]])
            if sa.size and sb.size:
                out["step_length_left_m"] = float(sa.mean())
                out["step_length_right_m"] = float(sb.mean())
                out["step_length_symmetry"] = symmetry_ratio(float(sa.mean()), float(sb.mean()))
    else:
        out["stance_symmetry"] = float("nan")
        out["step_length_symmetry"] = float("nan")
    return out


def contacts_matrix(records: Iterable[dict], names: Sequence[str]) -> np.ndarray:
    """Stack ``info["contacts"]`` dicts into a (T, E) boolean array in the order of ``names``."""
    return np.array([[bool(r[n]) for n in names] for r in records], dtype=bool).reshape(-1, len(names))
