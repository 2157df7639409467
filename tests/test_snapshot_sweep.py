"""The snapshot sweep: milestones per snapshot, stored beside it, reused only under the same settings."""

from __future__ import annotations

import json
import shutil

import pytest

from latent_controller import pretrained_path
from latent_controller import snapshot_sweep as sweep


@pytest.fixture
def run(tmp_path):
    src = pretrained_path("humanoid")
    if not src.is_file():
        pytest.skip("no shipped humanoid controller")
    d = tmp_path / "run" / "snapshots"
    d.mkdir(parents=True)
    for it in (120, 40):
        shutil.copy(src, d / f"controller-{it:06d}.pt")
    (d / "state-000040.pt").write_bytes(b"not a controller")  # a training state beside them is not a snapshot
    return tmp_path / "run"


def test_snapshots_are_found_oldest_first(run, tmp_path):
    assert [it for it, _ in sweep.snapshots(run)] == [40, 120]
    assert [it for it, _ in sweep.snapshots(run / "snapshots")] == [40, 120]
    with pytest.raises(FileNotFoundError, match="empty"):
        sweep.snapshots(tmp_path / "empty")


def test_sweep_measures_stores_and_reuses_under_the_same_settings(run, monkeypatch, capsys):
    argv = [str(run), "--episodes", "1", "--seconds", "0.5", "--max-goal-turn", "1.0"]
    rows = sweep.main(argv)
    assert [r["iteration"] for r in rows] == [40, 120]
    for it in (40, 120):
        res = json.loads((run / "snapshots" / f"controller-{it:06d}-ms.json").read_text())
        assert (res["episodes"], res["seconds"], res["seed"], res["max_goal_turn"]) == (1, 0.5, 20_000, 1.0)
        assert res["stand"]["full"] in (0, 1)
    out = capsys.readouterr().out
    assert "| 40 |" in out and "| 120 |" in out and "best:" in out
    assert rows[0]["m2_judged"] == 8  # 8 M2 tasks x 1 episode

    calls = []
    real_measure = __import__("latent_controller.milestones", fromlist=["measure"]).measure

    def counting(ctrl, episodes, seconds, seed, *a, **k):
        calls.append(seed)
        return real_measure(ctrl, episodes, seconds, seed, *a, **k)

    monkeypatch.setattr("latent_controller.milestones.measure", counting)
    assert [r["m2_passed"] for r in sweep.main(argv)] == [r["m2_passed"] for r in rows]
    assert calls == []  # both stored under these settings
    sweep.main([*argv, "--seed", "7"])
    assert calls == [7, 7]  # another seed: measured again, and stored
    assert json.loads((run / "snapshots" / "controller-000040-ms.json").read_text())["seed"] == 7


def test_every_keeps_the_last_and_table_only_measures_nothing(run, monkeypatch, capsys):
    monkeypatch.setattr("latent_controller.milestones.measure", lambda *a, **k: pytest.fail("measured"))
    assert sweep.main([str(run), "--table-only"]) == []
    assert "no snapshot measured yet" in capsys.readouterr().out
    monkeypatch.undo()
    rows = sweep.main([str(run), "--every", "5", "--episodes", "1", "--seconds", "0.5"])
    assert [r["iteration"] for r in rows] == [40, 120]  # the first of every 5, and the last
    with pytest.raises(SystemExit):
        sweep.main([str(run), "--every", "0"])


def test_rank_prefers_verdicts_then_m2_episodes_then_cheaper_pairs():
    def r(verdicts, m2, cheaper):
        return {"verdicts_passed": verdicts, "m2_passed": m2, "cheaper": cheaper}

    rows = [r(2, 79, 9), r(3, 75, 9), r(3, 78, 2), r(3, 78, 9), r(3, 78, None)]
    assert max(rows, key=sweep.rank_key) is rows[3]
    res = {"stand": {"full": 10}, "M1": True, "M2": False, "Energy": None, "energy": None,
           **{t: {"passed": 9, "full": 10} for t in ("walk_0.5", "walk_1.0", "walk_1.5", "any_0.5", "any_1.0", "any_1.5")},
           "switch": {"passed": 0, "full": 8}, "stop": {"passed": 0, "full": 10}, "episodes": 10}
    row = sweep.row(res)
    assert (row["m2_passed"], row["m2_judged"], row["verdicts_passed"], row["pairs"]) == (6 * 9 + 8 + 10, 80, 1, None)
