"""`python -m latent_controller.trace`: the fall test on synthetic records, a limp character's
real fall, and the command line end to end on a shipped controller."""

import json
import math

import numpy as np
import pytest

from latent_controller import trace

DT = 0.03


def test_fall_kind_names_what_came_first():
    n = 40
    upright = np.ones(n)
    sinking = np.linspace(1.0, 0.5, n)  # below 0.85 from step 12
    tilting = np.linspace(1.0, 0.0, n)  # below 0.8 from step 9
    sank = trace.fall_kind(sinking, upright, 1.0, DT)
    assert sank["kind"] == "sank" and math.isnan(sank["tilt_time"])
    assert sank["sink_time"] == pytest.approx(DT * (int(np.flatnonzero(sinking < 0.85)[0]) + 1))
    tipped = trace.fall_kind(sinking, tilting, 1.0, DT)
    assert tipped["kind"] == "tipped" and tipped["tilt_time"] < tipped["sink_time"]
    none = trace.fall_kind(upright, upright, 1.0, DT)
    assert none["kind"] is None and math.isnan(none["sink_time"])


def test_a_limp_character_falls_and_the_trace_says_how():
    from latent_controller.evaluation.runner import Runner, make_env

    env = make_env("humanoid")
    n_act = env.action_space.shape[0]
    runner = Runner(env, lambda obs: np.zeros(n_act, np.float32))  # no excitation: it collapses
    runner.reset(0)
    h0 = float(runner.sim_state[2])
    tr = runner.trace()
    runner.run(runner.steps(4.0), tr)
    env.close()
    ep = trace.summarize(tr, {"speed": 0.0, "direction": 0.0}, h0)
    assert ep["fell"] and ep["time_up"] < 4.0
    assert ep["kind"] in ("sank", "tipped")
    assert ep["sink_time"] <= ep["time_up"] + DT
    assert len(ep["up"]) == len(ep["height"]) == len(ep["contacts"]) == len(tr)
    assert min(ep["height"]) < 0.85 * h0


def test_cli_writes_the_trace_of_a_shipped_controller(tmp_path, capsys):
    res = trace.main(["--character", "ostrich", "--speed", "0", "--seconds", "0.6", "--seeds", "3",
                      "--every", "0.3", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "seed 3:" in out and "up for all" in out
    ep = res["episodes"]["3"]
    assert len(ep["height"]) == round(0.6 / res["dt"]) and not ep["fell"]
    saved = json.loads((tmp_path / "trace.json").read_text())
    assert saved["episodes"]["3"]["height"] == ep["height"] and saved["checkpoint"] == "pretrained:ostrich"
    assert (tmp_path / "trace.png").stat().st_size > 10_000


@pytest.mark.parametrize("argv, message", [
    (["--character", "ostrich", "--seconds", "0"], "--seconds must be"),
    (["--character", "ostrich", "--speed", "-1"], "'speed' = -1.0"),
    (["--character", "ostrich", "--latent-noise", "-0.1"], "--latent-noise"),
    ([], "give --character"),
])
def test_bad_arguments_name_the_field(argv, message, capsys):
    with pytest.raises(SystemExit) as e:
        trace.main(argv)
    assert e.value.code == 2 and message in capsys.readouterr().err
