"""Replay buffer of simulated trajectories, sampled as k-step windows inside one episode.

Storage is a ring of *slots*. Slot ``i`` holds a simulation state ``s_i`` and, when
``linked[i]`` is true, the action taken in it, the energy of that step, the goal in force and the
guarantee that slot ``i+1`` (mod capacity) holds the resulting state. A segment of ``L``
transitions occupies ``L + 1`` slots; its last slot is unlinked, so no window ever crosses an
episode (or segment) boundary, and overwriting old data never links new data to old. The last
slot of a segment records whether the segment ended in a fall (``fell``): policy rollouts start
only where enough transitions follow before a terminal, and the fall-risk value learns from it.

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
        self.fell = np.zeros(capacity, bool)  # on a segment's last slot: the segment ended in a fall
        self.ptr = 0  # next slot to write
        self.size = 0  # filled slots
        self.total_transitions = 0
        self._starts_cache: dict[int, np.ndarray] = {}
        self._ends: np.ndarray | None = None

    def __len__(self) -> int:
        """Number of stored transitions (linked slots)."""
        return int(self.linked.sum())

    def add_segment(self, states: np.ndarray, actions: np.ndarray, energy: np.ndarray, goals: np.ndarray,
                    fell: bool = False) -> None:
        """Append one trajectory segment: ``states`` (L+1, S), ``actions`` (L, A), ``energy`` (L,),
        ``goals`` (L, G), where ``actions[t]`` led from ``states[t]`` to ``states[t+1]``; ``fell``:
        the segment ended in a fall (its last state is a terminal one).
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
        self.fell[idx] = False
        self.fell[idx[-1]] = bool(fell)
        self.ptr = int((idx[-1] + 1) % self.capacity)
        self.size = min(self.capacity, self.size + L + 1)
        self.total_transitions += L
        self._starts_cache.clear()
        self._ends = None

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

    def sample_windows_upto(self, batch: int, k: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Windows of up to ``k`` steps from any non-terminal state, cut at the segment's end:
        like :meth:`sample_windows` plus ``length`` (B,) = transitions in each window (states past it
        repeat the last one) and ``fell`` (B,) = the window ends at a segment's fall."""
        starts = self.window_starts(1)
        if len(starts) == 0:
            raise ValueError("replay buffer is empty")
        i0 = starts[rng.integers(0, len(starts), batch)]
        length = np.minimum(self.steps_to_end()[i0], k)
        t = np.minimum(np.arange(k + 1)[:, None], length[None, :])  # (k+1, B)
        idx = (i0[None, :] + t) % self.capacity
        last = idx[-1]
        return {
            "sim_state": self.sim_state[idx],
            "action": self.action[idx[:-1]],
            "energy": self.energy[idx[:-1]],
            "goal": self.goal[(i0[None, :] + np.minimum(np.arange(k)[:, None], length[None, :] - 1)) % self.capacity],
            "length": length,
            "fell": self.fell[last] & ~self.linked[last],
        }

    def sample_states(self, batch: int, rng: np.random.Generator, min_steps: int = 1) -> np.ndarray:
        """Random states with at least ``min_steps`` recorded transitions after them inside their
        segment (so never closer than that to a fall), (B, S). ``min_steps = 1``: any
        non-terminal state. Raises ``ValueError`` when no slot qualifies."""
        if min_steps < 1:
            raise ValueError(f"min_steps must be >= 1, got {min_steps}")
        starts = self.window_starts(int(min_steps))
        if len(starts) == 0:
            raise ValueError(f"replay buffer holds no state with {min_steps} transitions before its segment's end "
                             f"({len(self)} transitions)")
        return self.sim_state[starts[rng.integers(0, len(starts), batch)]]

    def segment_ends(self) -> np.ndarray:
        """For every slot, the slot index of the last state of its segment (itself if unlinked)."""
        if self._ends is None:
            cap = self.capacity
            unlinked = np.flatnonzero(~self.linked)
            if len(unlinked) == 0:  # cannot happen after add_segment (a last slot is unlinked)
                raise ValueError("replay buffer has no segment end")
            # next unlinked slot at or after i, cyclically
            ext = np.concatenate([unlinked, unlinked[:1] + cap])
            pos = np.searchsorted(ext, np.arange(cap), side="left")
            self._ends = ext[pos] % cap
        return self._ends

    def steps_to_end(self) -> np.ndarray:
        """Recorded transitions from every slot to the end of its segment (0 on the last slot)."""
        return (self.segment_ends() - np.arange(self.capacity)) % self.capacity

    def sample_value_batch(self, batch: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Targets for a fall-risk value: random non-terminal states ``sim_state`` (B, S), the last
        state of their segment ``end_state`` (B, S), the transitions ``k`` (B,) between them, and
        ``fell`` (B,) whether the segment ended in a fall."""
        starts = self.window_starts(1)
        if len(starts) == 0:
            raise ValueError("replay buffer is empty")
        i = starts[rng.integers(0, len(starts), batch)]
        ends = self.segment_ends()[i]
        return {"sim_state": self.sim_state[i], "end_state": self.sim_state[ends],
                "k": (ends - i) % self.capacity, "fell": self.fell[ends]}

    def sample_goals(self, batch: int, rng: np.random.Generator) -> np.ndarray:
        """Random recorded goal vectors, (B, G)."""
        starts = self.window_starts(1)
        if len(starts) == 0:
            raise ValueError("replay buffer is empty")
        return self.goal[starts[rng.integers(0, len(starts), batch)]]

    _ARRAYS = ("sim_state", "action", "energy", "goal", "linked", "fell")

    def state_dict(self, dtype: np.dtype | None = None) -> dict[str, object]:
        """Contents for an (optional) checkpoint; ``dtype`` (e.g. float16) shrinks the float arrays."""
        out: dict[str, object] = {}
        for k in self._ARRAYS:
            v = getattr(self, k)
            out[k] = v.astype(dtype) if dtype is not None and v.dtype.kind == "f" else v.copy()
        return out | {"ptr": self.ptr, "size": self.size, "total_transitions": self.total_transitions}

    def load_state_dict(self, d: dict[str, object]) -> None:
        """Restore :meth:`state_dict` contents; arrays may hold fewer rows than the capacity (a
        trimmed copy: those fill the first slots, the rest are emptied)."""
        n = len(d["linked"])
        if n > self.capacity:
            raise ValueError(f"buffer state has {n} slots, capacity is {self.capacity}")
        for k in self._ARRAYS:
            arr = getattr(self, k)
            arr[n:] = 0
            if k in d:  # "fell" is absent from checkpoints of format 1
                arr[:n] = d[k]
        self.ptr, self.size, self.total_transitions = int(d["ptr"]), int(d["size"]), int(d["total_transitions"])
        self._starts_cache.clear()
        self._ends = None
