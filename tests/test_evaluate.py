"""Gait measures on synthetic contact sequences and a tiny end-to-end evaluation run."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from latent_controller import gait

DT = 0.01  # 100 samples per second in the synthetic sequences


def alternating(freq=1.0, stance=0.6, seconds=4.0, dt=DT):
    """Two feet, each in stance for ``stance`` of each stride, half a stride apart (integer sample
    arithmetic, so the answers are exact). Each stride starts in swing, so every stance is a full
    stance phase after a touchdown."""
    period = int(round(1.0 / (freq * dt)))
    on = int(round(stance * period))
    i = np.arange(int(round(seconds / dt)))
    left = (i % period) >= period - on
    right = ((i + period // 2) % period) >= period - on
    return np.stack([left, right], 1)


def test_touchdowns_and_clean():
    c = np.array([0, 1, 1, 0, 1, 0, 0, 1, 1, 1], bool)
    np.testing.assert_array_equal(gait.touchdowns(c), [1, 4, 7])
    assert gait.touchdowns(np.ones(5, bool)).size == 0
    chatter = np.array([1, 1, 1, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0, 0], bool)
    np.testing.assert_array_equal(gait.clean_contact(chatter, 2).astype(int), [1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(gait.clean_contact(chatter, 1), chatter)


def test_walking_gait_hand_computed():
    c = alternating(freq=1.0, stance=0.6, seconds=4.0)
    names = ["foot_l", "foot_r"]
    for k in range(2):
        assert gait.stance_fraction(c[:, k]) == pytest.approx(0.6, abs=1e-9)
        assert gait.duty_factor(c[:, k]) == pytest.approx(0.6, abs=1e-9)
        assert gait.stride_frequency(c[:, k], DT) == pytest.approx(1.0, abs=1e-9)
    s = gait.gait_summary(c, names, DT, speed=1.3)
    assert s["duty_factor_mean"] == pytest.approx(0.6)
    assert s["stance_symmetry"] == pytest.approx(1.0)
    assert s["stride_frequency_hz"] == pytest.approx(1.0)
    assert s["stride_length_m"] == pytest.approx(1.3)
    assert s["flight_fraction"] == 0.0
    assert s["double_support_fraction"] == pytest.approx(0.2)  # 2 * (0.6 - 0.5)
    assert s["hand_weight_fraction"] == 0.0


def test_running_gait_has_flight_and_asymmetry_shows():
    run = alternating(freq=1.5, stance=0.35, seconds=4.0)
    s = gait.gait_summary(run, ["l_foot", "r_foot"], DT, speed=3.0)
    assert s["flight_fraction"] == pytest.approx(0.3, abs=0.02)  # 1 - 2 * 0.35
    assert s["stride_frequency_hz"] == pytest.approx(1.5, rel=0.02)
    assert s["stride_length_m"] == pytest.approx(2.0, rel=0.02)
    skip = alternating(freq=1.0, stance=0.7, seconds=4.0)
    skip[:, 1] = alternating(freq=1.0, stance=0.2, seconds=4.0)[:, 1]
    s = gait.gait_summary(skip, ["foot_left", "foot_right"], DT)
    assert s["stance_symmetry"] == pytest.approx(0.2 / 0.7, abs=0.02)


def test_hands_and_symmetry_helpers():
    c = alternating(seconds=2.0)
    hands = np.zeros((c.shape[0], 2), bool)
    hands[: c.shape[0] // 4, 0] = True
    names = ["foot_l", "foot_r", "hand_l", "hand_r"]
    s = gait.gait_summary(np.concatenate([c, hands], 1), names, DT)
    assert s["hand_weight_fraction"] == pytest.approx(0.25)
    assert gait.classify_effectors(names) == {"feet": [0, 1], "hands": [2, 3], "left_foot": [0], "right_foot": [1]}
    assert gait.symmetry_ratio(0.3, 0.6) == pytest.approx(0.5)
    assert gait.symmetry_ratio(0.0, 0.0) == 1.0
    assert math.isnan(gait.stride_frequency(np.ones(10, bool), DT))
    assert gait.flight_fraction(np.zeros((4, 2), bool), np.array([[1], [0], [0], [0]], bool)) == 0.75


def test_step_lengths_symmetric_walk():
    c = alternating(freq=1.0, stance=0.6, seconds=4.0)
    t = np.arange(c.shape[0]) * DT
    # feet advance 1.2 m per stride while in swing; approximated by the stance-phase positions
    pos = np.zeros((c.shape[0], 2, 2))
    for k in range(2):
        cur = 0.0
        td = set(gait.touchdowns(c[:, k]).tolist())
        for i in range(c.shape[0]):
            if i in td:
                cur = 1.0 * t[i] + 0.3  # foot placed ahead of a root moving at 1 m/s
            pos[i, k, 0] = cur
    a, b = gait.step_lengths(c[:, 0], c[:, 1], pos[:, 0], pos[:, 1], direction=(1.0, 0.0))
    assert a.size and b.size
    assert gait.symmetry_ratio(float(a[1:].mean()), float(b[1:].mean())) == pytest.approx(1.0, abs=0.05)


def test_evaluate_end_to_end_constant_policy(tmp_path):
    pytest.importorskip("matplotlib")
    from latent_controller.evaluation import EvalConfig, evaluate, make_env

    env = make_env("humanoid")
    nm = env.unwrapped.n_muscles
    sd = env.unwrapped.state_dim
    action = np.full(nm, 0.05, np.float32)
    cfg = EvalConfig(
        speeds=(1.0,), settle_s=0.06, track_s=0.3, track_window_s=0.15, facing_walk_s=0.15,
        facing_window_s=0.09, turn_angles_deg=(90.0,), turn_timeout_s=0.15, turn_hold_s=0.06,
        robust_episodes=2, robust_episode_s=0.3, robust_switch_s=(0.09, 0.15), gait_speeds=(1.3,),
        gait_s=0.3, gait_window_s=0.15, posture_speeds=(0.0,), posture_s=0.3, posture_window_s=0.15,
        posture_episodes=1, latent_n=2, latent_hold_s=0.15, throughput_steps=20,
    )
    calls = []

    def decode(state, z):
        assert state.shape == (sd,) and z.shape == (8,) and abs(np.linalg.norm(z) - 1) < 1e-5
        calls.append(1)
        return action

    m = evaluate("humanoid", lambda obs: action, tmp_path, config=cfg, env=env, decode=decode, state_dim=sd,
                 latent_dim=8, checkpoint="constant", progress=False)
    env.close()
    data = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("character", "checkpoint", "speed_tracking", "direction", "robustness", "energy_gait",
                "posture", "latent_space", "throughput", "targets"):
        assert key in data
    assert data["character"] == "humanoid" and m["checkpoint"] == "constant"
    assert len(data["speed_tracking"]["per_speed"]) == 1
    assert data["robustness"]["episodes"] == 2
    assert len(data["energy_gait"]["conditions"]) == 2
    assert all(c["metabolic_rate_wkg"] > 0 for c in data["energy_gait"]["conditions"])
    assert all(c["root_tilt_deg"] >= 0 for c in data["energy_gait"]["conditions"])
    assert [c["condition"] for c in data["posture"]["summary"]] == ["crouch", "right_leg_bent", "bent_elbows"]
    assert (tmp_path / "posture.png").stat().st_size > 0
    assert data["latent_space"]["n"] == 2 and calls
    assert data["throughput"]["steps_per_s"] > 0
    for t in data["targets"].values():
        assert set(t) == {"value", "target", "pass"}
    assert "throughput" in data["targets"] and "speed_error" in data["targets"]
    assert (tmp_path / "speed_tracking.png").stat().st_size > 0
    assert (tmp_path / "gait_v1.3_low.png").is_file()
    assert (tmp_path / "metrics.md").read_text().startswith("# Evaluation: humanoid")


def test_evaluation_with_a_sampled_latent_repeats_with_its_seed():
    """The shipped controllers run a sampled latent from an unseeded generator: each episode
    reseeds it, so the same seed gives the same rows whatever ran before."""
    from latent_controller import load_controller
    from latent_controller.evaluation import EvalConfig, make_env
    from latent_controller.evaluation.measures import measure_speed_tracking

    ctrl, _ = load_controller("humanoid", None)
    assert ctrl.latent_noise > 0
    cfg = EvalConfig(speeds=(1.0,), settle_s=0.3, track_s=0.6, track_window_s=0.3)
    env = make_env("humanoid")
    try:
        first = measure_speed_tracking(env, ctrl.act, (1.0,), cfg, seed=3)
        ctrl.act(env.reset(seed=9)[0])  # draws from the generator between the two
        again = measure_speed_tracking(env, ctrl.act, (1.0,), cfg, seed=3)
    finally:
        env.close()
    assert first["per_speed"] == again["per_speed"]


def test_turn_time_and_cli_help(capsys):
    from latent_controller.evaluate import main  # the CLI shim
    from latent_controller.evaluation.measures import _turn_time

    dt = 0.03
    facing = np.minimum(np.arange(100) * dt * math.radians(90), math.radians(90))  # 90 deg/s, then holds
    t = _turn_time(facing, math.radians(90), dt, tol_deg=15, hold_s=0.3)
    assert t == pytest.approx((75 / 90) + dt, abs=dt)  # enters the 15 deg band at 75 deg
    assert math.isnan(_turn_time(np.zeros(50), math.pi, dt, 15, 0.3))
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    help_text = capsys.readouterr().out
    assert "--character" in help_text and "--max-goal-turn" in help_text


def test_cli_max_goal_turn_is_run_and_recorded(tmp_path, capsys):
    """``--max-goal-turn`` runs the controller with that bound and metrics.json records it; a bad
    value is a usage error naming the flag, before anything is written."""
    import json

    from latent_controller.evaluate import main

    out = tmp_path / "eval"
    assert main(["--character", "humanoid", "--out", str(out), "--quick", "--sections", "direction",
                 "--no-progress", "--max-goal-turn", "0.7"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["max_goal_turn"] == 0.7 and "goal-turn bound: 0.7 rad" in (out / "metrics.md").read_text()
    assert main(["--character", "humanoid", "--out", str(tmp_path / "own"), "--quick", "--sections", "direction",
                 "--no-progress"]) == 0
    from latent_controller import load_pretrained

    own = json.loads((tmp_path / "own" / "metrics.json").read_text())["max_goal_turn"]
    assert own == load_pretrained("humanoid").max_goal_turn  # default: the shipped bound
    with pytest.raises(SystemExit) as e:
        main(["--character", "humanoid", "--out", str(tmp_path / "bad"), "--max-goal-turn", "-1"])
    assert e.value.code == 2 and "--max-goal-turn" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_step_lengths_empty_window():
    """A window with no samples (the character fell before it) gives no steps, not an error."""
    from latent_controller import gait

    a, b = gait.step_lengths(np.zeros(0, bool), np.zeros(0, bool), np.zeros((0, 3)), np.zeros((0, 3)))
    assert a.size == 0 and b.size == 0


def test_shipped_posture_conditions_fit_their_characters():
    """Every condition in configs/evaluation/postures.yaml names real pose joints within range."""
    from latent_controller.evaluation import make_env
    from latent_controller.evaluation.config import posture_conditions

    for character in ("humanoid", "chimanoid", "ostrich"):
        conds = posture_conditions(character)
        assert len(conds) >= 3
        u = make_env(character).unwrapped
        for targets in conds.values():
            goal = u.goal_ranges_obj.make({"pose": targets}, u.rest_pose)
            assert not np.allclose(goal.pose, u.rest_pose)


def test_trained_posture_conditions_lie_inside_the_training_spread():
    """configs/evaluation/postures_trained.yaml asks what humanoid_scratch.yaml's goal noise can ask:
    every targeted joint within 1.5 noise std of the rest pose, unlike postures.yaml's bent elbows."""
    from latent_controller.config import load_config
    from latent_controller.evaluation import make_env
    from latent_controller.evaluation.config import posture_conditions

    root = Path(__file__).resolve().parents[1]
    gs = load_config(root / "configs/latent/humanoid_scratch.yaml")["env"]["kwargs"]["goal_sampling"]
    u = make_env("humanoid").unwrapped
    names = list(u.goal_ranges_obj.pose_joints)
    rest = dict(zip(names, u.rest_pose))
    conds = posture_conditions("humanoid", root / "configs/evaluation/postures_trained.yaml")
    assert len(conds) >= 3
    for targets in conds.values():
        for joint, angle in targets.items():
            assert any(k in joint for k in gs["pose_noise_joints"]), joint
            assert abs(angle - rest[joint]) <= 1.5 * gs["pose_noise"], (joint, angle)
    far = posture_conditions("humanoid")["bent_elbows"]
    assert max(abs(a - rest[j]) for j, a in far.items()) > 3 * gs["pose_noise"]


def test_evaluate_asks_the_postures_of_the_given_file(tmp_path):
    pytest.importorskip("matplotlib")
    from latent_controller.evaluation import EvalConfig, evaluate, make_env

    f = tmp_path / "postures.yaml"
    f.write_text("humanoid:\n  left_elbow: {elbow_l: 0.8}\n")
    env = make_env("humanoid")
    action = np.full(env.unwrapped.n_muscles, 0.05, np.float32)
    cfg = EvalConfig(settle_s=0.06, posture_speeds=(0.0,), posture_s=0.3, posture_window_s=0.15, posture_episodes=1)
    m = evaluate("humanoid", lambda obs: action, tmp_path / "out", config=cfg, env=env, sections=["posture"],
                 progress=False, postures_file=f)
    env.close()
    assert [c["condition"] for c in m["posture"]["summary"]] == ["left_elbow"]
    assert m["posture"]["conditions"] == {"left_elbow": {"elbow_l": 0.8}}


def test_posture_conditions_bad_file(tmp_path):
    from freemusco_envs.config import ConfigError
    from latent_controller.evaluation.config import posture_conditions

    f = tmp_path / "p.yaml"
    f.write_text("humanoid:\n  crouch: {knee_r: bent}\n")
    with pytest.raises(ConfigError, match="humanoid.crouch"):
        posture_conditions("humanoid", f)
    f.write_text("humanoid:\n  crouch: 0.5\n")
    with pytest.raises(ConfigError, match="humanoid.crouch"):
        posture_conditions("humanoid", f)
    assert posture_conditions("ostrich", f) == {}


def test_posture_response_follows_what_the_policy_does():
    """A policy that flexes the elbows only while bent elbows are asked: the measure sees the
    elbows respond (response > 0.3, error below the rest-goal episode's) and a crouch ignored."""
    from latent_controller.evaluation import EvalConfig, make_env
    from latent_controller.evaluation.measures import measure_posture

    env = make_env("humanoid")
    u = env.unwrapped
    names = [u.model.actuator(i).name for i in range(u.model.nu)]
    flex = np.array([n.startswith(("biceps", "brachialis")) for n in names])
    elbow = list(u.goal_ranges["pose"]).index("elbow_r")

    def policy(obs):
        a = np.full(u.model.nu, 0.05, np.float32)
        if u.goal.pose[elbow] > 1.0:
            a[flex] = 1.0
        return a

    cfg = EvalConfig(settle_s=0.1, posture_speeds=(0.0,), posture_s=0.6, posture_window_s=0.2, posture_episodes=1)
    conds = {"bent_elbows": {"elbow_r": 1.57, "elbow_l": 1.57}, "crouch": {"knee_r": 0.9, "knee_l": 0.9}}
    res = measure_posture(env, policy, cfg, conds)
    by = {c["condition"]: c for c in res["summary"]}
    assert by["bent_elbows"]["falls"] == 0 and by["bent_elbows"]["response"]["mean"] > 0.3
    assert by["bent_elbows"]["error_asked_rad"]["mean"] < by["bent_elbows"]["error_rest_goal_rad"]["mean"]
    assert abs(by["crouch"]["response"]["mean"]) < 0.05
    with pytest.raises(ValueError, match="posture condition 'bad'.*elbow_x"):
        measure_posture(env, policy, cfg, {"bad": {"elbow_x": 1.0}})
    env.close()


def test_robustness_names_the_goal_a_fall_was_asked():
    from types import SimpleNamespace

    from latent_controller.evaluation.measures import _last_goal
    from latent_controller.evaluation.runner import Trace

    tr = Trace(dt=0.03, names=[])
    tr.velocity = [(0.0, 0.0)] * 10
    tr.facing = [0.0] * 5 + [math.pi / 2] * 5
    schedule = {0: {"speed": 1.0, "direction": 0.5, "energy": 5.0},
                6: {"speed": 2.5, "direction": -math.pi / 2, "energy": 12.0}}
    r = SimpleNamespace(yaw0=0.2)
    g = _last_goal(r, tr, schedule)
    assert g["speed"] == 2.5 and g["energy"] == 12.0
    assert g["turn_deg"] == pytest.approx(180.0)  # asked the way back from where it faced at the switch
    assert g["after_switch_s"] == pytest.approx(4 * 0.03)
    tr.velocity, tr.facing = tr.velocity[:3], tr.facing[:3]  # fell before the second goal: the first, from yaw0
    g = _last_goal(r, tr, schedule)
    assert g["speed"] == 1.0 and g["turn_deg"] == pytest.approx(math.degrees(0.3))
    assert g["after_switch_s"] == pytest.approx(3 * 0.03)


def test_root_sway_hand_computed():
    from latent_controller.evaluation.measures import root_sway

    tilt = np.radians([10.0, 20.0, 10.0, 20.0])
    s = root_sway(np.cos(tilt), np.array([0.9, 1.0, 0.9, 1.0]))
    assert s["root_tilt_deg"] == pytest.approx(15.0) and s["root_tilt_std_deg"] == pytest.approx(5.0)
    assert s["root_bob_m"] == pytest.approx(0.05)
    assert math.isnan(root_sway(np.zeros(0), np.zeros(0))["root_bob_m"])


def test_report_tables_what_each_fall_was_asked():
    from latent_controller.evaluation.report import markdown_report

    goal = {"speed": 2.5, "energy": 0.0, "turn_deg": 180.0, "after_switch_s": 0.12}
    rb = {"falls": 1, "episodes": 2, "episode_s": 20.0, "switch_s": [3.0, 5.0], "fall_rate": 0.5,
          "per_episode": [{"fell": False, "last_goal": {**goal, "speed": 1.0}}, {"fell": True, "last_goal": goal}]}
    text = markdown_report({"character": "humanoid", "checkpoint": "x", "seed": 0, "quick": False, "targets": {},
                            "robustness": rb})
    assert "| 1 | 2.5 | 180 | 0.12 |" in text and "| 0 | 1 |" not in text
