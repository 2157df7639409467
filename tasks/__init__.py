"""High-level FreeMusco tasks on the latent action space of a trained controller.

* ``FreeMusco/<Character>Navigate-v0`` (:mod:`tasks.navigate`): reach random targets 3-8 m away;
* ``FreeMusco/<Character>Ribbon-v0`` (:mod:`tasks.ribbon`): walk around a figure-eight path.

Both are trained with SB3 PPO (``python -m tasks.navigate`` / ``python -m tasks.ribbon``; shared code
in :mod:`tasks.common`). :func:`load_policy` returns a shipped policy as ``policy(obs) -> action``.
"""

from __future__ import annotations

import os
from pathlib import Path

from tasks.common import Policy, load_policy_files, shipped_policy_paths, slug, training_command


def load_policy(env_id: str, path: str | os.PathLike | None = None) -> Policy:
    """A trained task policy as a callable ``policy(obs) -> action`` (deterministic), with its
    VecNormalize observation statistics applied.

    Without ``path`` the shipped policy ``tasks/pretrained/<slug>.zip`` (+ ``<slug>_vecnormalize.pkl``)
    of ``env_id`` (e.g. ``FreeMusco/ChimanoidNavigate-v0`` -> ``FreeMusco-ChimanoidNavigate-v0``) is
    loaded; ``path`` may be a model ``.zip`` or a training output folder (``model.zip`` +
    ``vecnormalize.pkl``). A missing policy raises ``FileNotFoundError`` naming the training command.
    """
    if path is not None:
        p = Path(path)
        return load_policy_files(p / "model.zip" if p.is_dir() else p)
    model, _ = shipped_policy_paths(env_id)
    if not model.is_file():
        name = env_id.split("/")[-1].split("-")[0]
        task = next((t for t in ("Navigate", "Ribbon") if name.endswith(t)), None)
        hint = training_command(task.lower(), name[: -len(task)].lower()) if task else "python -m tasks.navigate --help"
        raise FileNotFoundError(f"no shipped policy for {env_id} at {model}; train one with\n  {hint}")
    return load_policy_files(model)


__all__ = ["load_policy", "Policy", "slug"]
