"""Torch twin of :mod:`freemusco_envs.observation`.

Every function here mirrors the numpy function of the same name and is differentiable and batched
over any leading dimensions. The heading is used through its cosine and sine, computed by
normalising the xy part of the root's x axis (identical to ``cos/sin(atan2(y, x))`` but with a
well-defined gradient); ``tests/test_latent_features.py`` keeps the two modules equal.
"""

from __future__ import annotations

import torch

from freemusco_envs.observation import StateLayout

__all__ = [
    "StateLayout",
    "split",
    "join",
    "heading",
    "heading_cos_sin",
    "heading_matrix",
    "state_features",
    "posture",
    "goal_features",
    "root_facing",
    "recenter",
    "feature_groups",
]

_EPS = 1e-12


def split(sim_state: torch.Tensor, layout: StateLayout):
    """Return (pos, rot, linvel, angvel, act) shaped (..., nb, 3), (..., nb, 3, 3), (..., nb, 3),
    (..., nb, 3), (..., nm)."""
    nb = layout.n_bodies
    lead = sim_state.shape[:-1]
    pos = sim_state[..., : nb * 3].reshape(*lead, nb, 3)
    rot = sim_state[..., nb * 3 : nb * 12].reshape(*lead, nb, 3, 3)
    lin = sim_state[..., nb * 12 : nb * 15].reshape(*lead, nb, 3)
    ang = sim_state[..., nb * 15 : nb * 18].reshape(*lead, nb, 3)
    act = sim_state[..., nb * 18 :]
    return pos, rot, lin, ang, act


def join(
    pos: torch.Tensor, rot: torch.Tensor, lin: torch.Tensor, ang: torch.Tensor, act: torch.Tensor
) -> torch.Tensor:
    """Inverse of :func:`split`: flatten the parts back into a simulation state."""
    lead = act.shape[:-1]
    return torch.cat(
        [
            pos.reshape(*lead, -1),
            rot.reshape(*lead, -1),
            lin.reshape(*lead, -1),
            ang.reshape(*lead, -1),
            act,
        ],
        dim=-1,
    )


def heading(rot_root: torch.Tensor) -> torch.Tensor:
    """Yaw angle of the root's forward (x) axis, shape (...)."""
    return torch.atan2(rot_root[..., 1, 0], rot_root[..., 0, 0])


def heading_cos_sin(rot_root: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(cos yaw, sin yaw) of the root's forward axis without going through atan2."""
    x = rot_root[..., 0, 0]
    y = rot_root[..., 1, 0]
    n = torch.sqrt(x * x + y * y).clamp_min(_EPS)
    return x / n, y / n


def heading_matrix(cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
    """Rotation about world z, shape (..., 3, 3), from the cosine and sine of the yaw."""
    z = torch.zeros_like(cos)
    o = torch.ones_like(cos)
    return torch.stack(
        [torch.stack([cos, -sin, z], -1), torch.stack([sin, cos, z], -1), torch.stack([z, z, o], -1)],
        -2,
    )


def root_facing(sim_state: torch.Tensor, layout: StateLayout) -> torch.Tensor:
    """Unit xy vector of the root's forward axis, shape (..., 2)."""
    _, rot, _, _, _ = split(sim_state, layout)
    c, s = heading_cos_sin(rot[..., 0, :, :])
    return torch.stack([c, s], -1)


def state_features(sim_state: torch.Tensor, layout: StateLayout) -> torch.Tensor:
    """Heading-frame features of a simulation state, shape (..., layout.state_dim)."""
    pos, rot, lin, ang, act = split(sim_state, layout)
    c, s = heading_cos_sin(rot[..., 0, :, :])
    ht = heading_matrix(c, s).transpose(-1, -2).unsqueeze(-3)  # (..., 1, 3, 3)
    origin = torch.cat([pos[..., :1, :2], torch.zeros_like(pos[..., :1, 2:])], -1)
    rel = (ht @ (pos - origin).unsqueeze(-1)).squeeze(-1)
    local_rot = ht @ rot
    rot6 = local_rot[..., :, :2]
    v = (ht @ lin.unsqueeze(-1)).squeeze(-1)
    w = (ht @ ang.unsqueeze(-1)).squeeze(-1)
    up = (ht[..., 0, :, :] @ rot[..., 0, :, 2:3]).squeeze(-1)
    height = pos[..., 0, 2:3]
    lead = sim_state.shape[:-1]
    return torch.cat(
        [
            rel.reshape(*lead, -1),
            rot6.reshape(*lead, -1),
            v.reshape(*lead, -1),
            w.reshape(*lead, -1),
            height,
            up,
            act,
        ],
        dim=-1,
    )


def posture(sim_state: torch.Tensor, layout: StateLayout) -> torch.Tensor:
    """Orientation of each non-root body in the root frame (first two columns), (..., (nb-1)*6)."""
    _, rot, _, _, _ = split(sim_state, layout)
    rel = rot[..., :1, :, :].transpose(-1, -2) @ rot[..., 1:, :, :]
    return rel[..., :, :2].reshape(*sim_state.shape[:-1], -1)


def goal_features(sim_state: torch.Tensor, goal_vector: torch.Tensor, layout: StateLayout) -> torch.Tensor:
    """Goal in the heading frame (see ``freemusco_envs.observation.goal_features``)."""
    _, rot, _, _, _ = split(sim_state, layout)
    c, s = heading_cos_sin(rot[..., 0, :, :])
    vx, vy, fc, fs = (goal_vector[..., i] for i in range(4))
    local = torch.stack([c * vx + s * vy, -s * vx + c * vy, c * fc + s * fs, -s * fc + c * fs], -1)
    return torch.cat([local, goal_vector[..., 4:]], dim=-1)


def recenter(sim_state: torch.Tensor, layout: StateLayout, origin_xy: torch.Tensor | None = None) -> torch.Tensor:
    """Translate states horizontally so that ``origin_xy`` (default: the root's xy) is at 0.

    Features, dynamics and the locomotion objective are all invariant to horizontal translation,
    so this only removes large world coordinates before float32 arithmetic. ``origin_xy`` has
    shape (..., 2) broadcastable against the state's leading dims.
    """
    nb = layout.n_bodies
    pos = sim_state[..., : nb * 3].reshape(*sim_state.shape[:-1], nb, 3)
    if origin_xy is None:
        origin_xy = pos[..., 0, :2]
    shift = torch.cat([origin_xy, torch.zeros_like(origin_xy[..., :1])], -1).unsqueeze(-2)
    pos = pos - shift
    return torch.cat([pos.reshape(*sim_state.shape[:-1], -1), sim_state[..., nb * 3 :]], dim=-1)


def feature_groups(layout: StateLayout) -> dict[str, slice]:
    """Slices of the state features by kind, used for per-group world-model errors.

    ``pos`` (heading-frame body positions), ``rot`` (6-D orientations), ``vel``, ``angvel``,
    ``root`` (root height and up vector) and ``act`` (activations).
    """
    nb, nm = layout.n_bodies, layout.n_muscles
    i = 0
    out = {}
    for name, n in (("pos", nb * 3), ("rot", nb * 6), ("vel", nb * 3), ("angvel", nb * 3), ("root", 4), ("act", nm)):
        out[name] = slice(i, i + n)
        i += n
    assert i == layout.state_dim
    return out
