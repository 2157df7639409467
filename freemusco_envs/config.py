"""Where configs live and how YAML config blocks are merged and checked."""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml


def config_dir() -> Path:
    """The ``configs/`` folder (``FREEMUSCO_CONFIG_DIR`` overrides the one beside the package)."""
    override = os.environ.get("FREEMUSCO_CONFIG_DIR")
    return Path(override) if override else Path(__file__).resolve().parents[1] / "configs"


class ConfigError(ValueError):
    """An invalid config: a missing file, an unknown key, a bad value or a ``base`` cycle."""


def load_yaml(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def number_or_value(value: Any) -> Any:
    """``value``, with a string that reads as a number (YAML 1.1 reads ``1e-4`` as a string) as a float."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def parse_set(items: Sequence[str], flag: str = "--set") -> dict[str, Any]:
    """``["policy.lr=1e-4", "networks.hidden=64"]`` -> ``{"policy.lr": 1e-4, ...}``: values parsed as
    YAML, a number with an exponent as a float. A pair without ``=`` is a ``ConfigError`` naming ``flag``."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{flag} expects KEY=VALUE, got {item!r}")
        out[key.strip()] = number_or_value(yaml.safe_load(raw))
    return out


def deep_merge(base: Mapping[str, Any], override: Mapping[str, Any], *, where: str = "",
               strict: bool = True, free_form: frozenset[str] | set[str] = frozenset()) -> dict[str, Any]:
    """Recursively merge ``override`` into a copy of ``base``.

    With ``strict`` a key of ``override`` that ``base`` lacks is a ``ConfigError`` naming its
    dotted path, so a typo in a config never silently does nothing; mappings whose dotted path is
    in ``free_form`` accept any key.
    """
    out = copy.deepcopy(dict(base))
    for key, value in override.items():
        path = f"{where}.{key}" if where else str(key)
        if key not in out:
            if strict and where not in free_form:
                valid = ", ".join(sorted(map(str, out))) or "(none)"
                raise ConfigError(f"unknown config key '{path}' (valid keys here: {valid})")
            out[key] = copy.deepcopy(value)
        elif isinstance(out[key], dict) and isinstance(value, Mapping):
            out[key] = deep_merge(out[key], value, where=path, strict=strict, free_form=free_form)
        elif isinstance(out[key], dict) and value is not None and path not in free_form:
            raise ConfigError(f"config key '{path}' must be a mapping, got {value!r}")
        else:
            out[key] = copy.deepcopy(value)
    return out


def load_env_config(character: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Locomotion env settings for ``character``: the YAML default block, then the character's
    block, then ``overrides`` (e.g. gymnasium.make kwargs)."""
    path = config_dir() / "env" / "locomotion.yaml"
    raw = load_yaml(path)
    cfg = raw["default"]
    from freemusco_envs.characters.morphology import base_character

    block = raw.get(base_character(character)) or {}  # a variant (humanoid@leg=0.9) has its character's block
    try:
        cfg = deep_merge(cfg, block)
    except ConfigError as err:
        raise ConfigError(f"{path.name}, block '{character}': {err}") from None
    if overrides:
        try:
            cfg = deep_merge(cfg, overrides)
        except ConfigError as err:
            raise ConfigError(f"env kwargs: {err}") from None
    return cfg
