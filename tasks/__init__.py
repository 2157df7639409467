"""High-level FreeMusco tasks on the latent action space of a trained controller.

* ``FreeMusco/<Character>Navigate-v0`` (:mod:`tasks.navigate`): reach random targets 3-8 m away;
* ``FreeMusco/<Character>Ribbon-v0`` (:mod:`tasks.ribbon`): walk around a figure-eight path.

Both are trained with SB3 PPO (``python -m tasks.navigate`` / ``python -m tasks.ribbon``). One module
per job around them: :mod:`tasks.base` (the task env base class and its config),
:mod:`tasks.controllers` (which low-level controller), :mod:`tasks.hyperparams` (rl-zoo3 PPO files),
:mod:`tasks.training` (SB3 PPO), :mod:`tasks.policies` (shipped / trained policies),
:mod:`tasks.evaluation` (success rate, deviation, video), :mod:`tasks.plots` (trajectory plot) and
:mod:`tasks.cli` (the command line). :func:`load_policy` returns a shipped policy as
``policy(obs) -> action``.
"""

from __future__ import annotations

from tasks.policies import Policy, load_policy, slug

__all__ = ["load_policy", "Policy", "slug"]
