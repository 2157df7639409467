"""Collector: Gymnasium 1.x NEXT_STEP autoreset handling, episode stats, exploration."""

import gymnasium as gym
import numpy as np
import pytest

from latent_controller.collector import VectorEnvCollector


class CountEnv(gym.Env):
    """sim_state = (episode id, t, env seed); terminates ('falls') at t = 3 + episode % 3."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.action_space = gym.spaces.Box(0, 1, (2,), np.float32)
        self.ep = -1
        self.t = 0

    def _sim(self):
        return np.array([self.ep, self.t, 0.0])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.ep += 1
        self.t = 0
        return self._sim().astype(np.float32), {"sim_state": self._sim(), "goal_vector": np.array([1.0, 0, 1, 0, 0])}

    def step(self, action):
        self.t += 1
        fallen = self.t >= 3 + self.ep % 3
        info = {"sim_state": self._sim(), "goal_vector": np.array([1.0, 0, 1, 0, 0]), "energy": float(self.t),
                "fallen": fallen, "unstable": False, "root_speed": 0.5}
        return self._sim().astype(np.float32), 0.0, fallen, False, info


def make_env():
    return gym.wrappers.TimeLimit(CountEnv(), max_episode_steps=4)


@pytest.mark.parametrize("workers", [1, 2])
def test_autoreset_steps_are_not_transitions(workers):
    col = VectorEnvCollector([make_env] * (2 if workers > 1 else 3), num_workers=workers, action_noise=0.0)
    seen = []
    for _ in range(3):
        res = col.collect(lambda obs, prior: np.full((len(obs), 2), 0.5, np.float32), 40)
        assert res.n_transitions >= 40 and sum(len(s) for s in res.segments) == res.n_transitions
        for seg in res.segments:
            ep = seg.states[:, 0]
            assert (ep == ep[0]).all(), "segment spans two episodes (reset obs stored as a transition)"
            assert (np.diff(seg.states[:, 1]) == 1).all()
            assert (seg.energy == seg.states[1:, 1]).all()
            seen.append(seg)
        st = res.stats
        assert st["episodes"] > 0 and 0 <= st["fall_rate"] <= 1
        assert st["speed_error"] == pytest.approx(0.5)
        assert 3 <= st["episode_length"] <= 4
    col.close()
    # the first segment of each env starts at its reset state; episodes ep%3==2 (5 steps) are truncated at 4
    assert any(s.states[0, 1] == 0 for s in seen)
    assert max(s.states[-1, 1] for s in seen) == 4


def test_exploration_noise_and_prior_choice():
    col = VectorEnvCollector([make_env] * 4, action_noise=0.05, prior_prob=0.4, seed=3)
    fractions = []

    def policy(obs, use_prior):
        fractions.append(use_prior.mean())
        return np.full((len(obs), 2), 0.5, np.float32)

    res = col.collect(policy, 400)
    acts = np.concatenate([s.actions for s in res.segments])
    assert 0.03 < acts.std() < 0.07 and (acts >= 0).all() and (acts <= 1).all()
    assert 0.25 < np.mean(fractions) < 0.55
    col.close()


def test_merge_results_reweights_rates_and_means():
    from latent_controller.collector import CollectResult, merge_results

    a = CollectResult(["a1", "a2"], 10, {"transitions": 10.0, "episodes": 2.0, "fall_rate": 0.5, "episode_length": 4.0,
                                        "speed_error": 1.0, "energy": 2.0, "unstable": 1.0})
    b = CollectResult(["b1"], 30, {"transitions": 30.0, "episodes": 0.0, "fall_rate": float("nan"),  # no episode ended
                                   "episode_length": float("nan"), "speed_error": 2.0, "energy": 4.0, "unstable": 0.0})
    m = merge_results([a, b])
    assert m.segments == ["a1", "a2", "b1"] and m.n_transitions == 40
    assert m.stats == pytest.approx({"transitions": 40.0, "episodes": 2.0, "fall_rate": 0.5, "falls_per_1k_steps": 25.0,
                                     "episode_length": 4.0, "speed_error": 1.75, "energy": 3.5, "unstable": 1.0})
    assert np.isnan(merge_results([b]).stats["fall_rate"])
