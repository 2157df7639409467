"""Replay buffer of simulated trajectories, sampled as k-step windows inside one episode.

Storage is a ring of *slots*. Slot ``i`` holds a simulation state ``s_i`` and, when
``linked[i]`` is true, the action taken in it, the energy of that step, the goal in force and the
guarantee that slot ``i+1`` (mod capacity) holds the resulting state. A segment of ``L``
transitions occupies ``L + 1`` slots; its last slot is unlinked, so no window ever crosses an
episode (or segment) boundary, and overwriting old data never links new data to old.

Every insert copies into pre-allocated arrays (never stores references to the caller's arrays).
"""

from __future__ import annotations

import numpy as np


class ReplayBuffer:
    """Ring buffer of trajectory segments with window sampling (see the module docstring)."""

    def __init__(
        self, capacity: int, sim_state_dim: int, action_dim: int, goal_dim: int, dtype: np.dtype = np.float32
    ) -> None:
        if capacity < 2:
            raise ValueError(f"buffer capacity must be >= 2, got {capacity}")
        self.capacity = int(capacity)
        self.sim_state = np.zeros((capacity, sim_state_dim), dtype)
        self.action = np.zeros((capacity, action_dim), dtype)
        self.energy = np.zeros(capacity, dtype)
        self.goal = np.zeros((capacity, goal_dim), dtype)
        self.linked = np.zeros(capacity, bool)
        self.ptr = 0  # next slot to write
        self.size = 0  # filled slots
        self.total_transitions = 0
        self._starts_cache: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        """Number of stored transitions (linked slots)."""
        return int(self.linked.sum())

    def add_segment(self, states: np.ndarray, actions: np.ndarray, energy: np.ndarray, goals: np.ndarray) -> None:
        """Append one trajectory segment: ``states`` (L+1, S), ``actions`` (L, A), ``energy`` (L,),
        ``goals`` (L, G), where ``actions[t]`` led from ``states[t]`` to ``states[t+1]``.
        The arrays are copied. A segment longer than the capacity keeps its last part."""
        states = np.asarray(states)
        L = len(states) - 1
        if L < 1:
            return
        if not (len(actions) == len(energy) == len(goals) == L):
            raise ValueError(
                f"segment of {L + 1} states needs {L} actions/energies/goals, got "
                f"{len(actions)}/{len(energy)}/{len(goals)}"
            )
        if L + 1 > self.capacity:
            cut = L + 1 - self.capacity
            states, actions, energy, goals = states[cut:], actions[cut:], energy[cut:], goals[cut:]
            L = len(states) - 1
        idx = (self.ptr + np.arange(L + 1)) % self.capacity
        # numpy fancy-index assignment copies the data into our arrays
        self.sim_state[idx] = states
        self.action[idx[:-1]] = actions
        self.action[idx[-1]] = 0
        self.energy[idx[:-1]] = energy
        self.energy[idx[-1]] = 0
        self.goal[idx[:-1]] = goals
        self.goal[idx[-1]] = 0
        self.linked[idx[:-1]] = True
        self.linked[idx[-1]] = False
        self.ptr = int((idx[-1] + 1) % self.capacity)
        self.size = min(self.capacity, self.size + L + 1)
        self.total_transitions += L
        self._starts_cache.clear()

    def window_starts(self, k: int) -> np.ndarray:
        """Slots from which ``k`` consecutive linked transitions follow (within one segment)."""
        if k not in self._starts_cache:
            ext = np.concatenate([self.linked, self.linked[: k]]).astype(np.int64)
            csum = np.concatenate([[0], np.cumsum(ext)])
            counts = csum[k : k + self.capacity] - csum[: self.capacity]
            self._starts_cache[k] = np.flatnonzero(counts == k)
        return self._starts_cache[k]

    def sample_windows(self, batch: int, k: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """``batch`` random k-step windows, time-major: ``sim_state`` (k+1, B, S), ``action``
        (k, B, A), ``energy`` (k, B), ``goal`` (k, B, G)."""
        starts = self.window_starts(k)
        if len(starts) == 0:
            raise ValueError(f"replay buffer holds no {k}-step window yet ({len(self)} transitions)")
        i0 = starts[rng.integers(0, len(starts), batch)]
        idx = (i0[None, :] + np.arange(k + 1)[:, None]) % self.capacity  # (k+1, B)
        return {
            "sim_state": self.sim_state[idx],
            "action": self.action[idx[:-1]],
            "energy": self.energy[idx[:-1]],
            "goal": self.goal[idx[:-1]],
        }

    def sample_states(self, batch: int, rng: np.random.Generator) -> np.ndarray:
        """Random non-terminal states (slots followed by a transition), (B, S)."""
        starts = self.window_starts(1)
        if len(starts) == 0:
            raise ValueError("replay buffer is empty")
        return self.sim_state[starts[rng.integers(0, len(starts), batch)]]

    def sample_goals(self, batch: int, rng: np.random.Generator) -> np.ndarray:
        """Random recorded goal vectors, (B, G)."""
        starts = self.window_starts(1)
        if len(starts) == 0:
            raise ValueError("replay buffer is empty")
        return self.goal[starts[rng.integers(0, len(starts), batch)]]

    def state_dict(self) -> dict[str, object]:
        """Contents for an (optional) checkpoint."""
        return {k: getattr(self, k).copy() for k in ("sim_state", "action", "energy", "goal", "linked")} | {
            "ptr": self.ptr, "size": self.size, "total_transitions": self.total_transitions}

    def load_state_dict(self, d: dict[str, object]) -> None:
        for k in ("sim_state", "action", "energy", "goal", "linked"):
            getattr(self, k)[...] = d[k]
        self.ptr, self.size, self.total_transitions = int(d["ptr"]), int(d["size"]), int(d["total_transitions"])
        self._starts_cache.clear()
