"""CharacterSpec → MJCF text, given the muscles' length ranges (or the tendons only, without
actuators). Compiling and the length-range cache live in :mod:`.builder` and :mod:`.lengthrange`.

Model conventions (binding, see docs/design.md):

- body names = bone names, in depth-first order; the root bone has a free joint ``root`` and
  starts at (0, 0, root_height); with all joint angles 0 every body frame has world orientation.
- one spatial tendon per muscle (named as the muscle) through sites ``<muscle>_p<i>``; one
  actuator per muscle, in spec order, named as the muscle: ``<general dyntype/gaintype/biastype=
  "muscle">`` with explicit force, ``ctrlrange="0 1"``, ``actrange="0 1"`` and an explicit
  ``lengthrange`` (given by the caller; :mod:`.builder` takes it from the on-disk cache of
  :mod:`.lengthrange`), so MuJoCo never computes it.
- the torque twin (``motor_limits``) keeps all of the above but the muscles: one ``<motor>`` per
  joint instead, named as the joint, with ``ctrlrange`` = ``forcerange`` = the torque limits.
- a plane ``floor`` (contype 0, conaffinity 1); body geoms contype 1, conaffinity 0: only
  geom–floor contacts, no self collision.  End-effector geoms are named like the end effectors.
- a camera ``track`` (trackcom, side view from −y at 3.5 m) and a directional light.
- ``<option timestep="0.002" integrator="implicitfast">`` with a small Newton solver budget.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np

from .spec import CharacterSpec, GeomSpec, load_character

__all__ = ["BUILDER_VERSION", "DEFAULT_TIMESTEP", "INTEGRATORS", "spec_to_mjcf"]

BUILDER_VERSION = "1"
DEFAULT_TIMESTEP = 0.002

BODY_RGBA = "0.78 0.62 0.52 1"
EE_RGBA = "0.35 0.45 0.75 1"
FLOOR_FRICTION = "1.0 0.005 0.0001"


def _f(x) -> str:
    return " ".join(f"{float(v):.6g}" for v in np.atleast_1d(x))


def _geom_attrs(g: GeomSpec) -> str:
    a = f'type="{g.type}" size="{_f(g.size)}"'
    if g.fromto is not None:
        a += f' fromto="{_f(g.fromto)}"'
    if g.pos is not None:
        a += f' pos="{_f(g.pos)}"'
    return a


INTEGRATORS = ("implicitfast", "Euler", "implicit", "RK4")


def spec_to_mjcf(spec: CharacterSpec | str, lengthranges=None, timestep: float | None = None,
                 integrator: str = "implicitfast", motor_limits=None) -> str:
    """MJCF text for ``spec``.

    ``lengthranges``: {muscle: (lo, hi)} for the muscle actuators; None gives the tendons only (no
    actuators; used to sample length ranges).  ``integrator`` defaults to implicitfast (the
    contract); "Euler" (joint damping still implicit) is about 1.5x faster per step.
    ``motor_limits``: {joint: (negative, positive)} torque limits (N·m, both > 0) gives the torque
    twin instead: the same bodies, joints, geoms and contacts, no muscles (no tendons, sites or
    wrap geoms, all massless and contact-free anyway), one ``<motor>`` per joint in spec order,
    named as the joint, gear 1, ``ctrlrange`` = ``forcerange`` = ``[-negative, positive]``.
    """
    spec = load_character(spec)
    motors = motor_limits is not None
    if motors and lengthranges is not None:
        raise ValueError("give lengthranges (muscles) or motor_limits (motors), not both")
    actuators = lengthranges is not None
    dt = DEFAULT_TIMESTEP if timestep is None else float(timestep)
    if not dt > 0:
        raise ValueError(f"timestep must be positive, got {timestep!r}")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")

    sites: dict[str, list[str]] = {b.name: [] for b in spec.bones}
    for m in () if motors else spec.muscles:
        for i, p in enumerate(m.path):
            sites[p.bone].append(f'<site name="{m.name}_p{i}" pos="{_f(p.pos)}"/>')
        for k, w in enumerate(m.wraps):
            size = f"{w.radius:.6g}" if w.type == "sphere" else f"{w.radius:.6g} {w.radius:.6g}"
            zax = "" if w.type == "sphere" else f' zaxis="{_f(w.axis)}"'
            sites[w.bone].append(
                f'<geom name="{m.name}_w{k}" type="{w.type}" size="{size}" pos="{_f(w.pos)}"{zax} '
                f'contype="0" conaffinity="0" group="3" mass="0" rgba="0.5 0.5 0.9 0.3"/>')
            if w.side is not None:
                sites[w.bone].append(f'<site name="{m.name}_w{k}_side" pos="{_f(w.side)}"/>')
    ees: dict[str, list] = {b.name: [] for b in spec.bones}
    for e in spec.end_effectors:
        ees[e.bone].append(e)

    children: dict[str, list] = {b.name: [] for b in spec.bones}
    for b in spec.bones[1:]:
        children[b.parent].append(b)

    out: list[str] = []

    def emit_body(b, depth):
        ind = "  " * depth
        pos = (0.0, 0.0, spec.root_height) if b.parent is None else b.pos
        out.append(f'{ind}<body name="{b.name}" pos="{_f(pos)}">')
        if b.parent is None:
            out.append(f'{ind}  <freejoint name="root"/>')
            out.append(f'{ind}  <camera name="track" mode="trackcom" pos="0 -3.5 0.4" xyaxes="1 0 0 0 0.12 1"/>')
        for j in b.joints:
            lo, hi = j.range
            out.append(
                f'{ind}  <joint name="{j.name}" type="hinge" pos="{_f(j.pos)}" axis="{_f(j.axis)}" '
                f'range="{lo:.6g} {hi:.6g}" damping="{j.damping:.6g}" armature="{j.armature:.6g}"'
                + (f' stiffness="{j.stiffness:.6g}"' if j.stiffness > 0 else "") + "/>")
        geoms = [(g, f"{b.name}_g{i}", BODY_RGBA, None) for i, g in enumerate(b.geoms)]
        geoms += [(e.geom, e.name, EE_RGBA, e.friction) for e in ees[b.name]]
        vols = np.array([g.volume() for g, *_ in geoms])
        if len(geoms) == 0:
            # no geometry: a point mass with a small spherical inertia
            r = 0.05
            inert = 0.4 * b.mass * r * r
            out.append(f'{ind}  <inertial pos="0 0 0" mass="{b.mass:.6g}" diaginertia="{_f([inert] * 3)}"/>')
        for (g, gname, rgba, fr), v in zip(geoms, vols):
            mass = b.mass * v / vols.sum()
            col = _f(g.rgba) if g.rgba is not None else rgba
            extra = f' friction="{fr:.6g} 0.005 0.0001"' if fr is not None else ""
            out.append(f'{ind}  <geom name="{gname}" {_geom_attrs(g)} mass="{mass:.6g}" rgba="{col}"{extra}/>')
        out.extend(f"{ind}  {s}" for s in sites[b.name])
        for ch in children[b.name]:
            emit_body(ch, depth + 1)
        out.append(f"{ind}</body>")

    emit_body(spec.bones[0], 2)

    tendons = []
    acts = []
    if motors:
        for j in spec.joints:
            neg, pos = (float(x) for x in motor_limits[j.name])
            if not (neg > 0 and pos > 0):
                raise ValueError(f"motor limits of {j.name} must be > 0, got {(neg, pos)}")
            rng = f"{-neg:.17g} {pos:.17g}"  # round-trips a float64: the model has the limits exactly
            acts.append(f'    <motor name="{j.name}" joint="{j.name}" gear="1" ctrllimited="true" ctrlrange="{rng}" '
                        f'forcelimited="true" forcerange="{rng}"/>')
    for m in () if motors else spec.muscles:
        items = [f'      <site site="{m.name}_p{i}"/>' for i in range(len(m.path))]
        for k, w in sorted(enumerate(m.wraps), key=lambda kw: -kw[1].after):
            side = f' sidesite="{m.name}_w{k}_side"' if w.side is not None else ""
            items.insert(w.after + 1, f'      <geom geom="{m.name}_w{k}"{side}/>')
        tendons.append(f'    <spatial name="{m.name}">\n' + "\n".join(items) + "\n    </spatial>")
        if actuators:
            lo, hi = lengthranges[m.name]
            prm = _f([m.range[0], m.range[1], m.force, 200.0, m.lmin, m.lmax, m.vmax, m.fpmax, m.fvmax])
            acts.append(
                f'    <general name="{m.name}" tendon="{m.name}" dyntype="muscle" gaintype="muscle" '
                f'biastype="muscle" dynprm="{_f(m.timeconst)} 0" gainprm="{prm}" biasprm="{prm}" '
                f'ctrllimited="true" ctrlrange="0 1" actlimited="true" actrange="0 1" '
                f'lengthrange="{lo:.8g} {hi:.8g}"/>')

    body = "\n".join(out)
    return f"""<mujoco model={quoteattr(spec.name)}>
  <compiler angle="radian" autolimits="true" inertiafromgeom="true">
    <lengthrange mode="muscle" useexisting="true"/>
  </compiler>
  <option timestep="{dt:.6g}" integrator="{integrator}" solver="Newton" iterations="30" ls_iterations="10"
          cone="pyramidal"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <map znear="0.02"/>
  </visual>
  <default>
    <geom contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" solref="0.02 1"/>
    <site size="0.008" group="4" rgba="0.8 0.2 0.2 1"/>
    <tendon width="0.005" rgba="0.75 0.15 0.15 1"/>
    <joint limited="true" solreflimit="0.02 1"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.3 0.35 0.4" rgb2="0.2 0.25 0.3"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="40 40" reflectance="0.1"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 6" dir="-0.3 0.3 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" size="100 100 0.1" material="grid" contype="0" conaffinity="1"
          friction="{FLOOR_FRICTION}"/>
{body}
  </worldbody>
  <tendon>
{chr(10).join(tendons)}
  </tendon>
  <actuator>
{chr(10).join(acts)}
  </actuator>
</mujoco>
"""
