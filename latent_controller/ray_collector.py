"""Experience collection on Ray actors (one machine or a cluster), behind the :class:`Collector` interface.

Each of ``num_workers`` actors holds its own :class:`VectorEnvCollector` (built on the actor by a
picklable ``collector_factory(seed=...)``) and its own policy object. The policy runs *on the
actor*: every :meth:`RayCollector.collect` call takes the learner's current weights
(``weights_fn()``, by default ``LatentController.checkpoint``), puts them in Ray's object store
once and hands the same reference to every actor (one copy per node), which loads them into its
:class:`ControllerPolicy` and runs ``LatentController.explore`` with its own torch RNG. The action
noise and prior choice come from the actor's collector RNG, as in the local collector; with one
worker and the same seed the transitions are the local collector's.

Faults: an actor that dies (or hangs past ``timeout_s``) is replaced by a fresh one with a new
seed drawn from ``rng`` and the env attributes set so far; its share of the collection is run
again. What it had gathered is dropped whole: segments only leave an actor in a finished
``collect``, so the learner never sees a partial segment. An exception raised by the env or the
policy is a bug, not a fault, and propagates.

Overlap (``overlap=True``): ``collect`` returns the batch launched by the previous call (gathered
with the weights of one update earlier) and launches the next one, so the actors simulate while
the learner updates; ``stats["policy_lag"]`` is the mean lag in iterations (0 without overlap).
"""

from __future__ import annotations

import math
import os
import time
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import ray
import ray.exceptions as rex

from latent_controller.collector import CollectResult, PolicyFn, VectorEnvCollector, merge_results

WORKER_SEED_STRIDE = 1_000_003  # worker k uses seed + k * stride (worker 0: the run's seed, as locally)
# the actor (or its node, or the object holding its result) is gone: restart it and collect again
FAULTS = (rex.RayActorError, rex.WorkerCrashedError, rex.NodeDiedError, rex.ObjectLostError, rex.OutOfMemoryError)


class ControllerPolicy:
    """Collection policy on a worker: a ``LatentController`` rebuilt from broadcast checkpoint
    weights (``LatentController.checkpoint()``), sampled with ``explore`` on the CPU."""

    def __init__(self) -> None:
        self.controller: Any = None

    def load(self, payload: dict[str, Any]) -> None:
        from latent_controller.controller import LatentController

        if self.controller is None:
            self.controller = LatentController.from_checkpoint(payload, "cpu")
        else:
            self.controller.load_state_dict(payload["networks"])

    def __call__(self, obs: np.ndarray, use_prior: np.ndarray) -> np.ndarray:
        import torch

        sd = self.controller.state_dim
        o = torch.from_numpy(np.asarray(obs, dtype=np.float32))
        return self.controller.explore(o[:, :sd], o[:, sd:], torch.from_numpy(np.asarray(use_prior, bool))).numpy()


@ray.remote
class _Worker:
    """One actor: its own envs (a local collector) and policy; one core."""

    def __init__(self, collector_factory: Callable[..., VectorEnvCollector], seed: int, policy_cls: type,
                 env_attrs: dict[str, Any]) -> None:
        import torch

        from latent_controller.threads import limit_threads

        limit_threads(1)
        torch.manual_seed(seed)  # the policy's latent noise
        self.collector = collector_factory(seed=seed)
        for name, value in env_attrs.items():
            self.collector.set_env_attr(name, value)
        self.policy = policy_cls()
        self.version: int | None = None

    def pid(self) -> int:
        return os.getpid()

    def collect(self, payload: Any, version: int, n_steps: int) -> CollectResult:
        if version != self.version:  # new weights (a restarted actor loads them too)
            self.policy.load(payload)
            self.version = version
        return self.collector.collect(self.policy, n_steps)

    def get_attr(self, name: str) -> Any:
        return self.collector.get_attr(name)

    def set_env_attr(self, name: str, value: Any) -> None:
        self.collector.set_env_attr(name, value)


@dataclass
class _Batch:
    """One launched collection: a result reference per worker and what to run again on a restart."""

    refs: list[Any]
    payload: Any  # ObjectRef of the weights (kept alive while the batch is)
    version: int
    share: int  # transitions asked of each worker


class RayCollector:
    """:class:`~latent_controller.collector.Collector` over ``num_workers`` Ray actors (see the
    module docstring). ``collect(policy_fn, n)``'s ``policy_fn`` is the learner's in-process
    policy and is not called: the actors run ``policy_cls`` loaded with ``weights_fn()``.

    ``address``: where to find Ray when it is not initialised yet (``None``: ``RAY_ADDRESS`` or a
    new local Ray; ``"auto"``: the cluster this node belongs to); the collector then shuts Ray
    down in :meth:`close`. ``rng`` seeds restarted workers (the trainer checkpoints its state).
    ``timeout_s`` bounds a collection before its worker counts as hung; ``startup_timeout_s`` bounds
    the first start of the actors.
    """

    def __init__(
        self,
        collector_factory: Callable[..., VectorEnvCollector],
        num_workers: int,
        weights_fn: Callable[[], Any],
        policy_cls: type = ControllerPolicy,
        seed: int = 0,
        address: str | None = None,
        overlap: bool = False,
        prefetch_steps: int | None = None,
        timeout_s: float | None = 600.0,
        max_restarts: int = 3,
        startup_timeout_s: float | None = 600.0,
    ) -> None:
        if not isinstance(num_workers, int) or num_workers < 1:
            raise ValueError(f"num_workers must be a positive integer, got {num_workers!r}")
        self._owns_ray = not ray.is_initialized()
        new_local = self._owns_ray and address is None and not os.environ.get("RAY_ADDRESS")
        if self._owns_ray:
            ray.init(address=address, include_dashboard=False if new_local else None)
        cpus = ray.cluster_resources().get("CPU", 0.0)
        if cpus < num_workers:
            msg = f"num_workers={num_workers} Ray actors need one CPU each; this Ray cluster has {cpus:g}"
            if new_local:  # nothing will add CPUs: the actors would wait forever
                self.close()
                raise ValueError(msg + " (lower --num-workers or join a cluster with --ray-address)")
            warnings.warn(msg + ": the others wait until the cluster grows", stacklevel=2)
        self.num_workers = num_workers
        self.rng = np.random.default_rng(seed)
        self.restarts = 0  # over the collector's life
        self._factory = collector_factory
        self._weights_fn = weights_fn
        self._policy_cls = policy_cls
        self._overlap = bool(overlap)
        self._prefetch_steps = prefetch_steps
        self._timeout_s = timeout_s
        self._startup_timeout_s = startup_timeout_s
        self._max_restarts = int(max_restarts)
        self._env_attrs: dict[str, Any] = {}
        self._attr_calls: list[tuple[int, Any, Any]] = []  # (worker, actor, ref) not yet confirmed
        self._version = 0
        self._inflight: _Batch | None = None
        self.actors = [self._spawn(seed + k * WORKER_SEED_STRIDE) for k in range(num_workers)]
        try:  # start-up errors (a wrong env id, a missing package on a node) surface here, named;
            # on its own clock: a loaded machine can take over a minute to import and build the envs
            ray.get([a.pid.remote() for a in self.actors], timeout=startup_timeout_s)
        except Exception as err:
            self.close()
            raise RuntimeError(f"Ray collector workers failed to start: {err}") from err

    # ------------------------------------------------------------------ workers
    def _spawn(self, seed: int) -> Any:
        return _Worker.options(num_cpus=1, max_restarts=0, max_task_retries=0).remote(
            self._factory, int(seed), self._policy_cls, dict(self._env_attrs))

    def _restart(self, k: int) -> None:
        try:
            ray.kill(self.actors[k], no_restart=True)
        except Exception:  # already gone
            pass
        self.actors[k] = self._spawn(int(self.rng.integers(2**31 - 1)))
        self.restarts += 1
        try:  # its start-up is not collection time: a fresh actor imports and builds its envs first
            ray.get(self.actors[k].pid.remote(), timeout=self._startup_timeout_s)
        except Exception:  # one that cannot start fails its next task and is retried like any fault
            pass

    def _settle_attrs(self) -> None:
        """Confirm the queued ``set_env_attr`` calls; an actor found dead is restarted (with the attrs)."""
        calls, self._attr_calls = self._attr_calls, []
        for k, actor, ref in calls:
            try:
                ray.get(ref, timeout=self._timeout_s)
            except (*FAULTS, rex.GetTimeoutError):
                if self.actors[k] is actor:
                    self._restart(k)

    # ------------------------------------------------------------------ collection
    def _launch(self, payload: Any, version: int, n_steps: int) -> _Batch:
        self._settle_attrs()
        share = max(1, math.ceil(n_steps / self.num_workers))
        return _Batch([a.collect.remote(payload, version, share) for a in self.actors], payload, version, share)

    def _finish(self, batch: _Batch) -> list[CollectResult]:
        """Every worker's result of ``batch``; dead or hung workers are restarted and run their share again."""
        pending = {ref: k for k, ref in enumerate(batch.refs)}
        results: list[CollectResult | None] = [None] * self.num_workers
        tries = [0] * self.num_workers
        deadline = None if self._timeout_s is None else time.monotonic() + self._timeout_s

        def retry(k: int, why: object) -> None:
            nonlocal deadline
            tries[k] += 1
            if tries[k] > self._max_restarts:
                raise RuntimeError(f"Ray collector worker {k} failed {tries[k]} times in one collect; last: {why}")
            self._restart(k)
            pending[self.actors[k].collect.remote(batch.payload, batch.version, batch.share)] = k
            if deadline is not None:  # the restarted share gets the full time again
                deadline = time.monotonic() + self._timeout_s

        while pending:
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=left)
            if not ready:  # past the deadline: the unfinished workers are hung
                for ref, k in list(pending.items()):
                    del pending[ref]
                    retry(k, f"no result within {self._timeout_s} s")
                deadline = time.monotonic() + self._timeout_s
                continue
            k = pending.pop(ready[0])
            try:
                results[k] = ray.get(ready[0])
            except FAULTS as err:
                retry(k, err)
        return [r for r in results if r is not None]

    def collect(self, policy_fn: PolicyFn | None, n_steps: int) -> CollectResult:
        """At least ``n_steps`` transitions from the workers (``policy_fn`` is not called: see the class)."""
        self._version += 1
        payload = ray.put(self._weights_fn())
        parts: list[tuple[CollectResult, int]] = []  # (result, policy lag in iterations)
        restarts = self.restarts
        if self._inflight is not None:
            batch, self._inflight = self._inflight, None
            parts += [(r, self._version - batch.version) for r in self._finish(batch)]
        have = sum(r.n_transitions for r, _ in parts)
        if have < n_steps:  # the first call, no overlap, or more asked than was prefetched (warm-up)
            parts += [(r, 0) for r in self._finish(self._launch(payload, self._version, n_steps - have))]
        if self._overlap:
            self._inflight = self._launch(payload, self._version, self._prefetch_steps or n_steps)
        res = merge_results([r for r, _ in parts])
        res.stats["policy_lag"] = sum(r.n_transitions * lag for r, lag in parts) / max(res.n_transitions, 1)
        res.stats["worker_restarts"] = float(self.restarts - restarts)
        return res

    # ------------------------------------------------------------------ env attributes
    def get_attr(self, name: str) -> Any:
        """An attribute of the first env: the value last set through :meth:`set_env_attr`, else worker 0's."""
        if name in self._env_attrs:
            return self._env_attrs[name]
        for _ in range(self._max_restarts + 1):
            try:
                return ray.get(self.actors[0].get_attr.remote(name), timeout=self._timeout_s)
            except FAULTS:
                self._restart(0)
        raise RuntimeError(f"Ray collector worker 0 kept failing while reading env attribute {name!r}")

    def set_env_attr(self, name: str, value: Any) -> None:
        """Set an attribute of every env of every worker, and of the workers started after a fault.
        The calls queue behind a running collection (they apply from the next one) and never block."""
        self._env_attrs[name] = value
        self._attr_calls += [(k, a, a.set_env_attr.remote(name, value)) for k, a in enumerate(self.actors)]

    def close(self) -> None:
        """Stop the workers (a collection in flight is dropped); shut Ray down if this collector started it."""
        self._inflight = None
        for actor in getattr(self, "actors", []):
            try:
                ray.kill(actor, no_restart=True)
            except Exception:  # already gone
                pass
        self.actors = []
        if self._owns_ray and ray.is_initialized():
            ray.shutdown()
