"""Synthetic simulation states for tests and benchmarks that need no simulator."""

from __future__ import annotations

import numpy as np

from freemusco_envs.observation import StateLayout


def random_rotations(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Uniformly random rotation matrices, shape (*shape, 3, 3), from random unit quaternions."""
    q = rng.standard_normal((*shape, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = (q[..., i] for i in range(4))
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def random_sim_states(layout: StateLayout, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` random but valid simulation states (float64): rotations are orthonormal, activations
    lie in [0, 1], the root stands about 1 m high somewhere on a 20 m square."""
    nb, nm = layout.n_bodies, layout.n_muscles
    root = np.concatenate([rng.uniform(-10, 10, (n, 1, 2)), rng.uniform(0.5, 1.2, (n, 1, 1))], -1)
    pos = root + np.concatenate([np.zeros((n, 1, 3)), rng.normal(0, 0.4, (n, nb - 1, 3))], 1)
    rot = random_rotations(rng, (n, nb))
    lin = rng.normal(0, 1.0, (n, nb, 3))
    ang = rng.normal(0, 3.0, (n, nb, 3))
    act = rng.uniform(0, 1, (n, nm))
    s = np.concatenate(
        [pos.reshape(n, -1), rot.reshape(n, -1), lin.reshape(n, -1), ang.reshape(n, -1), act], -1
    )
    assert s.shape == (n, layout.sim_state_dim)
    return s


def random_goal_vectors(layout: StateLayout, n: int, rng: np.random.Generator) -> np.ndarray:
    """Random world-frame goal vectors ``[vx, vy, cos f, sin f, energy, posture...]``."""
    speed = rng.uniform(0, 3, n)
    d = rng.uniform(-np.pi, np.pi, n)
    f = rng.uniform(-np.pi, np.pi, n)
    energy = rng.uniform(0.1, 0.3, n)
    rot = random_rotations(rng, (n, layout.n_bodies - 1))
    post = rot[..., :, :2].reshape(n, -1)
    return np.concatenate(
        [np.stack([speed * np.cos(d), speed * np.sin(d), np.cos(f), np.sin(f), energy], -1), post], -1
    )
