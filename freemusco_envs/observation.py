"""Simulation state and the features the policy and the world model see.

The *simulation state* is the world-frame description of every body (bodies 1..nbody-1 of the
MjModel, so index 0 is the root) plus the muscle activations::

    [pos (nb*3), rot (nb*9, row-major xmat), linvel (nb*3, at the body origin), angvel (nb*3), act (nm)]

It is what the learned world model integrates. The *features* express it in the root's heading
frame (yaw only), which makes them invariant to where the character stands and which way it faces.
``latent_controller.state_features`` is the torch twin of this module; a test keeps them equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class StateLayout:
    """Sizes of the simulation state and of the observation parts for one character."""

    n_bodies: int
    n_muscles: int

    @property
    def sim_state_dim(self) -> int:
        return self.n_bodies * 18 + self.n_muscles

    @property
    def state_dim(self) -> int:
        return self.n_bodies * 15 + 4 + self.n_muscles

    @property
    def posture_dim(self) -> int:
        return (self.n_bodies - 1) * 6

    @property
    def goal_dim(self) -> int:
        return 5 + self.posture_dim

    def split(self, sim_state: np.ndarray):
        """Return (pos, rot, linvel, angvel, act) views shaped (..., nb, 3), (..., nb, 3, 3), ..."""
        nb = self.n_bodies
        lead = sim_state.shape[:-1]
        pos = sim_state[..., : nb * 3].reshape(*lead, nb, 3)
        rot = sim_state[..., nb * 3 : nb * 12].reshape(*lead, nb, 3, 3)
        lin = sim_state[..., nb * 12 : nb * 15].reshape(*lead, nb, 3)
        ang = sim_state[..., nb * 15 : nb * 18].reshape(*lead, nb, 3)
        act = sim_state[..., nb * 18 :]
        return pos, rot, lin, ang, act


def read_sim_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """World-frame state of all bodies from ``data.xpos``, ``xmat``, ``cvel`` and ``subtree_com``.
    These are current after mj_forward (or mj_kinematics + mj_comPos + mj_comVel); after a bare
    mj_step they lag qpos and qvel by that step."""
    xpos = data.xpos[1:]
    # cvel is (angular, linear) at the subtree centre of mass of each body's root; move the
    # linear part to the body origin: v(p) = v(c) + w x (p - c).
    cvel = data.cvel[1:]
    com = data.subtree_com[model.body_rootid[1:]]
    ang = cvel[:, :3]
    r = xpos - com
    lin = cvel[:, 3:].copy()  # + ang x r, written out: np.cross costs ~90 us per call
    lin[:, 0] += ang[:, 1] * r[:, 2] - ang[:, 2] * r[:, 1]
    lin[:, 1] += ang[:, 2] * r[:, 0] - ang[:, 0] * r[:, 2]
    lin[:, 2] += ang[:, 0] * r[:, 1] - ang[:, 1] * r[:, 0]
    act = data.act if model.na else np.zeros(0)
    return np.concatenate([xpos.ravel(), data.xmat[1:].ravel(), lin.ravel(), ang.ravel(), act])


def heading(rot_root: np.ndarray) -> np.ndarray:
    """Yaw angle of the root's forward (x) axis, shape (...)."""
    return np.arctan2(rot_root[..., 1, 0], rot_root[..., 0, 0])


def _heading_matrix(yaw: np.ndarray) -> np.ndarray:
    yaw = np.asarray(yaw)
    c, s = np.cos(yaw), np.sin(yaw)
    h = np.zeros(yaw.shape + (3, 3))
    h[..., 0, 0] = c
    h[..., 0, 1] = -s
    h[..., 1, 0] = s
    h[..., 1, 1] = c
    h[..., 2, 2] = 1.0
    return h


def state_features(sim_state: np.ndarray, layout: StateLayout) -> np.ndarray:
    """Heading-frame features of a simulation state, shape (..., layout.state_dim)."""
    pos, rot, lin, ang, act = layout.split(sim_state)
    yaw = heading(rot[..., 0, :, :])
    h = _heading_matrix(yaw)  # (..., 3, 3)
    origin = pos[..., :1, :].copy()
    origin[..., 2] = 0.0
    hm = h[..., None, :, :]  # (..., 1, 3, 3); row vectors times H == H^T times column vectors
    rel = ((pos - origin)[..., None, :] @ hm)[..., 0, :]
    local_rot = np.swapaxes(hm, -1, -2) @ rot
    rot6 = local_rot[..., :, :2].reshape(*local_rot.shape[:-2], 6)
    v = (lin[..., None, :] @ hm)[..., 0, :]
    w = (ang[..., None, :] @ hm)[..., 0, :]
    up = (rot[..., 0, None, :, 2] @ h)[..., 0, :]
    height = pos[..., 0, 2:3]
    lead = sim_state.shape[:-1]
    return np.concatenate(
        [
            rel.reshape(*lead, -1),
            rot6.reshape(*lead, -1),
            v.reshape(*lead, -1),
            w.reshape(*lead, -1),
            height,
            up,
            act,
        ],
        axis=-1,
    )


def posture(sim_state: np.ndarray, layout: StateLayout) -> np.ndarray:
    """Orientation of each non-root body in the root frame (first two columns), (..., (nb-1)*6)."""
    _, rot, _, _, _ = layout.split(sim_state)
    rel = np.swapaxes(rot[..., :1, :, :], -1, -2) @ rot[..., 1:, :, :]
    return rel[..., :, :2].reshape(*sim_state.shape[:-1], -1)


def goal_features(sim_state: np.ndarray, goal_vector: np.ndarray, layout: StateLayout) -> np.ndarray:
    """Goal in the heading frame.

    ``goal_vector`` is the world-frame goal ``[vx, vy, cos facing, sin facing, energy_scaled,
    posture...]`` (see ``goals.Goal.vector``); the result rotates the velocity and facing into the
    heading frame and passes energy and posture through.
    """
    _, rot, _, _, _ = layout.split(sim_state)
    yaw = heading(rot[..., 0, :, :])
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy, fc, fs = (goal_vector[..., i] for i in range(4))
    local = np.stack([c * vx + s * vy, -s * vx + c * vy, c * fc + s * fs, -s * fc + c * fs], -1)
    return np.concatenate([local, goal_vector[..., 4:]], axis=-1)


def _bytes(a: np.ndarray) -> memoryview:
    """A flat byte view of a C-contiguous array (raises for any other)."""
    return memoryview(a).cast("B")


class SingleStateFeatures:
    """Fast single-sample path of this module, used by the env on every control step.

    The functions above are batched and general (the torch twin and the tests rely on them);
    this class computes the same features for one state with index arrays and views made once,
    in a handful of numpy calls: the heading rotation only mixes x and y, so one gather puts
    every rotated (x, y) pair in a ``(2, K)`` block, one 2x2 matmul rotates it, and one more
    gather orders the result. ``tests/test_env_fast_path.py`` keeps the results equal to the
    general functions (1e-9; in practice bit for bit).

    Bound to ``model`` and ``data`` it also reads the simulation state (:meth:`read`, as
    :func:`read_sim_state`) into an internal buffer, and :meth:`last_observation` /
    :meth:`last_posture` work on the state of the last :meth:`read` without another copy.
    """

    def __init__(self, layout: StateLayout, model: mujoco.MjModel | None = None,
                 data: mujoco.MjData | None = None) -> None:
        self.layout = layout
        nb, nm = layout.n_bodies, layout.n_muscles
        S, D, G = layout.sim_state_dim, layout.state_dim, layout.goal_dim

        def pos(b, k):
            return 3 * b + k

        def rot(b, i, j):
            return 3 * nb + 9 * b + 3 * i + j

        def lin(b, k):
            return 12 * nb + 3 * b + k

        def ang(b, k):
            return 15 * nb + 3 * b + k

        # (x source, y source, x target, y target); sources index [sim_state, goal_vector]
        pairs = [(pos(b, 0), pos(b, 1), 3 * b, 3 * b + 1) for b in range(nb)]  # first: minus origin
        for b in range(nb):
            for j in range(2):
                pairs.append((rot(b, 0, j), rot(b, 1, j), 3 * nb + 6 * b + j, 3 * nb + 6 * b + 2 + j))
        pairs += [(lin(b, 0), lin(b, 1), 9 * nb + 3 * b, 9 * nb + 3 * b + 1) for b in range(nb)]
        pairs += [(ang(b, 0), ang(b, 1), 12 * nb + 3 * b, 12 * nb + 3 * b + 1) for b in range(nb)]
        pairs.append((rot(0, 0, 2), rot(0, 1, 2), 15 * nb + 1, 15 * nb + 2))  # root up
        pairs += [(S, S + 1, D, D + 1), (S + 2, S + 3, D + 2, D + 3)]  # goal velocity, facing
        jx, jy, ix, iy = (np.array(c, dtype=np.intp) for c in zip(*pairs))
        copy = [(pos(b, 2), 3 * b + 2) for b in range(nb)]
        copy += [(rot(b, 2, j), 3 * nb + 6 * b + 4 + j) for b in range(nb) for j in range(2)]
        copy += [(lin(b, 2), 9 * nb + 3 * b + 2) for b in range(nb)]
        copy += [(ang(b, 2), 12 * nb + 3 * b + 2) for b in range(nb)]
        copy += [(pos(0, 2), 15 * nb), (rot(0, 2, 2), 15 * nb + 3)]
        copy += [(18 * nb + m, 15 * nb + 4 + m) for m in range(nm)]
        copy += [(S + 4 + k, D + 4 + k) for k in range(G - 4)]
        jc, ic = (np.array(c, dtype=np.intp) for c in zip(*copy))
        # gather [sim, goal][src] = [x (K), y (K), copied]; rotate the (2, K) block in place;
        # the observation is that vector permuted: obs = v[perm]
        K = jx.size
        self._src = np.concatenate([jx, jy, jc])
        self._K, self._nb, self._S = K, nb, S
        perm = np.empty(D + G, dtype=np.intp)
        perm[ix] = np.arange(K)
        perm[iy] = K + np.arange(K)
        perm[ic] = 2 * K + np.arange(jc.size)
        assert np.array_equal(np.sort(perm), np.arange(D + G))
        self._perm = perm
        self._r00, self._r10 = rot(0, 0, 0), rot(0, 1, 0)
        self._rot = slice(3 * nb, 12 * nb)
        self._cs = np.zeros((2, 2))  # [[c, s], [-s, c]]
        self._cs_flat = self._cs.reshape(-1)

        # [sim_state, goal_vector] of the last read(), and views of it
        self._buf = np.zeros(S + G)
        self._goal = self._buf[S:]
        brot = self._buf[3 * nb: 12 * nb].reshape(nb, 3, 3)
        self._brot0_t, self._brot_rest = brot[0].T, brot[1:, :, :2]
        self.posture_shape = (max(nb - 1, 0), 3, 2)  # of last_posture()
        self._posture = np.zeros(self.posture_shape)

        self._data = data
        if data is not None:
            if model is None:
                raise ValueError("data needs its model")
            b = self._buf
            # byte views for the plain copies: a memoryview slice assignment is a bare memcpy
            # (checked for equal sizes), several times cheaper than np.copyto on small arrays
            self._copies = [(_bytes(b[: 3 * nb]), _bytes(data.xpos[1:])),
                            (_bytes(b[3 * nb: 12 * nb]), _bytes(data.xmat[1:])),
                            (_bytes(b[18 * nb: S]), _bytes(data.act if model.na else np.zeros(0)))]
            cvel = data.cvel[1:]
            self._ang, self._vlin = cvel[:, :3], cvel[:, 3:]
            self._bang = b[15 * nb: 18 * nb].reshape(nb, 3)
            self._blin = b[12 * nb: 15 * nb].reshape(nb, 3)
            self._xpos = data.xpos[1:]
            # subtree centre of mass of each body's root: one row when all bodies share a root
            roots = model.body_rootid[1:]
            same_root = bool((roots == roots[0]).all())
            self._com = data.subtree_com[int(roots[0]): int(roots[0]) + 1] if same_root else None
            self._roots = roots
            self._subtree_com = data.subtree_com
            # lin = v(com) + ang x r, from the outer product o[j, k] = ang_j·r_k:
            # (ang x r)_i = o[i+1, i+2] - o[i+2, i+1]
            self._r = np.zeros((nb, 3))
            self._r_flat = self._r.reshape(-1)
            self._outer = np.zeros((nb, 3, 3))
            self._outer_flat = self._outer.reshape(-1)
            self._ang_col, self._r_row = self._ang[:, :, None], self._r[:, None, :]
            k = 9 * np.arange(nb)[:, None]
            self._cross_idx = np.stack([(k + [5, 6, 1]).reshape(-1), (k + [7, 2, 3]).reshape(-1)])
            self._sim = self._buf[:S]

    # -- bound to an MjData ----------------------------------------------------------------

    def read(self) -> np.ndarray:
        """:func:`read_sim_state` of the bound data, as a new array (the same values, bit for
        bit); the state also stays in the internal buffer for the ``last_*`` methods."""
        for dst, src in self._copies:
            dst[:] = src
        np.copyto(self._bang, self._ang)
        com = self._com if self._com is not None else self._subtree_com[self._roots]
        np.subtract(self._xpos, com, out=self._r)
        np.multiply(self._ang_col, self._r_row, out=self._outer)
        a, b = self._outer_flat[self._cross_idx]
        np.subtract(a, b, out=self._r_flat)
        np.add(self._vlin, self._r, out=self._blin)
        return self._sim.copy()

    def last_observation(self, goal_vector: np.ndarray, cos_sin: tuple[float, float]) -> np.ndarray:
        """:meth:`observation` (float32) of the last :meth:`read` state, whose root heading has
        cosine and sine ``cos_sin``."""
        self._goal[:] = goal_vector
        return self._rotate_and_order(self._buf[self._src], cos_sin, np.float32)

    def last_posture(self) -> np.ndarray:
        """:func:`posture` of the last :meth:`read` state, shaped ``(nb - 1, 3, 2)``: an internal
        buffer, overwritten by the next call."""
        return np.matmul(self._brot0_t, self._brot_rest, out=self._posture)

    # -- any state --------------------------------------------------------------------------

    def heading_cos_sin(self, sim_state: np.ndarray) -> tuple[float, float, float]:
        """(yaw, cos yaw, sin yaw) of the root, as :func:`heading`."""
        yaw = float(np.arctan2(sim_state[self._r10], sim_state[self._r00]))
        return yaw, math.cos(yaw), math.sin(yaw)

    def observation(self, sim_state: np.ndarray, goal_vector: np.ndarray, cos_sin=None,
                    dtype=np.float32) -> np.ndarray:
        """``concatenate([state_features(s), goal_features(s, goal_vector)])`` as ``dtype``.
        ``cos_sin``: the root heading's (cos, sin) when already known."""
        cs = self.heading_cos_sin(sim_state)[1:] if cos_sin is None else cos_sin
        v = np.concatenate((sim_state, goal_vector))[self._src]
        return self._rotate_and_order(v, cs, dtype)

    def _rotate_and_order(self, v: np.ndarray, cos_sin, dtype) -> np.ndarray:
        c, s = cos_sin
        K, nb = self._K, self._nb
        xy = v[: 2 * K].reshape(2, K)
        pos = xy[:, :nb]
        np.subtract(pos, xy[:, :1], pos)  # positions relative to the root's ground point (x, y, 0)
        self._cs_flat[:] = (c, s, -s, c)
        np.matmul(self._cs, xy, out=xy)  # (c·x + s·y, c·y - s·x)
        return v[self._perm].astype(dtype)

    def posture(self, sim_state: np.ndarray) -> np.ndarray:
        """:func:`posture` of one state."""
        rot = sim_state[self._rot].reshape(self._nb, 3, 3)
        return np.matmul(rot[0].T, rot[1:, :, :2]).reshape(-1)
