"""Ray collector: same transitions as the local collector, weights broadcast, env attributes on
every (restarted) actor, actors killed or crashing mid-collection, overlap lag, the training CLI."""

import functools
import json
import os
import threading
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

ray = pytest.importorskip("ray")

from latent_controller.buffer import ReplayBuffer  # noqa: E402
from latent_controller.collector import VectorEnvCollector  # noqa: E402
from latent_controller.ray_collector import ControllerPolicy, RayCollector  # noqa: E402

pytestmark = pytest.mark.ray
TIMEOUT_S = 60.0  # a hung worker is replaced after this long, so no test waits forever


@pytest.fixture(scope="module", autouse=True)
def ray_session():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


class WalkEnv(gym.Env):
    """sim_state = (episode, t, x): x starts at U(-0.5, 0.5) from the env's seed and moves by
    (mean action - 0.5); 'falls' when |x| > 1; the goal changes at t = 3. ``delay`` slows each
    step; with ``crash_marker`` set, the first env (of any process) to step creates that file
    and kills its process, as a segfault would."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.action_space = gym.spaces.Box(0, 1, (2,), np.float32)
        self.ep, self.t, self.x = -1, 0, 0.0
        self.delay = 0.0
        self.crash_marker: str | None = None

    def _out(self, info):
        sim = np.array([self.ep, self.t, self.x])
        info.update(sim_state=sim, goal_vector=np.array([1.0 + (self.t >= 3), 0, 1, 0, 0]))
        return sim.astype(np.float32), info

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.ep, self.t = self.ep + 1, 0
        self.x = float(self.np_random.uniform(-0.5, 0.5))
        return self._out({})

    def step(self, action):
        if self.crash_marker is not None:
            try:
                os.close(os.open(self.crash_marker, os.O_CREAT | os.O_EXCL))
                os._exit(1)
            except FileExistsError:
                pass
        time.sleep(self.delay)
        self.t += 1
        self.x += float(np.mean(action)) - 0.5
        fallen = abs(self.x) > 1.0
        obs, info = self._out({"energy": float(np.sum(action)), "fallen": fallen, "unstable": False,
                               "root_speed": abs(self.x)})
        return obs, 0.0, fallen, False, info


def make_env():
    return gym.wrappers.TimeLimit(WalkEnv(), max_episode_steps=8)


class ScaledPolicy:
    """Deterministic, state- and mode-dependent policy whose weights are one number."""

    def __init__(self) -> None:
        self.scale = None

    def load(self, payload):
        self.scale = float(payload)

    def __call__(self, obs, use_prior):
        a = 0.5 + self.scale * np.tanh(obs[:, 2:3]) - 0.1 * use_prior[:, None]
        return np.repeat(a, 2, axis=1).astype(np.float32)


def envs(n=3, **kw):
    return functools.partial(VectorEnvCollector, [make_env] * n, **{"action_noise": 0.05, "prior_prob": 0.4, **kw})


def ray_collector(factory, workers, weights_fn, seed, **kw):
    return RayCollector(factory, workers, weights_fn, policy_cls=kw.pop("policy_cls", ScaledPolicy), seed=seed,
                        timeout_s=TIMEOUT_S, **kw)


def assert_valid(res, n_min):
    """Each segment is one episode of consecutive steps; counts add up."""
    assert res.n_transitions >= n_min and sum(len(s) for s in res.segments) == res.n_transitions
    for seg in res.segments:
        assert (seg.states[:, 0] == seg.states[0, 0]).all(), "segment spans two episodes"
        assert (np.diff(seg.states[:, 1]) == 1).all(), "segment skips or repeats a step"
        np.testing.assert_allclose(np.diff(seg.states[:, 2]), seg.actions.mean(1) - 0.5, atol=1e-6)
        assert np.isfinite(seg.states).all() and np.isfinite(seg.actions).all()


def assert_same_segments(a, b):
    assert len(a.segments) == len(b.segments)
    for x, y in zip(a.segments, b.segments):
        for field in ("states", "actions", "energy", "goals"):
            np.testing.assert_array_equal(getattr(x, field), getattr(y, field), err_msg=field)
        assert x.fell == y.fell


def test_one_worker_yields_the_local_collectors_transitions():
    local = envs(seed=7)()
    other_seed = envs(seed=8)()
    policy = ScaledPolicy()
    col = ray_collector(envs(), 1, lambda: 0.4, seed=7)
    try:
        for _ in range(3):  # segments handed over between calls continue the same way
            policy.load(0.4)
            mine, theirs = local.collect(policy, 50), col.collect(None, 50)
            assert_same_segments(mine, theirs)
            assert_valid(theirs, 50)
            assert {k: v for k, v in theirs.stats.items() if k not in ("policy_lag", "worker_restarts")} \
                == pytest.approx(mine.stats, nan_ok=True)
            assert theirs.stats["policy_lag"] == 0 and theirs.stats["worker_restarts"] == 0
        # the comparison can fail: another seed gives other transitions
        with pytest.raises(AssertionError):
            assert_same_segments(other_seed.collect(policy, 50), local.collect(policy, 50))
    finally:
        col.close()
        local.close()
        other_seed.close()


def test_controller_weights_are_broadcast_and_explored_on_the_worker():
    """The real path: a LatentController's checkpoint on the worker, explore with its own torch
    RNG, on the humanoid; new weights reach the worker at the next collect."""
    import torch

    import freemusco_envs  # noqa: F401
    from latent_controller.controller import LatentController

    env = gym.make("FreeMusco/Humanoid-v0")
    ctrl = LatentController.from_env(env, {"hidden": 16, "latent_dim": 8, "gate_hidden": 8})
    env.close()
    factory = functools.partial(VectorEnvCollector.from_id, "FreeMusco/Humanoid-v0", num_envs=2, action_noise=0.02)
    col = ray_collector(factory, 1, ctrl.checkpoint, seed=3, policy_cls=ControllerPolicy)
    local = factory(seed=3)
    try:
        torch.manual_seed(3)  # as the worker does at start-up, before its policy is built
        policy = ControllerPolicy()
        outs = []
        for _ in range(2):
            policy.load(ctrl.checkpoint())
            mine, theirs = local.collect(policy, 30), col.collect(None, 30)
            assert_same_segments(mine, theirs)
            outs.append(np.concatenate([s.actions for s in theirs.segments]))
            with torch.no_grad():  # the "update": the next collect must run these weights
                ctrl.decoder.out.bias.add_(0.3)
        assert outs[1].mean() > outs[0].mean() + 0.05
    finally:
        col.close()
        local.close()


def test_env_attributes_reach_every_worker_and_restarted_ones():
    col = ray_collector(envs(2), 2, lambda: 0.1, seed=1)
    try:
        assert col.get_attr("delay") == 0.0  # read from worker 0
        col.set_env_attr("delay", 0.001)
        assert col.get_attr("delay") == 0.001
        col.collect(None, 20)
        assert [ray.get(a.get_attr.remote("delay")) for a in col.actors] == [0.001, 0.001]
        ray.kill(col.actors[1])  # dies between collects: noticed, restarted, attrs applied
        assert_valid(col.collect(None, 20), 20)
        assert col.restarts == 1
        assert [ray.get(a.get_attr.remote("delay")) for a in col.actors] == [0.001, 0.001]
    finally:
        col.close()


def test_actor_killed_mid_collection_is_restarted_and_its_partial_segment_dropped():
    col = ray_collector(envs(3), 2, lambda: 0.2, seed=2)
    try:
        col.collect(None, 12)  # workers started, envs built
        col.set_env_attr("delay", 0.02)  # each worker: ~50 steps x 3 envs x 20 ms = 3 s
        victim = col.actors[0]
        pid = ray.get(victim.pid.remote())
        killer = threading.Timer(1.0, ray.kill, args=(victim,))
        killer.start()
        t0 = time.monotonic()
        res = col.collect(None, 300)
        killer.join()
        assert time.monotonic() - t0 > 1.0, "collect ended before the kill: nothing was tested"
        assert res.stats["worker_restarts"] == 1
        assert_valid(res, 300)
        buf = ReplayBuffer(5000, 3, 2, 5)
        for seg in res.segments:
            buf.add_segment(seg.states, seg.actions, seg.energy, seg.goals, fell=seg.fell)
        assert len(buf) == res.n_transitions
        w = buf.sample_windows(500, 2, np.random.default_rng(0))["sim_state"]  # (3, B, S): one episode each
        assert (w[0, :, 0] == w[-1, :, 0]).all() and (w[-1, :, 1] - w[0, :, 1] == 2).all()
        assert ray.get(col.actors[0].pid.remote()) != pid
        assert ray.get(col.actors[0].get_attr.remote("delay")) == 0.02  # the new actor has the attrs
        col.set_env_attr("delay", 0.0)
        assert_valid(col.collect(None, 30), 30)  # and keeps working
    finally:
        col.close()


def test_worker_process_crash_mid_collection(tmp_path):
    col = ray_collector(envs(2), 2, lambda: 0.2, seed=4)
    try:
        col.collect(None, 8)
        marker = tmp_path / "crashed"
        col.set_env_attr("crash_marker", str(marker))  # one env of one worker exits at its next step
        res = col.collect(None, 40)
        assert marker.exists() and res.stats["worker_restarts"] == 1
        assert_valid(res, 40)
    finally:
        col.close()


class VersionPolicy:
    """Weights = the learner's version number v; actions 0.5 + v / 100 show which weights ran."""

    def load(self, payload):
        self.a = 0.5 + payload / 100

    def __call__(self, obs, use_prior):
        return np.full((len(obs), 2), self.a, np.float32)


def test_overlap_collects_with_the_previous_weights_and_logs_the_lag():
    versions = iter(range(1, 100))
    col = ray_collector(envs(2, action_noise=0.0), 1, lambda: next(versions), seed=5, policy_cls=VersionPolicy,
                        overlap=True, prefetch_steps=20)

    def actions(res):
        return set(np.round(np.concatenate([s.actions for s in res.segments]).astype(float).ravel(), 6).tolist())

    try:
        first = col.collect(None, 20)  # nothing prefetched yet: collected now, lag 0
        assert first.stats["policy_lag"] == 0
        assert actions(first) == {0.51}
        t0 = time.monotonic()
        col.set_env_attr("delay", 0.0)  # queued behind the running prefetch: does not block
        assert time.monotonic() - t0 < 0.5
        second = col.collect(None, 20)  # the batch launched by the first call, with version 1
        assert second.stats["policy_lag"] == 1
        assert actions(second) == {0.51}
        third = col.collect(None, 60)  # more than was prefetched: 20 with version 2, the rest now
        assert actions(third) == {0.52, 0.53} and 0 < third.stats["policy_lag"] < 1
        assert_valid(third, 60)
    finally:
        col.close()


def test_train_cli_with_the_ray_collector(tmp_path):
    from tests.test_latent_train import run as run_tiny

    out = tmp_path / "run"
    summary = run_tiny(out, "--iterations", "2", "--collector", "ray", "--num-workers", "1",
                       "--set", "collection.overlap=true")
    assert summary["iteration"] == 2
    rows = [json.loads(line) for line in open(out / "metrics.jsonl")]
    assert [r["collect/policy_lag"] for r in rows] == [0.0, 1.0]
    assert [r["collect/worker_restarts"] for r in rows] == [0.0, 0.0]
    assert all(r["collect/transitions"] >= 48 for r in rows)
    assert Path(out / "latest.pt").exists()
    assert ray.is_initialized()  # the fixture's Ray: the collector did not shut it down
    summary = run_tiny(out, "--iterations", "3", "--resume", "--collector", "ray", "--num-workers", "1")
    assert summary["iteration"] == 3
    last = json.loads(open(out / "metrics.jsonl").read().splitlines()[-1])
    assert last["collect/policy_lag"] == 0.0  # a fresh collector has nothing prefetched
