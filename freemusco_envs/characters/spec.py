"""Character specifications: the YAML format, its dataclasses and its validation.

A character is one YAML file (``configs/characters/<name>.yaml``).  It is parsed and fully
validated here, before any MuJoCo call; every problem raises :class:`MorphologyError` (a
``ValueError``) whose message names the file and the field, e.g.::

    humanoid.yaml: muscles[3] 'vasti_r': path[1].bone 'femr' does not exist

Units: metres, kilograms, newtons, seconds; joint angles in the YAML are in **degrees**
(the parsed spec holds radians).

Top-level keys
--------------
``name`` (str, required)            character name.
``description`` (str)               free text.
``root_height`` (m, required)       height of the root body origin at the rest pose.
``joint_defaults`` (mapping)        defaults for every joint: ``damping`` (N·m·s/rad, default 1),
                                    ``armature`` (kg·m², default 0.02), ``stiffness`` (N·m/rad,
                                    default 0).
``muscle_defaults`` (mapping)       defaults for every muscle: ``timeconst`` ([act, deact] s,
                                    default [0.01, 0.04]), ``range`` (operating range of the
                                    normalised length, default [0.75, 1.05]), ``vmax`` (1.5),
                                    ``fpmax`` (1.3), ``fvmax`` (1.2), ``lmin`` (0.5), ``lmax`` (1.6)
                                    — MuJoCo's muscle model parameters.
``bones`` (list, required)          rigid bodies; the first is the root.
``muscles`` (list, required)        muscle-tendon units.
``end_effectors`` (list)            contact geoms that are feet or hands.
``rest_pose`` (mapping)             joint name → angle in degrees (unlisted joints are 0).

Bones
-----
``{name, parent, pos, mass, joints, geoms, mirror}``

- ``name`` (required, unique); ``parent``: the parent bone's name, ``null`` (or absent) only
  for the first bone, which is the root and gets a free joint named ``root`` (it may not list
  joints).
- ``pos``: [x, y, z] of the bone's origin (= its joints' centre) in the parent's frame; default
  [0, 0, 0].  Every body frame has the world orientation when all joint angles are 0
  (x forward, y left, z up), so positions are simply offsets in the standing character.
- ``mass`` (kg, > 0, required): spread over the bone's geoms (and end-effector geoms on it)
  in proportion to their volume; inertia follows from the geoms.
- ``joints``: list of ``{name, type: hinge, axis, range: [lo, hi] (deg), pos, damping, armature,
  stiffness}``; ``axis`` and ``range`` are required, ``name`` defaults to ``<bone>_j<i>``.
  Several hinges on one bone compose in list order (the first is nearest the parent).
- ``geoms``: list of ``{type, size, pos, fromto, rgba}``; ``type`` is capsule, cylinder, box,
  sphere or ellipsoid.  ``size`` follows MuJoCo: capsule/cylinder ``[radius]`` with ``fromto``
  (6 numbers) or ``[radius, half_length]`` (along z) with ``pos``; box and ellipsoid
  ``[hx, hy, hz]`` half sizes (axis aligned); sphere ``[radius]``.

Muscles
-------
``{name, path, force, timeconst, wrap, mirror}``

- ``path``: ≥ 2 points ``{bone, pos}`` (pos in that bone's frame), spanning ≥ 2 bones; the
  tendon runs through them in order (via points).  ``force``: peak isometric force (N, > 0).
- ``wrap`` (optional, keep it rare: wraps cost time): list of ``{after, bone, type: sphere|cylinder,
  pos, radius, axis, side}``; the wrapping geom is inserted between path points ``after`` and
  ``after + 1``; ``axis`` is the cylinder axis (default [0, 0, 1]); ``side`` (a position on the
  same bone) picks the side the tendon passes.

End effectors
-------------
``{name, bone, kind: foot|hand, geom: {...}, friction, mirror}``: a contact geom named exactly
``name`` on ``bone``; ``name`` must contain ``kind`` (e.g. ``foot_r``, ``hand_l``).

Mirroring
---------
A bone, muscle or end effector with ``mirror: true`` must have ``_r`` as a name token (``thigh_r``,
``vas_lat_r``, ``neck1_lat_r``) and generates a left twin right after itself in which every
``_r`` token of every name (its own, its parent, its joints, its path bones, its bone) becomes
``_l``, and the reflection y → −y is applied: positions and ``fromto`` get y negated, hinge axes
(x, y, z) become (−x, y, −z) — a reflected rotation R ↦ M R M with M = diag(1, −1, 1) is a
rotation of the same angle about −M·axis — so the same angle on ``hip_add_r`` and ``hip_add_l``
gives a mirror-symmetric pose; cylinder wrap axes become (x, −y, z).  A ``rest_pose`` entry for a
mirrored ``_r`` joint is copied to its ``_l`` twin unless the twin is listed explicitly.
Names without ``_r`` (``pelvis``) are shared by both sides.

Parsed spec
-----------
:class:`CharacterSpec` holds the bones in model (depth-first) order, the muscles in spec order
(twins right after their originals), the rest pose in radians, ``content_hash`` (sha256 of the
canonical JSON of the parsed YAML), ``total_mass``, ``pose_joints`` (non-root joint names in model
order), ``muscle_names`` and ``rest_qpos(model)``.  Unknown keys anywhere are errors.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = [
    "MorphologyError",
    "JointSpec",
    "GeomSpec",
    "BoneSpec",
    "PathPoint",
    "WrapSpec",
    "MuscleSpec",
    "EndEffectorSpec",
    "CharacterSpec",
    "load_character",
    "parse_character",
    "list_characters",
    "config_dir",
]


class MorphologyError(ValueError):
    """An invalid character specification (message names the file and the field)."""


GEOM_TYPES = ("capsule", "cylinder", "box", "sphere", "ellipsoid")
WRAP_TYPES = ("sphere", "cylinder")
EE_KINDS = ("foot", "hand")
RESERVED_NAMES = ("root", "floor", "world")

JOINT_DEFAULTS = {"damping": 1.0, "armature": 0.02, "stiffness": 0.0}
MUSCLE_DEFAULTS = {
    "timeconst": (0.01, 0.04),
    "range": (0.75, 1.05),
    "vmax": 1.5,
    "fpmax": 1.3,
    "fvmax": 1.2,
    "lmin": 0.5,
    "lmax": 1.6,
}

_MIRROR_RE = re.compile(r"_r(?=_|$)")


def mirror_name(name: str) -> str:
    """``thigh_r`` → ``thigh_l``; names without an ``_r`` token are unchanged."""
    return _MIRROR_RE.sub("_l", name)


def _mirror_pos(v):
    return None if v is None else (v[0], -v[1], v[2])


def _mirror_axis(a):
    return (-a[0], a[1], -a[2])


# ----------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True)
class JointSpec:
    name: str
    bone: str
    axis: tuple[float, float, float]
    range: tuple[float, float]  # radians
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    damping: float = 1.0
    armature: float = 0.02
    stiffness: float = 0.0
    type: str = "hinge"


@dataclass(frozen=True)
class GeomSpec:
    type: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] | None = None
    fromto: tuple[float, ...] | None = None
    rgba: tuple[float, float, float, float] | None = None

    def volume(self) -> float:
        s = self.size
        if self.type == "sphere":
            return 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.type in ("box",):
            return 8.0 * s[0] * s[1] * s[2]
        if self.type == "ellipsoid":
            return 4.0 / 3.0 * math.pi * s[0] * s[1] * s[2]
        r = s[0]
        if self.fromto is not None:
            f = self.fromto
            length = math.dist(f[:3], f[3:])
        else:
            length = 2.0 * s[1]
        vol = math.pi * r * r * length
        if self.type == "capsule":
            vol += 4.0 / 3.0 * math.pi * r**3
        return vol


@dataclass(frozen=True)
class BoneSpec:
    name: str
    parent: str | None
    pos: tuple[float, float, float]
    mass: float
    joints: tuple[JointSpec, ...]
    geoms: tuple[GeomSpec, ...]


@dataclass(frozen=True)
class PathPoint:
    bone: str
    pos: tuple[float, float, float]


@dataclass(frozen=True)
class WrapSpec:
    after: int
    bone: str
    type: str
    pos: tuple[float, float, float]
    radius: float
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    side: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class MuscleSpec:
    name: str
    path: tuple[PathPoint, ...]
    force: float
    timeconst: tuple[float, float]
    wraps: tuple[WrapSpec, ...] = ()
    range: tuple[float, float] = (0.75, 1.05)
    vmax: float = 1.5
    fpmax: float = 1.3
    fvmax: float = 1.2
    lmin: float = 0.5
    lmax: float = 1.6


@dataclass(frozen=True)
class EndEffectorSpec:
    name: str
    bone: str
    kind: str
    geom: GeomSpec
    friction: float | None = None


@dataclass
class CharacterSpec:
    name: str
    description: str
    source: Path | None
    content_hash: str
    root_height: float
    bones: list[BoneSpec]
    muscles: list[MuscleSpec]
    end_effectors: list[EndEffectorSpec]
    rest_pose: dict[str, float]  # every pose joint (model order) -> rest angle in radians
    raw: dict = field(default_factory=dict, repr=False)

    # ---- derived views
    @property
    def root(self) -> BoneSpec:
        return self.bones[0]

    @property
    def bone_names(self) -> list[str]:
        return [b.name for b in self.bones]

    @property
    def muscle_names(self) -> list[str]:
        return [m.name for m in self.muscles]

    @property
    def joints(self) -> list[JointSpec]:
        return [j for b in self.bones for j in b.joints]

    @property
    def pose_joints(self) -> list[str]:
        """Non-root joint names in model order."""
        return [j.name for j in self.joints]

    @property
    def total_mass(self) -> float:
        return float(sum(b.mass for b in self.bones))

    @property
    def total_muscle_force(self) -> float:
        return float(sum(m.force for m in self.muscles))

    def bone(self, name: str) -> BoneSpec:
        for b in self.bones:
            if b.name == name:
                return b
        raise KeyError(name)

    def rest_angles(self) -> np.ndarray:
        """Rest angles (radians) of ``pose_joints``, in that order."""
        return np.array([self.rest_pose.get(n, 0.0) for n in self.pose_joints])

    def rest_qpos(self, model) -> np.ndarray:
        """qpos of the rest pose for a model built from this spec.

        Root at (0, 0, root_height) with identity orientation, every listed joint at its
        rest angle, all others 0.
        """
        import mujoco

        q = np.array(model.qpos0, dtype=np.float64).copy()
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root")
        if jid < 0:
            raise ValueError("model has no free joint named 'root'")
        a = model.jnt_qposadr[jid]
        q[a : a + 3] = (0.0, 0.0, self.root_height)
        q[a + 3 : a + 7] = (1.0, 0.0, 0.0, 0.0)
        for name in self.pose_joints:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise ValueError(f"model has no joint {name!r}")
            q[model.jnt_qposadr[jid]] = self.rest_pose.get(name, 0.0)
        return q


# ----------------------------------------------------------------------------- validation helpers

_FLOAT_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


class _Checker:
    def __init__(self, fname: str):
        self.fname = fname

    def fail(self, loc: str, msg: str):
        raise MorphologyError(f"{self.fname}: {loc}: {msg}" if loc else f"{self.fname}: {msg}")

    def mapping(self, obj, loc, what, required=(), optional=()):
        if not isinstance(obj, dict):
            self.fail(loc, f"{what}must be a mapping, got {type(obj).__name__}")
        allowed = tuple(required) + tuple(optional)
        for k in obj:
            if k not in allowed:
                self.fail(loc, f"{what}unknown key {k!r} (allowed: {', '.join(allowed)})")
        for k in required:
            if k not in obj or obj[k] is None and k != "parent":
                self.fail(loc, f"{what}{k} is required")
        return obj

    def number(self, x, loc, fld, *, positive=False, nonneg=False):
        if isinstance(x, str) and _FLOAT_RE.match(x.strip()):
            x = float(x)
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            self.fail(loc, f"{fld} must be a finite number, got {x!r}")
        x = float(x)
        if positive and x <= 0:
            self.fail(loc, f"{fld} must be positive, got {x:g}")
        if nonneg and x < 0:
            self.fail(loc, f"{fld} must be non-negative, got {x:g}")
        return x

    def vec(self, x, loc, fld, n, *, positive=False):
        if not isinstance(x, (list, tuple)) or len(x) != n:
            self.fail(loc, f"{fld} must be a list of {n} numbers, got {x!r}")
        return tuple(self.number(v, loc, f"{fld}[{i}]", positive=positive) for i, v in enumerate(x))

    def name(self, x, loc, fld="name"):
        if not isinstance(x, str) or not re.match(r"^[A-Za-z][A-Za-z0-9_]*$", x):
            self.fail(loc, f"{fld} must be an identifier string (letters, digits, _), got {x!r}")
        return x

    def flag(self, x, loc, fld):
        if not isinstance(x, bool):
            self.fail(loc, f"{fld} must be true or false, got {x!r}")
        return x


def _item_loc(section: str, i: int, item) -> str:
    nm = item.get("name") if isinstance(item, dict) else None
    return f"{section}[{i}] {nm!r}" if isinstance(nm, str) else f"{section}[{i}]"


def _mirror_loc(loc: str, name: str, twin: str) -> str:
    return loc.replace(repr(name), f"{twin!r} (mirror of {name!r})")


# ----------------------------------------------------------------------------- parsing


def _parse_geom(c: _Checker, g, loc, fld) -> GeomSpec:
    c.mapping(g, loc, f"{fld}.", required=("type", "size"), optional=("pos", "fromto", "rgba"))
    t = g["type"]
    if t not in GEOM_TYPES:
        c.fail(loc, f"{fld}.type {t!r} is not one of {', '.join(GEOM_TYPES)}")
    size = g["size"]
    if not isinstance(size, (list, tuple)):
        size = [size]
    size = tuple(c.number(s, loc, f"{fld}.size[{i}]", positive=True) for i, s in enumerate(size))
    fromto = None
    if g.get("fromto") is not None:
        if t not in ("capsule", "cylinder"):
            c.fail(loc, f"{fld}.fromto is only allowed for capsule and cylinder geoms")
        if g.get("pos") is not None:
            c.fail(loc, f"{fld}: give either fromto or pos, not both")
        fromto = c.vec(g["fromto"], loc, f"{fld}.fromto", 6)
        if math.dist(fromto[:3], fromto[3:]) < 1e-9:
            c.fail(loc, f"{fld}.fromto has zero length")
        want = 1
    else:
        want = {"capsule": 2, "cylinder": 2, "box": 3, "sphere": 1, "ellipsoid": 3}[t]
    if len(size) != want:
        c.fail(loc, f"{fld}.size must have {want} value(s) for a {t}" + (" with fromto" if fromto else ""))
    pos = c.vec(g["pos"], loc, f"{fld}.pos", 3) if g.get("pos") is not None else None
    rgba = c.vec(g["rgba"], loc, f"{fld}.rgba", 4) if g.get("rgba") is not None else None
    return GeomSpec(type=t, size=size, pos=pos, fromto=fromto, rgba=rgba)


def _mirror_geom(g: GeomSpec) -> GeomSpec:
    ft = None
    if g.fromto is not None:
        f = g.fromto
        ft = (f[0], -f[1], f[2], f[3], -f[4], f[5])
    return GeomSpec(type=g.type, size=g.size, pos=_mirror_pos(g.pos), fromto=ft, rgba=g.rgba)


def _check_mirror_name(c, loc, name, item):
    mirror = c.flag(item.get("mirror", False), loc, "mirror")
    if mirror and mirror_name(name) == name:
        c.fail(loc, f"mirror: true requires a name with an '_r' token (e.g. 'thigh_r'), got {name!r}")
    return mirror


def parse_character(raw: Any, source: str | Path | None = None) -> CharacterSpec:
    """Validate a parsed YAML document and build a :class:`CharacterSpec`."""
    fname = Path(source).name if source is not None else "<spec>"
    c = _Checker(fname)
    c.mapping(
        raw,
        "",
        "",
        required=("name", "root_height", "bones", "muscles"),
        optional=("description", "end_effectors", "rest_pose", "joint_defaults", "muscle_defaults"),
    )
    name = c.name(raw["name"], "", "name")
    description = raw.get("description") or ""
    if not isinstance(description, str):
        c.fail("", "description must be a string")
    root_height = c.number(raw["root_height"], "", "root_height", positive=True)

    jd = dict(JOINT_DEFAULTS)
    if raw.get("joint_defaults") is not None:
        c.mapping(raw["joint_defaults"], "joint_defaults", "", optional=tuple(JOINT_DEFAULTS))
        for k, v in raw["joint_defaults"].items():
            jd[k] = c.number(v, "joint_defaults", k, nonneg=True)
    md = dict(MUSCLE_DEFAULTS)
    if raw.get("muscle_defaults") is not None:
        c.mapping(raw["muscle_defaults"], "muscle_defaults", "", optional=tuple(MUSCLE_DEFAULTS))
        for k, v in raw["muscle_defaults"].items():
            if k in ("timeconst", "range"):
                md[k] = c.vec(v, "muscle_defaults", k, 2, positive=True)
            else:
                md[k] = c.number(v, "muscle_defaults", k, positive=True)
        if md["range"][0] >= md["range"][1]:
            c.fail("muscle_defaults", f"range {list(md['range'])} is inverted")

    # ---------------- bones
    bones_raw = raw["bones"]
    if not isinstance(bones_raw, list) or not bones_raw:
        c.fail("", "bones must be a non-empty list")
    bones: list[BoneSpec] = []
    bone_locs: dict[str, str] = {}
    mirrored_joints: dict[str, str] = {}  # original _r joint -> twin
    for i, b in enumerate(bones_raw):
        loc = _item_loc("bones", i, b)
        c.mapping(b, loc, "", required=("name", "mass"), optional=("parent", "pos", "joints", "geoms", "mirror"))
        bname = c.name(b["name"], loc)
        parent = b.get("parent")
        if i == 0:
            if parent is not None:
                c.fail(loc, f"parent must be null for the first (root) bone, got {parent!r}")
        else:
            if parent is None:
                c.fail(loc, "parent is required (only the first bone, the root, has no parent)")
            c.name(parent, loc, "parent")
        pos = c.vec(b.get("pos", [0, 0, 0]), loc, "pos", 3)
        mass = c.number(b["mass"], loc, "mass", positive=True)
        joints_raw = b.get("joints") or []
        if not isinstance(joints_raw, list):
            c.fail(loc, "joints must be a list")
        if i == 0 and joints_raw:
            c.fail(loc, "joints: the root bone gets the free joint 'root' and may not list joints")
        joints = []
        for k, j in enumerate(joints_raw):
            fld = f"joints[{k}]"
            c.mapping(j, loc, f"{fld}.", required=("axis", "range"),
                      optional=("name", "type", "pos", "damping", "armature", "stiffness"))
            jname = c.name(j["name"], loc, f"{fld}.name") if j.get("name") is not None else f"{bname}_j{k}"
            jtype = j.get("type", "hinge")
            if jtype != "hinge":
                c.fail(loc, f"{fld}.type {jtype!r} is not supported (only 'hinge')")
            axis = c.vec(j["axis"], loc, f"{fld}.axis", 3)
            norm = math.sqrt(sum(a * a for a in axis))
            if norm < 1e-9:
                c.fail(loc, f"{fld}.axis must be non-zero")
            axis = tuple(a / norm for a in axis)
            rng = c.vec(j["range"], loc, f"{fld}.range", 2)
            if rng[0] >= rng[1]:
                c.fail(loc, f"{fld}.range [{rng[0]:g}, {rng[1]:g}] is inverted (need lo < hi)")
            if rng[0] < -360 or rng[1] > 360:
                c.fail(loc, f"{fld}.range must lie within [-360, 360] degrees")
            props = {k2: c.number(j.get(k2, jd[k2]), loc, f"{fld}.{k2}", nonneg=True) for k2 in JOINT_DEFAULTS}
            jpos = c.vec(j.get("pos", [0, 0, 0]), loc, f"{fld}.pos", 3)
            joints.append(JointSpec(name=jname, bone=bname, axis=axis,
                                    range=(math.radians(rng[0]), math.radians(rng[1])), pos=jpos, **props))
        geoms_raw = b.get("geoms") or []
        if not isinstance(geoms_raw, list):
            c.fail(loc, "geoms must be a list")
        geoms = tuple(_parse_geom(c, g, loc, f"geoms[{k}]") for k, g in enumerate(geoms_raw))
        bone = BoneSpec(name=bname, parent=parent, pos=pos, mass=mass, joints=tuple(joints), geoms=geoms)
        items = [(bone, loc)]
        if _check_mirror_name(c, loc, bname, b):
            twin_joints = []
            for k, (jj, jr) in enumerate(zip(joints, joints_raw)):
                tn = f"{mirror_name(bname)}_j{k}" if jr.get("name") is None else mirror_name(jj.name)
                if tn == jj.name:
                    c.fail(loc, f"joints[{k}].name {jj.name!r} of a mirrored bone needs an '_r' token")
                mirrored_joints[jj.name] = tn
                twin_joints.append(JointSpec(name=tn, bone=mirror_name(bname), axis=_mirror_axis(jj.axis),
                                             range=jj.range, pos=_mirror_pos(jj.pos), damping=jj.damping,
                                             armature=jj.armature, stiffness=jj.stiffness))
            twin = BoneSpec(name=mirror_name(bname), parent=mirror_name(parent) if parent else None,
                            pos=_mirror_pos(pos), mass=mass, joints=tuple(twin_joints),
                            geoms=tuple(_mirror_geom(g) for g in geoms))
            items.append((twin, _mirror_loc(loc, bname, twin.name)))
        for bn, bl in items:
            if bn.name in RESERVED_NAMES:
                c.fail(bl, f"name {bn.name!r} is reserved")
            if bn.name in bone_locs:
                c.fail(bl, f"duplicate bone name {bn.name!r} (first defined at {bone_locs[bn.name]})")
            bone_locs[bn.name] = bl
            bones.append(bn)

    by_name = {b.name: b for b in bones}
    for b in bones[1:]:
        if b.parent not in by_name:
            c.fail(bone_locs[b.name], f"parent {b.parent!r} does not exist")
    for b in bones[1:]:  # cycles: every chain of parents must reach the root
        seen = [b.name]
        cur = b
        while cur.parent is not None:
            cur = by_name[cur.parent]
            if cur.name in seen:
                chain = " -> ".join(seen + [cur.name])
                c.fail(bone_locs[b.name], f"parent cycle: {chain}")
            seen.append(cur.name)
    # depth-first (model) order
    children: dict[str, list[BoneSpec]] = {b.name: [] for b in bones}
    for b in bones[1:]:
        children[b.parent].append(b)
    ordered: list[BoneSpec] = []
    stack = [bones[0]]
    while stack:
        b = stack.pop()
        ordered.append(b)
        stack.extend(reversed(children[b.name]))
    joint_locs: dict[str, str] = {}
    joint_by_name: dict[str, JointSpec] = {}
    for b in ordered:
        for k, j in enumerate(b.joints):
            if j.name in RESERVED_NAMES:
                c.fail(bone_locs[b.name], f"joints[{k}].name {j.name!r} is reserved")
            if j.name in joint_locs:
                c.fail(bone_locs[b.name], f"joints[{k}].name: duplicate joint name {j.name!r} "
                                          f"(also in {joint_locs[j.name]})")
            joint_locs[j.name] = bone_locs[b.name]
            joint_by_name[j.name] = j

    # ---------------- end effectors
    ees: list[EndEffectorSpec] = []
    ee_raw = raw.get("end_effectors") or []
    if not isinstance(ee_raw, list):
        c.fail("", "end_effectors must be a list")
    ee_names: dict[str, str] = {}
    for i, e in enumerate(ee_raw):
        loc = _item_loc("end_effectors", i, e)
        c.mapping(e, loc, "", required=("name", "bone", "kind", "geom"), optional=("friction", "mirror"))
        ename = c.name(e["name"], loc)
        kind = e["kind"]
        if kind not in EE_KINDS:
            c.fail(loc, f"kind {kind!r} is invalid (must be one of {', '.join(EE_KINDS)})")
        if kind not in ename:
            c.fail(loc, f"name {ename!r} must contain its kind {kind!r}")
        c.name(e["bone"], loc, "bone")
        geom = _parse_geom(c, e["geom"], loc, "geom")
        fr = c.number(e["friction"], loc, "friction", positive=True) if e.get("friction") is not None else None
        items = [(EndEffectorSpec(ename, e["bone"], kind, geom, fr), loc)]
        if _check_mirror_name(c, loc, ename, e):
            tn = mirror_name(ename)
            items.append((EndEffectorSpec(tn, mirror_name(e["bone"]), kind, _mirror_geom(geom), fr),
                          _mirror_loc(loc, ename, tn)))
        for ee, el in items:
            if ee.bone not in by_name:
                c.fail(el, f"bone {ee.bone!r} does not exist")
            if ee.name in ee_names or ee.name in RESERVED_NAMES:
                c.fail(el, f"name {ee.name!r} is duplicate or reserved")
            ee_names[ee.name] = el
            ees.append(ee)

    # ---------------- muscles
    ms_raw = raw["muscles"]
    if not isinstance(ms_raw, list) or not ms_raw:
        c.fail("", "muscles must be a non-empty list")
    muscles: list[MuscleSpec] = []
    m_locs: dict[str, str] = {}
    for i, m in enumerate(ms_raw):
        loc = _item_loc("muscles", i, m)
        c.mapping(m, loc, "", required=("name", "path", "force"), optional=("timeconst", "wrap", "mirror"))
        mname = c.name(m["name"], loc)
        force = c.number(m["force"], loc, "force", positive=True)
        tc = c.vec(m["timeconst"], loc, "timeconst", 2, positive=True) if m.get("timeconst") is not None \
            else md["timeconst"]
        path_raw = m["path"]
        if not isinstance(path_raw, list) or len(path_raw) < 2:
            n = len(path_raw) if isinstance(path_raw, list) else 0
            c.fail(loc, f"path must be a list of at least 2 points, got {n}")
        path = []
        for k, p in enumerate(path_raw):
            c.mapping(p, loc, f"path[{k}].", required=("bone", "pos"))
            c.name(p["bone"], loc, f"path[{k}].bone")
            path.append(PathPoint(p["bone"], c.vec(p["pos"], loc, f"path[{k}].pos", 3)))
        wraps = []
        wr = m.get("wrap") or []
        if not isinstance(wr, list):
            c.fail(loc, "wrap must be a list")
        for k, w in enumerate(wr):
            fld = f"wrap[{k}]"
            c.mapping(w, loc, f"{fld}.", required=("after", "bone", "type", "pos", "radius"), optional=("axis", "side"))
            after = w["after"]
            if isinstance(after, bool) or not isinstance(after, int) or not 0 <= after < len(path) - 1:
                c.fail(loc, f"{fld}.after must be an integer in [0, {len(path) - 2}], got {after!r}")
            if w["type"] not in WRAP_TYPES:
                c.fail(loc, f"{fld}.type {w['type']!r} is not one of {', '.join(WRAP_TYPES)}")
            c.name(w["bone"], loc, f"{fld}.bone")
            axis = c.vec(w.get("axis", [0, 0, 1]), loc, f"{fld}.axis", 3)
            side = c.vec(w["side"], loc, f"{fld}.side", 3) if w.get("side") is not None else None
            wraps.append(WrapSpec(after, w["bone"], w["type"], c.vec(w["pos"], loc, f"{fld}.pos", 3),
                                  c.number(w["radius"], loc, f"{fld}.radius", positive=True), axis, side))
        ms = MuscleSpec(mname, tuple(path), force, tc, tuple(wraps), md["range"], md["vmax"], md["fpmax"],
                        md["fvmax"], md["lmin"], md["lmax"])
        items = [(ms, loc)]
        if _check_mirror_name(c, loc, mname, m):
            tn = mirror_name(mname)
            tpath = tuple(PathPoint(mirror_name(p.bone), _mirror_pos(p.pos)) for p in path)
            twraps = tuple(WrapSpec(w.after, mirror_name(w.bone), w.type, _mirror_pos(w.pos), w.radius,
                                    _mirror_pos(w.axis), _mirror_pos(w.side)) for w in wraps)
            items.append((MuscleSpec(tn, tpath, force, tc, twraps, md["range"], md["vmax"], md["fpmax"],
                                     md["fvmax"], md["lmin"], md["lmax"]), _mirror_loc(loc, mname, tn)))
        for mm, ml in items:
            if mm.name in m_locs:
                c.fail(ml, f"duplicate muscle name {mm.name!r} (first defined at {m_locs[mm.name]})")
            for k, p in enumerate(mm.path):
                if p.bone not in by_name:
                    c.fail(ml, f"path[{k}].bone {p.bone!r} does not exist")
            if len({p.bone for p in mm.path}) < 2:
                c.fail(ml, "path must span at least two bones (otherwise its length never changes)")
            for k, w in enumerate(mm.wraps):
                if w.bone not in by_name:
                    c.fail(ml, f"wrap[{k}].bone {w.bone!r} does not exist")
            m_locs[mm.name] = ml
            muscles.append(mm)

    # ---------------- rest pose
    rest: dict[str, float] = {}
    rp = raw.get("rest_pose") or {}
    c.mapping(rp, "rest_pose", "", optional=tuple(rp) if isinstance(rp, dict) else ())
    for jn, deg in rp.items():
        if not isinstance(jn, str) or jn not in joint_by_name:
            c.fail("rest_pose", f"{jn}: joint {jn!r} does not exist")
        val = c.number(deg, "rest_pose", jn)
        rest[jn] = math.radians(val)
    for jn in list(rest):
        tw = mirrored_joints.get(jn)
        if tw is not None and tw not in rest:
            rest[tw] = rest[jn]
    for jn, val in rest.items():
        lo, hi = joint_by_name[jn].range
        if not lo <= val <= hi:
            c.fail("rest_pose", f"{jn}: {math.degrees(val):g} deg is outside its range "
                                f"[{math.degrees(lo):g}, {math.degrees(hi):g}]")

    rest = {j.name: rest.get(j.name, 0.0) for b in ordered for j in b.joints}  # every joint, model order
    canon = json.dumps(raw, sort_keys=True, separators=(",", ":"), default=str)
    return CharacterSpec(
        name=name,
        description=description,
        source=Path(source).resolve() if source is not None else None,
        content_hash=hashlib.sha256(canon.encode()).hexdigest(),
        root_height=root_height,
        bones=ordered,
        muscles=muscles,
        end_effectors=ees,
        rest_pose=rest,
        raw=raw,
    )


# ----------------------------------------------------------------------------- loading


def config_dir() -> Path:
    """Directory of the shipped character YAMLs (``$FREEMUSCO_CONFIG_DIR`` overrides the base)."""
    env = os.environ.get("FREEMUSCO_CONFIG_DIR")
    if env:
        p = Path(env)
        return p / "characters" if (p / "characters").is_dir() else p
    return Path(__file__).resolve().parents[2] / "configs" / "characters"


def list_characters() -> list[str]:
    d = config_dir()
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def load_character(name_or_path: str | os.PathLike | CharacterSpec) -> CharacterSpec:
    """Load a character by name (``configs/characters/<name>.yaml``) or from a YAML path; either may
    end in a morphology variant, ``humanoid@leg=0.9`` (:mod:`.morphology`)."""
    if isinstance(name_or_path, CharacterSpec):
        return name_or_path
    s, variant = str(name_or_path), ""
    if "@" in s:
        s, variant = s.split("@", 1)
    p = Path(s)
    if not (s.endswith((".yaml", ".yml")) or os.sep in s or p.is_file()):
        p = config_dir() / f"{s}.yaml"
        if not p.is_file():
            raise MorphologyError(f"{s}: no such character (known: {', '.join(list_characters()) or 'none'}; "
                                  f"looked in {config_dir()})")
    if not p.is_file():
        raise MorphologyError(f"{p.name}: file not found ({p})")
    try:
        raw = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        raise MorphologyError(f"{p.name}: invalid YAML: {e}") from None
    if variant:
        from .morphology import load_variant  # it builds MuJoCo models: imported only for variants

        name = raw.get("name") if isinstance(raw, dict) else None
        return load_variant(f"{name or p.stem}@{variant}", raw, p)
    return parse_character(raw, p)
