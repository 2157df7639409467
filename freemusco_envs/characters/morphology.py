"""Morphology variants of a character: segment lengths scaled, by name.

A variant is named ``<character>@<key>=<scale>[,<key>=<scale>...]``, e.g. ``humanoid@leg=0.9``; the name
works wherever a character name does (``gymnasium.make(..., character=...)``, ``--character``, a
training config's ``env.character``). A key is a segment group of ``configs/morphology/segments.yaml``
(``leg``) or a bone name; a mirrored bone and its twin are scaled together (name the ``_r`` one).

Scaling a bone's length by ``s`` stretches the bone along its length axis, the direction from its
origin to its one child bone's origin, by ``s``: the child's offset, the bone's geoms (``fromto``,
``pos`` and, for an axis-aligned length, the half-size along it), the muscle path points, wraps and
end-effector geoms on the bone. Perpendicular to the axis nothing moves (the girth and the muscles'
moment arms about it stay), so the mass scales with the length (``mass × s``) and the peak muscle forces
stay. The root height is re-measured so that the rest pose stands on the ground again, and the muscle
length ranges follow from the new geometry (the length-range cache is keyed by the content hash).
The character YAMLs are never written: a variant lives in memory only.
"""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from .spec import CharacterSpec, MorphologyError, mirror_name, parse_character

__all__ = ["VARIANT_SEP", "base_character", "load_variant", "parse_variant", "segment_groups", "variant_name"]

VARIANT_SEP = "@"
SCALE_RANGE = (0.5, 2.0)  # outside it the muscles' operating ranges no longer mean what they were tuned for
_KEY_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def base_character(name: str) -> str:
    """The character a (variant) name is built from: ``humanoid@leg=0.9`` → ``humanoid``."""
    return str(name).split(VARIANT_SEP, 1)[0]


def variant_name(base: str, scales: Mapping[str, float]) -> str:
    """Canonical variant name (keys sorted, scales as ``%g``); ``base`` itself when ``scales`` is empty."""
    if not scales:
        return base
    return base + VARIANT_SEP + ",".join(f"{k}={float(v):g}" for k, v in sorted(scales.items()))


def canonical_name(name: str) -> str:
    """The name the env gives ``name`` (``humanoid@leg=1.0`` → ``humanoid@leg=1``); a ``MorphologyError`` if it is bad."""
    return variant_name(*parse_variant(name))


def parse_variant(name: str) -> tuple[str, dict[str, float]]:
    """``'humanoid@leg=0.9'`` → ``('humanoid', {'leg': 0.9})``; a clear error naming the bad part."""
    s = str(name)
    if VARIANT_SEP not in s:
        return s, {}
    base, rest = s.split(VARIANT_SEP, 1)
    if not base:
        raise MorphologyError(f"{s}: no character before '{VARIANT_SEP}' (e.g. humanoid{VARIANT_SEP}leg=0.9)")
    scales: dict[str, float] = {}
    for part in rest.split(","):
        key, eq, val = part.partition("=")
        key = key.strip()
        if not eq or not _KEY_RE.match(key):
            raise MorphologyError(f"{s}: '{part}' is not KEY=SCALE (e.g. leg=0.9)")
        try:
            v = float(val)
        except ValueError:
            raise MorphologyError(f"{s}: scale of '{key}' must be a number, got {val!r}") from None
        if not (math.isfinite(v) and SCALE_RANGE[0] <= v <= SCALE_RANGE[1]):
            raise MorphologyError(f"{s}: scale of '{key}' must lie in [{SCALE_RANGE[0]:g}, {SCALE_RANGE[1]:g}], got {val}")
        if key in scales:
            raise MorphologyError(f"{s}: '{key}' is given twice")
        scales[key] = v
    return base, scales


def _segments_path() -> Path:
    from .spec import config_dir

    return config_dir().parent / "morphology" / "segments.yaml"


def segment_groups(character: str) -> dict[str, list[str]]:
    """The named segment groups of ``character`` (``configs/morphology/segments.yaml``)."""
    p = _segments_path()
    data = yaml.safe_load(p.read_text()) if p.is_file() else {}
    return {k: list(v) for k, v in ((data or {}).get(character) or {}).items()}


def _scaled(v, axis: np.ndarray, s: float) -> list[float]:
    p = np.asarray(v, dtype=float)
    return [float(x) for x in p + (s - 1.0) * float(p @ axis) * axis]


def _scale_geom(g: dict, axis: np.ndarray, s: float) -> None:
    if "fromto" in g:
        ft = g["fromto"]
        g["fromto"] = _scaled(ft[:3], axis, s) + _scaled(ft[3:], axis, s)
    if "pos" in g:
        g["pos"] = _scaled(g["pos"], axis, s)
        k = int(np.argmax(np.abs(axis)))
        if abs(axis[k]) > 1.0 - 1e-9:  # an axis-aligned length: the half-size along it stretches too
            size = list(g.get("size", []))
            t = g.get("type", "")
            if t in ("box", "ellipsoid") and len(size) == 3:
                size[k] *= s
            elif t in ("capsule", "cylinder") and len(size) == 2 and k == 2:
                size[1] *= s
            g["size"] = size


def _bone_scales(raw: Mapping[str, Any], base: str, scales: Mapping[str, float]) -> dict[str, float]:
    """{written bone name: scale} from the variant's keys (groups expanded, twins mapped to originals)."""
    written = {b["name"]: b for b in raw["bones"]}
    twins = {mirror_name(n): n for n, b in written.items() if b.get("mirror")}
    groups = segment_groups(base)
    out: dict[str, float] = {}
    for key, s in scales.items():
        if key in groups:
            names = groups[key]
        elif key in written:
            names = [key]
        elif key in twins:
            raise MorphologyError(f"{base}{VARIANT_SEP}{key}: '{key}' is the mirror twin of '{twins[key]}'; "
                                  f"name '{twins[key]}' (both sides scale together)")
        else:
            known = sorted(groups) + sorted(written)
            raise MorphologyError(f"{base}{VARIANT_SEP}{key}: '{key}' is neither a segment group nor a bone of {base} "
                                  f"(known: {', '.join(known)})")
        for n in names:
            if n not in written:
                raise MorphologyError(f"{_segments_path().name}: group '{key}' of {base} names bone '{n}', "
                                      f"which {base} does not have")
            if n in out and out[n] != s:
                raise MorphologyError(f"{base}{VARIANT_SEP}: bone '{n}' gets two scales ({out[n]:g}, {s:g})")
            out[n] = s
    return out


def _lowest_at_rest(spec: CharacterSpec) -> float:
    import mujoco

    from .builder import lowest_point
    from .mjcf import spec_to_mjcf

    model = mujoco.MjModel.from_xml_string(spec_to_mjcf(spec))  # tendons only: no length ranges needed
    data = mujoco.MjData(model)
    data.qpos[:] = spec.rest_qpos(model)
    mujoco.mj_kinematics(model, data)
    return lowest_point(model, data)[0]


def load_variant(name: str, base_raw: Mapping[str, Any], source: Path | None = None) -> CharacterSpec:
    """The spec of variant ``name`` built from the base character's parsed YAML ``base_raw``."""
    base, scales = parse_variant(name)
    base_spec = parse_character(base_raw, source)
    if not scales:
        return base_spec
    raw = copy.deepcopy(dict(base_raw))
    bone_scale = _bone_scales(raw, base, scales)
    children: dict[str, list[dict]] = {}
    for b in raw["bones"]:
        if b.get("parent") is not None:
            children.setdefault(b["parent"], []).append(b)
    axes: dict[str, np.ndarray] = {}
    for n, s in bone_scale.items():
        kids = children.get(n, [])
        if len(kids) != 1:
            raise MorphologyError(f"{name}: bone '{n}' has {len(kids)} child bones; a length is defined by exactly one "
                                  f"(origin → child)")
        off = np.asarray(kids[0].get("pos", [0.0, 0.0, 0.0]), dtype=float)
        if np.linalg.norm(off) < 1e-9:
            raise MorphologyError(f"{name}: bone '{n}' has its child at its origin: no length to scale")
        axes[n] = off / np.linalg.norm(off)
    for b in raw["bones"]:
        n = b["name"]
        if b.get("parent") in bone_scale:
            p = b["parent"]
            b["pos"] = _scaled(b.get("pos", [0.0, 0.0, 0.0]), axes[p], bone_scale[p])
        if n in bone_scale:
            b["mass"] = float(b["mass"]) * bone_scale[n]
            for g in b.get("geoms", []) or []:
                _scale_geom(g, axes[n], bone_scale[n])
    for m in raw["muscles"]:
        for pt in m["path"]:
            if pt["bone"] in bone_scale:
                pt["pos"] = _scaled(pt["pos"], axes[pt["bone"]], bone_scale[pt["bone"]])
        for w in m.get("wrap", []) or []:
            if w["bone"] in bone_scale:
                for k in ("pos", "side"):
                    if w.get(k) is not None:
                        w[k] = _scaled(w[k], axes[w["bone"]], bone_scale[w["bone"]])
    for e in raw.get("end_effectors", []) or []:
        if e["bone"] in bone_scale:
            _scale_geom(e["geom"], axes[e["bone"]], bone_scale[e["bone"]])
    spec = parse_character(raw, source)
    # stand the rest pose on the ground again: the base's clearance at rest is kept
    raw["root_height"] = round(float(spec.root_height) + _lowest_at_rest(base_spec) - _lowest_at_rest(spec), 6)
    raw["name"] = base_spec.name  # parse_character wants an identifier; the variant name is set after
    spec = parse_character(raw, source)
    spec.name = variant_name(base, scales)
    return spec
