"""The low-level controller a task env drives (:func:`resolve_controller`) and a file's identity
(:func:`file_sha256`).

Lookup order: the ``checkpoint`` kwarg (a ``.pt`` file, a folder holding ``<character>.pt``, or a
LatentController), else ``$FREEMUSCO_CHECKPOINT_DIR/<character>.pt``, else
``latent_controller.load_pretrained(character)``. A controller loaded from a file is cached per
process (the n_envs of one process share one, inference-only).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any


CHECKPOINT_DIR_ENV = "FREEMUSCO_CHECKPOINT_DIR"
_CONTROLLER_CACHE: dict[tuple[str, float], Any] = {}


def _load_cached(path: Path):
    from latent_controller.controller import LatentController

    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _CONTROLLER_CACHE:  # n_envs in one process share one (inference-only) controller
        _CONTROLLER_CACHE[key] = LatentController.load(path)
    return _CONTROLLER_CACHE[key]


def resolve_controller(character: str, checkpoint: Any = None) -> tuple[Any, str]:
    """The low-level controller for ``character`` and a description of where it came from."""
    from latent_controller.controller import LatentController

    if isinstance(checkpoint, LatentController):
        return checkpoint, "<LatentController object>"
    if checkpoint is not None and str(checkpoint) != "":
        p = Path(os.path.expanduser(str(checkpoint)))
        if p.is_dir():
            p = p / f"{character}.pt"
        if not p.is_file():
            raise FileNotFoundError(f"controller checkpoint not found: {p}")
        return _load_cached(p), str(p)
    env_dir = os.environ.get(CHECKPOINT_DIR_ENV)
    if env_dir:
        p = Path(env_dir) / f"{character}.pt"
        if not p.is_file():
            raise FileNotFoundError(f"${CHECKPOINT_DIR_ENV} is set to {env_dir} but {p} does not exist")
        return _load_cached(p), str(p)
    from latent_controller import load_pretrained, pretrained_path

    p = pretrained_path(character)
    if p.is_file():
        return _load_cached(p), str(p)
    return load_pretrained(character), str(p)  # raises FileNotFoundError naming the training command


def file_sha256(path: str | os.PathLike) -> str | None:
    try:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        return h.hexdigest()
    except OSError:
        return None
