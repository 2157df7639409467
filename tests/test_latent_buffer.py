"""Replay buffer: copies on insert, windows never cross segment boundaries, ring wrap-around."""

import numpy as np
import pytest

from latent_controller.buffer import ReplayBuffer


def _segment(episode: int, start: int, length: int):
    """States encode (episode, t) so a window's continuity can be checked."""
    t = np.arange(start, start + length + 1)
    states = np.stack([np.full_like(t, episode), t], 1).astype(np.float64)
    actions = states[:-1, :1] * 0 + t[:-1, None]  # action "t"
    energy = t[:-1].astype(float)
    goals = np.full((length, 3), float(episode))
    return states, actions, energy, goals


def _check_windows(buf, k, n=500):
    w = buf.sample_windows(n, k, np.random.default_rng(0))
    s = w["sim_state"]
    assert s.shape == (k + 1, n, 2)
    assert (s[:, :, 0] == s[:1, :, 0]).all(), "window crosses an episode boundary"
    assert (np.diff(s[:, :, 1], axis=0) == 1).all(), "window is not consecutive"
    assert (w["action"][:, :, 0] == s[:-1, :, 1]).all()
    assert (w["energy"] == s[:-1, :, 1]).all()
    assert (w["goal"][..., 0] == s[:-1, :, 0]).all()


def test_insert_copies_arrays():
    buf = ReplayBuffer(100, 2, 1, 3)
    states, actions, energy, goals = _segment(1, 0, 10)
    buf.add_segment(states, actions, energy, goals)
    states[:] = -1
    actions[:] = -1
    energy[:] = -1
    goals[:] = -1
    w = buf.sample_windows(50, 3, np.random.default_rng(0))
    assert (w["sim_state"] >= 0).all() and (w["action"] >= 0).all() and (w["energy"] >= 0).all()
    assert (w["goal"] == 1).all()
    assert not np.shares_memory(buf.sim_state, states)


def test_windows_stay_inside_segments():
    buf = ReplayBuffer(1000, 2, 1, 3)
    for ep, L in enumerate([3, 8, 1, 20, 5]):
        buf.add_segment(*_segment(ep, 0, L))
    assert len(buf) == 37
    _check_windows(buf, 4)
    starts = buf.window_starts(8)
    assert len(starts) == (8 - 8 + 1) + (20 - 8 + 1)  # only the 8- and 20-step segments hold 8-windows
    with pytest.raises(ValueError):
        buf.sample_windows(1, 21, np.random.default_rng(0))
    assert (buf.sample_states(100, np.random.default_rng(0))[:, 1] < 20).all()  # never a final state


def test_ring_wraparound_and_overwrite():
    buf = ReplayBuffer(50, 2, 1, 3)
    rng = np.random.default_rng(1)
    for ep in range(40):
        buf.add_segment(*_segment(ep, int(rng.integers(0, 5)), int(rng.integers(1, 15))))
        _check_windows(buf, 3, 100) if len(buf.window_starts(3)) else None
    assert buf.size == 50
    # a segment longer than the buffer keeps its tail
    buf.add_segment(*_segment(99, 0, 120))
    _check_windows(buf, 10)
    assert buf.sim_state[:, 1].max() == 120 and buf.sim_state[:, 1].min() == 71


def test_segment_length_mismatch_raises():
    buf = ReplayBuffer(10, 2, 1, 3)
    s, a, e, g = _segment(0, 0, 4)
    with pytest.raises(ValueError, match="needs 4"):
        buf.add_segment(s, a[:3], e, g)
