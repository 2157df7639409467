"""Goal-conditioned locomotion environment for a muscle-actuated character.

## Description
A character built from a morphology spec (``configs/characters/<name>.yaml``) is driven by its
muscles. Each control step (default 0.03 s = 15 physics steps of 2 ms) the agent sets every
muscle's excitation; MuJoCo integrates the activation dynamics and the body. The task is to move
with a commanded velocity and facing, at a commanded metabolic rate, keeping a target posture.

## Action space
``Box(0, 1, (n_muscles,), float32)``: muscle excitations, in the spec's muscle order. Values
outside [0, 1] are clipped; NaN or inf raises ``ValueError``.

## Observation space
``Box(-inf, inf, (state_dim + goal_dim,), float32)``: the character state in the root's heading
frame followed by the goal features (``freemusco_envs.observation`` gives the exact layout;
``env.unwrapped.state_dim`` / ``goal_dim`` split them).

## Goals
``speed`` (m/s), travel ``direction`` and ``facing`` (rad, world frame), ``energy`` (W/kg) and
``pose`` (joint angles, rad). Random goals are drawn at reset and resampled every
``goal_resample_steps`` control steps, until the user fixes one with
``reset(options={"goal": {...}})`` or ``env.unwrapped.set_goal(...)`` (any subset of keys; the rest
take defaults). ``env.unwrapped.goal_ranges`` lists the valid ranges; an out-of-range goal raises
``ValueError``.

## Rewards
The negative per-step locomotion objective: ``reward = sum(info["reward_<term>"])`` with terms
vel (|v_root,xy - v_goal|_1), dir (|facing vector - goal facing|_1), height (one-sided: only a root
below the target height counts), up (|root up - world up|_1), pose (|posture - goal posture|_1) and
energy (|E - E_goal| / energy_scale), each multiplied by its weight from the env YAML.

## Episode end
Terminated when the root stays below ``fall_height_fraction`` of its nominal height for
``fall_patience`` steps (``info["fallen"]``) or when the simulation becomes unstable (non-finite
state or a MuJoCo warning; ``info["unstable"]``). Truncated by the registered TimeLimit.
"""

from __future__ import annotations

import functools
import math
from types import ModuleType
from typing import Any, Mapping

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from freemusco_envs.characters import build_model, load_character
from freemusco_envs.config import load_env_config
from freemusco_envs.energy import MuscleEnergyModel, muscle_mass
from freemusco_envs.goals import POSTURE_START, Goal, GoalRanges, GoalSampler, goal_vector
from freemusco_envs.observation import SingleStateFeatures, StateLayout, posture, read_sim_state

REWARD_TERMS = ("vel", "dir", "height", "up", "pose", "energy")


class LocomotionEnv(gym.Env):
    """Muscle-driven locomotion toward a commanded velocity, facing, energy and posture."""

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 33}

    def __init__(
        self,
        character: str = "humanoid",
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        **config_overrides: Any,
    ) -> None:
        self.spec_character = load_character(character)
        self.character_name = self.spec_character.name
        self.config = load_env_config(self.character_name, config_overrides)
        cfg = self.config
        self.frame_skip = int(cfg["frame_skip"])
        if self.frame_skip < 1:
            raise ValueError(f"frame_skip must be >= 1, got {self.frame_skip}")
        if cfg["kernels"] not in ("numba", "numpy"):
            raise ValueError(f"kernels must be 'numba' or 'numpy', got {cfg['kernels']!r}")
        self.model = self._build_model(cfg)
        self.data = mujoco.MjData(self.model)
        self.dt = self.model.opt.timestep * self.frame_skip
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}

        m = self.model
        # the sim state carries the activation states: one per muscle (none for motors)
        self.layout = StateLayout(n_bodies=m.nbody - 1, n_muscles=m.na)
        self.state_dim = self.layout.state_dim
        self.goal_dim = self.layout.goal_dim
        self.body_mass = float(m.body_mass.sum())
        self.root_height_nominal = float(self.spec_character.root_height)
        self.target_height = cfg["target_height_fraction"] * self.root_height_nominal
        self.fall_height = cfg["fall_height_fraction"] * self.root_height_nominal
        self.energy_scale = float(cfg["energy_scale"])
        self.reward_weights = {k: float(cfg["reward_weights"][k]) for k in REWARD_TERMS}
        self._pose_qpos_adr = np.array([m.joint(n).qposadr[0] for n in self.spec_character.pose_joints])
        self._rest_qpos = self.spec_character.rest_qpos(m)
        self._scratch = mujoco.MjData(m)
        self.energy_model = self._make_energy_model(cfg["energy_model"])
        self.rest_pose = self._rest_qpos[self._pose_qpos_adr].copy()
        jnt_ids = [m.joint(n).id for n in self.spec_character.pose_joints]
        self.goal_ranges_obj = GoalRanges(
            speed=tuple(cfg["goal_ranges"]["speed"]),
            energy=tuple(cfg["goal_ranges"]["energy"]),
            pose_joints=tuple(self.spec_character.pose_joints),
            pose_low=m.jnt_range[jnt_ids, 0].copy(),
            pose_high=m.jnt_range[jnt_ids, 1].copy(),
        )
        gs = cfg["goal_sampling"]
        self.goal_sampler = GoalSampler(
            ranges=self.goal_ranges_obj,
            p_stand=gs["p_stand"],
            p_independent_facing=gs["p_independent_facing"],
            p_random_pose=gs["p_random_pose"],
            pose_noise=gs["pose_noise"],
            pose_noise_joints=tuple(gs["pose_noise_joints"]),
            pose_joint_share=gs["pose_joint_share"],
        )
        self.rest_posture = self.posture_of_pose(self.rest_pose)

        self.effector_names = [e.name for e in self.spec_character.end_effectors]
        self._effector_geoms = np.array([m.geom(n).id for n in self.effector_names], dtype=int)
        self._floor_geom = m.geom("floor").id

        self._init_actuation()
        obs_dim = self.state_dim + self.goal_dim
        self.observation_space = spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        self._init_fast_path()

        self.render_mode = render_mode
        self._renderer = None
        self._render_size = (width, height)

        self.goal = Goal(pose=self.rest_pose.copy())
        self.goal_vector = goal_vector(self.goal, self.energy_scale, self.rest_posture)
        self._user_goal = False
        self._next_resample = 0
        self._steps = 0
        self._low_steps = 0
        self._sim_state = read_sim_state(m, self.data)

    # ------------------------------------------------------------------ actuation
    # The muscle-specific parts, overridden by the torque twin (freemusco_envs.torque): the model,
    # the energy model, the action space and its sample buffers, the fast-path views, the action ->
    # ctrl map and the physics substeps with their energy samples.
    def _build_model(self, cfg: Mapping[str, Any]) -> mujoco.MjModel:
        return build_model(self.spec_character, timestep=float(cfg["timestep"]), integrator=str(cfg["integrator"]))

    def _init_actuation(self) -> None:
        """The action space and the per-substep muscle samples of the energy model (filled in
        step, no allocation)."""
        self.n_muscles = self.model.nu
        self.action_space = spaces.Box(0.0, 1.0, (self.n_muscles,), np.float32)
        self._act_buf = np.zeros((self.frame_skip, self.n_muscles))
        self._len_buf = np.zeros_like(self._act_buf)
        self._vel_buf = np.zeros_like(self._act_buf)

    def _make_actuation_path(self, kernels: ModuleType | None) -> None:
        """Fast-path part of :meth:`_init_actuation`: the bound energy step and the MjData views."""
        d = self.data
        samples = (d.ctrl, self._act_buf, self._len_buf, self._vel_buf)
        if kernels is None:
            self._step_energy = functools.partial(self.energy_model.rate_mean, *samples)
        else:
            self._step_energy = kernels.EnergyKernel(self.energy_model).bind(*samples)
        self._action_shape = (self.n_muscles,)
        self._d_ctrl = d.ctrl
        self._zero_action, self._one_action = np.zeros(self.n_muscles), np.ones(self.n_muscles)
        self._mv_samples = tuple(memoryview(x) for x in (d.act, d.actuator_length, d.actuator_velocity))
        self._sample_rows = [tuple(memoryview(r) for r in rows)
                             for rows in zip(self._act_buf, self._len_buf, self._vel_buf)]

    def _checked_action(self, action: Any) -> np.ndarray:
        """``action`` as float64 of the action shape, finite; else a ValueError naming the entry."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self._action_shape:
            raise ValueError(f"action must have shape {self._action_shape}, got {a.shape}")
        if not a.dot(self._zero_action) == 0.0:  # NaN iff some entry is NaN/inf (0·inf = NaN)
            bad = np.flatnonzero(~np.isfinite(a))
            raise ValueError(f"action contains NaN/inf at index {bad.tolist()[:5]} ({self._action_name(int(bad[0]))})")
        return a

    def _action_name(self, index: int) -> str:
        """What action entry ``index`` drives (for error messages): the muscle's name."""
        return self.model.actuator(index).name

    def _set_ctrl(self, action: Any) -> None:
        """Check ``action`` (a ValueError changes nothing) and write it, clipped to [0, 1], to ctrl."""
        a = self._checked_action(action)
        ctrl = self._d_ctrl
        np.maximum(a, self._zero_action, out=ctrl)  # = clip(a, 0, 1): a is finite
        np.minimum(ctrl, self._one_action, out=ctrl)

    def _substeps(self) -> None:
        """``frame_skip`` physics steps; the energy model gets each substep's activation, length
        and velocity: the values its muscle force came from (act before mj_step integrates it;
        length and velocity as mj_step computed them). Memoryview slice assignments: plain memcpy."""
        m, d = self.model, self.data
        mj_step = mujoco.mj_step
        act, length, velocity = self._mv_samples
        for act_row, len_row, vel_row in self._sample_rows:
            act_row[:] = act
            mj_step(m, d)
            len_row[:] = length
            vel_row[:] = velocity

    def _make_energy_model(self, em: dict[str, Any]) -> MuscleEnergyModel:
        # Muscle mass m = rho*F*L_opt/sigma needs a physiological optimal fibre length. MuJoCo's own
        # L0 spans the whole sampled length range (often 0.3-0.9 m, i.e. 2-3x the body's muscle
        # mass), so L_opt is estimated as a fraction of the rest-pose muscle-tendon length.
        d = self._scratch
        d.qpos[:] = self._rest_qpos
        mujoco.mj_forward(self.model, d)
        model = MuscleEnergyModel.from_mujoco(self.model, body_mass=self.body_mass)
        l_opt = np.minimum(em["fiber_length_fraction"] * d.actuator_length[model.actuator_ids],
                           model.optimal_fiber_length)
        masses = muscle_mass(model.fmax, l_opt)
        return MuscleEnergyModel.from_mujoco(
            self.model, body_mass=self.body_mass, slow_twitch_fraction=em["slow_twitch_fraction"],
            basal_rate=em["basal_rate"], muscle_mass_kg=masses,
        )

    # ------------------------------------------------------------------ goals
    @property
    def goal_ranges(self) -> dict[str, Any]:
        """Valid range of every goal key for this character."""
        return self.goal_ranges_obj.as_dict()

    def posture_of_pose(self, pose: np.ndarray) -> np.ndarray:
        """Posture features (see observation.posture) of the rest root with ``pose`` joint angles."""
        d = self._scratch
        d.qpos[:] = self._rest_qpos
        d.qpos[self._pose_qpos_adr] = pose
        mujoco.mj_kinematics(self.model, d)
        return posture(read_sim_state(self.model, d), self.layout)

    def _apply_goal(self, goal: Goal) -> None:
        self.goal = goal
        pose = self.rest_pose if goal.pose is None else goal.pose
        post = self.rest_posture if np.array_equal(pose, self.rest_pose) else self.posture_of_pose(pose)
        self.goal_vector = goal_vector(goal, self.energy_scale, post)

    def set_goal(self, **values: Any) -> Goal:
        """Fix the goal (keys: speed, direction, facing, energy, pose; the rest take defaults).
        It stays in force, with no random resampling, until changed."""
        goal = self.goal_ranges_obj.make(values, self.rest_pose)
        self._apply_goal(goal)
        self._user_goal = True
        return goal

    def sample_goal_vector(self, rng: np.random.Generator) -> np.ndarray:
        """A random training goal as a world-frame goal vector (does not change the env's goal)."""
        g = self.goal_sampler.sample(rng, self.rest_pose)
        post = self.rest_posture if g.pose is None or np.array_equal(g.pose, self.rest_pose) else self.posture_of_pose(g.pose)
        return goal_vector(g, self.energy_scale, post)

    def _resample_goal(self) -> None:
        self._apply_goal(self.goal_sampler.sample(self.np_random, self.rest_pose))
        lo, hi = self.config["goal_resample_steps"]
        self._next_resample = self._steps + int(self.np_random.integers(lo, hi + 1))

    # ------------------------------------------------------------------ gym API
    def _goal_option(self, options: dict[str, Any]) -> Goal | None:
        """The validated ``options["goal"]`` of a reset (None when absent or None)."""
        values = options.get("goal")
        if values is None:
            return None
        if not isinstance(values, Mapping):
            raise ValueError(f"options['goal'] must be a mapping of goal keys, got {type(values).__name__}")
        return self.goal_ranges_obj.make(values, self.rest_pose)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        options = options or {}
        # validate before anything changes: a rejected goal leaves the env as it was
        user_goal = self._goal_option(options)
        super().reset(seed=seed)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        qpos = self._rest_qpos.copy()
        noise = self.config["reset_noise_scale"]
        if noise > 0:
            lo, hi = self.goal_ranges_obj.pose_low, self.goal_ranges_obj.pose_high
            qpos[self._pose_qpos_adr] = np.clip(
                qpos[self._pose_qpos_adr] + self.np_random.uniform(-noise, noise, self._pose_qpos_adr.size), lo, hi
            )
        if self.config["random_initial_heading"]:
            yaw = float(self.np_random.uniform(-math.pi, math.pi))
            qpos[3:7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)
        self._steps = 0
        self._low_steps = 0
        self._warnings = int(d.warning.number.sum())
        if user_goal is not None:
            self._apply_goal(user_goal)
            self._user_goal = True
        elif self._user_goal and "goal" not in options:
            self._apply_goal(self.goal)  # a user goal outlives resets; options={"goal": None} frees it
        else:
            self._user_goal = False
            self._resample_goal()
        self._sim_state = read_sim_state(m, d)
        obs = self._observation()
        info = {"sim_state": self._sim_state.copy(), "goal_vector": self.goal_vector.copy()}
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action):
        self._set_ctrl(action)
        m, d = self.model, self.data
        goal_in_force = self.goal_vector
        self._substeps()  # physics, and the energy model's samples
        self._steps += 1

        warnings = sum(self._d_warnings.tolist())
        # qpos·0 + qvel·0 is 0 when both are finite and NaN otherwise
        unstable = warnings > self._warnings or not (
            self._d_qpos.dot(self._zero_qpos) + self._d_qvel.dot(self._zero_qvel) == 0.0)
        self._warnings = warnings
        if unstable:
            # keep the last finite state as the observation; the episode ends here
            obs = self._observation()
            return obs, 0.0, True, False, self._info(self._sim_state, float("nan"), False, True, goal_in_force)
        # mj_step leaves xpos, xmat, cvel and subtree_com where the last substep began, 2 ms behind
        # qpos, qvel and act: recompute the ones the features read (the next mj_step computes them
        # again anyway, so the physics is unchanged)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)

        energy = self._step_energy()  # rate_mean of ctrl and the sample buffers
        self._sim_state = sim = self._features.read()
        root = sim[self._root_idx].tolist()  # height, R00, R10, R02, R12, R22, vx, vy
        pz, r00, r10, _, _, _, vx, vy = root
        terms = self._reward_terms(sim, energy, goal_in_force, root, self._features.last_posture())
        reward = float(sum(terms.values()))
        self._low_steps = self._low_steps + 1 if pz < self.fall_height else 0
        fallen = self._low_steps >= self._fall_patience
        info = self._info(sim, energy, fallen, False, goal_in_force, root)
        info.update(terms)
        yaw = info["facing"]
        if not self._user_goal and self._steps >= self._next_resample:
            self._resample_goal()
        obs = self._features.last_observation(self.goal_vector, (math.cos(yaw), math.sin(yaw)))
        if self.render_mode == "human":
            self.render()
        return obs, reward, bool(fallen), False, info

    # ------------------------------------------------------------------ pieces
    def _init_fast_path(self) -> None:
        """Index arrays and views of ``self.data`` that step() reuses (the arrays of an MjData
        never move, so the views stay valid). Everything set here is left out of a pickle and
        made again on unpickling (see ``__getstate__``)."""
        before = set(vars(self))
        self._make_fast_path()
        self._fast_path_attrs = tuple(sorted(set(vars(self)) - before))

    def _make_fast_path(self) -> None:
        m, d = self.model, self.data
        nb = self.layout.n_bodies
        kernels = self._kernels()
        if kernels is None:
            self._features = SingleStateFeatures(self.layout, m, d)
        else:
            self._features = kernels.FeatureKernels(self.layout, m, d)
        self._make_actuation_path(kernels)
        self._d_qpos, self._d_qvel = d.qpos, d.qvel
        self._d_warnings = d.warning.number
        self._zero_qpos, self._zero_qvel = np.zeros(m.nq), np.zeros(m.nv)
        # sim_state indices of root quantities: height, rotation entries R[i, j], linear velocity
        R = [[3 * nb + 3 * i + j for j in range(3)] for i in range(3)]
        vx, vy = 12 * nb, 12 * nb + 1
        self._root_idx = np.array([2, R[0][0], R[1][0], R[0][2], R[1][2], R[2][2], vx, vy])
        self._goal_views = (None, None, None)  # views of the last goal vector seen by _reward_terms
        self._reward_items = tuple((f"reward_{k}", -self.reward_weights[k]) for k in REWARD_TERMS)
        self._fall_patience = self.config["fall_patience"]
        self._effectors = tuple(zip(self.effector_names, self._effector_geoms.tolist()))

    def _kernels(self) -> ModuleType | None:
        """The compiled kernels module, or None for the pure-numpy path (config ``kernels``)."""
        if self.config["kernels"] == "numpy":
            return None
        try:
            from freemusco_envs import kernels  # numba: imported only by an env that uses it
        except ImportError as err:
            gym.logger.warn(f"kernels: numba is not available ({err}); using the numpy path")
            return None
        return kernels

    def _observation(self) -> np.ndarray:
        return self._features.observation(self._sim_state, self.goal_vector)

    def _reward_terms(self, sim: np.ndarray, energy: float, goal: np.ndarray, root=None,
                      pose=None) -> dict[str, float]:
        """The weighted reward terms. ``root`` (``sim[self._root_idx]`` as floats) and ``pose``
        (``posture(sim)``, any shape; it is overwritten) when already at hand."""
        pz, fx, fy, r02, r12, r22, vx, vy = sim[self._root_idx].tolist() if root is None else root
        norm = max(math.sqrt(fx * fx + fy * fy), 1e-8)  # the root's x axis, xy part: |fwd|
        if goal is not self._goal_views[0]:
            self._goal_views = (goal, goal[:POSTURE_START], goal[POSTURE_START:].reshape(self._features.posture_shape))
        _, goal_head, goal_posture = self._goal_views
        gvx, gvy, gfx, gfy, genergy = goal_head.tolist()
        pose = self._features.posture(sim) if pose is None else pose
        np.subtract(pose, goal_posture.reshape(pose.shape), out=pose)
        np.abs(pose, out=pose)
        raw = (
            abs(vx - gvx) + abs(vy - gvy),  # vel
            abs(fx / norm - gfx) + abs(fy / norm - gfy),  # dir
            max(0.0, self.target_height - pz),  # height
            abs(r02) + abs(r12) + abs(r22 - 1.0),  # up
            float(np.add.reduce(pose, axis=None)),  # pose
            abs(energy / self.energy_scale - genergy),  # energy
        )
        return {k: w * v for (k, w), v in zip(self._reward_items, raw)}

    def contacts(self) -> dict[str, bool]:
        """End-effector name -> touching the floor now (after a step: in the last substep's
        collision pass, 2 ms before the state; detecting them again would take mj_collision)."""
        d = self.data
        if not d.ncon:
            return dict.fromkeys(self.effector_names, False)
        # the few contact pairs as Python ints: cheaper than any numpy masking at this size
        floor, touching = self._floor_geom, set()
        for g1, g2 in d.contact.geom.tolist():
            if g1 == floor:
                touching.add(g2)
            elif g2 == floor:
                touching.add(g1)
        return {name: g in touching for name, g in self._effectors}

    def _info(self, sim, energy, fallen, unstable, goal_in_force, root=None) -> dict[str, Any]:
        """The step's ``info`` (without the reward terms); ``root`` is ``sim[self._root_idx]`` as a
        list when the caller already has it."""
        pz, r00, r10, _, _, _, vx, vy = sim[self._root_idx].tolist() if root is None else root
        return {
            "energy": energy,
            "root_velocity": np.array((vx, vy)),
            "root_speed": float(np.hypot(vx, vy)),
            "facing": float(np.arctan2(r10, r00)),
            "root_height": pz,
            "contacts": self.contacts(),
            "fallen": bool(fallen),
            "unstable": bool(unstable),
            "sim_state": sim.copy(),
            "goal_vector": np.asarray(goal_in_force).copy(),
        }

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        # MjModel and MjData pickle whole (every field, the solver warm start included), but the
        # fast path's memoryviews cannot, and its numpy views would come back as copies cut off
        # from the new MjData: leave them out and make them again for the unpickled data.
        state = {k: v for k, v in vars(self).items() if k not in self._fast_path_attrs}
        state["_renderer"] = None  # a GL context does not travel; render() makes a new one
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        vars(self).update(state)
        self._init_fast_path()

    # ------------------------------------------------------------------ rendering
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gymnasium.make")
            return None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            w, h = self._render_size
            self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, w)
            self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, h)
            self._renderer = MujocoRenderer(self.model, self.data, width=w, height=h, camera_name="track")
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
