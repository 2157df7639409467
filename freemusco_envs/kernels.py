"""Compiled (numba) kernels for the env's per-step work: the energy model's mean rate over a
control step and the state features.

At this size (15 substeps x 46-72 muscles, 12-13 bodies) one control step's numpy code is some
forty small array operations, each paying numpy's per-call overhead; one loop per job is several
times faster. The pure-numpy code stays the reference and the fallback
(``MuscleEnergyModel.rate_mean``, ``observation.SingleStateFeatures``): the kernels compute the
same formulas (the recruitment heat in an equivalent sin/cos form, see ``_recruitment``), and
``tests/test_kernels.py`` keeps the two paths equal. The env picks the path with its ``kernels``
config key. ``cache=True`` keeps the compiled code on disk: the first process after an install
compiles (~1.5 s), later ones load it (~0.3 s, once per process).
"""

from __future__ import annotations

import functools
import math
from typing import Any, Callable

import numba
import numpy as np

from freemusco_envs.energy import MuscleEnergyModel
from freemusco_envs.observation import SingleStateFeatures, StateLayout

_QUARTER_PI = 0.25 * math.pi


# ------------------------------------------------------------------------------------- energy
# Taylor coefficients of sin h and cos h in powers of h² for h in [0, π/4]: the first terms left
# out are below 1e-19. Unlike math.tan these polynomials vectorise.
_SIN = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(9))
_COS = tuple((-1) ** k / math.factorial(2 * k) for k in range(10))
# reassoc lets the sums over muscles vectorise, contract fuses multiply-adds; no NaN/inf
# assumptions (results differ from numpy's by rounding, ~1e-16 relative)
_FASTMATH = {"reassoc", "contract"}


@numba.njit(cache=True, fastmath=_FASTMATH)
def _recruitment(x: float, c_slow: float, c_fast: float) -> float:  # pragma: no cover (compiled)
    """``c_fast + (c_slow·τ - c_fast) / (1 + τ²)`` with ``τ = tan(π/4·clip(x, 0, 1))`` (the
    numpy path's form), computed as ``s·(c_fast·s + c_slow·c)`` with s, c = sin, cos(π/4·x)."""
    h = min(max(x, 0.0), 1.0) * _QUARTER_PI
    z = h * h
    sn = _SIN[8]
    for k in range(7, -1, -1):
        sn = sn * z + _SIN[k]
    cs = _COS[9]
    for k in range(8, -1, -1):
        cs = cs * z + _COS[k]
    sn *= h
    return sn * (c_fast * sn + c_slow * cs)


@numba.njit(cache=True, fastmath=_FASTMATH)
def _rate_mean(c: np.ndarray, ctrl: np.ndarray, act: np.ndarray, length: np.ndarray,
               vel: np.ndarray) -> float:  # pragma: no cover (compiled)
    """Sum of heat and power over the samples, divided by the sample count (W), with the formulas
    of MuscleEnergyModel.rate_mean; ``c`` holds its per-muscle constants (see EnergyKernel)."""
    T, n = act.shape
    heat = 0.0
    power = 0.0
    for t in range(T):
        for j in range(n):
            d = length[t, j] * c[0, j] + c[1, j]  # l̃ - 1
            sigma = max(1.0 - max(d * c[2, j], d * c[3, j]), -1.0)
            fl2 = 1.0 + sigma * (2.0 - abs(sigma))  # 2·FL
            nv = min(vel[t, j], 0.0)  # -v_s
            fv = max(nv * c[4, j] + 1.0, 0.0)
            a0 = max(act[t, j], 0.0)
            power += fl2 * a0 * (fv * fv) * nv * c[5, j]
            g = min(max(d + 1.0, 0.5), max(d * -2.0 + 1.0, 0.0))  # maintenance length dependence
            heat += _recruitment(a0, c[6, j], c[7, j]) * g
    w = T / ctrl.shape[0]
    for r in range(ctrl.shape[0]):
        for j in range(n):
            heat += _recruitment(ctrl[r, j], c[8, j], c[9, j]) * w
    return (heat + power) / T


class EnergyKernel:
    """``MuscleEnergyModel.rate_mean`` compiled, for the default options (no lengthening heat,
    positive work only); other models and inputs go to the model's own method."""

    def __init__(self, model: MuscleEnergyModel) -> None:
        self.model = model
        self._consts = np.ascontiguousarray(np.stack([
            model._inv_L0, model._d_offset, model._neg_inv_wl, model._inv_wr, model._inv_L0vmax,
            0.5 * model._neg_power_coef, model._M_s, model._M_f, model._A_s, model._A_f]))

    def _compiles(self, ctrl: Any, act: Any, length: Any, velocity: Any) -> bool:
        n = self.model.n_muscles
        arrays = (ctrl, act, length, velocity)
        return (self.model._fast and all(isinstance(x, np.ndarray) and x.dtype == np.float64 for x in arrays)
                and ctrl.ndim in (1, 2) and ctrl.shape[-1] == n and act.ndim == 2 and act.shape[1] == n
                and act.shape == length.shape == velocity.shape)

    def rate_mean(self, ctrl: Any, act: Any, actuator_length: Any, actuator_velocity: Any) -> float:
        """Mean whole-body rate (W/kg) over one control step's samples, as the model's method."""
        if not self._compiles(ctrl, act, actuator_length, actuator_velocity):
            return self.model.rate_mean(ctrl, act, actuator_length, actuator_velocity)
        watts = _rate_mean(self._consts, ctrl.reshape(-1, self.model.n_muscles), act, actuator_length,
                           actuator_velocity)
        return watts * self.model._inv_body_mass + self.model.basal

    def bind(self, ctrl: np.ndarray, act: np.ndarray, actuator_length: np.ndarray,
             actuator_velocity: np.ndarray) -> Callable[[], float]:
        """A no-argument :meth:`rate_mean` of these arrays' contents at call time: the checks run
        once here, not on every control step."""
        if not self._compiles(ctrl, act, actuator_length, actuator_velocity):
            return functools.partial(self.model.rate_mean, ctrl, act, actuator_length, actuator_velocity)
        rows = ctrl.view()
        rows.shape = (-1, self.model.n_muscles)  # a view (raises if it would need a copy)
        args = (self._consts, rows, act, actuator_length, actuator_velocity)
        scale, basal = self.model._inv_body_mass, self.model.basal

        def rate() -> float:
            return _rate_mean(*args) * scale + basal

        return rate


# ----------------------------------------------------------------------------------- features
@numba.njit(cache=True)
def _read(xpos, xmat, cvel, com, roots, act, buf, posture):  # pragma: no cover (compiled)
    """SingleStateFeatures.read into ``buf`` and last_posture into ``posture``."""
    nb = roots.shape[0]
    for b in range(nb):
        i = b + 1
        c = roots[b]
        for k in range(3):
            buf[3 * b + k] = xpos[i, k]
        for k in range(9):
            buf[3 * nb + 9 * b + k] = xmat[i, k]
        wx, wy, wz = cvel[i, 0], cvel[i, 1], cvel[i, 2]
        rx, ry, rz = xpos[i, 0] - com[c, 0], xpos[i, 1] - com[c, 1], xpos[i, 2] - com[c, 2]
        o = 12 * nb + 3 * b  # linear velocity at the body origin: v(com) + w x r
        buf[o] = cvel[i, 3] + (wy * rz - wz * ry)
        buf[o + 1] = cvel[i, 4] + (wz * rx - wx * rz)
        buf[o + 2] = cvel[i, 5] + (wx * ry - wy * rx)
        o = 15 * nb + 3 * b
        buf[o], buf[o + 1], buf[o + 2] = wx, wy, wz
    for m in range(act.shape[0]):
        buf[18 * nb + m] = act[m]
    r0 = 3 * nb  # posture: R_root^T R_b, first two columns
    for b in range(1, nb):
        rb = 3 * nb + 9 * b
        for i in range(3):
            for j in range(2):
                posture[b - 1, i, j] = (buf[r0 + i] * buf[rb + j] + buf[r0 + 3 + i] * buf[rb + 3 + j]
                                        + buf[r0 + 6 + i] * buf[rb + 6 + j])


@numba.njit(cache=True)
def _observation(buf, src, perm, K, nb, c, s):  # pragma: no cover (compiled)
    """SingleStateFeatures._rotate_and_order of ``buf`` (state and goal) as float32."""
    v = np.empty(src.shape[0])
    for i in range(src.shape[0]):
        v[i] = buf[src[i]]
    ox, oy = v[0], v[K]  # the root's ground point
    for i in range(nb):
        v[i] -= ox
        v[K + i] -= oy
    for i in range(K):
        x, y = v[i], v[K + i]
        v[i] = c * x + s * y
        v[K + i] = c * y - s * x
    out = np.empty(perm.shape[0], np.float32)
    for i in range(perm.shape[0]):
        out[i] = v[perm[i]]
    return out


class FeatureKernels(SingleStateFeatures):
    """SingleStateFeatures bound to an MjData, with read / last_observation / last_posture
    compiled (the unbound methods are the parent's)."""

    def __init__(self, layout: StateLayout, model: Any, data: Any) -> None:
        super().__init__(layout, model, data)
        self._read_posture = np.zeros(self.posture_shape)
        self._args = (data.xpos, data.xmat, data.cvel, data.subtree_com,
                      np.ascontiguousarray(model.body_rootid[1:], dtype=np.intp),
                      data.act if model.na else np.zeros(0), self._buf, self._read_posture)

    def read(self) -> np.ndarray:
        _read(*self._args)
        return self._sim.copy()

    def last_posture(self) -> np.ndarray:
        self._posture[...] = self._read_posture  # read() computed it; the caller may overwrite this
        return self._posture

    def last_observation(self, goal_vector: np.ndarray, cos_sin: tuple[float, float]) -> np.ndarray:
        self._goal[:] = goal_vector
        return _observation(self._buf, self._src, self._perm, self._K, self._nb, cos_sin[0], cos_sin[1])
