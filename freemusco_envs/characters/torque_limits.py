"""Joint torque limits derived from a character's muscles, for its torque-actuated twin.

Per hinge DoF (the free root has none), at the rest pose: the positive-direction limit is the sum
over the muscles that turn the joint the positive way of ``moment arm × F_max``, the negative
limit likewise for the other way. A muscle's moment arm on DoF ``q`` is ``r = -∂L/∂q`` (its joint
torque per newton of tension; MuJoCo's ``actuator_moment`` is ``∂L/∂q`` and a muscle's actuator
force is negative when it pulls), taken from ``data.actuator_moment`` of the muscle model built by
:func:`.builder.build_model`. Force-length and force-velocity factors are left out: the limit is
what all the muscles on one side could give at their peak isometric force.

Fallback: a direction that no muscle turns gets ``FALLBACK_FRACTION`` of the same DoF's other
direction, and never less than ``MIN_TORQUE`` (so a DoF no muscle crosses at all gets
``MIN_TORQUE`` both ways). A one-way motor could not hold a pose against a load the other way;
none of the shipped characters (humanoid, chimanoid, ostrich) has such a DoF
(``TorqueLimits.fallback`` lists the ones that do).

Computing takes one compile of the muscle model and one ``mj_forward`` (~0.1 s with the length
ranges cached); the result is memoised per spec content hash within a process.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .builder import build_model
from .spec import CharacterSpec, load_character

__all__ = ["FALLBACK_FRACTION", "MIN_TORQUE", "TorqueLimits", "derive_torque_limits", "limits_from_moments",
           "muscle_moment_arms"]

FALLBACK_FRACTION = 0.25
MIN_TORQUE = 1.0  # N·m
_EPS = 1e-9  # |moment arm| (m) below which a muscle does not cross a DoF


@dataclass(frozen=True)
class TorqueLimits:
    """Per hinge DoF (in spec joint order): the largest torque each way, in N·m (both > 0), and
    the DoF directions that took the fallback (``"<joint>+"`` / ``"<joint>-"``)."""

    joints: tuple[str, ...]
    positive: np.ndarray
    negative: np.ndarray
    fallback: tuple[str, ...] = ()

    def scaled(self, scale: float) -> "TorqueLimits":
        """Both directions multiplied by ``scale`` (> 0), e.g. a hand-tuned ``torque_scale``."""
        s = float(scale)
        if not (np.isfinite(s) and s > 0):
            raise ValueError(f"torque scale must be a positive finite number, got {scale!r}")
        return TorqueLimits(self.joints, self.positive * s, self.negative * s, self.fallback)

    def as_dict(self) -> dict[str, tuple[float, float]]:
        """joint -> (negative, positive) limit in N·m."""
        return {j: (float(n), float(p)) for j, n, p in zip(self.joints, self.negative, self.positive)}


def limits_from_moments(moment_arms: np.ndarray, fmax: np.ndarray, joints: tuple[str, ...] | list[str]
                        ) -> TorqueLimits:
    """Limits from muscle moment arms ``r`` (n_muscles, n_dof; m, positive = turns the DoF the
    positive way when pulling) and peak forces ``fmax`` (n_muscles,; N), with the fallback."""
    r = np.asarray(moment_arms, dtype=float)
    f = np.asarray(fmax, dtype=float)[:, None]
    if r.ndim != 2 or r.shape != (f.shape[0], len(joints)):
        raise ValueError(f"moment arms {r.shape} do not match {f.shape[0]} muscles x {len(joints)} joints")
    pos = (np.where(r > _EPS, r, 0.0) * f).sum(0)
    neg = (np.where(r < -_EPS, -r, 0.0) * f).sum(0)
    fallback = []
    for i, name in enumerate(joints):
        p, n = pos[i], neg[i]
        if p <= 0.0:
            pos[i] = max(FALLBACK_FRACTION * n, MIN_TORQUE)
            fallback.append(f"{name}+")
        if n <= 0.0:
            neg[i] = max(FALLBACK_FRACTION * p, MIN_TORQUE)
            fallback.append(f"{name}-")
    return TorqueLimits(tuple(joints), pos, neg, tuple(fallback))


def muscle_moment_arms(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """Moment arms ``-∂L/∂q`` (nu, nv) of every actuator at ``qpos``, from the (sparse in
    mujoco >= 3.2) ``data.actuator_moment``."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    dense = np.zeros((model.nu, model.nv))
    mujoco.mju_sparse2dense(dense, data.actuator_moment, data.moment_rownnz, data.moment_rowadr,
                            data.moment_colind)
    return -dense


_MEMO: dict[str, TorqueLimits] = {}


def derive_torque_limits(spec: CharacterSpec | str) -> TorqueLimits:
    """The muscle-derived limits of every joint of ``spec`` at its rest pose (memoised)."""
    spec = load_character(spec)
    hit = _MEMO.get(spec.content_hash)
    if hit is not None:
        return hit
    model = build_model(spec)
    r = muscle_moment_arms(model, spec.rest_qpos(model))
    joints = spec.pose_joints
    dofs = [int(model.jnt_dofadr[model.joint(j).id]) for j in joints]
    # the muscle model's peak forces (gainprm[2], explicit for every muscle: see .mjcf)
    limits = limits_from_moments(r[:, dofs], model.actuator_gainprm[:, 2], joints)
    _MEMO[spec.content_hash] = limits
    return limits
