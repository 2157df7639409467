"""Every entry point that reads a user's file (controller, checkpoint, resumable copy, policy zip,
VecNormalize pickle) answers a wrong one with one line naming the file and what it is not; the
command lines exit with status 2 and no traceback; the file is left as it was."""

import hashlib
import subprocess
import sys
import zipfile
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
import torch

from freemusco_envs.observation import StateLayout
from latent_controller import LatentController
from latent_controller.file_checks import BadFileError, MissingFileError, check_file, cli_main, read_torch_file

ROOT = Path(__file__).resolve().parents[1]
SMALL = {"hidden": 16, "latent_dim": 8, "gate_hidden": 8}
SHIPPED_POLICY = ROOT / "tasks" / "pretrained" / "FreeMusco-ChimanoidNavigate-v0.zip"
# what each bad file is, as the message says it
PROBLEM = {"text": "a text file", "truncated": "truncated", "zip": "zip archive", "empty": "empty",
           "version": "another format version", "character": "character", "checkpoint": "a torch file"}


class TinyEnv(gym.Env):
    """Just enough of a locomotion env for a controller to check itself against (no MuJoCo)."""

    def __init__(self, name: str = "humanoid", nb: int = 4, nm: int = 6) -> None:
        self.layout = StateLayout(n_bodies=nb, n_muscles=nm)
        self.state_dim, self.goal_dim = self.layout.state_dim, self.layout.goal_dim
        self.character_name = name
        self.spec_character = SimpleNamespace(content_hash="abc123")
        self.dt, self.energy_scale, self.target_height = 0.03, 10.0, 0.8
        self.action_space = gym.spaces.Box(0, 1, (nm,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.state_dim + self.goal_dim,), np.float32)


@pytest.fixture(scope="module")
def real(tmp_path_factory):
    """A real (tiny, untrained) controller checkpoint, a training checkpoint beside it and their controller."""
    d = tmp_path_factory.mktemp("real")
    torch.manual_seed(0)
    ctrl = LatentController.from_env(TinyEnv(), SMALL)
    ctrl.save(d / "controller.pt")
    ctrl.save(d / "latest.pt", extra={"training": {"format_version": 2, "iteration": 1}})
    return SimpleNamespace(ctrl=ctrl, controller=d / "controller.pt", training=d / "latest.pt")


def make_bad(real, folder: Path, kind: str, name: str = "bad.pt") -> Path:
    """A bad file of ``kind`` in ``folder``: text, truncated (half of a real checkpoint), zip (not a
    checkpoint nor a policy), empty, version (format_version 99), character (a chimanoid's file)."""
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / name
    if kind == "text":
        p.write_text("these are my notes, not a checkpoint\n" * 20)
    elif kind == "truncated":
        data = real.training.read_bytes()
        p.write_bytes(data[: len(data) // 2])
    elif kind == "zip":
        with zipfile.ZipFile(p, "w") as z:
            z.writestr("readme.txt", "holiday photos")
    elif kind == "empty":
        p.write_bytes(b"")
    elif kind == "version":
        ck = torch.load(real.training, weights_only=True)
        ck["format_version"] = 99
        torch.save(ck, p)
    elif kind == "character":
        torch.manual_seed(0)
        LatentController.from_env(TinyEnv("chimanoid"), SMALL).save(p, extra={"training": {"format_version": 2}})
    else:
        raise ValueError(kind)
    return p


def digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def assert_names(message: str, path: Path, kind: str) -> None:
    assert "\n" not in message and "Traceback" not in message
    assert str(path) in message, message
    assert PROBLEM[kind] in message, message


def expect_bad(fn, path: Path, kind: str, *args, **kwargs) -> BadFileError:
    before = digest(path)
    with pytest.raises(BadFileError) as e:
        fn(*args, **kwargs)
    assert_names(str(e.value), path, kind)
    assert digest(path) == before  # the file is left untouched
    return e.value


def expect_exit(capsys, main, path: Path, kind: str, argv: list[str]) -> str:
    """Run a CLI's ``main(argv)``: status 2, one ``error:`` line on stderr naming the file, no traceback."""
    before = digest(path)
    with pytest.raises(SystemExit) as e:
        main(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, err
    assert_names(lines[0], path, kind)
    assert digest(path) == before
    return lines[0]


# ---------------------------------------------------------------------------------- the reader itself
def test_file_checks_missing_folder_empty_and_cli_main(tmp_path, capsys):
    with pytest.raises(MissingFileError) as e:
        check_file(tmp_path / "nope.pt", "controller checkpoint")
    assert isinstance(e.value, FileNotFoundError) and str(tmp_path / "nope.pt") in str(e.value)
    with pytest.raises(BadFileError, match="folder"):
        read_torch_file(tmp_path)
    (tmp_path / "e.pt").write_bytes(b"")
    with pytest.raises(BadFileError, match="empty"):
        read_torch_file(tmp_path / "e.pt")

    @cli_main
    def main(argv):
        raise BadFileError(argv[0], "a text file, not a controller checkpoint")

    with pytest.raises(SystemExit) as e:
        main(["x.pt"])
    assert e.value.code == 2
    assert capsys.readouterr().err == "error: x.pt: a text file, not a controller checkpoint\n"


def test_truncated_anywhere_is_truncated(real, tmp_path):
    data = real.controller.read_bytes()
    for n in (2, 4, 100, len(data) // 2, len(data) - 23, len(data) - 10, len(data) - 1):
        p = tmp_path / f"cut{n}.pt"
        p.write_bytes(data[:n])
        expect_bad(LatentController.load, p, "truncated", p)


# ---------------------------------------------------------------------------------- library entry points
@pytest.mark.parametrize("kind", ["text", "truncated", "zip", "empty", "version"])
def test_controller_load(real, tmp_path, kind):
    p = make_bad(real, tmp_path, kind)
    expect_bad(LatentController.load, p, kind, p)


def test_controller_load_other_character_and_shapes(real, tmp_path):
    p = make_bad(real, tmp_path, "character")
    err = expect_bad(LatentController.load, p, "character", p, env=TinyEnv())
    assert "'chimanoid'" in str(err) and "'humanoid'" in str(err)
    # a plain torch file, a pickle, an SB3 zip: named as what they are
    torch.save({"weights": torch.zeros(2)}, tmp_path / "state_dict.pt")
    with pytest.raises(BadFileError, match="not a FreeMusco latent controller checkpoint"):
        LatentController.load(tmp_path / "state_dict.pt")
    if SHIPPED_POLICY.is_file():
        with pytest.raises(BadFileError, match="Stable-Baselines3 model zip, not a controller checkpoint"):
            LatentController.load(SHIPPED_POLICY)
    # a controller object built in code keeps the plain ValueError of check_env
    with pytest.raises(ValueError, match="character 'humanoid'.*'chimanoid'") as e:
        real.ctrl.check_env(TinyEnv("chimanoid"))
    assert not isinstance(e.value, BadFileError)


@pytest.mark.parametrize("kind", ["text", "truncated"])
def test_load_pretrained(real, tmp_path, monkeypatch, kind):
    import latent_controller

    p = make_bad(real, tmp_path, kind, name="humanoid.pt")
    monkeypatch.setattr(latent_controller, "PRETRAINED_DIR", tmp_path)
    expect_bad(latent_controller.load_pretrained, p, kind, "humanoid")


@pytest.mark.parametrize("kind", ["text", "truncated", "character"])
def test_latent_action_wrapper_path(real, tmp_path, kind):
    from latent_controller.wrappers import LatentActionWrapper

    p = make_bad(real, tmp_path, kind)
    expect_bad(LatentActionWrapper, p, kind, TinyEnv(), p)
    LatentActionWrapper(TinyEnv(), real.controller)  # a good file still works


@pytest.mark.parametrize("kind", ["text", "truncated", "version"])
def test_export(real, tmp_path, capsys, kind):
    from latent_controller import export

    run = tmp_path / "run"
    p = make_bad(real, run, kind, name="latest.pt")
    dst = tmp_path / "shipped.pt"
    expect_bad(export.export, p, kind, run, dst)
    expect_exit(capsys, export.main, p, kind, [str(run), str(dst)])
    assert not dst.exists()
    with pytest.raises(BadFileError, match="not a run folder"):
        export.export(real.training, dst)


@pytest.mark.parametrize("kind", ["text", "truncated", "version"])
def test_resumable(real, tmp_path, capsys, kind):
    from latent_controller import resumable

    p = make_bad(real, tmp_path, kind)
    dst = tmp_path / "copy.pt"
    expect_bad(resumable.compact, p, kind, p, dst)
    expect_exit(capsys, resumable.main, p, kind, [str(p), str(dst)])
    before = digest(real.controller)
    with pytest.raises(BadFileError, match="without training state"):
        resumable.compact(real.controller, dst)
    assert digest(real.controller) == before and not dst.exists()


@pytest.mark.parametrize("kind", ["text", "truncated", "version", "character"])
def test_trainer_load(real, tmp_path, kind):
    from latent_controller.trainer import Trainer

    p = make_bad(real, tmp_path, kind)
    # the checks run before the trainer's own state is touched: a stand-in trainer is enough
    me = SimpleNamespace(device=torch.device("cpu"), meta=real.ctrl.meta, controller=real.ctrl)
    expect_bad(Trainer.load, p, kind, me, str(p))
    ck = torch.load(real.training, weights_only=True)
    ck["training"]["format_version"] = 99  # training state written by newer code
    torch.save(ck, tmp_path / "newer.pt")
    with pytest.raises(BadFileError, match="training state of another format version"):
        Trainer.load(me, str(tmp_path / "newer.pt"))


# ---------------------------------------------------------------------------------- command lines
@pytest.mark.parametrize("kind", ["text", "truncated"])
def test_train_resume_from(real, tmp_path, capsys, kind):
    from latent_controller.train import main

    p = make_bad(real, tmp_path, kind)
    out = tmp_path / "out"
    expect_exit(capsys, main, p, kind, ["--out", str(out), "--resume-from", str(p), "--no-progress"])
    assert not out.exists()  # nothing written for a bad file
    with pytest.raises(SystemExit) as e:  # a shipped controller is no run to resume
        main(["--out", str(out), "--resume-from", str(real.controller), "--no-progress"])
    assert e.value.code == 2 and "without training state" in capsys.readouterr().err and not out.exists()


def test_train_resume(real, tmp_path, capsys):
    from latent_controller.train import main

    out = tmp_path / "out"
    p = make_bad(real, out, "truncated", name="latest.pt")
    expect_exit(capsys, main, p, "truncated", ["--out", str(out), "--resume", "--no-progress"])
    assert sorted(x.name for x in out.iterdir()) == ["latest.pt"]


@pytest.mark.parametrize("kind", ["text", "truncated", "version"])
def test_evaluate_checkpoint(real, tmp_path, capsys, kind):
    from latent_controller.evaluate import main

    p = make_bad(real, tmp_path, kind)
    expect_exit(capsys, main, p, kind, ["--character", "humanoid", "--checkpoint", str(p), "--out", str(tmp_path / "e")])
    assert not (tmp_path / "e").exists()


def test_evaluate_checkpoint_of_another_character(real, tmp_path, capsys):
    from latent_controller.evaluation.cli import main

    p = make_bad(real, tmp_path, "character")  # a chimanoid controller evaluated as the humanoid
    expect_exit(capsys, main, p, "character", ["--character", "humanoid", "--checkpoint", str(p),
                                               "--out", str(tmp_path / "e")])


@pytest.mark.parametrize("kind", ["text", "truncated"])
def test_milestones_checkpoint(real, tmp_path, capsys, kind):
    from latent_controller.milestones import main

    p = make_bad(real, tmp_path, kind)
    expect_exit(capsys, main, p, kind, ["--checkpoint", str(p), "--episodes", "1"])


@pytest.mark.parametrize("kind", ["text", "truncated"])
def test_snapshot_sweep_checkpoint(real, tmp_path, capsys, kind):
    from latent_controller.snapshot_sweep import main

    p = make_bad(real, tmp_path / "run" / "snapshots", kind, name="controller-000010.pt")
    expect_exit(capsys, main, p, kind, [str(tmp_path / "run"), "--episodes", "1"])
    assert not (p.parent / "controller-000010-ms.json").exists()


@pytest.mark.parametrize("kind", ["text", "truncated"])
def test_sample_checkpoint(real, tmp_path, capsys, kind):
    from latent_controller.sample import main

    p = make_bad(real, tmp_path, kind)
    video = tmp_path / "v.mp4"
    expect_exit(capsys, main, p, kind, ["--character", "chimanoid", "--video", str(video), "--checkpoint", str(p)])
    assert not video.exists()


@pytest.mark.parametrize("kind", ["text", "truncated", "character"])
def test_trace_checkpoint(real, tmp_path, capsys, kind):
    from latent_controller.trace import main

    p = make_bad(real, tmp_path, kind)  # "character": a chimanoid controller traced as the humanoid
    expect_exit(capsys, main, p, kind, ["--character", "humanoid", "--checkpoint", str(p), "--seconds", "0.1",
                                        "--out", str(tmp_path / "t")])
    assert not (tmp_path / "t").exists()


# ---------------------------------------------------------------------------------- policies and tasks
@pytest.fixture
def policy_truncated(tmp_path):
    if not SHIPPED_POLICY.is_file():
        pytest.skip("no shipped policy")
    data = SHIPPED_POLICY.read_bytes()
    p = tmp_path / "policy.zip"
    p.write_bytes(data[: len(data) // 2])
    return p


@pytest.mark.parametrize("kind", ["text", "truncated", "zip", "checkpoint"])
def test_load_policy_files(real, tmp_path, policy_truncated, kind):
    from tasks.policies import load_policy_files

    if kind == "truncated":
        p = policy_truncated
    elif kind == "checkpoint":  # a controller checkpoint handed over as a policy
        p = tmp_path / "ctrl.zip"
        p.write_bytes(real.controller.read_bytes())
    else:
        p = make_bad(real, tmp_path, kind, name="model.zip")
    err = expect_bad(load_policy_files, p, kind, p)
    assert "Stable-Baselines3 PPO model zip" in str(err) and "not a" in str(err)


@pytest.mark.parametrize("kind", ["text", "truncated", "pickle"])
def test_vecnormalize_beside_policy(real, tmp_path, kind):
    import pickle

    from tasks.policies import load_policy_files

    if not SHIPPED_POLICY.is_file():
        pytest.skip("no shipped policy")
    model = tmp_path / "model.zip"
    model.write_bytes(SHIPPED_POLICY.read_bytes())
    vn = tmp_path / "vecnormalize.pkl"
    if kind == "text":
        vn.write_text("mean 0 std 1\n")
    elif kind == "truncated":
        data = (SHIPPED_POLICY.with_name(SHIPPED_POLICY.stem + "_vecnormalize.pkl")).read_bytes()
        vn.write_bytes(data[: len(data) // 2])
    else:
        vn.write_bytes(pickle.dumps({"mean": [0.0]}))
    before = digest(vn)
    with pytest.raises(BadFileError) as e:
        load_policy_files(model)
    msg = str(e.value)
    assert str(vn) in msg and "not a" in msg and "VecNormalize pickle" in msg and "\n" not in msg
    assert {"text": "a text file", "truncated": "truncated", "pickle": "a pickle of a dict"}[kind] in msg
    assert digest(vn) == before


def test_policy_of_another_character_names_its_file():
    from tasks.policies import check_policy_spaces

    box = gym.spaces.Box(-1, 1, (3,), np.float32)
    policy = SimpleNamespace(observation_space=box, action_space=box, source="runs/humanoid/model.zip")
    env = SimpleNamespace(observation_space=gym.spaces.Box(-1, 1, (5,), np.float32), action_space=box)
    with pytest.raises(BadFileError, match="runs/humanoid/model.zip: policy observation_space"):
        check_policy_spaces(policy, env)


@pytest.mark.parametrize("task", ["navigate", "ribbon"])
@pytest.mark.parametrize("kind", ["text", "truncated", "zip"])
def test_tasks_cli_eval_only_policy(real, tmp_path, capsys, policy_truncated, task, kind):
    import importlib

    mod = importlib.import_module(f"tasks.{task}")
    p = policy_truncated if kind == "truncated" else make_bad(real, tmp_path, kind, name="model.zip")
    out = tmp_path / "out"
    expect_exit(capsys, mod.main, p, kind, ["--eval-only", "--policy", str(p), "--out", str(out)])
    assert not out.exists()


def test_tasks_cli_checkpoint(real, tmp_path, capsys):
    from tasks import navigate

    p = make_bad(real, tmp_path, "truncated")
    expect_exit(capsys, navigate.main, p, "truncated", ["--checkpoint", str(p), "--out", str(tmp_path / "out"),
                                                        "--timesteps", "8"])
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------- as a user runs them
@pytest.mark.parametrize("argv", [
    ["latent_controller.evaluate", "--character", "humanoid", "--out", "{out}", "--checkpoint", "{bad}"],
    ["latent_controller.train", "--out", "{out}", "--resume-from", "{bad}"],
    ["tasks.navigate", "--eval-only", "--policy", "{bad}", "--out", "{out}"],
])
def test_python_m_exits_2_without_traceback(real, tmp_path, argv):
    bad = make_bad(real, tmp_path, "text")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m"] + [a.format(out=out, bad=bad) for a in argv]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1] == f"error: {bad}: a text file, not a " + (
        "Stable-Baselines3 PPO model zip" if argv[0] == "tasks.navigate" else
        "training checkpoint" if argv[0] == "latent_controller.train" else "controller checkpoint")
    assert not out.exists()


@pytest.mark.parametrize("kind", ["text", "truncated", "version"])
def test_posture_model_check_checkpoint(real, tmp_path, capsys, kind):
    from latent_controller.posture_model_check import main

    p = make_bad(real, tmp_path, kind)
    expect_exit(capsys, main, p, kind, ["--checkpoint", str(p), "--episodes", "1"])
