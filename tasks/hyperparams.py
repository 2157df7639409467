"""rl-zoo3-format PPO hyperparameters: the block of an env id in a YAML file
(:func:`read_hyperparams`), split into ``PPO(...)`` kwargs and the training set-up
(:func:`prepare_hyperparams`), with a whitelisting parser for the ``policy_kwargs`` / ``normalize``
strings (:func:`safe_eval`) instead of ``eval``.
"""

from __future__ import annotations

import ast
import copy
import os
from pathlib import Path
from typing import Any, Callable, Mapping

import yaml

from freemusco_envs.config import config_dir, number_or_value


_ALLOWED_NAMES: dict[str, Any] | None = None


def _allowed_names() -> dict[str, Any]:
    """Dotted names ``safe_eval`` resolves: ``dict``/``list``/``tuple``, activation classes and
    optimisers (the spellings rl-zoo3 files use: ``nn.X``, ``th.nn.X``, ``torch.nn.X``, ``th.optim.X``)."""
    global _ALLOWED_NAMES
    if _ALLOWED_NAMES is None:
        import torch
        from torch import nn

        names: dict[str, Any] = {"dict": dict, "list": list, "tuple": tuple, "True": True, "False": False, "None": None}
        for act in ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus", "Identity", "SELU", "Mish"):
            for prefix in ("nn", "th.nn", "torch.nn"):
                names[f"{prefix}.{act}"] = getattr(nn, act)
        for opt in ("Adam", "AdamW", "RMSprop", "SGD"):
            for prefix in ("th.optim", "torch.optim"):
                names[f"{prefix}.{opt}"] = getattr(torch.optim, opt)
        _ALLOWED_NAMES = names
    return _ALLOWED_NAMES


def safe_eval(text: str) -> Any:
    """Evaluate a hyperparameter string such as ``"dict(net_arch=dict(pi=[256, 256]), activation_fn=nn.ReLU)"``
    or ``"{'norm_obs': True, 'norm_reward': False}"`` without ``eval``: only literals, lists, tuples,
    dicts, ``dict(...)``/``list(...)``/``tuple(...)`` calls and whitelisted names are accepted;
    anything else raises ``ValueError`` naming it."""
    names = _allowed_names()

    def dotted(node: ast.AST) -> str:
        if isinstance(node, ast.Name):
            return node.id
        if isinstance(node, ast.Attribute):
            return f"{dotted(node.value)}.{node.attr}"
        raise ValueError(f"not allowed in a hyperparameter string: {ast.dump(node)[:60]}")

    def ev(node: ast.AST) -> Any:
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise ValueError("unary +/- only applies to numbers")
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.List):
            return [ev(e) for e in node.elts]
        if isinstance(node, ast.Tuple):
            return tuple(ev(e) for e in node.elts)
        if isinstance(node, ast.Dict):
            if any(k is None for k in node.keys):
                raise ValueError("'**' is not allowed in a hyperparameter string")
            return {ev(k): ev(v) for k, v in zip(node.keys, node.values)}
        if isinstance(node, (ast.Name, ast.Attribute)):
            name = dotted(node)
            if name not in names:
                raise ValueError(f"name '{name}' is not allowed in a hyperparameter string (allowed: dict, list, "
                                 f"tuple, nn.<activation>, th.optim.<optimizer>)")
            return names[name]
        if isinstance(node, ast.Call):
            fn = dotted(node.func)
            if fn not in ("dict", "list", "tuple"):
                raise ValueError(f"call of '{fn}' is not allowed in a hyperparameter string (only dict/list/tuple)")
            if any(kw.arg is None for kw in node.keywords):
                raise ValueError("'**' is not allowed in a hyperparameter string")
            args = [ev(a) for a in node.args]
            kwargs = {kw.arg: ev(kw.value) for kw in node.keywords}
            return names[fn](*args, **kwargs)
        raise ValueError(f"not allowed in a hyperparameter string: {type(node).__name__}")

    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise ValueError(f"cannot parse hyperparameter string {text!r}: {e}") from None
    return ev(tree.body)


def default_hyperparams_path() -> Path:
    return config_dir() / "hyperparams" / "ppo.yml"


def read_hyperparams(path: str | os.PathLike | None, env_id: str) -> dict[str, Any]:
    """The block of ``env_id`` in an rl-zoo3-format YAML file (``default`` if the id is missing)."""
    path = Path(path) if path else default_hyperparams_path()
    if not path.is_file():
        raise FileNotFoundError(f"hyperparameter file not found: {path}")
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if env_id in data:
        return copy.deepcopy(data[env_id])
    if "default" in data:
        return copy.deepcopy(data["default"])
    raise KeyError(f"{path}: no hyperparameters for {env_id} (ids there: {', '.join(map(str, data))})")


_SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")


def _linear_schedule(initial: float) -> Callable[[float], float]:
    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


def prepare_hyperparams(raw: Mapping[str, Any], overrides: Mapping[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split an rl-zoo3 block into ``(ppo_kwargs, setup)``.

    ``setup`` = ``{n_envs, n_timesteps, policy, normalize (bool), normalize_kwargs, env_kwargs}``;
    ``ppo_kwargs`` go to ``PPO(...)``, with ``policy_kwargs`` parsed by :func:`safe_eval` and
    ``lin_<x>`` schedules turned into linear schedules (as rl-zoo3 does).
    """
    hp = {k: number_or_value(v) for k, v in {**raw, **(overrides or {})}.items()}  # "3e-4" in a file is a string to YAML
    setup: dict[str, Any] = {
        "n_envs": int(hp.pop("n_envs", 1)),
        "n_timesteps": int(float(hp.pop("n_timesteps", 1e6))),
        "policy": hp.pop("policy", "MlpPolicy"),
        "env_kwargs": dict(hp.pop("env_kwargs", None) or {}),
    }
    norm = hp.pop("normalize", False)
    if isinstance(norm, str):
        norm = safe_eval(norm)
    if isinstance(norm, Mapping):
        setup["normalize"], setup["normalize_kwargs"] = True, dict(norm)
    else:
        setup["normalize"], setup["normalize_kwargs"] = bool(norm), {}
    if setup["normalize"] and "gamma" in hp:
        setup["normalize_kwargs"].setdefault("gamma", float(hp["gamma"]))
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = safe_eval(hp["policy_kwargs"])
    for key in _SCHEDULE_KEYS:
        v = hp.get(key)
        if isinstance(v, str):
            kind, _, value = v.partition("_")
            if kind != "lin":
                raise ValueError(f"{key}: unknown schedule {v!r} (use a number or lin_<initial value>)")
            hp[key] = _linear_schedule(float(value))
    unsupported = {"frame_stack", "env_wrapper", "vec_env_wrapper", "callback", "monitor_kwargs", "normalize_kwargs"} & set(hp)
    if unsupported:
        raise ValueError(f"hyperparameter keys not supported by tasks.hyperparams: {sorted(unsupported)}")
    return hp, setup
