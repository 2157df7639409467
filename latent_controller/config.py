"""Training configs: YAML files with ``base:`` inheritance, checked against ``default.yaml``.

``load_config(path)`` reads ``path``, recursively merges it onto its ``base`` file(s) (a name or a
list, relative to the file's folder) and finally onto ``configs/latent/default.yaml``, which
lists every valid key: an unknown key anywhere is a ``ConfigError`` naming its dotted path.
``overrides`` (``{"policy.lr": 1e-4}`` or nested dicts) are applied last with the same check.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping


from freemusco_envs.config import ConfigError, deep_merge, load_yaml, parse_set  # noqa: F401 (parse_set: the CLIs' --set)
from freemusco_envs.characters.morphology import VARIANT_SEP, canonical_name
from freemusco_envs.characters.spec import MorphologyError

__all__ = ["ConfigError", "load_config", "parse_set", "validate"]

DEFAULT_PATH = Path(__file__).resolve().parents[1] / "configs" / "latent" / "default.yaml"
FREE_FORM = {"env.kwargs"}  # mappings whose keys are not checked


def _read(path: Path) -> dict[str, Any]:
    return load_yaml(path)


def merge(base: Mapping[str, Any], override: Mapping[str, Any], where: str = "", strict: bool = True) -> dict[str, Any]:
    """Recursive merge of ``override`` onto a copy of ``base``; with ``strict`` unknown keys raise."""
    return deep_merge(base, override, where=where, strict=strict, free_form=FREE_FORM)


def _resolve(path: Path, seen: tuple[Path, ...]) -> dict[str, Any]:
    path = path.resolve()
    if path in seen:
        raise ConfigError(f"config base cycle: {' -> '.join(map(str, (*seen, path)))}")
    data = _read(path)
    bases = data.pop("base", None)
    if bases is None:
        return data
    merged: dict[str, Any] = {}
    for b in [bases] if isinstance(bases, str) else list(bases):
        merged = merge(merged, _resolve(path.parent / b, (*seen, path)), strict=False)
    return merge(merged, data, strict=False)


def _unflatten(overrides: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in overrides.items():
        node = out
        parts = str(key).split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return out


def load_config(path: str | Path | Mapping[str, Any] | None = None,
                overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The full config: ``default.yaml`` <- ``path`` (with its bases; or a config mapping, such as
    the one a training checkpoint stores) <- ``overrides``."""
    cfg = _read(DEFAULT_PATH)
    cfg.pop("base", None)
    if isinstance(path, Mapping):
        cfg = merge(cfg, path)
    elif path is not None:
        cfg = merge(cfg, _resolve(Path(path), ()))
    if overrides:
        cfg = merge(cfg, _unflatten(overrides))
    character = cfg["env"]["character"]
    if isinstance(character, str) and VARIANT_SEP in character and isinstance(cfg["env"]["kwargs"], dict):
        try:  # the trainer and checkpoints compare this with the env's name, which is canonical
            character = canonical_name(character)
        except MorphologyError as e:
            raise ConfigError(f"env.character: {e}") from None
        cfg["env"]["character"] = character
        cfg["env"]["kwargs"].setdefault("character", character)  # a morphology variant: the id builds its base
    validate(cfg)
    return cfg


def check_average_tau(value: Any) -> float:
    """``policy.average_tau`` as a float in [0, 1] (0 = off), else a ``ConfigError`` naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
        raise ConfigError(f"policy.average_tau must be a number in [0, 1] (0 = off), got {value!r}")
    return float(value)


def validate(cfg: Mapping[str, Any]) -> None:
    """Value checks that a merge cannot express."""
    forms = ("averaged", "step")
    for name, term in cfg["objective"]["terms"].items():
        if set(term) != {"weight", "form"}:
            raise ConfigError(f"objective.terms.{name} needs exactly 'weight' and 'form', got {sorted(term)}")
        if term["form"] not in forms:
            raise ConfigError(f"objective.terms.{name}.form must be one of {forms}, got '{term['form']}'")
    if cfg["world_model"]["activation"] not in ("analytic", "learned"):
        raise ConfigError(f"world_model.activation must be 'analytic' or 'learned', got '{cfg['world_model']['activation']}'")
    clip = cfg["policy"]["state_grad_clip"]
    if clip is not None and not (isinstance(clip, (int, float)) and clip > 0):
        raise ConfigError(f"policy.state_grad_clip must be null or a number > 0, got {clip!r}")
    lp = cfg["policy"]["logit_penalty"]
    for key in ("weight", "margin"):
        v = lp[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0:
            raise ConfigError(f"policy.logit_penalty.{key} must be a number >= 0, got {v!r}")
    check_average_tau(cfg["policy"]["average_tau"])
    if cfg["curriculum"]["widen_on"] not in ("falls", "probe"):
        raise ConfigError(f"curriculum.widen_on must be 'falls' or 'probe', got {cfg['curriculum']['widen_on']!r}")
    if cfg["device"] not in ("cpu", "cuda") and not str(cfg["device"]).startswith("cuda:"):
        raise ConfigError(f"device must be cpu or cuda, got '{cfg['device']}'")
    col = cfg["collection"]
    if col["collector"] not in ("local", "ray"):
        raise ConfigError(f"collection.collector must be 'local' or 'ray', got {col['collector']!r}")
    if col["ray_address"] is not None and not isinstance(col["ray_address"], str):
        raise ConfigError(f"collection.ray_address must be null, 'auto' or 'host:port', got {col['ray_address']!r}")
    if not isinstance(col["overlap"], bool):
        raise ConfigError(f"collection.overlap must be true or false, got {col['overlap']!r}")
    pairs = cfg["goals"]["energy_pairs"]
    if not isinstance(pairs, bool):
        raise ConfigError(f"goals.energy_pairs must be true or false, got {pairs!r}")
    positive = ["world_model.rollout", "world_model.batch", "policy.horizon", "policy.batch",
                "collection.steps_per_iteration", "collection.num_envs", "collection.num_workers", "buffer.capacity"]
    for key in positive:
        node: Any = cfg
        for p in key.split("."):
            node = node[p]
        if not isinstance(node, int) or node < 1:
            raise ConfigError(f"{key} must be a positive integer, got {node!r}")
    if pairs and cfg["policy"]["batch"] % 2:
        raise ConfigError(f"goals.energy_pairs needs an even policy.batch, got {cfg['policy']['batch']}")
    for key in ("world_model.lr", "policy.lr"):
        a, b = key.split(".")
        if not isinstance(cfg[a][b], (int, float)):
            raise ConfigError(f"{key} must be a number, got {cfg[a][b]!r} (write exponents as !!float 1e-4)")
