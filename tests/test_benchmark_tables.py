"""The comparison tables of benchmarks/ (ablation_table.py, morphology_sweep.py, posture_table.py,
posture_model_table.py) on evaluation files shipped in docs/."""

import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import ablation_table  # noqa: E402
import morphology_sweep  # noqa: E402
import posture_model_table  # noqa: E402
import posture_table  # noqa: E402


def _run_dir(tmp_path: Path, name: str) -> Path:
    d = tmp_path / name
    d.mkdir()
    shutil.copy(ROOT / "docs/img/milestones-humanoid.json", d / "milestones.json")
    shutil.copy(ROOT / "docs/data/gait/s0-7191.json", d / "metrics-e0.json")
    shutil.copy(ROOT / "docs/data/gait/s0-7191-e1.json", d / "metrics-e1.json")
    return d


def test_points_per_value_and_a_reference_row_and_line(tmp_path):
    a, b, ref = (_run_dir(tmp_path, n) for n in ("a", "b", "ref"))
    out = tmp_path / "sweep.png"
    text = morphology_sweep.main(["--point", "0.9", "s0", str(a), "--point", "0.9", "s1", str(b),
                                  "--reference", "7191 (start)", str(ref), "--plot", str(out)])
    lines = text.splitlines()
    assert lines[2].startswith("| reference | 7191 (start) | 79 / 80 |")
    assert lines[3].startswith("| 0.9 | s0 | 79 / 80 |") and lines[4].startswith("| 0.9 | s1 |")
    # the per-value table: the reference is not one of the value's runs
    assert any(line.startswith("| 0.9 | 2 | 79 |") for line in lines)
    assert not any(line.startswith("| reference |") for line in lines[lines.index(""):])
    assert out.stat().st_size > 10_000


def test_a_folder_without_its_files_is_named(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(SystemExit) as e:
        morphology_sweep.main(["--point", "1.1", "s0", str(_run_dir(tmp_path, "a")), "--reference", "start", str(empty)])
    assert e.value.code == 2
    assert f"--reference {empty}: needs milestones.json" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        morphology_sweep.main(["--point", "long", "s0", str(empty)])
    assert "VALUE must be a number, got 'long'" in capsys.readouterr().err


POSTURE = [str(ROOT / f"docs/data/posture/humanoid-5028-e{e}.json") for e in (0, 1)]


def test_posture_table_pools_episodes_over_evaluation_seeds(tmp_path):
    out = tmp_path / "posture.png"
    text = posture_table.main(["--run", "5028", *POSTURE, "--run", "5028 e0", POSTURE[0], "--plot", str(out)])
    lines = text.splitlines()
    assert len(lines) == 2 + 2 * 6  # 3 postures x 2 speed goals per run
    # docs/comparisons.md's table of these files: 4 episodes, one crouch stand fell, its response range
    assert lines[2].startswith("| 5028 | crouch | 0 |") and "(-0.27 … -0.03)" in lines[2] and lines[2].endswith("| 1 / 0 of 4 |")
    assert lines[7].startswith("| 5028 | bent_elbows | 1 |") and lines[7].endswith("| 2 / 0 of 4 |")
    assert lines[8].startswith("| 5028 e0 | crouch | 0 |") and lines[8].endswith("of 2 |")
    assert out.stat().st_size > 10_000


def test_posture_table_names_a_file_without_posture(tmp_path, capsys):
    other = str(ROOT / "docs/data/gait/s0-7191.json")  # an evaluation of other sections
    with pytest.raises(SystemExit) as e:
        posture_table.main(["--run", "7191", other])
    assert f"{other}: no posture section" in str(e.value)
    with pytest.raises(SystemExit) as e:
        posture_table.main(["--run", "7191", str(tmp_path / "missing.json")])
    assert e.value.code == 2 and "no such file" in capsys.readouterr().err


def test_ablation_table_rows_per_run_and_per_arm_from_the_sweeps_files(tmp_path, capsys):
    d = ROOT / "docs/data/morphology"
    out = tmp_path / "ablation.png"
    text = ablation_table.main(["--run", "1.0", "s0", str(d / "leg1.0-s0"), "--run", "1.0", "s1", str(d / "leg1.0-s1"),
                                "--run", "0.9", "s0", str(d / "leg0.9-s0"), "--plot", str(out)])
    # docs/comparisons.md's morphology table: M2 74 and 74 at 1.0, 63 at 0.9
    assert "| 1.0 | s0 | pass / fail / pass | 74 / 80 |" in text and "| 0.9 | s0 | pass / fail / fail | 63 / 80 |" in text
    assert "| 1.0 | 2 | 74 | 26 (25–26) |" in text  # the per-arm table: mean (range) over its runs
    assert out.stat().st_size > 10_000 and f"wrote {out}" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        ablation_table.main(["--run", "x", "s0", str(tmp_path)])
    assert e.value.code == 2


def test_posture_model_table_groups_legs_and_elbows_per_speed_goal(tmp_path):
    d = ROOT / "docs/data/posture"
    out = tmp_path / "model.png"
    text = posture_model_table.main(["--run", "7191", str(d / "model-check-7191.json"),
                                     "--run", "27a s0", str(d / "model-check-27a-s0.json"), "--plot", str(out)])
    lines = text.splitlines()
    assert len(lines) == 2 + 2 * 4  # (legs, elbows) x speed goals 0, 1 per run
    assert [line.split(" | ")[1:3] for line in lines[2:6]] == [["0", "legs"], ["0", "elbows"], ["1", "legs"], ["1", "elbows"]]
    angle = lambda line: float(line.split(" | ")[3].rstrip("°"))  # noqa: E731
    # the posture-goal run's encoder turns its latent less for an asked posture than 7191's, on every row
    assert all(angle(b) < angle(a) for a, b in zip(lines[2:6], lines[6:10]))
    assert out.stat().st_size > 10_000


def test_posture_model_table_names_a_file_that_is_not_a_check(tmp_path):
    other = str(ROOT / "docs/data/gait/s0-7191.json")
    with pytest.raises(SystemExit) as e:
        posture_model_table.main(["--run", "7191", other])
    assert f"{other}: not a posture_model_check result" in str(e.value)
    with pytest.raises(SystemExit) as e:
        posture_model_table.main(["--run", "7191", str(ROOT / "docs/data/posture/model-check-7191.json"), "--steps", "20"])
    assert "not [20]" in str(e.value)
