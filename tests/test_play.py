"""The live playground (``python -m latent_controller.play``): the key -> goal state machine, key
scripts and their errors, the headless script mode end to end, and a real viewer window under Xvfb."""

from __future__ import annotations

import math
import os
import select
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from latent_controller.playground.keys import KEY_NAMES, KeyConfig, PlayState, glfw_key_name, press
from latent_controller.playground.script import KeyScriptError, ScriptPlayer, parse_key_script

ROOT = Path(__file__).resolve().parents[1]
CFG = KeyConfig(speed_max=2.0, energy_range=(0.0, 5.0))


def run_keys(keys: str, state: PlayState | None = None) -> PlayState:
    state = state or PlayState()
    for k in keys.split():
        state, _ = press(state, k, CFG)
    return state


# ---------------------------------------------------------------- keys -> goal (pure)
def test_speed_keys_set_levels_and_the_same_key_again_stands():
    assert PlayState().goal(CFG) == {"speed": 0.0, "direction": 0.0, "energy": 0.0}
    assert run_keys("Q").goal(CFG)["speed"] == CFG.speeds["low"]
    assert run_keys("Z").goal(CFG)["speed"] == CFG.speeds["medium"]
    assert run_keys("E").goal(CFG)["speed"] == 2.0  # high (2.5) cut to the env's top speed
    assert run_keys("Q Z").goal(CFG)["speed"] == CFG.speeds["medium"]
    assert run_keys("Z Z").goal(CFG)["speed"] == 0.0


def test_arrows_turn_the_direction_and_wrap():
    assert run_keys("LEFT").direction == pytest.approx(math.pi / 4)
    assert run_keys("RIGHT RIGHT").direction == pytest.approx(-math.pi / 2)
    assert run_keys("LEFT " * 4).direction == pytest.approx(-math.pi)  # +180 deg wraps to -180
    assert run_keys("LEFT " * 8).direction == pytest.approx(0.0, abs=1e-12)


def test_energy_keys_step_within_the_range():
    assert run_keys("O").energy == 0.0
    assert run_keys("L L").energy == 4.0
    assert run_keys("L L L L").energy == 5.0
    assert run_keys("L L L O").energy == 3.0


def test_posture_latent_pause_muscles_and_reset():
    s = run_keys("N")
    assert s.posture == 1
    assert run_keys("N B").posture == 0
    assert run_keys("N B N").posture == 2  # every N asks for a new recorded posture
    assert run_keys("V").prior and not run_keys("V V").prior
    assert run_keys("SPACE").paused and not run_keys("SPACE SPACE").paused
    assert run_keys("U").muscles and not run_keys("u u").muscles  # names are case-insensitive
    before = run_keys("Z L")
    after, reset = press(before, "R", CFG)
    assert reset and after == before  # R resets the character, not the goal
    assert not press(before, "Z", CFG)[1]
    with pytest.raises(ValueError, match="unknown key 'X'"):
        press(before, "X", CFG)


def test_glfw_codes_map_to_key_names():
    assert [glfw_key_name(c) for c in (82, 32, 263, 262, 81, 85)] == ["R", "SPACE", "LEFT", "RIGHT", "Q", "U"]
    assert glfw_key_name(65) is None and glfw_key_name(265) is None  # A, UP: not playground keys
    assert {glfw_key_name(ord(k)) for k in KEY_NAMES if len(k) == 1} == {k for k in KEY_NAMES if len(k) == 1}


def test_status_line_wraps_at_its_separators():
    from latent_controller.playground.window import wrap_status

    assert wrap_status("goal a  |  now b  |  falls 0", 16) == "goal a  |  now b\nfalls 0"
    assert wrap_status("goal a  |  now b", 100) == "goal a  |  now b"


# ---------------------------------------------------------------- key scripts
def test_key_script_parses_sorts_and_plays_once():
    events = parse_key_script("- {t: 1.0, key: z}\n- {t: 0, key: SPACE}\n- {t: 1.0, key: LEFT}\n")
    assert [(e.t, e.key, e.line) for e in events] == [(0.0, "SPACE", 2), (1.0, "Z", 1), (1.0, "LEFT", 3)]
    player = ScriptPlayer(events)
    assert [e.key for e in player.due(0.5)] == ["SPACE"]
    assert [e.key for e in player.due(1.0)] == ["Z", "LEFT"]
    assert player.due(9.0) == [] and player.remaining == 0
    assert parse_key_script("") == []
    assert len(parse_key_script((ROOT / "configs/play/demo_keys.yaml").read_text())) > 5


@pytest.mark.parametrize("text, line, reason", [
    ("- {t: 0.5, key: Q}\n- {t: 1.0, key: X}\n", 2, "unknown key 'X'"),
    ("# comment\n- {t: 0.5, key: Q}\n- {t: -1, key: Z}\n", 3, "t must be >= 0"),
    ("- {t: soon, key: Q}\n", 1, "t must be a number"),
    ("- {t: true, key: Q}\n", 1, "t must be a number"),
    ("- {t: 1, key: Q, extra: 1}\n", 1, "each entry must be {t: seconds, key: NAME}"),
    ("- Q\n", 1, "each entry must be"),
    ("t: 1\nkey: Q\n", 1, "a key script is a YAML list"),
    ("- {t: 1, key: Q}\n- {t: 2, key: [Z\n", 3, "not valid YAML"),
])
def test_bad_key_script_names_the_line(text, line, reason):
    with pytest.raises(KeyScriptError) as err:
        parse_key_script(text, "keys.yaml")
    assert str(err.value).startswith(f"keys.yaml:{line}: ") and reason in str(err.value), str(err.value)


def test_cli_bad_files_are_one_line_and_exit_2(tmp_path, capsys):
    from latent_controller.play import main

    bad = tmp_path / "keys.yaml"
    bad.write_text("- {t: 0.5, key: Q}\n- {t: 1.0, key: F1}\n")
    junk = tmp_path / "junk.pt"
    junk.write_text("not a checkpoint")
    shipped = str(ROOT / "latent_controller/pretrained/chimanoid.pt")
    cases = [
        (["--character", "humanoid", "--record", str(tmp_path / "o.mp4"), "--script", str(bad)],
         f"{bad}:2: unknown key 'F1'"),
        (["--checkpoint", str(junk)], f"{junk}: a text file, not a controller checkpoint"),
        (["--checkpoint", str(tmp_path / "missing.pt")], "missing.pt: no such file"),
        (["--character", "humanoid", "--checkpoint", shipped],
         "a controller of character 'chimanoid', not of 'humanoid'"),
        (["--character", "nosuch"], "no pretrained controller for 'nosuch'"),
        (["--character", "humanoid", "--script", str(tmp_path / "none.yaml")], "none.yaml: no such file"),
    ]
    for argv, message in cases:
        with pytest.raises(SystemExit) as exit_:
            main(argv)
        err = capsys.readouterr().err.strip()
        assert exit_.value.code == 2 and err.startswith("error: ") and message in err, (argv, err)
        assert "\n" not in err, err
    with pytest.raises(SystemExit) as exit_:
        main(["--character", "humanoid", "--seconds", "0"])
    assert exit_.value.code == 2 and "--seconds must be > 0" in capsys.readouterr().err


def test_cli_window_without_a_display_says_so(monkeypatch, capsys):
    from latent_controller.play import main

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    with pytest.raises(SystemExit) as exit_:
        main(["--character", "humanoid"])
    assert exit_.value.code == 2 and "no display for a window" in capsys.readouterr().err


# ---------------------------------------------------------------- script mode, end to end
def test_script_mode_writes_a_video(tmp_path, capsys):
    import imageio.v2 as imageio

    from latent_controller.play import main

    script = tmp_path / "keys.yaml"
    script.write_text("- {t: 0.1, key: U}\n- {t: 0.3, key: Z}\n- {t: 0.6, key: LEFT}\n- {t: 0.9, key: V}\n"
                      "- {t: 1.2, key: SPACE}\n- {t: 1.5, key: R}\n- {t: 5.0, key: Q}\n")
    out = tmp_path / "play.mp4"
    res = main(["--character", "humanoid", "--record", str(out), "--script", str(script), "--seconds", "2",
                "--width", "160", "--height", "128"])
    assert res["keys"] == 6 and res["frames"] == 67  # 2 s at 33 Hz; the key at 5 s comes after the end
    assert "1 key(s) of the script come after --seconds 2" in capsys.readouterr().err
    frames = imageio.mimread(out, memtest=False)
    assert len(frames) == 67 and frames[0].shape == (128, 160, 3)
    assert all(float(np.std(f)) > 5.0 for f in frames[::10])  # the scene, not a blank frame
    # the keys took effect: Z, LEFT, V, then SPACE (paused from 1.2 s: the same picture until R at 1.5 s)
    assert res["status"].startswith("PAUSED  goal 1.3 m/s @ +45 deg") and "prior" in res["status"], res["status"]
    still = np.abs(frames[40].astype(int) - frames[44]).mean()
    moving = np.abs(frames[5].astype(int) - frames[30]).mean()
    assert still < 1.0 < moving, (still, moving)


# ---------------------------------------------------------------- a real window
def _start_xvfb() -> tuple[subprocess.Popen, str]:
    r, w = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "640x480x24", "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        number = f.readline().strip()  # Xvfb writes its display number here once it accepts clients
    if not number:
        xvfb.kill()
        pytest.fail("Xvfb did not start")
    return xvfb, f":{number}"


def test_window_under_xvfb_shows_the_character(tmp_path):
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (apt-get install -y xvfb; .ci/run installs it)")
    from PIL import Image, ImageGrab

    xvfb, display = _start_xvfb()
    env = {**os.environ, "DISPLAY": display, "MUJOCO_GL": "glfw"}  # CI exports MUJOCO_GL=egl
    play = subprocess.Popen([sys.executable, "-m", "latent_controller.play", "--character", "humanoid",
                             "--seconds", "3"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([play.stdout], [], [], 120)  # the window is up (or the process ended)
        line = play.stdout.readline() if ready else ""
        assert "window open" in line, (line, play.stderr.read() if play.poll() is not None else "")
        time.sleep(1.5)  # a few rendered frames
        shot = np.asarray(ImageGrab.grab(xdisplay=display).convert("RGB"))
        out, err = play.communicate(timeout=60)
    finally:
        if play.poll() is None:
            play.kill()
        xvfb.kill()
        xvfb.wait()
    assert play.returncode == 0, err
    assert "played" in out, out
    Image.fromarray(shot).save(tmp_path / "window.png")  # kept for a look when this fails
    assert shot.std() > 10.0, "blank screenshot"
    r, g, b = (shot[..., i].astype(int) for i in range(3))
    skin = (r > 110) & (r - b > 40) & (r >= g) & (g >= b)  # the body's (0.78, 0.62, 0.52) under light
    assert skin.mean() > 0.002, f"no character in the screenshot ({skin.mean():.4f} skin-coloured)"
