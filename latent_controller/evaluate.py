"""Command line: evaluate a locomotion controller in the real simulator.

Usage::

    python -m latent_controller.evaluate --character humanoid --out runs/eval_humanoid [--checkpoint PATH]
        [--quick] [--video] [--seed 0] [--sections speed direction robustness energy_gait latent throughput]

Without ``--checkpoint`` the character's pretrained controller (``latent_controller.load_pretrained``)
is evaluated. Output in ``--out``: ``metrics.json``, ``metrics.md`` and PNG plots (plus
``demo.mp4``, ``demo.gif`` and ``demo.png`` with ``--video``). Durations and counts live in
:class:`~latent_controller.evaluation.config.EvalConfig` (``--quick``: ``EvalConfig.quick()``).

A thin shim over the :mod:`latent_controller.evaluation` package, which holds the episode runner,
the measures, targets, plots and the report; its public names are importable from here too.
"""

from __future__ import annotations

import sys

from latent_controller.evaluation import *  # noqa: F401,F403  (the public names, as before)
from latent_controller.evaluation.cli import main

if __name__ == "__main__":
    sys.exit(main())
