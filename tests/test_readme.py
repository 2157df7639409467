"""The README's "add a character" example is a valid spec that yields a working env."""

import re
from pathlib import Path

import gymnasium as gym
import numpy as np

import freemusco_envs  # noqa: F401
from freemusco_envs.characters import load_character


def test_readme_character_example(tmp_path):
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = re.search(r"```yaml\n(name: hopper.*?)```", readme, re.S).group(1)
    path = tmp_path / "hopper.yaml"
    path.write_text(block)
    spec = load_character(str(path))
    assert spec.name == "hopper" and len(spec.muscles) == 4
    env = gym.make("FreeMusco/Locomotion-v0", character=str(path))
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.full(env.action_space.shape, 0.2, np.float32))
    assert np.isfinite(obs).all()
    env.close()


def test_readme_error_example(tmp_path):
    import pytest

    from freemusco_envs.characters import MorphologyError

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = re.search(r"```yaml\n(name: hopper.*?)```", readme, re.S).group(1)
    bad = block.replace("{bone: shank_r, pos: [0.04, 0, -0.06]}", "{bone: shnk_r, pos: [0.04, 0, -0.06]}")
    assert bad != block
    path = tmp_path / "hopper.yaml"
    path.write_text(bad)
    with pytest.raises(MorphologyError) as err:
        load_character(str(path))
    msg = str(err.value)
    assert "hopper.yaml: muscles[1] 'knee_ext_r': path[2].bone 'shnk_r' does not exist" in msg, msg


def test_pictures_and_files_the_docs_link_exist():
    """Every relative link of README.md and docs/*.md (pictures, data, other docs) names a file on main."""
    root = Path(__file__).resolve().parents[1]
    missing = []
    for md in [root / "README.md", *sorted((root / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)\s]+)\)", md.read_text()):
            if "://" in target or target.startswith("#"):
                continue
            path = (md.parent / target.split("#")[0]).resolve()
            if not path.exists():
                missing.append(f"{md.relative_to(root)} -> {target}")
    assert not missing, "links to files that are not there:\n" + "\n".join(missing)
