"""Evaluating a locomotion controller in the real simulator, one module per job.

- :mod:`~latent_controller.evaluation.config`: what runs (sections, :class:`EvalConfig`);
- :mod:`~latent_controller.evaluation.runner`: the episode runner and its per-step record;
- :mod:`~latent_controller.evaluation.measures`: each measure (``measure_speed_tracking``,
  ``measure_direction``, ``measure_robustness``, ``measure_energy_gait``, ``measure_latent_space``,
  ``measure_throughput``);
- :mod:`~latent_controller.evaluation.targets`: the project's thresholds, pass / fail;
- :mod:`~latent_controller.evaluation.plots` and :mod:`~latent_controller.evaluation.video`: PNGs
  and the demo video;
- :mod:`~latent_controller.evaluation.report`: ``metrics.json`` (JSON-safe) and ``metrics.md``;
- :mod:`~latent_controller.evaluation.suite`: :func:`evaluate`, all of it into one folder;
- :mod:`~latent_controller.evaluation.cli`: ``python -m latent_controller.evaluate``.

Everything is measured from MuJoCo itself (``env.unwrapped.data`` and the env's ``info``: root
positions and velocity, facing, ``info["contacts"]``, ``info["energy"]``), never from a world
model. The measurement functions take any ``policy(obs) -> excitations`` callable and an env, so
they also run without a checkpoint (the tests use a constant-excitation policy); the latent-space
test takes ``decode(state_features, z) -> excitations`` and the state/latent sizes.

Conventions: every condition starts from ``reset`` with a fixed initial heading (the env is made
with ``random_initial_heading=False``; "direction 0" is the root's heading after reset), then a
``settle_s`` stand (speed 0) before the commanded goal. A condition ends early on a fall
(``info["fallen"]``) or an unstable simulation; both count as a fall.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering, before mujoco creates a GL context

from latent_controller.evaluation.cli import main  # noqa: E402
from latent_controller.evaluation.config import SECTIONS, EvalConfig, default_speeds  # noqa: E402
from latent_controller.evaluation.report import json_safe, markdown_report  # noqa: E402
from latent_controller.evaluation.runner import Runner, Trace, make_env, wrap_angle  # noqa: E402
from latent_controller.evaluation.suite import evaluate  # noqa: E402
from latent_controller.evaluation.targets import targets  # noqa: E402
from latent_controller.evaluation.video import record_video  # noqa: E402

__all__ = [
    "SECTIONS", "EvalConfig", "Runner", "Trace", "default_speeds", "evaluate", "json_safe", "main", "make_env",
    "markdown_report", "record_video", "targets", "wrap_angle",
]
