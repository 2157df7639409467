"""End-to-end training CLI on a real character with tiny sizes: checkpoint, reload, resume,
reproducibility, mismatch errors, clean stop on SIGTERM."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from latent_controller.config import ConfigError, load_config
from latent_controller.controller import LatentController
from latent_controller.train import keep_best, main

ROOT = Path(__file__).resolve().parents[1]
CFG = str(ROOT / "configs/latent/humanoid.yaml")
TINY = [
    "networks.hidden=16", "networks.latent_dim=8", "networks.gate_hidden=8", "world_model.hidden=16",
    "world_model.batch=16", "world_model.minibatches=2", "world_model.rollout=4", "policy.batch=8",
    "policy.horizon=4", "policy.minibatches=2", "policy.start_iteration=0", "collection.steps_per_iteration=48",
    "collection.warmup_steps=48", "collection.num_envs=2", "buffer.capacity=2000", "probe.episodes=1",
    "probe.seconds=1", "value.hidden=16", "value.minibatches=1", "policy.start_states.reset_pool=8",
]


def run(out, *extra):
    args = ["--config", CFG, "--out", str(out), "--no-progress"]
    for s in TINY:
        args += ["--set", s]
    return main(args + list(extra))


def test_train_checkpoint_reload_resume(tmp_path, capsys):
    out = tmp_path / "run"
    summary = run(out, "--iterations", "2")
    assert summary["iteration"] == 2 and summary["reason"] == "iterations"
    ckpt = out / "latest.pt"
    assert ckpt.exists() and (out / "controller.pt").exists() and (out / "config.yaml").exists()
    assert (out / "best-000001.pt").exists() and (out / "best_state-000001.pt").exists()  # the first probe's best
    assert any((out / "tb").iterdir())
    rows = [json.loads(line) for line in open(out / "metrics.jsonl")]
    assert [r["iteration"] for r in rows] == [1, 2]
    assert rows[-1]["policy/objective"] is not None and rows[-1]["wm/err1_vel"] is not None
    assert len(open(out / "metrics.csv").read().splitlines()) == 3

    trained = summary["controller"]
    obs = np.random.default_rng(0).normal(size=(5, trained.state_dim + trained.goal_dim)).astype(np.float32)
    for path in (ckpt, out / "controller.pt"):
        loaded = LatentController.load(path)
        assert loaded.latent_noise == trained.latent_noise > 0  # the sampled latent it was trained with
        for c in (loaded, trained):
            c.set_latent_noise(seed=1)
        np.testing.assert_array_equal(loaded.act(obs), trained.act(obs))
        np.testing.assert_array_equal(loaded.act(obs[0]), trained.act(obs[0]))

    step_before = _opt_steps(ckpt)
    assert step_before == 2 * 2  # 2 iterations x 2 minibatches
    with pytest.raises(SystemExit, match="--resume"):
        run(out, "--iterations", "3")
    summary = run(out, "--iterations", "3", "--resume", "--set", "policy.lr=0.0005")
    assert summary["iteration"] == 3 and summary["iterations"] == 1
    assert _opt_steps(ckpt) == step_before + 2
    assert torch.load(ckpt, weights_only=True)["training"]["opt_policy"]["param_groups"][0]["lr"] == 0.0005
    assert [json.loads(line)["iteration"] for line in open(out / "metrics.jsonl")] == [1, 2, 3]

    # another character's config on this run's checkpoint, other network sizes: one clear line, exit 2
    for argv, what in ((["--config", str(ROOT / "configs/latent/chimanoid.yaml"), "--out", str(out), "--resume",
                         "--no-progress", "--iterations", "4"] + [x for s in TINY for x in ("--set", s)], "character"),
                       (["--config", CFG, "--out", str(out), "--resume", "--no-progress", "--iterations", "4"]
                        + [x for s in TINY for x in ("--set", s)] + ["--set", "networks.hidden=24"], "network config")):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert what in err and "Traceback" not in err


def test_keep_best_keeps_the_last_n_bests_and_their_states(tmp_path):
    for it in (5, 40, 120, 300):
        (tmp_path / "best.pt").write_bytes(b"controller %d" % it)
        (tmp_path / "best_state.pt").write_bytes(b"state %d" % it)
        kept = keep_best(tmp_path, it, keep=2)
    assert sorted(p.name for p in kept) == ["best-000120.pt", "best-000300.pt",
                                            "best_state-000120.pt", "best_state-000300.pt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["best-000120.pt", "best-000300.pt", "best.pt",
                                                          "best_state-000120.pt", "best_state-000300.pt", "best_state.pt"]
    assert (tmp_path / "best_state-000120.pt").read_bytes() == b"state 120"
    assert keep_best(tmp_path, 400, keep=0) == [] and not (tmp_path / "best-000400.pt").exists()
    kept = keep_best(tmp_path, 500, keep=2, with_state=False)  # a run without best states: no stale copy
    assert (tmp_path / "best-000500.pt").exists() and not (tmp_path / "best_state-000500.pt").exists()
    assert all(p.name.startswith("best-") for p in kept)


def _opt_steps(path):
    st = torch.load(path, weights_only=True)["training"]["opt_policy"]["state"]
    return int(next(iter(st.values()))["step"])


def test_same_seed_same_result(tmp_path):
    a = run(tmp_path / "a", "--iterations", "2", "--seed", "7")["controller"]
    b = run(tmp_path / "b", "--iterations", "2", "--seed", "7")["controller"]
    c = run(tmp_path / "c", "--iterations", "2", "--seed", "8")["controller"]
    sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)


def test_resume_with_saved_buffer(tmp_path):
    sets = ["--set", "logging.save_buffer=true", "--set", "collection.warmup_steps=96"]
    first = run(tmp_path / "buf", "--iterations", "1", *sets)
    assert first["last"]["collect/transitions"] >= 96
    data = torch.load(tmp_path / "buf" / "latest.pt", weights_only=True)["training"]["buffer"]
    assert int(data["linked"].sum()) >= 96
    summary = run(tmp_path / "buf", "--iterations", "2", "--resume", *sets)
    # the restored buffer already holds the warm-up: only steps_per_iteration (48) are collected
    assert summary["last"]["collect/transitions"] < 96 and summary["last"]["buffer"] >= 96 + 48


def test_hours_budget_stops_cleanly(tmp_path):
    summary = run(tmp_path / "h", "--hours", "0.00001")
    assert summary["reason"] == "hours" and summary["iteration"] >= 1
    assert (tmp_path / "h" / "latest.pt").exists()


def test_logit_penalty_enters_the_policy_loss_and_is_logged(tmp_path):
    from latent_controller.config import parse_set
    from latent_controller.trainer import Trainer

    for weight in (0.0, 0.5):
        # the second run also asks a random posture in every goal: its posture effect is measured
        asked = ["env.kwargs.goal_sampling.p_random_pose=1.0", "goals.p_rest_posture=0.0"] if weight else []
        t = Trainer(load_config(CFG, parse_set(TINY + [f"policy.logit_penalty.weight={weight}"] + asked)))
        try:
            for _ in range(2):  # the second iteration trains the policy on a buffer with windows
                m = t.train_iteration()
        finally:
            t.close()
        assert 0.0 <= m["policy/saturated"] <= 1.0 and np.isfinite(m["policy/goal_effect"])
        assert m["policy/energy_goal_effect"] >= 0.0
        if weight:
            assert m["policy/posture_goal_effect"] > 0.0 and m["policy/posture_goal_angle_deg"] > 0.0
        else:  # only the rest posture asked
            assert np.isnan(m["policy/posture_goal_effect"])
        assert np.isnan(m["policy/term_logit"]) if weight == 0 else m["policy/term_logit"] >= 0.0
    with pytest.raises(ConfigError, match="policy.logit_penalty.weight"):
        load_config(CFG, {"policy.logit_penalty.weight": -0.1})
    with pytest.raises(ConfigError, match="policy.logit_penalty.margin"):
        load_config(CFG, {"policy.logit_penalty.margin": "4"})


def test_config_errors():
    with pytest.raises(ConfigError, match="policy.lrr"):
        load_config(CFG, {"policy.lrr": 1.0})
    with pytest.raises(ConfigError, match="form"):
        load_config(CFG, {"objective.terms.vel.form": "mean"})
    with pytest.raises(ConfigError, match="goals.energy_pairs must be true or false, got 'yes'"):
        load_config(CFG, {"goals.energy_pairs": "yes"})
    with pytest.raises(ConfigError, match="even policy.batch, got 63"):
        load_config(CFG, {"goals.energy_pairs": True, "policy.batch": 63})
    cfg = load_config(str(ROOT / "configs/latent/paper.yaml"))
    assert cfg["networks"]["hidden"] == 512 and cfg["policy"]["lr"] == pytest.approx(1e-5)
    for name in ("humanoid", "chimanoid", "ostrich"):
        assert load_config(str(ROOT / f"configs/latent/{name}.yaml"))["env"]["character"] == name


def test_sigterm_saves_and_exits(tmp_path):
    out = tmp_path / "sig"
    cmd = [sys.executable, "-m", "latent_controller.train", "--config", CFG, "--out", str(out), "--no-progress"]
    cmd += [x for s in TINY for x in ("--set", s)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        deadline = time.time() + 120
        log = out / "metrics.jsonl"
        while time.time() < deadline and proc.poll() is None and not (log.exists() and log.read_text().strip()):
            time.sleep(0.2)
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        text, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, text
    assert "stopped (SIGTERM)" in text
    assert torch.load(out / "latest.pt", weights_only=True)["training"]["iteration"] >= 1


def test_compact_resumable_copy_continues_the_run(tmp_path):
    from latent_controller.resumable import compact

    out = tmp_path / "run"
    run(out, "--iterations", "2")
    full = torch.load(out / "latest.pt", weights_only=True)["training"]
    small = tmp_path / "committed.pt"
    r = compact(out / "latest.pt", small, max_mb=2.0)  # tiny networks: the buffer is what gets cut
    assert r["mb"] <= 2.0 and 0 < r["buffer_slots"] <= full["buffer"]["size"]
    tr = torch.load(small, weights_only=True)["training"]
    assert tr["buffer"]["sim_state"].dtype == torch.float16
    assert next(iter(tr["opt_policy"]["state"].values()))["exp_avg_sq"].dtype == torch.bfloat16
    assert tr["curriculum"] == full["curriculum"] and tr["value"] is not None
    before = small.read_bytes()
    with pytest.raises(ValueError, match="max-mb 0.01.*nothing written"):
        compact(out / "latest.pt", small, max_mb=0.01)  # too small even without the buffer
    assert small.read_bytes() == before  # the copy already there is untouched

    with pytest.raises(SystemExit, match="not both"):
        main(["--out", str(out), "--resume", "--resume-from", str(small), "--no-progress"])
    summary = main(["--out", str(tmp_path / "cont"), "--resume-from", str(small), "--iterations", "3", "--no-progress"])
    assert summary["iteration"] == 3 and summary["iterations"] == 1
    cont = torch.load(tmp_path / "cont" / "latest.pt", weights_only=True)["training"]
    assert cont["env_steps"] > full["env_steps"] and cont["value"] is not None
    # the run went on with its own (tiny) config, read from the checkpoint
    assert (tmp_path / "cont" / "config.yaml").read_text().count("hidden: 16") >= 2

    # without the first moments (a run whose networks outgrow the limit): smaller, and it resumes
    lean = tmp_path / "lean.pt"
    r_lean = compact(out / "latest.pt", lean, max_mb=2.0, first_moments=False)
    assert r_lean["buffer_slots"] == r["buffer_slots"] and r_lean["mb"] < r["mb"]  # the same buffer, smaller
    lean_tr = torch.load(lean, weights_only=True)["training"]
    for opt in ("opt_policy", "opt_world_model"):
        states = lean_tr[opt]["state"].values()
        assert states and all("exp_avg" not in st and "exp_avg_sq" in st for st in states)
    summary = main(["--out", str(tmp_path / "cont-lean"), "--resume-from", str(lean), "--iterations", "3", "--no-progress"])
    assert summary["iteration"] == 3
    resumed = torch.load(tmp_path / "cont-lean" / "latest.pt", weights_only=True)["training"]["opt_policy"]["state"]
    assert all(st["exp_avg"].abs().sum() > 0 for st in resumed.values())  # restarted at zero, then stepped


def test_trainer_flushes_denormals_as_configured():
    from latent_controller.config import load_config
    from latent_controller.trainer import Trainer
    from tests.test_balance import TINY

    tiny = 1e-40  # a float32 denormal
    for flush in (False, True):
        t = Trainer(load_config("configs/latent/humanoid.yaml", TINY | {"flush_denormal": flush}))
        try:
            kept = float(torch.tensor([tiny], dtype=torch.float32)[0])
            assert (kept == 0.0) == flush
        finally:
            t.close()
    torch.set_flush_denormal(False)


def test_init_controller_grafts_a_policy_onto_a_run(tmp_path, capsys):
    from latent_controller.trainer import Trainer

    run(tmp_path / "a", "--iterations", "2", "--seed", "1")
    run(tmp_path / "b", "--iterations", "2", "--seed", "2")
    a = torch.load(tmp_path / "a" / "latest.pt", weights_only=True)
    b_nets = torch.load(tmp_path / "b" / "controller.pt", weights_only=True)["networks"]
    assert not all(torch.equal(a["networks"][k], b_nets[k]) for k in b_nets)

    # what the graft holds before it trains: B's policy on A's world model, value and curriculum
    from latent_controller.config import parse_set

    cfg = load_config(CFG, parse_set(TINY))
    t = Trainer(cfg)
    try:
        t.load(str(tmp_path / "a" / "latest.pt"))
        t.best_probe_score = 5.0
        t.adopt_controller(str(tmp_path / "b" / "controller.pt"))
        assert all(torch.equal(v, b_nets[k]) for k, v in t.controller.state_dict().items())
        assert all(torch.equal(v, a["training"]["world_model"][k]) for k, v in t.world_model.state_dict().items())
        assert t.iteration == 2 and t.opt_policy.state == {} and t.best_probe_score == float("-inf")
    finally:
        t.close()

    summary = main(["--out", str(tmp_path / "g"), "--resume-from", str(tmp_path / "a" / "latest.pt"),
                    "--init-controller", str(tmp_path / "b" / "controller.pt"), "--iterations", "3", "--no-progress"])
    assert summary["iteration"] == 3 and _opt_steps(tmp_path / "g" / "latest.pt") == 2  # a fresh optimiser
    # the sampling noise may change on resume (it is no part of the networks); the new one is kept
    s = main(["--out", str(tmp_path / "gs"), "--resume-from", str(tmp_path / "a" / "latest.pt"), "--set", "networks.sigma=0.05",
              "--init-controller", str(tmp_path / "b" / "controller.pt"), "--iterations", "3", "--no-progress"])
    assert s["controller"].sigma == 0.05 and LatentController.load(tmp_path / "gs" / "latest.pt").latent_noise == 0.05
    # --seed on a graft: another run (the restored random streams of A otherwise)
    other = main(["--out", str(tmp_path / "g2"), "--resume-from", str(tmp_path / "a" / "latest.pt"), "--seed", "9",
                  "--init-controller", str(tmp_path / "b" / "controller.pt"), "--iterations", "3", "--no-progress"])
    same = main(["--out", str(tmp_path / "g3"), "--resume-from", str(tmp_path / "a" / "latest.pt"),
                 "--init-controller", str(tmp_path / "b" / "controller.pt"), "--iterations", "3", "--no-progress"])
    nets = [r["controller"].state_dict() for r in (summary, same, other)]
    assert all(torch.equal(nets[0][k], nets[1][k]) for k in nets[0])
    assert not all(torch.equal(nets[0][k], nets[2][k]) for k in nets[0])

    # a continued run cannot adopt again; another character's controller or a text file: one line, exit 2
    with pytest.raises(SystemExit, match="--init-controller"):
        main(["--out", str(tmp_path / "g"), "--resume", "--init-controller", str(tmp_path / "b" / "controller.pt")])
    text = tmp_path / "notes.pt"
    text.write_text("not a controller")
    for bad, what in ((str(ROOT / "latent_controller/pretrained/chimanoid.pt"), "character"), (str(text), "notes.pt")):
        with pytest.raises(SystemExit) as e:
            main(["--out", str(tmp_path / "h"), "--resume-from", str(tmp_path / "a" / "latest.pt"),
                  "--init-controller", bad, "--iterations", "3", "--no-progress"])
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert what in err and "Traceback" not in err


def test_forget_best_keeps_a_branch_s_own_best(tmp_path, capsys):
    run(tmp_path / "a", "--iterations", "1", "--seed", "1")
    src = tmp_path / "a" / "latest.pt"
    data = torch.load(src, weights_only=False)
    data["training"]["best_probe_score"] = 1e9  # a bar no probe of the branch reaches
    torch.save(data, src)
    every = ["--set", "probe.every_minutes=1e-6", "--iterations", "2", "--no-progress"]
    main(["--out", str(tmp_path / "keep"), "--resume-from", str(src)] + every)
    assert not (tmp_path / "keep" / "best.pt").exists()  # below the resumed bar: nothing kept
    main(["--out", str(tmp_path / "own"), "--resume-from", str(src), "--forget-best"] + every)
    assert (tmp_path / "own" / "best.pt").exists() and (tmp_path / "own" / "best-000002.pt").exists()
    assert "1000000000.000 is forgotten" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="--forget-best needs --resume-from"):
        main(["--out", str(tmp_path / "keep"), "--resume", "--forget-best"])


def test_seed_branches_a_resumed_run(tmp_path):
    run(tmp_path / "a", "--iterations", "2", "--seed", "1")
    src = str(tmp_path / "a" / "latest.pt")
    again = [main(["--out", str(tmp_path / name), "--resume-from", src, "--iterations", "3", "--no-progress"]
                  + extra) for name, extra in (("r1", []), ("r2", []), ("r9", ["--seed", "9"]))]
    nets = [r["controller"].state_dict() for r in again]
    assert all(torch.equal(nets[0][k], nets[1][k]) for k in nets[0])  # without --seed: the saved streams
    assert not all(torch.equal(nets[0][k], nets[2][k]) for k in nets[0])  # --seed 9: a branch
    # a continued run keeps its own streams: --seed there is refused, not silently ignored
    with pytest.raises(SystemExit, match="--seed"):
        main(["--out", str(tmp_path / "r1"), "--resume", "--seed", "3", "--iterations", "4", "--no-progress"])


def test_a_changed_probe_measure_forgets_the_best_probe_score(tmp_path, capsys):
    from latent_controller.config import parse_set
    from latent_controller.trainer import Trainer

    run(tmp_path / "a", "--iterations", "1")
    src = str(tmp_path / "a" / "latest.pt")
    for extra, kept in (([], True), (["probe.every_minutes=1"], True), (["probe.turn_range=1.5"], False),
                        (["probe.episodes=3"], False), (["probe.stand_drift_weight=0.25"], False),
                        (["probe.walk_error_weight=2.0"], False)):
        t = Trainer(load_config(CFG, parse_set(TINY + extra)))
        try:
            t.load(src)
            t.best_probe_score = 1.25
            t.save(str(tmp_path / "scored.pt"))
        finally:
            t.close()
        cfg = load_config(CFG, parse_set(TINY + extra))
        t = Trainer(cfg)
        try:
            t.load(str(tmp_path / "scored.pt"))
            assert t.best_probe_score == 1.25  # the same measure: the bar stands
        finally:
            t.close()
        t = Trainer(load_config(CFG, parse_set(TINY)))
        try:
            t.load(str(tmp_path / "scored.pt"))
            assert (t.best_probe_score == 1.25) is kept, extra  # how often it probes is no part of the measure
        finally:
            t.close()
    assert "is forgotten" in capsys.readouterr().out


def test_weight_average_follows_the_online_controller_by_tau(tmp_path):
    from latent_controller.weight_average import WeightAverage

    run(tmp_path / "src", "--iterations", "1")
    online = LatentController.load(tmp_path / "src" / "controller.pt")
    avg = WeightAverage(online, 0.25)
    before = {k: v.clone() for k, v in avg.average.state_dict().items()}
    buffers = {k for k, _ in online.named_buffers()}
    with torch.no_grad():
        for p in online.parameters():
            p.add_(1.0)
        for b in online.buffers():
            if b.is_floating_point():
                b.add_(3.0)
    avg.update()
    after = avg.average.state_dict()
    for k, v in online.state_dict().items():
        if k in buffers:  # normalisers are copied, not averaged
            torch.testing.assert_close(after[k], v)
        else:
            torch.testing.assert_close(after[k], before[k] + 0.25)
    assert not any(p.requires_grad for p in avg.average.parameters())
    avg.reset()
    for k, v in online.state_dict().items():
        torch.testing.assert_close(avg.average.state_dict()[k], v)
    with pytest.raises(ConfigError, match="policy.average_tau"):
        WeightAverage(online, 1.5)
    for bad in (-0.1, 1.5, "x", True):
        with pytest.raises(ConfigError, match="policy.average_tau"):
            load_config(CFG, {"policy.average_tau": bad})


def test_runs_judge_ship_and_resume_the_weight_average(tmp_path):
    out = tmp_path / "avg"
    run(out, "--iterations", "2", "--set", "policy.average_tau=0.5")
    state = torch.load(out / "latest.pt", weights_only=True)
    online, avg2 = state["networks"], state["training"]["average"]["networks"]
    shipped = torch.load(out / "controller.pt", weights_only=True)["networks"]
    buffers = {k for k, _ in LatentController.load(out / "controller.pt").named_buffers()}
    weights = [k for k in online if k not in buffers]
    assert any(not torch.equal(online[k], avg2[k]) for k in weights)  # the average lags the online weights
    assert set(avg2) == set(weights)  # the saved average holds parameters only (normalisers are copied)
    for k in online:
        if k in buffers:
            torch.testing.assert_close(shipped[k], online[k])  # controller.pt: the online normalisers
        else:
            torch.testing.assert_close(shipped[k], avg2[k])  # and the averaged weights
    best = torch.load(out / "best.pt", weights_only=True)["networks"]
    assert any(not torch.equal(best[k], online[k]) for k in weights)  # a probe-best is an average too
    run(out, "--resume", "--iterations", "3", "--set", "policy.average_tau=0.5")
    state3 = torch.load(out / "latest.pt", weights_only=True)
    avg3 = state3["training"]["average"]["networks"]
    for k in weights:  # continued from the saved average, not restarted at the online weights
        torch.testing.assert_close(avg3[k], 0.5 * avg2[k] + 0.5 * state3["networks"][k])
    # off (the default): no average is kept and the files hold the online controller
    run(tmp_path / "off", "--iterations", "1")
    assert torch.load(tmp_path / "off" / "latest.pt", weights_only=True)["training"]["average"] is None


def test_controller_pt_holds_the_judged_average_at_every_save(tmp_path, monkeypatch):
    """With a weight average, ``controller.pt`` is the averaged (judged) controller and is written at
    each periodic save, not only at the end; ``latest.pt`` loads the online one."""
    from latent_controller import train as train_cli

    saved = []
    real = LatentController.save

    def spy(self, path, *a, **k):
        if Path(path).name == "controller.pt":
            saved.append(Path(path))
        return real(self, path, *a, **k)

    monkeypatch.setattr(LatentController, "save", spy)
    out = tmp_path / "avg"
    run(out, "--iterations", "3", "--save-every-minutes", "0", "--set", "policy.average_tau=0.5")
    assert len(saved) >= 4  # one per iteration (save every 0 minutes) and the final one
    judged, online = LatentController.load(out / "controller.pt"), LatentController.load(out / "latest.pt")
    obs = np.random.default_rng(0).normal(size=(3, judged.state_dim + judged.goal_dim)).astype(np.float32)
    for c in (judged, online):
        c.set_latent_noise(0.0)
    assert not np.allclose(judged.act(obs), online.act(obs))  # tau 0.5: the average lags the online weights
    assert train_cli.__doc__ and "the judged one" in train_cli.__doc__


def test_snapshots_keep_the_judged_controller_and_its_state(tmp_path):
    out = tmp_path / "run"
    run(out, "--iterations", "2", "--set", "logging.snapshot_every_minutes=1e-6")
    snaps = out / "snapshots"
    assert sorted(p.name for p in snaps.iterdir()) == ["controller-000001.pt", "controller-000002.pt",
                                                      "state-000001.pt", "state-000002.pt"]
    ctrl = torch.load(snaps / "controller-000001.pt", weights_only=True)
    assert ctrl["iteration"] == 1 and "training" not in ctrl
    assert torch.load(snaps / "state-000001.pt", weights_only=True)["training"]["iteration"] == 1
    summary = main(["--out", str(tmp_path / "branch"), "--resume-from", str(snaps / "state-000001.pt"),
                    "--iterations", "2", "--no-progress"])
    assert summary["iteration"] == 2 and summary["iterations"] == 1
    run(tmp_path / "off", "--iterations", "1")  # the default: no snapshots
    assert not (tmp_path / "off" / "snapshots").exists()


def test_a_run_with_snapshots_on_keeps_its_end_as_one(tmp_path):
    out = tmp_path / "run"
    run(out, "--iterations", "2", "--set", "logging.snapshot_every_minutes=60")  # no period passes: only the end
    assert sorted(p.name for p in (out / "snapshots").iterdir()) == ["controller-000002.pt", "state-000002.pt"]
    end = torch.load(out / "snapshots" / "controller-000002.pt", weights_only=True)
    assert end["iteration"] == 2
    judged = torch.load(out / "controller.pt", weights_only=True)
    assert end["networks"].keys() == judged["networks"].keys()
    assert all(torch.equal(end["networks"][k], judged["networks"][k]) for k in judged["networks"])
