"""A small CMA-ES (Hansen's (mu/mu_w, lambda) form with rank-one and rank-mu updates and
cumulative step-size adaptation), ask / tell, for black-box searches over a few goal values
(the cost-of-transport posture search). Minimises; numpy only; seeded.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


def default_popsize(n: int) -> int:
    """CMA-ES's default population for ``n`` variables: ``4 + floor(3 ln n)``."""
    return 4 + int(3 * math.log(n))


class CMAES:
    """Minimise a function of ``n`` variables: ``xs = es.ask()``, evaluate each, ``es.tell(xs, fs)``.

    ``mean0`` is the start point, ``sigma0`` the initial step size (in the variables' units; scale
    them to a unit box first), ``popsize`` defaults to ``4 + floor(3 ln n)``. ``best_x`` / ``best_f``
    hold the best point told so far (``None`` / inf until a finite value is told)."""

    def __init__(self, mean0: ArrayLike, sigma0: float, popsize: int | None = None, seed: int | None = None) -> None:
        m = np.asarray(mean0, dtype=float).reshape(-1)
        if m.size < 1 or not np.isfinite(m).all():
            raise ValueError(f"mean0 must be a non-empty finite vector, got {mean0!r}")
        if not (math.isfinite(sigma0) and sigma0 > 0):
            raise ValueError(f"sigma0 must be a finite number > 0, got {sigma0!r}")
        n = m.size
        if popsize is not None and (isinstance(popsize, bool) or not isinstance(popsize, (int, np.integer))):
            raise ValueError(f"popsize must be an integer >= 2, got {popsize!r}")
        lam = int(popsize) if popsize is not None else default_popsize(n)
        if lam < 2:
            raise ValueError(f"popsize must be >= 2, got {popsize!r}")
        self.n, self.lam, self.mean, self.sigma = n, lam, m, float(sigma0)
        self.mu = lam // 2
        w = math.log(self.mu + 0.5) - np.log(np.arange(1, self.mu + 1))
        self.weights = w / w.sum()
        self.mueff = 1.0 / float(np.sum(self.weights ** 2))
        self.cc = (4 + self.mueff / n) / (n + 4 + 2 * self.mueff / n)
        self.cs = (self.mueff + 2) / (n + self.mueff + 5)
        self.c1 = 2 / ((n + 1.3) ** 2 + self.mueff)
        self.cmu = min(1 - self.c1, 2 * (self.mueff - 2 + 1 / self.mueff) / ((n + 2) ** 2 + self.mueff))
        self.damps = 1 + 2 * max(0.0, math.sqrt((self.mueff - 1) / (n + 1)) - 1) + self.cs
        self.chin = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))
        self.pc, self.ps = np.zeros(n), np.zeros(n)
        self.C = np.eye(n)
        self._B, self._D = np.eye(n), np.ones(n)  # the eigen-decomposition of C, refreshed by ask()
        self.rng = np.random.default_rng(seed)
        self.generation = 0
        self.best_x: np.ndarray | None = None
        self.best_f = math.inf

    def ask(self) -> np.ndarray:
        """``(popsize, n)`` candidate points of this generation."""
        vals, vecs = np.linalg.eigh(self.C)
        self._B, self._D = vecs, np.sqrt(np.maximum(vals, 1e-20))
        z = self.rng.standard_normal((self.lam, self.n))
        return self.mean + self.sigma * (z * self._D) @ self._B.T

    def tell(self, xs: ArrayLike, fs: ArrayLike) -> None:
        """Update from the points of :meth:`ask` and their values (lower is better)."""
        xs, fs = np.asarray(xs, dtype=float), np.asarray(fs, dtype=float)
        if xs.shape != (self.lam, self.n) or fs.shape != (self.lam,):
            raise ValueError(f"tell needs {self.lam} points of {self.n} values and {self.lam} values, "
                             f"got {xs.shape} and {fs.shape}")
        if np.isnan(fs).any():
            raise ValueError("tell got a NaN value: give failed points a large finite value instead")
        order = np.argsort(fs, kind="stable")
        if fs[order[0]] < self.best_f:
            self.best_f, self.best_x = float(fs[order[0]]), xs[order[0]].copy()
        old = self.mean
        y = (xs[order[: self.mu]] - old) / self.sigma
        yw = self.weights @ y
        self.mean = old + self.sigma * yw
        inv_sqrt_c = self._B @ np.diag(1 / self._D) @ self._B.T
        self.ps = (1 - self.cs) * self.ps + math.sqrt(self.cs * (2 - self.cs) * self.mueff) * inv_sqrt_c @ yw
        self.generation += 1
        hsig = (np.linalg.norm(self.ps) / math.sqrt(1 - (1 - self.cs) ** (2 * self.generation))
                < (1.4 + 2 / (self.n + 1)) * self.chin)
        self.pc = (1 - self.cc) * self.pc + hsig * math.sqrt(self.cc * (2 - self.cc) * self.mueff) * yw
        rank_mu = (self.weights[:, None] * y).T @ y
        self.C = ((1 - self.c1 - self.cmu) * self.C + self.c1 * (np.outer(self.pc, self.pc)
                  + (not hsig) * self.cc * (2 - self.cc) * self.C) + self.cmu * rank_mu)
        self.C = (self.C + self.C.T) / 2
        self.sigma *= math.exp((self.cs / self.damps) * (np.linalg.norm(self.ps) / self.chin - 1))
