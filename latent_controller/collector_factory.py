"""The collector a training config asks for: ``collection.collector`` ``local`` or ``ray``.

Ray is an optional extra (``pip install -e .[ray]``): it is imported only when a config asks for it.
"""

from __future__ import annotations

import functools
from typing import Any, Mapping

from latent_controller.collector import Collector, VectorEnvCollector

COLLECTORS = ("local", "ray")


def make_collector(config: Mapping[str, Any], controller: Any = None) -> Collector:
    """Build the collector of a full training config. ``controller`` (a ``LatentController``) is
    the learner's: the Ray workers run its weights, taken at every ``collect``."""
    col, env = config["collection"], config["env"]
    kind = col["collector"]
    seed, workers = int(config["seed"]), int(col["num_workers"])
    envs = functools.partial(VectorEnvCollector.from_id, env["id"], num_envs=int(col["num_envs"]),
                             env_kwargs=env["kwargs"], action_noise=float(col["action_noise"]),
                             prior_prob=float(col["prior_prob"]))
    if kind == "local":
        return envs(num_workers=workers, seed=seed)
    if kind != "ray":
        raise ValueError(f"collection.collector must be one of {COLLECTORS}, got {kind!r}")
    if controller is None:
        raise ValueError("collection.collector 'ray' needs the controller whose weights the workers run")
    try:
        from latent_controller.ray_collector import RayCollector
    except ImportError as err:
        raise ImportError(f"collection.collector 'ray' needs Ray: pip install -e '.[ray]' ({err})") from err
    # each worker steps collection.num_envs envs in its own process (envs(seed=...) runs there)
    return RayCollector(envs, workers, controller.checkpoint, seed=seed, address=col["ray_address"],
                        overlap=bool(col["overlap"]), prefetch_steps=int(col["steps_per_iteration"]))
