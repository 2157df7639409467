"""Simulation state and the features the policy and the world model see.

The *simulation state* is the world-frame description of every body (bodies 1..nbody-1 of the
MjModel, so index 0 is the root) plus the muscle activations::

    [pos (nb*3), rot (nb*9, row-major xmat), linvel (nb*3, at the body origin), angvel (nb*3), act (nm)]

It is what the learned world model integrates. The *features* express it in the root's heading
frame (yaw only), which makes them invariant to where the character stands and which way it faces.
``latent_controller.state_features`` is the torch twin of this module; a test keeps them equal.
"""

from __future__ import annotations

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
    """World-frame state of all bodies after ``mj_step`` (uses ``data.cvel``; call mj_forward
    or mj_step first so that it is current)."""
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
