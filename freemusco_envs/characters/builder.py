"""CharacterSpec → ``mujoco.MjModel``: the MJCF text of :mod:`.mjcf` with the muscles' length
ranges from the on-disk cache (:mod:`.lengthrange`), compiled; its torque-motor twin
(:func:`build_motor_model`); and the lowest point of a posed model.

The model conventions (binding, see docs/design.md) are listed in :mod:`.mjcf`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .lengthrange import get_lengthranges
from .mjcf import BUILDER_VERSION, DEFAULT_TIMESTEP, INTEGRATORS, spec_to_mjcf
from .spec import CharacterSpec, load_character

__all__ = ["BUILDER_VERSION", "build_mjcf", "build_model", "build_motor_model", "lowest_point", "DEFAULT_TIMESTEP",
           "INTEGRATORS"]


def build_mjcf(spec: CharacterSpec | str, timestep: float | None = None, lengthranges=None,
               actuators: bool = True, integrator: str = "implicitfast") -> str:
    """MJCF text for ``spec``.

    ``lengthranges``: {muscle: (lo, hi)}; when None and ``actuators`` is true they come from the
    length-range cache (computed on first use).  ``actuators=False`` gives the tendons only (used
    to sample length ranges).  ``integrator`` defaults to implicitfast (the contract); "Euler"
    (joint damping still implicit) is about 1.5x faster per step.
    """
    spec = load_character(spec)
    if actuators and lengthranges is None:
        lengthranges = get_lengthranges(spec)
    return spec_to_mjcf(spec, lengthranges if actuators else None, timestep=timestep, integrator=integrator)


def build_model(spec: CharacterSpec | str, timestep: float | None = None,
                integrator: str = "implicitfast") -> mujoco.MjModel:
    """Compile ``spec`` (a CharacterSpec, a character name or a YAML path) into an MjModel."""
    spec = load_character(spec)
    return mujoco.MjModel.from_xml_string(build_mjcf(spec, timestep=timestep, integrator=integrator))


def build_motor_model(spec: CharacterSpec | str, motor_limits, timestep: float | None = None,
                      integrator: str = "implicitfast") -> mujoco.MjModel:
    """Compile the torque twin of ``spec``: its bodies, joints and contacts with one motor per
    joint instead of the muscles. ``motor_limits``: {joint: (negative, positive)} in N·m, or an
    object with ``as_dict()`` giving that (``torque_limits.TorqueLimits``)."""
    spec = load_character(spec)
    limits = motor_limits.as_dict() if hasattr(motor_limits, "as_dict") else dict(motor_limits)
    missing = [j for j in spec.pose_joints if j not in limits]
    if missing:
        raise ValueError(f"motor limits missing for joints {missing}")
    xml = spec_to_mjcf(spec, timestep=timestep, integrator=integrator, motor_limits=limits)
    return mujoco.MjModel.from_xml_string(xml)


def lowest_point(model: mujoco.MjModel, data: mujoco.MjData, geom_ids=None) -> tuple[float, int]:
    """(min z, geom id) over the collidable body geoms (needs mj_kinematics / mj_forward)."""
    best, best_id = math.inf, -1
    ids = range(model.ngeom) if geom_ids is None else geom_ids
    for g in ids:
        if model.geom_contype[g] == 0 or model.geom_bodyid[g] == 0:
            continue
        t = model.geom_type[g]
        s = model.geom_size[g]
        p = data.geom_xpos[g]
        R = data.geom_xmat[g].reshape(3, 3)
        if t == mujoco.mjtGeom.mjGEOM_SPHERE:
            z = p[2] - s[0]
        elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            z = p[2] - abs(R[2, 2]) * s[1] - s[0]
        elif t == mujoco.mjtGeom.mjGEOM_CYLINDER:
            z = p[2] - abs(R[2, 2]) * s[1] - s[0] * math.hypot(R[2, 0], R[2, 1])
        elif t == mujoco.mjtGeom.mjGEOM_BOX:
            z = p[2] - float(np.abs(R[2, :]) @ s[:3])
        elif t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            z = p[2] - float(np.sqrt(((R[2, :] * s[:3]) ** 2).sum()))
        else:
            continue
        if z < best:
            best, best_id = z, g
    return best, best_id
