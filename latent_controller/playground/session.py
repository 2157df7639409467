"""One playground session: the character's env, its controller and the key state, stepped one
control step at a time (:class:`PlaySession`). Both front-ends (window, recording) drive it.

The controller acts with the posterior latent ``q(z | s, g)`` of the current goal (``act``), or,
after V, with a latent sampled from the prior ``p(z | s)`` (``explore`` with ``use_prior``, as in
the prior share of training collection), which ignores the goal. A fall resets the character and
the goal stays. N asks for a *recorded goal posture* as in training: the joint angles of a state
the character itself held earlier in this session (one is recorded every ``RECORD_EVERY_S``).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
import torch

from latent_controller.controller import LatentController
from latent_controller.playground.keys import KeyConfig, PlayState, press
from latent_controller.playground.muscles import MusclePainter

RECORD_EVERY_S = 0.25   # recorded postures: one per this many seconds ...
RECORD_MAX = 400        # ... the latest this many (100 s)
SMOOTH_S = 0.3          # time constant of the shown measured speed / energy


class PlaySession:
    """The character and its controller under the playground keys (see :mod:`.keys`)."""

    def __init__(self, controller: LatentController, character: str | None = None, seed: int = 0,
                 render_size: tuple[int, int] | None = None, keys: KeyConfig | None = None) -> None:
        from latent_controller.evaluation.runner import Runner, make_env

        self.character = character or controller.character
        kwargs: dict[str, Any] = {}
        if render_size is not None:
            kwargs = {"render_mode": "rgb_array", "width": int(render_size[0]), "height": int(render_size[1])}
        self.env = make_env(self.character, **kwargs)
        self.u = self.env.unwrapped
        controller.check_env(self.env)  # ValueError (BadFileError for a loaded one) naming the mismatch
        self.controller = controller.eval()
        self.runner = Runner(self.env, self._policy)
        self.dt = float(self.u.dt)
        self.keys = keys or KeyConfig.for_env(self.u.goal_ranges)
        self.state = PlayState()
        self.seed = int(seed)
        self.rng = np.random.default_rng(seed)
        self.painter = MusclePainter(self.u.model)
        ranges = self.u.goal_ranges_obj
        m = self.u.model
        self._pose_adr = np.array([m.joint(n).qposadr[0] for n in ranges.pose_joints])
        self._pose_lo, self._pose_hi = ranges.pose_low, ranges.pose_high
        self.postures: deque[np.ndarray] = deque(maxlen=RECORD_MAX)
        self._record_every = max(1, int(round(RECORD_EVERY_S / self.dt)))
        self.pose = self.u.rest_pose.copy()
        self.resets = -1  # the first reset is the start, not a user reset
        self.falls = 0
        self.steps = 0  # control steps since the start of the session
        self.t = 0.0  # seconds since the last reset
        self.speed = 0.0  # measured, smoothed over SMOOTH_S
        self.energy = 0.0
        self.contacts: dict[str, bool] = {}
        # one throw-away step: the env's compiled kernels load on the first one (~1 s), better
        # before a window shows than as a stall in it; the seeds below make it leave no trace
        self.runner.reset(self.seed, **self.goal())
        self.runner.run(1)
        torch.manual_seed(seed)  # the prior's latent samples (explore draws from torch's generator)
        controller.set_latent_noise(seed=seed)  # the posterior's, where the controller samples its latent
        self.reset()

    # ------------------------------------------------------------------ control
    def _policy(self, obs: np.ndarray) -> np.ndarray:
        if not self.state.prior:
            return self.controller.act(obs)
        x = torch.from_numpy(np.asarray(obs, np.float32)[None])
        sd = self.controller.state_dim
        with torch.inference_mode():
            a = self.controller.explore(x[:, :sd], x[:, sd:], torch.ones(1, dtype=torch.bool))
        return a[0].numpy()

    def goal(self) -> dict[str, Any]:
        """The env goal in force (speed, direction, energy, pose)."""
        return {**self.state.goal(self.keys), "pose": self.pose}

    def reset(self) -> None:
        """The character back to its start (a new reset seed each time); the goal stays."""
        self.resets += 1
        self.runner.reset(self.seed + self.resets, **self.goal())
        self.t = 0.0
        self.speed = self.energy = 0.0
        self.contacts = dict.fromkeys(self.u.effector_names, False)
        self._record_posture()

    def press(self, key: str) -> None:
        """Apply one key (a :mod:`.keys` name); ``ValueError`` for an unknown one."""
        old = self.state
        self.state, want_reset = press(old, key, self.keys)
        if self.state.posture != old.posture:
            self.pose = self._draw_posture() if self.state.posture else self.u.rest_pose.copy()
        if old.muscles and not self.state.muscles:
            self.painter.restore()
        if want_reset:
            self.reset()
        elif (self.state.goal(self.keys), self.state.posture) != (old.goal(self.keys), old.posture):
            self.runner.set_goal(**self.goal())  # the observation's goal features follow at once
        if self.state.muscles:
            self.painter.paint(self.u.data)

    def tick(self) -> bool:
        """One control step unless paused (True when it stepped). A fall resets the character."""
        if self.state.paused:
            return False
        trace = self.runner.trace()
        alive = self.runner.run(1, trace)
        self.steps += 1
        self.t += self.dt
        a = min(1.0, self.dt / SMOOTH_S)
        self.speed += a * (trace.speed[0] - self.speed)
        energy = trace.energy[0]
        if math.isfinite(energy):
            self.energy += a * (energy - self.energy)
        self.contacts = dict(zip(trace.names, trace.contacts[0]))
        if self.steps % self._record_every == 0:
            self._record_posture()
        if not alive:
            self.falls += 1
            self.reset()
        if self.state.muscles:
            self.painter.paint(self.u.data)
        return True

    # ------------------------------------------------------------------ postures
    def _record_posture(self) -> None:
        pose = np.clip(self.u.data.qpos[self._pose_adr], self._pose_lo, self._pose_hi)
        if np.isfinite(pose).all():
            self.postures.append(pose)

    def _draw_posture(self) -> np.ndarray:
        return self.postures[int(self.rng.integers(len(self.postures)))].copy()

    # ------------------------------------------------------------------ display
    def status_line(self) -> str:
        """One line: the goal, then the measured speed, energy and contacts."""
        s, g = self.state, self.state.goal(self.keys)
        touching = [n for n, c in self.contacts.items() if c]
        parts = [
            "PAUSED  " if s.paused else "",
            f"goal {g['speed']:.1f} m/s @ {math.degrees(g['direction']):+.0f} deg, {g['energy']:.0f} W/kg, ",
            f"posture {'rest' if s.posture == 0 else f'recorded #{s.posture}'}, {'prior' if s.prior else 'posterior'}",
            f"  |  now {self.speed:.2f} m/s, {self.energy:.1f} W/kg, contacts {' '.join(touching) or 'none'}",
            f"  |  falls {self.falls}",
        ]
        return "".join(parts)

    def render(self) -> np.ndarray:
        """The tracking camera's RGB frame (a session made with ``render_size``)."""
        frame = self.u.render()
        if frame is None:
            raise RuntimeError("this session was made without render_size: it cannot render frames")
        return np.asarray(frame)

    def close(self) -> None:
        self.painter.restore()
        self.env.close()
