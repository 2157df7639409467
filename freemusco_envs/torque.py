"""Goal-conditioned locomotion of a character's torque-actuated twin.

## Description
``FreeMusco/<Character>Torque-v0``: the character of :class:`~freemusco_envs.locomotion.LocomotionEnv`
(the same bodies, masses, joints, contacts, goals, rewards, episode end and config) with its
muscles replaced by one torque motor per joint DoF (the free root stays unactuated). The motor
of a DoF can give ``τ_pos`` one way and ``τ_neg`` the other, derived from the muscles
(:mod:`freemusco_envs.characters.torque_limits`: moment arm × F_max summed per direction at the
rest pose) and multiplied by ``torque_scale`` (1: the derived limits; < 1: a hand-tuned, weaker
variant). ``env.unwrapped.torque_limits`` holds the limits in force, ``derived_limits`` the
unscaled ones.

## Action space
``Box(0, 1, (2 * n_motors,), float32)``: a positive-direction then a negative-direction command
per motor (joint order of the spec, ``env.unwrapped.motor_joints``), so the motor torque is
``τ = u⁺ · τ_pos - u⁻ · τ_neg``. Two non-negative commands per DoF, like an agonist and an
antagonist, keep everything the muscle envs' trainer assumes: the decoder's sigmoid output in
[0, 1], the collector's clip to [0, 1], the excitation cost ``l2·Σu² + l1·Σ|u|`` (an effort cost
here, minimal at zero torque; a single [0, 1] command mapped affinely to [-τ_neg, τ_pos] would make
the cost pull every joint towards its full negative torque), and zero action = zero torque.
Values outside [0, 1] are clipped; NaN or inf raises ``ValueError``.

## Observation space, goals, rewards, episode end
As :class:`~freemusco_envs.locomotion.LocomotionEnv`. The state has no activations (a motor has
none): ``layout.n_muscles`` is 0.

## Energy
``info["energy"]`` (W/kg): positive mechanical power over an efficiency of 0.25 plus the muscle
model's basal rate (:mod:`freemusco_envs.motor_energy`), averaged over the physics substeps, in
the units of the muscle envs, so the energy goals and ``energy_scale`` are the same.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any, Mapping

import mujoco
import numpy as np
from gymnasium import spaces

from freemusco_envs.characters import build_motor_model, derive_torque_limits
from freemusco_envs.locomotion import LocomotionEnv
from freemusco_envs.motor_energy import MotorEnergyModel


class TorqueLocomotionEnv(LocomotionEnv):
    """:class:`LocomotionEnv` of the torque twin: one motor per joint DoF, limits derived from the
    muscles times ``torque_scale`` (see the module docstring)."""

    def __init__(
        self,
        character: str = "humanoid",
        torque_scale: float = 1.0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        **config_overrides: Any,
    ) -> None:
        scale = float(torque_scale)
        if not (math.isfinite(scale) and scale > 0):
            raise ValueError(f"torque_scale must be a positive finite number, got {torque_scale!r}")
        self.torque_scale = scale
        super().__init__(character, render_mode=render_mode, width=width, height=height, **config_overrides)

    # ------------------------------------------------------------------ actuation
    def _build_model(self, cfg: Mapping[str, Any]) -> mujoco.MjModel:
        self.derived_limits = derive_torque_limits(self.spec_character)
        self.torque_limits = self.derived_limits.scaled(self.torque_scale)
        return build_motor_model(self.spec_character, self.torque_limits, timestep=float(cfg["timestep"]),
                                 integrator=str(cfg["integrator"]))

    def _make_energy_model(self, em: dict[str, Any]) -> MotorEnergyModel:
        return MotorEnergyModel(self.model.nu, body_mass=self.body_mass, basal=float(em["basal_rate"]))

    def _init_actuation(self) -> None:
        m = self.model
        self.n_muscles = 0
        self.n_motors = m.nu
        self.motor_joints = [m.joint(int(m.actuator_trnid[i, 0])).name for i in range(m.nu)]
        self.action_space = spaces.Box(0.0, 1.0, (2 * m.nu,), np.float32)
        # the limits as compiled (the model's ctrlrange), so the map and MuJoCo's clamp agree
        tau_neg, tau_pos = -m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
        self._ctrl_map = np.concatenate([np.diag(tau_pos), -np.diag(tau_neg)])  # ctrl = u @ map
        # per-substep motor torque and joint velocity for the energy model
        self._torque_buf = np.zeros((self.frame_skip, m.nu))
        self._omega_buf = np.zeros_like(self._torque_buf)

    def _make_actuation_path(self, kernels: ModuleType | None) -> None:
        d = self.data
        n = self.action_space.shape[0]
        self._step_energy = self.energy_model.bind(self._torque_buf, self._omega_buf)
        self._action_shape = (n,)
        self._d_ctrl = d.ctrl
        self._zero_action, self._one_action = np.zeros(n), np.ones(n)
        self._u = np.zeros(n)
        self._mv_samples = (memoryview(d.actuator_force), memoryview(d.actuator_velocity))
        self._sample_rows = [(memoryview(t), memoryview(w)) for t, w in zip(self._torque_buf, self._omega_buf)]

    def _action_name(self, index: int) -> str:
        """The joint of motor command ``index`` (u+ first, then u-)."""
        return f"{self.motor_joints[index % self.n_motors]} {'+' if index < self.n_motors else '-'}"

    def _set_ctrl(self, action: Any) -> None:
        """Check ``action`` (a ValueError changes nothing), clip it to [0, 1] and map it to torques."""
        a = self._checked_action(action)
        u = self._u
        np.maximum(a, self._zero_action, out=u)  # = clip(a, 0, 1): a is finite
        np.minimum(u, self._one_action, out=u)
        np.dot(u, self._ctrl_map, out=self._d_ctrl)

    def _substeps(self) -> None:
        """``frame_skip`` physics steps; the energy model gets each substep's motor torque and
        joint velocity as mj_step computed them (the torque it applied, the velocity it began at)."""
        m, d = self.model, self.data
        mj_step = mujoco.mj_step
        torque, omega = self._mv_samples
        for t_row, w_row in self._sample_rows:
            mj_step(m, d)
            t_row[:] = torque
            w_row[:] = omega

    def motor_torque(self, action: np.ndarray) -> np.ndarray:
        """The motor torques (N·m, ``(n_motors,)``) an action commands, clipped as in ``step``."""
        a = np.clip(np.asarray(action, dtype=np.float64), 0.0, 1.0)
        if a.shape != self._action_shape:
            raise ValueError(f"action must have shape {self._action_shape}, got {a.shape}")
        return a @ self._ctrl_map
