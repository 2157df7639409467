"""The pieces that make balance learnable: start states never near a fall, segment fall flags,
the fall-risk value learned from real segments, the speed curriculum, and the in-MuJoCo probe."""

import json
import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest
import torch

import freemusco_envs  # noqa: F401
from latent_controller.buffer import ReplayBuffer
from latent_controller.collector import VectorEnvCollector
from latent_controller.config import load_config
from latent_controller import probe as probe_mod
from latent_controller.probe import probe_direction, probe_keys, run_probe
from latent_controller.trainer import Trainer
from latent_controller.value import FallRiskLearner

TINY = {
    "probe.episodes": 1, "probe.seconds": 1.0,
    "networks.hidden": 16, "networks.latent_dim": 8, "networks.gate_hidden": 8, "world_model.hidden": 16,
    "world_model.batch": 16, "world_model.minibatches": 1, "world_model.rollout": 4, "policy.batch": 8,
    "policy.horizon": 4, "policy.minibatches": 1, "policy.start_iteration": 0, "collection.steps_per_iteration": 48,
    "collection.warmup_steps": 48, "collection.num_envs": 2, "buffer.capacity": 2000, "value.hidden": 16,
    "value.batch": 32, "value.minibatches": 1, "policy.start_states.reset_pool": 8,
}


def _fill(buf: ReplayBuffer, rng: np.random.Generator, n_segments: int) -> list[tuple[int, bool]]:
    """Random segments whose states encode (segment id, t, length, fell)."""
    made = []
    for sid in range(n_segments):
        L = int(rng.integers(1, 40))
        fell = bool(rng.random() < 0.6)
        t = np.arange(L + 1)
        states = np.stack([np.full(L + 1, sid), t, np.full(L + 1, L), np.full(L + 1, fell)], 1).astype(np.float32)
        buf.add_segment(states, np.zeros((L, 1)), np.zeros(L), np.zeros((L, 1)), fell=fell)
        made.append((L, fell))
    return made


@pytest.mark.parametrize("capacity", [5000, 300])  # 300: the ring wraps and overwrites segments
def test_start_states_never_closer_to_a_terminal_than_asked(capacity):
    rng = np.random.default_rng(0)
    buf = ReplayBuffer(capacity, 4, 1, 1)
    _fill(buf, rng, 200)
    for min_steps in (1, 5, 12, 24):
        s = buf.sample_states(2000, rng, min_steps=min_steps)
        remaining = s[:, 2] - s[:, 1]  # transitions recorded after the sampled state in its segment
        assert (remaining >= min_steps).all()
    with pytest.raises(ValueError, match="40 transitions"):
        buf.sample_states(4, rng, min_steps=40)  # no segment is that long
    with pytest.raises(ValueError, match="min_steps"):
        buf.sample_states(4, rng, min_steps=0)


@pytest.mark.parametrize("capacity", [5000, 300])
def test_value_batch_knows_steps_to_the_end_and_the_fall(capacity):
    rng = np.random.default_rng(1)
    buf = ReplayBuffer(capacity, 4, 1, 1)
    _fill(buf, rng, 200)
    b = buf.sample_value_batch(3000, rng)
    s, e = b["sim_state"], b["end_state"]
    assert (e[:, 0] == s[:, 0]).all(), "end state from another segment"
    assert (e[:, 1] == e[:, 2]).all(), "end state is not the segment's last state"
    np.testing.assert_array_equal(b["k"], s[:, 2] - s[:, 1])
    np.testing.assert_array_equal(b["fell"], s[:, 3].astype(bool))
    assert b["fell"].any() and not b["fell"].all()
    # the flags survive a (float16) checkpoint round trip
    other = ReplayBuffer(capacity, 4, 1, 1)
    other.load_state_dict(buf.state_dict(np.float16))
    np.testing.assert_array_equal(other.fell, buf.fell)
    np.testing.assert_array_equal(other.segment_ends(), buf.segment_ends())


def test_collector_marks_segments_that_end_in_a_fall():
    col = VectorEnvCollector.from_id("FreeMusco/Humanoid-v0", num_envs=2, seed=0, action_noise=0.0)
    res = col.collect(lambda obs, prior: np.zeros((len(obs), 72), np.float32), 200)  # limp: it falls
    col.close()
    ended = [s for s in res.segments[:-2]]  # the last two are handed-over unfinished segments
    assert any(s.fell for s in ended)
    assert not any(s.fell for s in res.segments[-2:])


def _real_falls(seed: int, hi: float) -> tuple[ReplayBuffer, object]:
    """1200 humanoid transitions under random weak excitations (every episode falls)."""
    col = VectorEnvCollector.from_id("FreeMusco/Humanoid-v0", num_envs=4, seed=seed, action_noise=0.0)
    layout = col.get_attr("layout")
    rng = np.random.default_rng(0)
    res = col.collect(lambda obs, prior: rng.uniform(0.0, hi, (len(obs), 72)).astype(np.float32), 1200)
    col.close()
    buf = ReplayBuffer(5000, layout.sim_state_dim, 72, layout.goal_dim)
    for seg in res.segments:
        buf.add_segment(seg.states, seg.actions, seg.energy, seg.goals, fell=seg.fell)
    return buf, layout


def _plain_step(loss, opt, params, clip, stage):
    opt.zero_grad()
    loss.backward()
    opt.step()
    return 0.0


def test_fall_risk_value_learns_from_real_falls():
    buf, layout = _real_falls(seed=0, hi=0.3)
    rng = np.random.default_rng(0)
    cfg = load_config(None)["value"] | {"hidden": 64, "layers": 2, "batch": 128, "minibatches": 1}
    learner = FallRiskLearner(layout, cfg, torch.device("cpu"))
    learner.observe(torch.from_numpy(buf.sim_state[buf.window_starts(1)]))
    torch.manual_seed(0)
    for _ in range(300):
        m = learner.update(buf, rng, _plain_step)
    assert math.isfinite(m["value/loss"])
    k = buf.steps_to_end()
    fell_seg = buf.fell[buf.segment_ends()]
    near = np.flatnonzero(buf.linked & fell_seg & (k <= 3))
    far = np.flatnonzero(buf.linked & fell_seg & (k >= 25))
    assert len(near) > 20 and len(far) > 20
    with torch.no_grad():
        v_near = learner.value(learner.features(buf.sim_state[near])).mean().item()
        v_far = learner.value(learner.features(buf.sim_state[far])).mean().item()
    assert v_near > 0.6 and v_far < 0.55 and v_near - v_far > 0.25, (v_near, v_far)
    # the penalty is differentiable in the states
    s = torch.from_numpy(buf.sim_state[near[:8]]).unsqueeze(0).repeat(3, 1, 1).requires_grad_(True)
    loss, step_risk, end_risk = learner.penalty(s)
    loss.backward()
    assert s.grad is not None and s.grad.abs().sum() > 0


@pytest.fixture(scope="module")
def trainer():
    t = Trainer(load_config("configs/latent/humanoid.yaml", TINY))
    t.train_iteration()  # a filled buffer (recorded goal postures, start states)
    yield t
    t.close()


def test_policy_batches_mix_reset_states_and_feasible_buffer_states(trainer):
    B = 40
    starts = trainer.sample_start_states(B)
    assert starts.shape == (B, trainer.layout.sim_state_dim)
    n_reset = round(0.25 * B)
    resets = {r.tobytes() for r in trainer.reset_states.astype(starts.dtype)}
    assert sum(s.tobytes() in resets for s in starts) >= n_reset


def test_energy_pairs_differ_in_their_energy_goal_alone(trainer):
    from freemusco_envs.goals import ENERGY_INDEX

    import copy

    from latent_controller import state_features as sf

    goals_cfg = trainer.config["goals"]
    rng = copy.deepcopy(trainer.rng)
    # off (the default): the draws of before, start states then goals; each step draws its own noise
    start, goal, noise = trainer.policy_batch(8)
    assert noise is None
    trainer.rng = copy.deepcopy(rng)
    old = torch.from_numpy(trainer.sample_start_states(8)).float()
    old = sf.recenter(old, trainer.layout)
    torch.testing.assert_close(start, old)
    torch.testing.assert_close(goal, trainer.sample_goals(old))
    goals_cfg["energy_pairs"] = True
    try:
        start, goal, noise = trainer.policy_batch(8)
        lo, hi = (e / trainer.energy_scale for e in trainer.energy_range)
        assert torch.equal(start[:4], start[4:]) and torch.equal(noise[:, :4], noise[:, 4:])
        assert noise.shape == (int(trainer.config["policy"]["horizon"]), 8, trainer.controller.latent_dim)
        rest = [i for i in range(goal.shape[1]) if i != ENERGY_INDEX]
        assert torch.equal(goal[:4, rest], goal[4:, rest])
        torch.testing.assert_close(goal[:4, ENERGY_INDEX] + goal[4:, ENERGY_INDEX], torch.full((4,), lo + hi))
        assert (goal[:4, ENERGY_INDEX] != goal[4:, ENERGY_INDEX]).all()
        # the rollout uses the noise given: the pair's twins with the same energy goal act alike
        same = goal.clone()
        same[4:] = same[:4]
        traj, _ = trainer.policy_rollout(start, same, True, noise)
        torch.testing.assert_close(traj.action[:, :4], traj.action[:, 4:])
        with pytest.raises(ValueError, match="even policy.batch, got 7"):
            trainer.policy_batch(7)
    finally:
        goals_cfg["energy_pairs"] = False
        trainer.rng = rng  # the fixture's later tests draw as they did


def test_curriculum_widens_speed_only_while_it_stays_up(trainer):
    cur = trainer.curriculum
    cur.update(speed_max=0.5, energy_factor=0.0, falls_ema=math.nan)
    trainer.update_curriculum(30.0)  # falling every ~1 s: nothing widens
    assert cur["speed_max"] == 0.5 and cur["energy_factor"] == 0.0
    cur["falls_ema"] = 0.0
    m = trainer.update_curriculum(0.0)
    assert cur["speed_max"] == pytest.approx(0.52) and cur["energy_factor"] > 0
    assert m["curriculum/speed_max"] == pytest.approx(0.52)
    # the collection envs sample within the widened range
    sampler = trainer.collector.get_attr("goal_sampler")
    assert sampler.ranges.speed[1] == pytest.approx(0.52)
    goals = trainer.sample_goals(torch.from_numpy(trainer.reset_states[:8]).float().repeat(50, 1))
    assert goals[:, :2].norm(dim=-1).max() <= 0.52 + 1e-5


def test_probe_runs_in_mujoco_and_compares_the_world_model(trainer):
    env = gym.make("FreeMusco/Humanoid-v0", random_initial_heading=False)
    m = run_probe(env, trainer.controller, trainer.world_model, horizon=4, episodes=2, seconds=1.0)
    env.close()
    assert set(m) == set(probe_keys(4))
    for task in ("stand", "walk"):
        assert 0.0 < m[f"probe/{task}_time_up"] <= 1.0
    assert all(math.isfinite(m[f"wm/onpolicy_up_{k}"]) and m[f"wm/onpolicy_up_{k}"] >= 0 for k in (4, 8, 16)
               if not math.isnan(m[f"wm/onpolicy_up_{k}"]))
    assert math.isfinite(m["wm/onpolicy_height_4"])


def test_probe_turn_range_asks_each_walk_episode_a_faced_direction_judged_along_it(trainer, monkeypatch):
    assert probe_direction(5, 0.0) == 0.0
    dirs = [probe_direction(s, 1.5) for s in range(10_000, 10_040)]
    assert dirs == [probe_direction(s, 1.5) for s in range(10_000, 10_040)]  # drawn by the seed
    assert max(map(abs, dirs)) <= 1.5 and max(dirs) > 0.75 and min(dirs) < -0.75

    asked = []
    real = probe_mod.run_episode

    def recording(env, ctrl, goal, seed, steps, record=0, switch=None):
        ep = real(env, ctrl, goal, seed, steps, record, switch)
        asked.append((dict(goal), ep))
        return ep

    monkeypatch.setattr(probe_mod, "run_episode", recording)
    env = gym.make("FreeMusco/Humanoid-v0", random_initial_heading=False)
    m = run_probe(env, trainer.controller, trainer.world_model, horizon=4, episodes=2, seconds=1.0, turn_range=1.5)
    env.close()
    stand, walk = asked[:2], asked[2:]
    assert all(g["direction"] == 0.0 and g["speed"] == 0.0 for g, _ in stand)
    assert [g["direction"] for g, _ in walk] == [probe_direction(10_000 + i, 1.5) for i in range(2)]
    assert all(g["facing"] == g["direction"] for g, _ in walk)
    errs = [ep.along_error for _, ep in walk if not math.isnan(ep.along_error)]
    if errs:  # the walk's error is the one along the asked direction
        assert m["probe/walk_speed_error"] == pytest.approx(np.mean(errs))


@pytest.mark.parametrize("name", ["humanoid", "chimanoid", "ostrich"])
def test_rest_pose_centre_of_mass_over_the_middle_of_the_feet(name):
    env = gym.make(f"FreeMusco/{name.capitalize()}-v0", reset_noise_scale=0.0, random_initial_heading=False)
    env.reset(seed=0)
    u = env.unwrapped
    m, d = u.model, u.data
    mujoco.mj_forward(m, d)
    corners = []
    for ee in u.spec_character.end_effectors:
        if ee.kind != "foot":
            continue
        g = m.geom(ee.name).id
        R, c, size = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g], m.geom_size[g]
        corners += [c + R @ (np.array([sx, sy, sz]) * size) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    corners = np.array(corners)
    com = d.subtree_com[1, :2]
    lo, hi = corners[:, :2].min(0), corners[:, :2].max(0)
    frac = (com - lo) / (hi - lo)
    env.close()
    assert ((frac >= 0.25) & (frac <= 0.75)).all(), f"{name}: COM at {frac} of the support (x, y)"


def test_objective_critic_learns_the_cost_to_go_and_trains_end_to_end():
    from latent_controller.critic import CriticLearner

    buf, layout = _real_falls(seed=1, hi=0.4)
    rng = np.random.default_rng(0)
    cfg = load_config(None)
    weights = {k: v["weight"] for k, v in cfg["objective"]["terms"].items()}
    cc = cfg["critic"] | {"hidden": 64, "layers": 2, "batch": 128, "minibatches": 1, "tau": 0.05}
    learner = CriticLearner(layout, cc, weights, 0.95, 0.9, 10.0, torch.device("cpu"))
    i = buf.window_starts(1)
    learner.observe(torch.from_numpy(buf.sim_state[i]), torch.from_numpy(buf.goal[i]))
    torch.manual_seed(0)
    for _ in range(300):
        m = learner.update(buf, rng, weights, _plain_step)
    assert m["critic/mean"] > 0 and math.isfinite(m["critic/loss"])
    # costs grow as the character falls: states near a fall have a higher cost to go than fresh ones
    k, fell_seg = buf.steps_to_end(), buf.fell[buf.segment_ends()]
    near = np.flatnonzero(buf.linked & fell_seg & (k <= 3))
    start = np.flatnonzero(buf.linked & fell_seg & (k >= 25))
    with torch.no_grad():
        q = lambda idx: learner.q(torch.from_numpy(buf.sim_state[idx]), torch.from_numpy(buf.goal[idx])).mean().item()  # noqa: E731
        assert q(near) > q(start), (q(near), q(start))

    t = Trainer(load_config("configs/latent/humanoid.yaml", TINY | {"critic.enabled": True, "critic.hidden": 16,
                                                                     "critic.batch": 16, "critic.minibatches": 1,
                                                                     "critic.nstep": 2}))
    try:
        t.train_iteration()
        out = t.train_iteration()
    finally:
        t.close()
    assert math.isfinite(out["critic/loss"]) and math.isfinite(out["policy/term_critic_end"])


@pytest.mark.parametrize("capacity", [5000, 300])
def test_windows_upto_stop_at_the_segment_end(capacity):
    rng = np.random.default_rng(2)
    buf = ReplayBuffer(capacity, 4, 1, 1)
    _fill(buf, rng, 200)
    w = buf.sample_windows_upto(2000, 8, rng)
    s, L = w["sim_state"], w["length"]
    assert (s[:, :, 0] == s[:1, :, 0]).all(), "window crosses a segment"
    np.testing.assert_array_equal(L, np.minimum(s[0, :, 2] - s[0, :, 1], 8))
    np.testing.assert_array_equal(s[-1, :, 1], s[0, :, 1] + L)  # the last state is the window's end
    np.testing.assert_array_equal(w["fell"], (s[-1, :, 1] == s[-1, :, 2]) & s[-1, :, 3].astype(bool))
    assert w["fell"].any() and (L < 8).any() and (L == 8).any()


def test_milestones_count_an_episode_that_stays_up_as_full(monkeypatch):
    """10 s at 0.03 s is 333 control steps (9.99 s): surviving all of them is a full episode."""
    from freemusco_envs.goals import Goal
    from latent_controller import milestones
    from latent_controller.probe import Episode, run_episode

    class Upright:  # never falls; a goal switch is recorded
        unwrapped = None

        goal_ranges = {"energy": (0.0, 30.0)}

        def __init__(self):
            self.unwrapped, self.dt, self.switched = self, 0.03, []

        def reset(self, seed=None, options=None):
            self.goal = Goal(**(options or {}).get("goal", {}))
            return np.zeros(3), {"goal_vector": np.zeros(2), "sim_state": np.zeros(4)}

        def step(self, action):
            return np.zeros(3), 0.0, False, False, {"sim_state": np.zeros(4), "root_speed": 1.0,
                                                    "root_velocity": np.array([-1.0, 0.0]), "energy": 2.2}

        def set_goal(self, **goal):
            self.switched.append(goal)
            self.goal = Goal(**goal)

        def close(self):
            pass

    class Ctrl:
        character = "humanoid"

        def act(self, obs):
            return np.zeros(1)

        def check_env(self, env):
            pass

    env = Upright()
    ep = run_episode(env, Ctrl(), {"speed": 0.0}, 0, 333, switch=(100, {"speed": 1.2}))
    assert ep.full and ep.time_up == pytest.approx(9.99) and env.switched == [{"speed": 1.2}]
    assert ep.speed_error == pytest.approx(0.2)  # measured against the goal in force after the switch
    assert ep.speed == pytest.approx(1.0)
    # it moves at 1 m/s, but backwards (-x) where the goal says +x: right speed, wrong way
    back = run_episode(env, Ctrl(), {"speed": 1.0, "direction": 0.0}, 0, 333)
    assert back.speed_error == pytest.approx(0.0) and back.along_error == pytest.approx(2.0)
    assert run_episode(env, Ctrl(), {"speed": 1.0, "direction": math.pi}, 0, 333).along_error == pytest.approx(0.0)
    # 1 m/s at 2.2 W/kg: 1.0 W/kg above the 1.2 basal for 1 s per metre, over the steps after the settle
    assert back.energy_rate == pytest.approx(2.2) and back.net_cot == pytest.approx(1.0)
    assert back.distance == pytest.approx(0.03 * (333 - round(2.0 / 0.03)))

    goals = []
    cheaper_at = {"low": 1.0, "high": 2.0}  # net cost of transport by energy goal

    def fake(env, ctrl, goal, seed, steps, switch=None):
        goals.append((goal, switch))
        cot = cheaper_at["low" if goal.get("energy", 0.0) == 0.0 else "high"]
        return Episode(steps * 0.03, True, 0.1, [], None, 1.0, 0.1, 2.0, 8.0, cot)

    monkeypatch.setattr(milestones, "run_episode", fake)
    monkeypatch.setattr(milestones.gym, "make", lambda *a, **k: Upright())
    res = milestones.measure(Ctrl(), episodes=2, seconds=10.0)
    assert res["stand"]["full"] == 2 and res["M1"]
    assert res["switch"]["full"] == 2 and res["stop"]["full"] == 2 and res["M2"]
    assert milestones.m2_episodes(res) == (16, 16)  # 8 M2 tasks x 2 episodes, every one passed
    # energy: 1.3 m/s at the env's lowest and highest energy goal, the same seeds; cheaper at the lowest passes
    e = res["energy"]
    assert e["energy_goals"] == [0.0, 30.0] and e["pairs"] == 2 and e["cheaper_at_low"] == 2 and res["Energy"] is True
    assert sorted(g["energy"] for g, _ in goals if "energy" in g) == [0.0, 0.0, 30.0, 30.0]
    assert {g["speed"] for g, _ in goals if "energy" in g} == {1.3}
    cheaper_at.update(low=2.0, high=1.0)
    assert milestones.measure(Ctrl(), episodes=2, tasks=["energy"])["Energy"] is False
    cheaper_at.update(low=1.0, high=2.0)
    # another band inside the env's range (the one a run was trained on): its ends are the goals asked
    n = len(goals)
    band = milestones.measure(Ctrl(), episodes=2, tasks=["energy"], energy_goals=(10.0, 25.0))["energy"]
    assert band["energy_goals"] == [10.0, 25.0] and sorted(g["energy"] for g, _ in goals[n:]) == [10.0, 10.0, 25.0, 25.0]
    del goals[n:]
    for bad in ((25.0, 10.0), (10.0, 10.0), (-1.0, 10.0), (10.0, 31.0)):
        with pytest.raises(ValueError, match="energy goals .* within the env's range \\[0, 30\\]"):
            milestones.measure(Ctrl(), episodes=2, tasks=["energy"], energy_goals=bad)
    # cheaper on average but in only half the pairs (a coin toss) is not a pass
    monkeypatch.setattr(milestones, "run_episode", lambda env, ctrl, goal, seed, steps, switch=None: Episode(
        9.99, True, 0.1, [], None, 1.3, 0.1, 2.0, 8.0, (1.0 if seed % 2 else 5.5) if goal["energy"] else 3.0))
    half = milestones.measure(Ctrl(), episodes=10, tasks=["energy"])["energy"]
    assert half["net_cot_low_mean"] < half["net_cot_high_mean"] and half["cheaper_at_low"] == 5
    assert milestones.measure(Ctrl(), episodes=10, tasks=["energy"])["Energy"] is False
    # any direction: each episode's own direction, faced; the stop starts walking and ends standing
    dirs = res["any_1.0"]["directions"]
    assert len(set(dirs)) == 2 and all(-math.pi <= d < math.pi for d in dirs)
    assert [g["direction"] for g, _ in goals if g["direction"] != 0.0] == dirs * 3
    stop = [(g, sw) for g, sw in goals if g["speed"] == 1.2 and sw is not None]
    assert len(stop) == 2 and stop[0][1][1]["speed"] == 0.0
    # one fall in ten episodes of every task passes (>= 9/10); two fail
    for falls, passes in ((1, True), (2, False)):
        monkeypatch.setattr(milestones, "run_episode", lambda env, ctrl, goal, seed, steps, switch=None:
                            Episode(1.0, False, math.nan, [], None) if seed - 20_000 < falls
                            else Episode(9.99, True, 0.1, [], None, 1.0, 0.1))
        res = milestones.measure(Ctrl(), episodes=10)
        assert res["M1"] is passes and res["M2"] is passes
        # a fall leaves its pair out; the verdict needs >= 9/10 pairs (these episodes have no cost: none count)
        assert res["energy"]["pairs"] == 0 and res["Energy"] is False
    # a subset: the same seeds and rule for the tasks named, in TASKS order; no verdict without all of one's tasks
    goals.clear()
    monkeypatch.setattr(milestones, "run_episode", fake)
    sub = milestones.measure(Ctrl(), episodes=2, tasks=["any_1.5", "stand"])
    assert [k for k in milestones.TASKS if k in sub] == ["stand", "any_1.5"]
    assert sub["any_1.5"]["directions"] == res["any_1.5"]["directions"][:2] and len(goals) == 4
    assert sub["M1"] is True and sub["M2"] is None and sub["Energy"] is None
    with pytest.raises(ValueError, match="'walk_2.0'.*walk_1.5"):
        milestones.measure(Ctrl(), episodes=2, tasks=["walk_2.0"])
    # the ostrich's M2 asks 0.7 / 1.4 / 2.0 m/s (the walking issue's M3)
    class Ostrich(Ctrl):
        character = "ostrich"

    goals.clear()
    res = milestones.measure(Ostrich(), episodes=2)
    assert [k for k in milestones.tasks_for("ostrich") if k.startswith("walk")] == ["walk_0.7", "walk_1.4", "walk_2.0"]
    assert "walk_2.0" in res and "walk_1.5" not in res and res["M2"] is True
    assert sorted({g["speed"] for g, _ in goals}) == [0.0, 0.7, 1.2, 1.3, 1.4, 2.0]


def test_milestones_cli_measures_the_tasks_named(tmp_path, capsys):
    from latent_controller import milestones

    out = tmp_path / "m.json"
    res = milestones.main(["--character", "humanoid", "--episodes", "1", "--seconds", "1",
                           "--tasks", "walk_1.5,stand", "--json", str(out)])
    text = capsys.readouterr().out
    assert "walk_1.5" in text and "stand" in text and "any_1.5" not in text and "not measured" in text
    saved = json.loads(out.read_text())
    assert set(saved) & set(milestones.TASKS) == {"stand", "walk_1.5"} and saved["M2"] is None
    assert saved["walk_1.5"]["time_up_mean"] == res["walk_1.5"]["time_up_mean"] > 0
    with pytest.raises(SystemExit) as e:
        milestones.main(["--character", "humanoid", "--tasks", "walk_2.0"])
    assert e.value.code == 2 and "--tasks: unknown task 'walk_2.0'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        milestones.main(["--character", "humanoid", "--tasks", "energy", "--energy-goals", "20", "40"])
    assert e.value.code == 2 and "--energy-goals: energy goals 20 40" in capsys.readouterr().err


def test_probe_curriculum_widens_on_passing_probes_and_says_why(trainer):
    cfg = trainer.config["curriculum"]
    cur = trainer.curriculum
    old_rule = cfg["widen_on"]
    cfg["widen_on"] = "probe"
    try:
        cur.update(speed_max=0.5, energy_factor=0.0, falls_ema=0.0)
        trainer.update_curriculum(0.0)  # the fall rule does not widen under widen_on: probe
        assert cur["speed_max"] == 0.5
        secs = trainer.config["probe"]["seconds"]
        note = trainer.curriculum_from_probe({"probe/stand_time_up": secs, "probe/walk_time_up": 0.5 * secs})
        assert cur["speed_max"] == 0.5 and "held" in note and "walk up 0.50" in note
        note = trainer.curriculum_from_probe({"probe/stand_time_up": secs, "probe/walk_time_up": secs})
        step = cfg["probe_speed_step"]
        assert cur["speed_max"] == pytest.approx(min(trainer.speed_range[1], 0.5 + step)) and "widened" in note
        assert cur["energy_factor"] == pytest.approx(cfg["probe_energy_step"])
        assert trainer.collector.get_attr("goal_sampler").ranges.speed[1] == pytest.approx(cur["speed_max"])
    finally:
        cfg["widen_on"] = old_rule
        cur.update(speed_max=0.5, energy_factor=0.0, falls_ema=math.nan)
        trainer._apply_curriculum()


def test_critic_warms_up_at_weight_zero_then_ramps_in_and_resumes_its_count():
    from latent_controller.critic import CriticLearner

    buf, layout = _real_falls(seed=2, hi=0.4)
    cfg = load_config(None)
    weights = {k: v["weight"] for k, v in cfg["objective"]["terms"].items()}
    cc = cfg["critic"] | {"hidden": 32, "layers": 2, "batch": 32, "minibatches": 1, "weight": 2.0,
                          "warmup_iterations": 3, "ramp_iterations": 4}
    learner = CriticLearner(layout, cc, weights, 0.95, 0.9, 10.0, torch.device("cpu"))
    rng = np.random.default_rng(0)
    i = buf.window_starts(1)
    s, g = torch.from_numpy(buf.sim_state[i[:8]]), torch.from_numpy(buf.goal[i[:8]])
    learner.observe(s, g)
    seen = []
    for _ in range(9):
        seen.append(learner.update(buf, rng, weights, _plain_step)["critic/weight"])
    assert seen == pytest.approx([0, 0, 0, 0.5, 1.0, 1.5, 2.0, 2.0, 2.0])
    assert learner.terminal_cost(s, g, 12).item() != 0.0
    fresh = CriticLearner(layout, cc, weights, 0.95, 0.9, 10.0, torch.device("cpu"))
    assert fresh.terminal_cost(s, g, 12).item() == 0.0  # in its warm-up the critic does not steer the policy
    fresh.load_state_dict(learner.state_dict())
    assert fresh.fit_steps == 9 and fresh.weight_now() == 2.0


def test_the_probe_score_charges_the_stands_drift():
    from latent_controller.probe import probe_score

    up = {"probe/stand_time_up": 10.0, "probe/walk_time_up": 10.0, "probe/walk_speed_error": 0.1,
          "probe/stand_speed_error": 0.4}
    assert probe_score(up, 10.0) == pytest.approx(2.0 - 0.05)  # weight 0: the score before the drift counted
    assert probe_score(up, 10.0, 0.5) == pytest.approx(2.0 - 0.05 - 0.2)
    wandering = dict(up, **{"probe/stand_speed_error": 3.0})
    assert probe_score(wandering, 10.0, 0.5) == pytest.approx(2.0 - 0.05 - 0.5)  # capped at 1 m/s
    fell = dict(up, **{"probe/stand_speed_error": math.nan, "probe/walk_speed_error": math.nan})
    assert probe_score(fell, 10.0, 0.5) == pytest.approx(2.0 - 0.5 - 0.5)  # no error measured counts in full


def test_a_walking_stage_probe_score_ranks_a_walk_above_standing_still():
    from latent_controller.probe import probe_score

    still = {"probe/stand_time_up": 10.0, "probe/walk_time_up": 10.0, "probe/walk_speed_error": 1.0,
             "probe/stand_speed_error": 0.0}
    walks = {"probe/stand_time_up": 8.0, "probe/walk_time_up": 8.0, "probe/walk_speed_error": 0.2,
             "probe/stand_speed_error": 0.0}
    assert probe_score(still, 10.0) == pytest.approx(1.5) and probe_score(walks, 10.0) == pytest.approx(1.5)
    assert probe_score(still, 10.0, walk_error_weight=2.0) == pytest.approx(0.0)
    assert probe_score(walks, 10.0, walk_error_weight=2.0) == pytest.approx(1.2)
