"""Model-based training of the latent controller (ControlVAE / FreeMusco recipe).

Each iteration has three stages:

1. **collect** ``collection.steps_per_iteration`` transitions in the real simulator with the
   current controller (posterior or prior, plus action noise) into the replay buffer;
2. **world model**: ``world_model.minibatches`` RAdam steps on k-step open-loop rollouts of
   recorded windows;
3. **policy**: ``policy.minibatches`` RAdam steps of the locomotion objective on rollouts of
   ``policy.horizon`` steps through the (frozen, but differentiated) world model from buffer start
   states that are at least ``policy.start_states.min_steps_to_terminal`` steps from a fall, plus a
   share of fresh reset states, under freshly sampled goals; the fall-risk value
   (``latent_controller.value``, fitted on the real segments in stage 2) adds the risk of falling
   after the horizon.

A balance-first curriculum widens the speed goals (collection and policy) and ramps the energy
weight in only while the collected fall rate stays low; :meth:`Trainer.probe` measures the
controller in MuJoCo from reset (``probe/*``) and the world model's on-policy error.

:class:`Trainer` holds everything; ``latent_controller.train`` is the command line around it.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import random
import time
from typing import Any, Mapping

import gymnasium as gym
import numpy as np
import torch

import freemusco_envs  # noqa: F401  (registers the env ids)
from freemusco_envs.characters.morphology import base_character
from freemusco_envs.goals import ENERGY_INDEX, POSTURE_START
from latent_controller import state_features as sf
from latent_controller.buffer import ReplayBuffer
from latent_controller.collector_factory import make_collector
from latent_controller.controller import LatentController, env_metadata, with_energy
from latent_controller.critic import CriticLearner
from latent_controller.gradients import clip_rows_backward
from latent_controller.file_checks import BadFileError
from latent_controller.objectives import (TERMS, Trajectory, kl_weight, locomotion_objective, logit_penalty,
                                          saturated_share)
from latent_controller.probe import probe_keys, probe_measure, run_probe
from latent_controller.weight_average import WeightAverage
from latent_controller.threads import limit_threads
from latent_controller.value import FallRiskLearner
from latent_controller.world_model import GROUPS, MuscleActivation, WorldModel

TRAIN_FORMAT_VERSION = 2  # 2: fall-risk value, curriculum, best probe score, buffer "fell" flags


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch.manual_seed(seed)


def check_compatible(path: str, ctrl: LatentController, meta: Mapping[str, Any], network_config: Mapping[str, Any],
                     what: str, transfer: bool = False) -> None:
    """Raise a ``BadFileError`` naming ``path`` when ``ctrl`` (read from it) is of another character,
    layout or network than a run of ``meta`` and ``network_config``; ``what`` the run wanted of it.
    ``transfer``: a morphology variant of the same character (``humanoid`` → ``humanoid@leg=0.9``, the
    same layout) is accepted."""
    theirs_c, ours_c = str(ctrl.meta.get("character")), str(meta.get("character"))
    same_base = base_character(theirs_c) == base_character(ours_c)
    if transfer and not same_base:
        raise BadFileError(path, f"cannot {what} across morphologies: it is of '{theirs_c}', not a variant of "
                                 f"this run's '{base_character(ours_c)}'")
    for key in ("character", "spec_hash", "layout", "state_dim", "goal_dim", "action_dim"):
        if transfer and key in ("character", "spec_hash"):
            continue
        if ctrl.meta.get(key) != meta.get(key):
            hint = (" (a morphology variant of the same character: --transfer resumes across)"
                    if key in ("character", "spec_hash") and same_base and theirs_c != ours_c else "")
            raise BadFileError(path, f"cannot {what}: its {key} is {ctrl.meta.get(key)!r}, "
                                     f"this run's env has {meta.get(key)!r}{hint}")
    # sigma (the sampling noise) is no part of the networks: a run may change it on resume
    theirs, ours = ({k: v for k, v in c.items() if k != "sigma"} for c in (ctrl.network_config, network_config))
    if theirs != ours:
        raise BadFileError(path, f"cannot {what}: network config differs ({ctrl.network_config} vs {network_config})")


def _with_first_moments(opt_state: Mapping[str, Any]) -> Mapping[str, Any]:
    """An optimiser state whose first moments were left out of a compact copy
    (``resumable --drop-first-moments``), with them restarted at zero."""
    for st in opt_state.get("state", {}).values():
        if "exp_avg" not in st and "exp_avg_sq" in st:
            st["exp_avg"] = torch.zeros_like(st["exp_avg_sq"])
    return opt_state


class Trainer:
    """Holds the controller, world model, buffer, collector and optimisers of one training run."""

    def __init__(self, config: Mapping[str, Any], num_workers: int | None = None, device: str | None = None) -> None:
        self.config = cfg = copy.deepcopy(dict(config))
        if num_workers is not None:
            cfg["collection"]["num_workers"] = int(num_workers)
        if device is not None:
            cfg["device"] = device
        limit_threads(int(cfg["torch_threads"]))
        torch.set_flush_denormal(bool(cfg["flush_denormal"]))  # denormals cost ~100x per op on this CPU
        seed = int(cfg["seed"])
        seed_everything(seed)
        self.rng = np.random.default_rng(seed)
        self.device = torch.device(cfg["device"])
        if self.device.type == "cuda" and not torch.cuda.is_available():
            raise RuntimeError("device cuda requested but torch.cuda.is_available() is False")

        env_cfg = cfg["env"]
        env = gym.make(env_cfg["id"], **env_cfg["kwargs"])
        try:
            u = env.unwrapped
            if u.character_name != env_cfg["character"]:
                raise ValueError(
                    f"config env.character is '{env_cfg['character']}' but {env_cfg['id']} builds '{u.character_name}'"
                )
            self.meta = env_metadata(env)
            self.layout = u.layout
            self.rest_posture = np.asarray(u.rest_posture, dtype=np.float64).copy()
            self.root_height = float(u.root_height_nominal)
            ranges = u.goal_ranges
            act_model = None
            if cfg["world_model"]["activation"] == "analytic":
                act_model = MuscleActivation.from_mujoco(u.model, int(u.frame_skip))
                if act_model is None and u.layout.n_muscles > 0:  # no activation states (motors): nothing to model
                    raise ValueError("world_model.activation 'analytic' needs MuJoCo muscle actuators (dyntype muscle) "
                                     "on every actuator; use 'learned'")
            self.controller = LatentController.from_env(env, cfg)
            n_reset = int(cfg["policy"]["start_states"]["reset_pool"])
            self.reset_states = np.stack([env.reset(seed=seed * 100_003 + i)[1]["sim_state"] for i in range(n_reset)])
        finally:
            env.close()
        g = cfg["goals"]
        self.speed_range = tuple(g["speed"] if g["speed"] is not None else ranges["speed"])
        self.energy_range = tuple(g["energy"] if g["energy"] is not None else ranges["energy"])
        self.energy_scale = self.meta["energy_scale"]
        frac = cfg["objective"]["height_target_fraction"]
        self.target_height = self.meta["target_height"] if frac is None else float(frac) * self.root_height
        self.env_speed_range = tuple(ranges["speed"])
        cur = cfg["curriculum"]
        self.curriculum = {"speed_max": float(cur["speed_start"]) if cur["enabled"] else self.speed_range[1],
                           "energy_factor": 0.0 if cur["enabled"] else 1.0, "falls_ema": math.nan}

        wm = cfg["world_model"]
        self.world_model = WorldModel(self.layout, self.meta["dt"], self.energy_scale, int(wm["hidden"]),
                                      int(wm["layers"]), min_std=float(wm["min_std"]), activation=act_model,
                                      action_dim=self.meta["action_dim"])
        self.controller.to(self.device)
        self.world_model.to(self.device)
        self.controller.bf16 = self.world_model.bf16 = bool(cfg["bf16"])
        self.opt_wm = torch.optim.RAdam(self.world_model.parameters(), lr=float(wm["lr"]))
        self.opt_policy = self._policy_optimizer()
        tau = float(cfg["policy"]["average_tau"])
        self.average = WeightAverage(self.controller, tau) if tau > 0 else None  # what probes judge and runs ship
        self.buffer = ReplayBuffer(int(cfg["buffer"]["capacity"]), self.layout.sim_state_dim,
                                   self.meta["action_dim"], self.layout.goal_dim)
        self.collector = make_collector(cfg, self.controller)  # local vector envs or Ray actors
        obj = cfg["objective"]
        self.weights = {k: float(v["weight"]) for k, v in obj["terms"].items()}
        self.weights.update(action_l2=float(obj["action_l2"]), action_l1=float(obj["action_l1"]))
        self.forms = {k: v["form"] for k, v in obj["terms"].items()}
        self.value = FallRiskLearner(self.layout, cfg["value"], self.device) if cfg["value"]["enabled"] else None
        self.critic = (CriticLearner(self.layout, cfg["critic"], self.weights, float(cfg["policy"]["gamma"]),
                                     self.target_height, self.energy_scale, self.device)
                       if cfg["critic"]["enabled"] else None)
        self.iteration = 0
        self.env_steps = 0
        self.skipped = {"world_model": 0, "policy": 0, "value": 0, "critic": 0}  # non-finite losses skipped (cumulative)
        self.elapsed_s = 0.0
        self.best_probe_score = -math.inf
        self._probe_env: gym.Env | None = None
        self.curriculum_note = ""  # the last probe's widen/hold reason (curriculum.widen_on: probe)
        self._apply_curriculum()

    # ------------------------------------------------------------------ curriculum
    def _speed_range_now(self, full: tuple[float, float] | None = None) -> tuple[float, float]:
        """``full`` (default: the policy goals' speed range) cut at the curriculum's speed_max."""
        lo, hi = full or self.speed_range
        return lo, min(hi, max(lo, self.curriculum["speed_max"]))

    def _apply_curriculum(self) -> None:
        """Give the collection envs the current speed range (their goal sampler's)."""
        if not self.config["curriculum"]["enabled"]:
            return
        sampler = self.collector.get_attr("goal_sampler")
        speed = self._speed_range_now(self.env_speed_range)
        new = dataclasses.replace(sampler, ranges=dataclasses.replace(sampler.ranges, speed=speed))
        self.collector.set_env_attr("goal_sampler", new)

    def curriculum_from_probe(self, m: Mapping[str, float]) -> str:
        """``curriculum.widen_on: probe``: widen the speed goals by ``probe_speed_step`` and ramp the
        energy weight by ``probe_energy_step`` when the probe's stand and walk episodes both stay up
        at least ``probe_stand_up`` / ``probe_walk_up`` of ``probe.seconds``. Returns why it widened
        or held (one line, for the log)."""
        c, cur = self.config["curriculum"], self.curriculum
        if not c["enabled"] or c["widen_on"] != "probe":
            return ""
        secs = float(self.config["probe"]["seconds"])
        stand, walk = m["probe/stand_time_up"] / secs, m["probe/walk_time_up"] / secs
        bars = f"stand up {stand:.2f} (bar {float(c['probe_stand_up']):.2f}), walk up {walk:.2f} (bar {float(c['probe_walk_up']):.2f})"
        if stand < float(c["probe_stand_up"]) or walk < float(c["probe_walk_up"]):
            return f"curriculum held at {self._speed_range_now()[1]:.2f} m/s: {bars}"
        old = cur["speed_max"]
        cur["speed_max"] = min(self.speed_range[1], old + float(c["probe_speed_step"]))
        cur["energy_factor"] = min(1.0, cur["energy_factor"] + float(c["probe_energy_step"]))
        if cur["speed_max"] != old:
            self._apply_curriculum()
        return (f"curriculum widened to {self._speed_range_now()[1]:.2f} m/s, energy factor {cur['energy_factor']:.2f}: "
                f"{bars}")

    def update_curriculum(self, falls_per_1k: float) -> dict[str, float]:
        """Track the collected fall rate (an EMA of falls per 1000 collected steps); with
        ``curriculum.widen_on: falls`` widen the speed goals and ramp the energy weight in while it is
        at most ``curriculum.fall_threshold`` (``probe``: see :meth:`curriculum_from_probe`)."""
        c, cur = self.config["curriculum"], self.curriculum
        if c["enabled"] and math.isfinite(falls_per_1k):
            ema = cur["falls_ema"]
            a = float(c["ema"])
            cur["falls_ema"] = falls_per_1k if not math.isfinite(ema) else (1 - a) * ema + a * falls_per_1k
            if c["widen_on"] == "falls" and cur["falls_ema"] <= float(c["fall_threshold"]):
                old = cur["speed_max"]
                cur["speed_max"] = min(self.speed_range[1], old + float(c["speed_step"]))
                cur["energy_factor"] = min(1.0, cur["energy_factor"] + float(c["energy_step"]))
                if cur["speed_max"] != old:
                    self._apply_curriculum()
        return {"curriculum/speed_max": self._speed_range_now()[1], "curriculum/energy_factor": cur["energy_factor"],
                "curriculum/falls_ema": cur["falls_ema"]}

    # ------------------------------------------------------------------ stage 1: collect
    def _policy_fn(self, obs: np.ndarray, use_prior: np.ndarray) -> np.ndarray:
        sd = self.layout.state_dim
        o = torch.from_numpy(np.asarray(obs, dtype=np.float32)).to(self.device)
        a = self.controller.explore(o[:, :sd], o[:, sd:], torch.from_numpy(use_prior).to(self.device))
        return a.cpu().numpy()

    def collect(self, n_steps: int) -> dict[str, float]:
        """Run the simulator for ``n_steps`` transitions, store them, update the normalisers."""
        res = self.collector.collect(self._policy_fn, n_steps)
        states, nexts, energies, goal_states, goals = [], [], [], [], []
        for seg in res.segments:
            self.buffer.add_segment(seg.states, seg.actions, seg.energy, seg.goals, fell=seg.fell)
            states.append(seg.states[:-1])
            nexts.append(seg.states[1:])
            energies.append(seg.energy)
            goals.append(seg.goals)
        if states:
            t = lambda x: torch.from_numpy(np.concatenate(x)).to(self.device, torch.float32)  # noqa: E731
            s, s2, e, g = t(states), t(nexts), t(energies) / self.energy_scale, t(goals)
            s, s2 = sf.recenter(s, self.layout), sf.recenter(s2, self.layout, sf.split(s, self.layout)[0][:, 0, :2])
            self.world_model.update_normalizers(s, s2, e)
            self.controller.state_norm.update(sf.state_features(s, self.layout))
            self.controller.goal_norm.update(sf.goal_features(s, g, self.layout))
            if self.value is not None:
                self.value.observe(s)
            if self.critic is not None:
                self.critic.observe(s, g)
        self.env_steps += res.n_transitions
        return {f"collect/{k}": v for k, v in res.stats.items()}

    def _guarded_step(self, loss: torch.Tensor, opt: torch.optim.Optimizer, params, grad_clip: float,
                      stage: str) -> float | None:
        """Backward, clip, step; a non-finite loss or gradient skips the step (counted in
        ``self.skipped[stage]``) so one bad batch never poisons the weights. Returns the grad norm."""
        opt.zero_grad(set_to_none=True)
        if not torch.isfinite(loss):
            self.skipped[stage] += 1
            return None
        loss.backward()
        gn = torch.nn.utils.clip_grad_norm_(params, grad_clip or float("inf"))
        if not torch.isfinite(gn):
            self.skipped[stage] += 1
            return None
        opt.step()
        return float(gn)

    # ------------------------------------------------------------------ stage 2: world model
    def _window_tensors(self, w: dict[str, np.ndarray]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        states = torch.from_numpy(w["sim_state"]).to(self.device, torch.float32)
        origin = sf.split(states[0], self.layout)[0][:, 0, :2]
        states = sf.recenter(states, self.layout, origin)
        actions = torch.from_numpy(w["action"]).to(self.device, torch.float32)
        energy = torch.from_numpy(w["energy"]).to(self.device, torch.float32) / self.energy_scale
        return states, actions, energy

    def train_world_model(self) -> dict[str, float]:
        c = self.config["world_model"]
        k, B = int(c["rollout"]), int(c["batch"])
        sums: dict[str, float] = {}
        n = int(c["minibatches"])
        self.world_model.train()
        for _ in range(n):
            states, actions, energy = self._window_tensors(self.buffer.sample_windows(B, k, self.rng))
            loss, m = self.world_model.rollout_loss(states, actions, energy, float(c["energy_weight"]))
            gn = self._guarded_step(loss, self.opt_wm, self.world_model.parameters(), float(c["grad_clip"]), "world_model")
            if gn is None:
                continue
            m["grad_norm"] = gn
            for key, v in m.items():
                sums[key] = sums.get(key, 0.0) + v / n
        return {f"wm/{k}": v for k, v in sums.items()}

    # ------------------------------------------------------------------ stage 3: policy
    def sample_goals(self, start: torch.Tensor) -> torch.Tensor:
        """World-frame goal vectors for start states ``start`` (B, S), relative to their heading."""
        g = self.config["goals"]
        B = start.shape[0]
        rng = self.rng
        yaw = sf.heading(sf.split(start, self.layout)[1][:, 0]).cpu().numpy().astype(np.float64)
        speed = rng.uniform(*self._speed_range_now(), B)
        speed[rng.random(B) < float(g["p_stand"])] = 0.0
        direction = yaw + rng.uniform(-float(g["direction_range"]), float(g["direction_range"]), B)
        facing = np.where(rng.random(B) < float(g["p_independent_facing"]), yaw + rng.uniform(-np.pi, np.pi, B), direction)
        energy = rng.uniform(*self.energy_range, B) / self.energy_scale
        posture = np.repeat(self.rest_posture[None], B, 0)
        recorded = rng.random(B) >= float(g["p_rest_posture"])
        if recorded.any():
            posture[recorded] = self.buffer.sample_goals(int(recorded.sum()), rng)[:, POSTURE_START:]
        head = np.stack([speed * np.cos(direction), speed * np.sin(direction), np.cos(facing), np.sin(facing), energy], -1)
        return torch.from_numpy(np.concatenate([head, posture], -1)).to(self.device, torch.float32)

    def policy_batch(self, batch: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """One policy batch: recentred start states (B, S), their goals (B, G) and the rollout's latent
        noise (T, B, latent_dim), or None to let each step draw its own. With ``goals.energy_pairs``
        the second half repeats the first with each energy goal mirrored about the middle of the
        range and the same noise, so that a pair differs in its energy goal alone. The twins'
        normalised energy inputs are opposite (the other terms' gradients on the encoder's energy
        input cancel) when that middle is the goal normaliser's mean, i.e. with ``goals.energy``
        null: collection draws the env's range too."""
        pairs = self.config["goals"]["energy_pairs"]
        if pairs and batch % 2:
            raise ValueError(f"goals.energy_pairs needs an even policy.batch, got {batch}")
        n = batch // 2 if pairs else batch
        start = sf.recenter(torch.from_numpy(self.sample_start_states(n)).to(self.device, torch.float32), self.layout)
        goal = self.sample_goals(start)
        if not pairs:
            return start, goal, None
        lo, hi = (e / self.energy_scale for e in self.energy_range)
        twin = with_energy(goal, lo + hi - goal[:, ENERGY_INDEX])
        noise = None
        if self.config["policy"]["sample_latent"]:
            eps = self.controller.sigma * torch.randn(int(self.config["policy"]["horizon"]), n, self.controller.latent_dim,
                                                      device=self.device)
            noise = torch.cat([eps, eps], 1)
        return torch.cat([start, start]), torch.cat([goal, twin]), noise

    def policy_rollout(self, start: torch.Tensor, goal: torch.Tensor, sample: bool,
                       noise: torch.Tensor | None = None) -> tuple[Trajectory, torch.Tensor]:
        """Differentiable rollout of the posterior+decoder through the world model; ``noise``
        (T, B, latent_dim), if given, is each step's latent noise."""
        T = int(self.config["policy"]["horizon"])
        clip = self.config["policy"]["state_grad_clip"]
        s = start
        states, energies, actions, logits, kls = [], [], [], [], []
        for t in range(T):
            a, kl, x = self.controller.policy_step(sf.state_features(s, self.layout),
                                                   sf.goal_features(s, goal, self.layout), sample=sample,
                                                   noise=None if noise is None else noise[t], logits=True)
            s, e = self.world_model(s, a)
            states.append(s)  # the step's own terms see the state unclipped ...
            energies.append(e)
            actions.append(a)
            logits.append(x)
            kls.append(kl)
            s = clip_rows_backward(s, clip)  # ... the gradient from later steps is clipped per sample
        traj = Trajectory(torch.stack(states), torch.stack(energies), torch.stack(actions), torch.stack(logits))
        return traj, torch.stack(kls)

    def current_weights(self) -> dict[str, float]:
        """Objective weights now: the energy weight scaled by the curriculum's energy factor."""
        weights = dict(self.weights)
        weights["energy"] = weights.get("energy", 0.0) * self.curriculum["energy_factor"]
        return weights

    def sample_start_states(self, batch: int) -> np.ndarray:
        """Policy start states: ``reset_share`` of fresh reset states, the rest from the buffer at
        least ``min_steps_to_terminal`` (default: the horizon) steps before their segment's end."""
        c = self.config["policy"]
        ss = c["start_states"]
        n_reset = int(round(float(ss["reset_share"]) * batch))
        min_steps = int(ss["min_steps_to_terminal"] or c["horizon"])
        try:
            from_buffer = self.buffer.sample_states(batch - n_reset, self.rng, min_steps=min_steps)
        except ValueError:  # no state that far from a fall yet: reset states only
            n_reset, from_buffer = batch, self.buffer.sim_state[:0]
        resets = self.reset_states[self.rng.integers(0, len(self.reset_states), n_reset)]
        return np.concatenate([from_buffer, resets.astype(from_buffer.dtype)])

    def train_policy(self) -> dict[str, float]:
        c = self.config["policy"]
        B, n = int(c["batch"]), int(c["minibatches"])
        klw = kl_weight(self.iteration, float(c["kl"]["start"]), float(c["kl"]["end"]), int(c["kl"]["ramp_iterations"]))
        weights = self.current_weights()
        lp_weight, lp_margin = float(c["logit_penalty"]["weight"]), float(c["logit_penalty"]["margin"])
        sums: dict[str, float] = {}
        frozen = [self.world_model] + ([self.value.value] if self.value is not None else []) + (
            [self.critic.critic] if self.critic is not None else [])
        for net in frozen:
            net.requires_grad_(False)
        try:
            for _ in range(n):
                start, goal, noise = self.policy_batch(B)
                traj, kl = self.policy_rollout(start, goal, bool(c["sample_latent"]), noise)
                obj, terms = locomotion_objective(traj, goal, weights, self.forms, float(c["gamma"]),
                                                  layout=self.layout, target_height=self.target_height)
                loss = obj + klw * kl.mean()
                if lp_weight:
                    terms["logit"] = logit_penalty(traj.logits, lp_margin)
                    loss = loss + lp_weight * terms["logit"]
                if self.value is not None:
                    risk, step_risk, end_risk = self.value.penalty(traj.sim_state)
                    loss = loss + risk
                    terms["risk_step"], terms["risk_end"] = step_risk, end_risk
                if self.critic is not None:
                    terms["critic_end"] = self.critic.terminal_cost(traj.sim_state[-1], goal, int(c["horizon"]))
                    loss = loss + terms["critic_end"]
                gn = self._guarded_step(loss, self.opt_policy, self.controller.parameters(), float(c["grad_clip"]), "policy")
                if gn is None:
                    continue
                m = {"loss": float(loss.detach()), "objective": float(obj.detach()), "kl": float(kl.mean().detach()),
                     "grad_norm": gn, **self.latent_diagnostics(start, goal, traj, self.iteration)}
                m.update({f"term_{k}": float(v.detach()) for k, v in terms.items()})
                for key, v in m.items():
                    sums[key] = sums.get(key, 0.0) + v / n
        finally:
            for net in frozen:
                net.requires_grad_(True)
        sums["kl_weight"] = klw
        return {f"policy/{k}": v for k, v in sums.items()}

    @torch.no_grad()
    def latent_diagnostics(self, start: torch.Tensor, goal: torch.Tensor, traj: Trajectory, seed: int) -> dict[str, float]:
        """What reaches the excitations, on a policy batch: the prior's and the posterior offset's
        norms, the latent and goal effects (seeded by ``seed``), the energy goal's effect (the lowest
        against the highest of the policy goals' energy range), the posture goals' effect and latent
        angle (the batch's asked postures against the rest posture) and the rollout's saturated share.
        The features are computed once for all of them."""
        ctrl = self.controller
        state_f, goal_f = sf.state_features(start, self.layout), sf.goal_features(start, goal, self.layout)
        sn, gn = ctrl.normalize_inputs(state_f, goal_f)
        posture = ctrl.posture_goal_change(state_f, goal_f, goal_f.new_tensor(self.rest_posture))
        return {"prior_norm": float(ctrl.prior(sn).norm(dim=-1).mean()),
                "offset_norm": float(ctrl.posterior(sn, gn).norm(dim=-1).mean()),
                "latent_effect": ctrl.latent_effect(state_f, torch.Generator().manual_seed(seed)),
                "goal_effect": ctrl.goal_effect(state_f, goal_f, torch.Generator().manual_seed(seed)),
                "energy_goal_effect": ctrl.energy_goal_effect(state_f, goal_f, *(e / self.energy_scale for e in self.energy_range)),
                "posture_goal_effect": posture["effect"], "posture_goal_angle_deg": posture["angle_deg"],
                "saturated": saturated_share(traj.logits)}

    # ------------------------------------------------------------------ one iteration
    def metric_keys(self) -> list[str]:
        """Every metric an iteration reports (missing ones are NaN), in a fixed order."""
        keys = ["iteration", "env_steps", "buffer", "skipped/world_model", "skipped/policy", "time/collect", "time/world_model", "time/policy", "time/total"]
        keys += [f"collect/{k}" for k in ("transitions", "episodes", "fall_rate", "falls_per_1k_steps",
                                          "episode_length", "speed_error", "energy", "unstable",
                                          "policy_lag", "worker_restarts")]  # the last two: Ray only
        keys += ["wm/loss", "wm/grad_norm"] + [f"wm/err1_{g}" for g in GROUPS] + [f"wm/errk_{g}" for g in GROUPS]
        keys += [f"policy/{k}" for k in ("loss", "objective", "kl", "kl_weight", "grad_norm", "prior_norm", "offset_norm",
                                                   "latent_effect", "goal_effect", "energy_goal_effect", "posture_goal_effect",
                                                   "posture_goal_angle_deg", "saturated")]
        keys += [f"policy/term_{t}" for t in (*TERMS, "action", "logit", "risk_step", "risk_end", "critic_end")]
        keys += [f"critic/{k}" for k in ("loss", "mean", "target_mean", "grad_norm", "weight")]
        keys += [f"value/{k}" for k in ("loss", "grad_norm", "mean", "target_mean", "abs_err", "fell_share")]
        keys += ["curriculum/speed_max", "curriculum/energy_factor", "curriculum/falls_ema", "skipped/value",
                 "skipped/critic"]
        keys += probe_keys(int(self.config["policy"]["horizon"])) + ["time/probe"]
        return keys

    def train_iteration(self) -> dict[str, float]:
        """Collect, update the world model, update the policy; returns the iteration's metrics."""
        col = self.config["collection"]
        t0 = time.perf_counter()
        n = int(col["steps_per_iteration"])
        warmup = min(int(col["warmup_steps"]), self.buffer.capacity // 2)  # a full ring can never hold more
        if len(self.buffer) < warmup:
            n = max(n, warmup - len(self.buffer))
        metrics: dict[str, float] = dict(self.collect(n))
        t1 = time.perf_counter()
        metrics.update(self.train_world_model())
        if self.value is not None:
            metrics.update(self.value.update(self.buffer, self.rng, self._guarded_step))
        if self.critic is not None:
            metrics.update(self.critic.update(self.buffer, self.rng, self.current_weights(), self._guarded_step))
        metrics.update(self.update_curriculum(metrics.get("collect/falls_per_1k_steps", math.nan)))
        t2 = time.perf_counter()
        if self.iteration >= int(self.config["policy"]["start_iteration"]):
            metrics.update(self.train_policy())
            if self.average is not None:
                self.average.update()
        t3 = time.perf_counter()
        self.iteration += 1
        self.elapsed_s += t3 - t0
        metrics.update({"iteration": self.iteration, "env_steps": self.env_steps, "buffer": len(self.buffer),
                        "skipped/world_model": self.skipped["world_model"], "skipped/policy": self.skipped["policy"],
                        "skipped/value": self.skipped["value"], "skipped/critic": self.skipped["critic"],
                        "time/collect": t1 - t0, "time/world_model": t2 - t1, "time/policy": t3 - t2,
                        "time/total": t3 - t0})
        return {k: float(metrics.get(k, math.nan)) for k in self.metric_keys()}

    # ------------------------------------------------------------------ judged in MuJoCo
    @property
    def judged_controller(self) -> LatentController:
        """The controller probes measure and ``best.pt`` / ``controller.pt`` hold: the weight
        average with ``policy.average_tau`` > 0, else the online controller."""
        return self.controller if self.average is None else self.average.judged()

    def probe(self) -> dict[str, float]:
        """Stand/walk episodes from reset in MuJoCo and the world model's on-policy error
        (:func:`latent_controller.probe.run_probe`); ``probe.*`` in the config sizes it."""
        c = self.config["probe"]
        t0 = time.perf_counter()
        if self._probe_env is None:
            # the env's default fall rule, whatever rule collection uses: probes stay comparable
            kwargs = {k: v for k, v in self.config["env"]["kwargs"].items() if not k.startswith("fall_")}
            kwargs["random_initial_heading"] = False
            self._probe_env = gym.make(self.config["env"]["id"], **kwargs)
        m = run_probe(self._probe_env, self.judged_controller, self.world_model, int(self.config["policy"]["horizon"]),
                      episodes=int(c["episodes"]), seconds=float(c["seconds"]), walk_speed=float(c["walk_speed"]),
                      turn_range=float(c.get("turn_range", 0.0)),
                      stand_drift_weight=float(c.get("stand_drift_weight", 0.0)),
                      walk_error_weight=float(c.get("walk_error_weight", 0.5)))
        m["time/probe"] = time.perf_counter() - t0
        self.curriculum_note = self.curriculum_from_probe(m)
        m["curriculum/speed_max"] = self._speed_range_now()[1]
        m["curriculum/energy_factor"] = self.curriculum["energy_factor"]
        return m

    # ------------------------------------------------------------------ checkpoints
    def rng_state(self) -> dict[str, Any]:
        return {
            "numpy": self.rng.bit_generator.state,
            "collector": self.collector.rng.bit_generator.state,
            "torch": torch.get_rng_state(),
            "python": random.getstate(),
            "cuda": torch.cuda.get_rng_state_all() if self.device.type == "cuda" else [],
        }

    def training_state(self) -> dict[str, Any]:
        return {
            "format_version": TRAIN_FORMAT_VERSION,
            "iteration": self.iteration,
            "env_steps": self.env_steps,
            "elapsed_s": self.elapsed_s,
            "skipped": dict(self.skipped),
            "curriculum": dict(self.curriculum),
            "best_probe_score": self.best_probe_score,
            "value": None if self.value is None else self.value.state_dict(),
            "critic": None if self.critic is None else self.critic.state_dict(),
            "average": None if self.average is None else self.average.state_dict(),
            "world_model": {k: v.detach().cpu().clone() for k, v in self.world_model.state_dict().items()},
            "opt_world_model": self.opt_wm.state_dict(),
            "opt_policy": self.opt_policy.state_dict(),
            "rng": self.rng_state(),
            "buffer": ({k: torch.from_numpy(v) if isinstance(v, np.ndarray) else v
                        for k, v in self.buffer.state_dict(np.float16 if self.config["logging"]["save_buffer"] == "float16"
                                                           else None).items()}
                       if self.config["logging"]["save_buffer"] else None),
        }

    def save(self, path: str) -> None:
        """Controller checkpoint plus everything needed to resume (atomic write)."""
        self.controller.save(path, extra={"training": self.training_state()})

    @classmethod
    def from_checkpoint(cls, path: str, overrides: Mapping[str, Any] | None = None) -> "Trainer":
        """A trainer on the config a training checkpoint stores (``overrides`` on top), loaded from
        it: for tools that need the run's world model or objective, not its collection (one local
        env on the CPU unless ``overrides`` say otherwise). The file is only read."""
        from latent_controller.config import load_config

        data, _ = LatentController.read_checkpoint(path, training=True)
        if not data.get("config"):
            raise BadFileError(path, "a training checkpoint that stores no config")
        base = {"torch_threads": 1, "device": "cpu", "collection.num_envs": 1, "collection.num_workers": 1,
                "collection.collector": "local"}
        trainer = cls(load_config(data["config"], {**base, **dict(overrides or {})}))
        trainer.load(path)
        return trainer

    def load(self, path: str, transfer: bool = False) -> None:
        """Resume from a checkpoint written by :meth:`save`. The replay buffer is restored when the
        checkpoint has one (``logging.save_buffer``), else it starts empty and is refilled by
        ``collection.warmup_steps``; the envs restart from reset. ``transfer``: the checkpoint is of
        another morphology of this run's character (``humanoid`` → ``humanoid@leg=0.9``): everything
        but its buffer (the other body's transitions) carries over, and the best probe is forgotten."""
        # a bad file (text, truncated, another format version, no training state): one BadFileError line
        data, ctrl = LatentController.read_checkpoint(path, training=True, map_location=self.device)  # data on the CPU
        check_compatible(path, ctrl, self.meta, self.controller.network_config, "resume from it", transfer=transfer)
        transfer = transfer and ctrl.meta.get("spec_hash") != self.meta.get("spec_hash")
        tr = data["training"]
        version = tr.get("format_version", 1)
        if not isinstance(version, int) or version > TRAIN_FORMAT_VERSION:  # written by newer code; older ones load as before
            raise BadFileError(path, f"training state of another format version: format_version {version!r} "
                                     f"(this code reads up to {TRAIN_FORMAT_VERSION})")
        self.controller.load_state_dict(data["networks"])
        self.world_model.load_state_dict(tr["world_model"])
        self.opt_wm.load_state_dict(_with_first_moments(tr["opt_world_model"]))
        self.opt_policy.load_state_dict(_with_first_moments(tr["opt_policy"]))
        for opt, lr in ((self.opt_wm, self.config["world_model"]["lr"]), (self.opt_policy, self.config["policy"]["lr"])):
            for group in opt.param_groups:  # the config's learning rates win (change them on resume)
                group["lr"] = float(lr)
        self.iteration, self.env_steps, self.elapsed_s = int(tr["iteration"]), int(tr["env_steps"]), float(tr["elapsed_s"])
        self.skipped.update({k: int(v) for k, v in tr.get("skipped", {}).items()})
        if tr.get("curriculum") is not None and self.config["curriculum"]["enabled"]:
            self.curriculum.update(tr["curriculum"])
            self._apply_curriculum()
        self.best_probe_score = float(tr.get("best_probe_score", -math.inf))
        saved_probe = probe_measure((data.get("config") or {}).get("probe", {}))
        if saved_probe != probe_measure(self.config["probe"]):
            # a score from other probe episodes is no bar: the next probe writes best.pt
            self.forget_best_probe(f"probe changed {saved_probe} -> {probe_measure(self.config['probe'])}")
        if self.value is not None:
            if tr.get("value") is None:
                raise ValueError(f"cannot resume from {path} with value.enabled: the checkpoint has no fall-risk value "
                                 f"(a value relearned from a refilled buffer threw earlier runs back; set value.enabled=false)")
            self.value.load_state_dict(tr["value"])
        if self.critic is not None and tr.get("critic") is not None:
            self.critic.load_state_dict(tr["critic"])  # else it starts fresh: it is cheap to relearn
        if self.average is not None:  # a run that had none (or turns it on now) starts it at the online weights
            self.average.load_state_dict(tr["average"]) if tr.get("average") is not None else self.average.reset()
        rng = tr["rng"]
        self.rng.bit_generator.state = rng["numpy"]
        self.collector.rng.bit_generator.state = rng["collector"]
        torch.set_rng_state(rng["torch"])
        random.setstate(rng["python"])
        if self.device.type == "cuda" and rng.get("cuda"):
            torch.cuda.set_rng_state_all(rng["cuda"])
        buf = None if transfer else tr.get("buffer")
        if transfer:
            self.forget_best_probe(f"transfer {ctrl.meta.get('character')} -> {self.meta.get('character')}")
            print(f"transfer {ctrl.meta.get('character')} -> {self.meta.get('character')}: the buffer is refilled "
                  f"by {self.config['collection']['warmup_steps']} warm-up steps")
        if buf is not None and buf["sim_state"].shape[1:] == self.buffer.sim_state.shape[1:] \
                and buf["sim_state"].shape[0] <= self.buffer.capacity:
            self.buffer.load_state_dict({k: v.numpy() if isinstance(v, torch.Tensor) else v for k, v in tr["buffer"].items()})
        self.controller.train()

    def _policy_optimizer(self) -> torch.optim.Optimizer:
        return torch.optim.RAdam(self.controller.parameters(), lr=float(self.config["policy"]["lr"]))

    def adopt_controller(self, path: str) -> None:
        """Start the policy from the controller in ``path`` (any controller file of this character,
        e.g. a run's probe-best or a shipped one): its networks and normalisers replace the run's,
        which keeps its world model, value, critic, buffer and curriculum. The policy optimiser
        starts fresh (its moments belong to the replaced networks) and the best probe is forgotten,
        so the next probe writes ``best.pt`` for the adopted controller."""
        data, ctrl = LatentController.read_checkpoint(path, map_location=self.device)
        check_compatible(path, ctrl, self.meta, self.controller.network_config, "start the policy from it")
        self.controller.load_state_dict(data["networks"])
        self.opt_policy = self._policy_optimizer()
        if self.average is not None:
            self.average.reset()
        self.forget_best_probe(f"--init-controller {path}")
        self.controller.train()

    def forget_best_probe(self, why: str) -> None:
        """Drop the best-probe bar, so the next probe writes ``best.pt`` (a changed probe measure, an
        adopted controller, a branch that keeps its own best)."""
        if self.best_probe_score > -math.inf:
            print(f"{why}: the checkpoint's best probe score {self.best_probe_score:.3f} is forgotten")
        self.best_probe_score = -math.inf

    def reseed(self, seed: int) -> None:
        """New random streams for the trainer and the collector (a grafted run's second seed; a
        resume restores the saved ones)."""
        seed_everything(seed)
        self.rng = np.random.default_rng(seed)
        self.collector.rng = np.random.default_rng([seed, 1])

    def close(self) -> None:
        self.collector.close()
        if self._probe_env is not None:
            self._probe_env.close()
