"""Where configs live and how YAML config blocks are merged and checked."""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any, Mapping

import yaml


def config_dir() -> Path:
    """The ``configs/`` folder (``FREEMUSCO_CONFIG_DIR`` overrides the one beside the package)."""
    override = os.environ.get("FREEMUSCO_CONFIG_DIR")
    return Path(override) if override else Path(__file__).resolve().parents[1] / "configs"


def load_yaml(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {path}")
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def deep_merge(base: Mapping[str, Any], override: Mapping[str, Any], *, where: str = "config",
               strict: bool = True) -> dict[str, Any]:
    """Recursively merge ``override`` into a copy of ``base``.

    With ``strict`` a key of ``override`` that ``base`` lacks is an error naming its dotted path,
    so a typo in a config never silently does nothing.
    """
    out = copy.deepcopy(dict(base))
    for key, value in override.items():
        if key not in out:
            if strict:
                raise KeyError(f"{where}: unknown key '{key}' (valid: {', '.join(sorted(map(str, out)))})")
            out[key] = copy.deepcopy(value)
        elif isinstance(out[key], dict) and isinstance(value, Mapping):
            out[key] = deep_merge(out[key], value, where=f"{where}.{key}", strict=strict)
        else:
            out[key] = copy.deepcopy(value)
    return out


def load_env_config(character: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Locomotion env settings for ``character``: the YAML default block, then the character's
    block, then ``overrides`` (e.g. gymnasium.make kwargs)."""
    path = config_dir() / "env" / "locomotion.yaml"
    raw = load_yaml(path)
    cfg = raw["default"]
    block = raw.get(character) or {}
    cfg = deep_merge(cfg, block, where=f"{path.name}:{character}")
    if overrides:
        cfg = deep_merge(cfg, overrides, where="env kwargs")
    return cfg
