"""The cost-of-transport posture search: CMA-ES on known functions, the search space, the scoring
rule and the command line end to end on the shipped humanoid (tiny budget, real MuJoCo)."""

import json

import numpy as np
import pytest

from latent_controller.evaluation.cmaes import CMAES
from latent_controller.evaluation.cot_search import PENALTY, score, search_space
from latent_controller.evaluation.runner import make_env


def test_cmaes_finds_the_minimum_of_an_ill_conditioned_quadratic():
    target = np.array([0.3, -0.2, 0.7, 0.1])
    scale = np.array([1.0, 10.0, 100.0, 3.0])
    f = lambda x: float(np.sum(scale * (x - target) ** 2))  # noqa: E731
    es = CMAES(np.zeros(4), 0.5, seed=0)
    for _ in range(120):
        xs = es.ask()
        es.tell(xs, [f(x) for x in xs])
    assert es.best_f < 1e-6 and np.allclose(es.best_x, target, atol=2e-3)
    same = CMAES(np.zeros(4), 0.5, seed=0)
    np.testing.assert_array_equal(same.ask(), CMAES(np.zeros(4), 0.5, seed=0).ask())  # seeded


def test_cmaes_rejects_bad_input_and_stays_usable():
    for args, what in (((np.zeros(0), 0.3), "mean0"), ((np.zeros(2), 0.0), "sigma0"), ((np.zeros(2), float("nan")), "sigma0")):
        with pytest.raises(ValueError, match=what):
            CMAES(*args)
    with pytest.raises(ValueError, match="popsize"):
        CMAES(np.zeros(2), 0.3, popsize=1)
    es = CMAES(np.zeros(2), 0.3, seed=1)
    xs = es.ask()
    with pytest.raises(ValueError, match="NaN"):
        es.tell(xs, [np.nan] * len(xs))
    with pytest.raises(ValueError, match="points"):
        es.tell(xs[:-1], [0.0] * (len(xs) - 1))
    es.tell(xs, [float(np.sum(x ** 2)) for x in xs])  # the rejected calls changed nothing
    assert es.generation == 1


def test_search_space_of_the_characters():
    env = make_env("humanoid")
    u = env.unwrapped
    space = search_space(u)
    assert space.names == ("hip_flex", "knee", "ankle", "energy")
    assert space.groups[1] == ("knee_r", "knee_l")
    ranges = u.goal_ranges["pose"]
    for g, lo, hi, r in zip(space.groups, space.low, space.high, space.rest):
        assert ranges[g[0]][0] <= lo < r <= hi <= ranges[g[0]][1] + 1e-9 and hi - lo <= 1.0 + 1e-9
    assert (space.low[-1], space.high[-1], space.rest[-1]) == (0.0, 30.0, 0.0)
    goal = space.goal(space.values(np.full(4, 2.0)))  # out of the box: clipped to the upper bounds
    assert goal["pose"]["knee_l"] == goal["pose"]["knee_r"] == pytest.approx(space.high[1]) and goal["energy"] == 30.0
    u.set_goal(speed=1.0, **goal)  # a goal the env accepts
    np.testing.assert_allclose(space.values(space.to_unit(space.rest)), space.rest)
    with pytest.raises(ValueError, match="'elbw'.*known: .*elbow_r"):
        search_space(u, ["elbw"])
    with pytest.raises(ValueError, match="span"):
        search_space(u, span=-1)
    with pytest.raises(ValueError, match="'knee_r' sets knee_r a second time"):
        search_space(u, ["knee", "knee_r"])
    with pytest.raises(ValueError, match="list of joint names"):
        search_space(u, "knee")
    from types import SimpleNamespace

    odd = SimpleNamespace(goal_ranges={"pose": {"knee_r": (0.5, 1.0)}, "energy": (0.0, 30.0)}, rest_pose=[0.0])
    with pytest.raises(ValueError, match=r"'knee': the searched bound \[0.500, 0.200\] rad is empty"):
        search_space(odd, ["knee"], span=0.2)  # a rest pose outside the goal range by more than the span
    assert search_space(u, ["knee_r"], energy=False).goal(np.array([0.5]))["energy"] == 0.0
    assert search_space(u, ["elbow"], energy=False).names == ("elbow",)
    env.close()
    ostrich = make_env("ostrich")
    assert search_space(ostrich.unwrapped).names == ("hip_flex", "knee", "intertarsal", "energy")
    ostrich.close()


def test_score_ranks_falls_and_speed_misses_behind_every_valid_walk():
    ok = [{"fell": False, "speed": 1.3, "net_cot": 14.0}, {"fell": False, "speed": 1.25, "net_cot": 16.0}]
    s_ok = score(ok, 1.3, 0.2)
    assert s_ok["valid"] and s_ok["value"] == pytest.approx(15.0) and s_ok["speed"] == pytest.approx(1.275)
    slow = [{"fell": False, "speed": 0.9, "net_cot": 9.0}] * 2
    slower = [{"fell": False, "speed": 0.5, "net_cot": 8.0}] * 2
    fell = [ok[0], {"fell": True, "speed": 0.2, "net_cot": float("nan")}]
    both = [{"fell": True, "speed": 0.1, "net_cot": float("nan")}] * 2
    s = {k: score(v, 1.3, 0.2) for k, v in (("slow", slow), ("slower", slower), ("fell", fell), ("both", both))}
    assert not any(x["valid"] for x in s.values()) and s["fell"]["falls"] == 1 and s["both"]["falls"] == 2
    assert s_ok["value"] < PENALTY < s["slow"]["value"] < s["slower"]["value"] < s["fell"]["value"] < s["both"]["value"]
    assert np.isnan(s["both"]["speed"]) and np.isfinite(s["both"]["value"])  # CMA-ES gets a finite value


def test_search_finds_a_known_optimum_and_pulls_back_from_the_bounds(monkeypatch):
    """``search`` with the walk replaced by a known function of the goal: CMA-ES finds its minimum,
    also one that lies on the energy goal's lower bound, where the rest pose starts."""
    from latent_controller.evaluation import cot_search

    env = make_env("humanoid")
    space = search_space(env.unwrapped)
    target = space.low + np.array([0.7, 0.3, 0.6, 0.0]) * (space.high - space.low)  # energy at its floor
    seen = []

    def fake_walk(r, seed, speed, goal, settle_s, walk_s, window_s):
        seen.append(seed)
        x = np.array([goal["pose"]["hip_flex_r"], goal["pose"]["knee_r"], goal["pose"]["ankle_r"], goal["energy"]])
        cost = 10.0 + float(np.sum(((x - target) / (space.high - space.low)) ** 2)) * 10
        return {"seed": seed, "fell": False, "speed": speed, "net_cot": cost, "rate_wkg": 15.0}

    monkeypatch.setattr(cot_search, "walk_episode", fake_walk)
    res = cot_search.search(env, lambda obs: None, 1.3, space, generations=40, popsize=8, episodes=2,
                            check_episodes=3, seed=0)
    assert res["best"]["value"] < 10.01 and np.allclose(res["best"]["values"], target, atol=0.05 * (space.high - space.low))
    assert all(lo <= v <= hi for v, lo, hi in zip(res["best"]["values"], space.low, space.high))
    assert set(res["search_seeds"]) == {0, 1} and not set(res["held_out_seeds"]) & set(res["search_seeds"])
    assert set(seen) == set(res["search_seeds"]) | set(res["held_out_seeds"]) and len(res["history"]) == 40
    assert res["held_out"]["best"]["value"] < res["held_out"]["rest"]["value"]
    for bad, what in (({"window_s": 8.0}, "window_s"), ({"episodes": 0}, "episodes"), ({"sigma0": -1.0}, "sigma0")):
        with pytest.raises(ValueError, match=what):
            cot_search.search(env, lambda obs: None, 1.3, space, **bad)
    env.close()


def test_cli_end_to_end_on_the_shipped_humanoid(tmp_path, capsys):
    from latent_controller import posture_search

    out = tmp_path / "cot"
    res = posture_search.main(["--character", "humanoid", "--generations", "1", "--popsize", "2", "--episodes", "1",
                               "--check-episodes", "1", "--walk-seconds", "2", "--out", str(out), "--no-progress"])
    text = capsys.readouterr().out
    assert "rest pose, held-out seeds" in text and "best, held-out seeds" in text
    data = json.loads((out / "cot_search.json").read_text())
    s = data["searches"][0]
    assert data["controller"] == "pretrained:humanoid" and s["speed"] == 1.3 and len(s["history"]) == 1
    assert len(s["history"][0]["candidates"]) == 2 and s["held_out_seeds"][0] != s["search_seeds"][0]
    rest = s["held_out"]["rest"]["episodes"][0]
    assert rest["speed"] > 0.5 and np.isfinite(rest["net_cot"])  # the shipped humanoid walks it
    assert (out / "cot_search.png").stat().st_size > 5000 and res[0]["best"]["values"] == s["best"]["values"]
    json.loads((out / "cot_search.json").read_text(), parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert all(lo <= v <= hi for v, lo, hi in zip(s["best"]["values"], s["low"], s["high"]))


@pytest.mark.parametrize("argv, what", [
    (["--character", "humanoid", "--speeds", "9"], "--speeds"),
    (["--character", "humanoid", "--joints", "wing"], "'wing'"),
    (["--character", "humanoid", "--generations", "0"], "--generations"),
    (["--character", "humanoid", "--popsize", "1"], "--popsize"),
    (["--character", "humanoid", "--sigma", "nan"], "--sigma"),
])
def test_cli_bad_arguments_are_usage_errors(argv, what, tmp_path, capsys):
    from latent_controller import posture_search

    with pytest.raises(SystemExit) as e:
        posture_search.main(argv + ["--out", str(tmp_path / "x"), "--no-progress"])
    assert e.value.code == 2 and what in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_cli_bad_checkpoint_file_is_one_line(tmp_path, capsys):
    from latent_controller import posture_search

    bad = tmp_path / "notes.pt"
    bad.write_text("not a checkpoint")
    with pytest.raises(SystemExit) as e:
        posture_search.main(["--checkpoint", str(bad), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert e.value.code == 2 and str(bad) in err and "Traceback" not in err and bad.read_text() == "not a checkpoint"
