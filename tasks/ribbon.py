"""Follow a ribbon-shaped closed path on the latent action space: ``FreeMusco/<Character>Ribbon-v0``.

## Task
At reset a figure-eight ("ribbon") is laid on the floor: a lemniscate of Bernoulli
(``x = a cos t / (1 + sin² t)``, ``y = a sin t cos t / (1 + sin² t)``) or of Gerono
(``x = a sin t``, ``y = a sin t cos t``), with half-width ``a`` drawn from ``size``, randomly
mirrored, starting at its crossing point under the character, with its start tangent at
``orientation`` (rad, random in the config range) from the character's initial heading. It is
sampled as waypoints ``waypoint_spacing`` apart (arc length) and closed (the last waypoint joins the
first). The character must walk once around it.

Progress is the arc length ``s`` of the character's projection onto the path polyline, searched
only ``search_window`` segments ahead of the current segment (so cutting across the crossing
does not count) and never decreasing. ``lap_fraction = s / L``; the lap is complete (terminated,
``info["lap_complete"]``) once less than ``finish_tolerance`` is left.

## Action space
``Box(-1, 1, (latent_dim,), float32)``: a latent for the decoder (see ``latent_controller.wrappers``).

## Observation space
``Box(-inf, inf, (state_dim + 2 * lookahead,), float32)``: the character state features, then the
next ``lookahead`` (4) waypoints after the current progress, relative to the character in its
heading frame, ``[x1, y1, x2, y2, ...]`` (metres; x forward, y left).

## Reward
``progress_weight * Δs - distance_weight * |p - next target| - deviation_weight * lateral_deviation
+ alive_bonus`` per step, plus ``lap_bonus`` when the lap completes and minus ``fall_penalty`` on a
fall.

## Info
``lateral_deviation`` (m: distance from the root to the whole path polyline), ``mean_deviation``
(its mean so far this episode), ``lap_fraction`` (fraction of the path completed, in [0, 1],
non-decreasing), ``progress`` (m), ``path_length`` (m), ``lap_complete``, ``next_target`` (world
xy), ``target_distance`` (m), plus the base keys (``time``, ``root_xy``, ``heading``, ``fallen``, ...).
``env.unwrapped.path`` is the :class:`RibbonPath`.

All settings: ``configs/tasks/ribbon.yaml``. Command line: ``python -m tasks.ribbon --help``.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from tasks.base import LatentTaskEnv, load_task_config, sphere_marker

SHAPES = ("bernoulli", "gerono")


def lemniscate(shape: str, size: float, n: int = 2000) -> np.ndarray:
    """``n`` points of a figure-eight of half-width ``size`` starting at its crossing point (the
    origin), one full turn, not closed (the first point is not repeated)."""
    t = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    if shape == "bernoulli":
        t = t + math.pi / 2  # crossing at t = pi/2
        d = 1.0 + np.sin(t) ** 2
        pts = np.stack([size * np.cos(t) / d, size * np.sin(t) * np.cos(t) / d], 1)
    elif shape == "gerono":
        pts = np.stack([size * np.sin(t), size * np.sin(t) * np.cos(t)], 1)
    else:
        raise ValueError(f"unknown ribbon shape {shape!r} (valid: {', '.join(SHAPES)})")
    pts[0] = 0.0
    return pts


def resample_closed(points: np.ndarray, spacing: float) -> np.ndarray:
    """Resample a closed polyline at (nearly) equal arc-length steps of about ``spacing``."""
    closed = np.vstack([points, points[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(8, int(round(cum[-1] / spacing)))
    s = np.linspace(0.0, cum[-1], n, endpoint=False)
    return np.stack([np.interp(s, cum, closed[:, 0]), np.interp(s, cum, closed[:, 1])], 1)


class RibbonPath:
    """A closed polyline of waypoints with arc-length bookkeeping and point-to-path distances."""

    def __init__(self, points: np.ndarray) -> None:
        self.points = np.asarray(points, dtype=np.float64)
        if self.points.ndim != 2 or self.points.shape[1] != 2 or len(self.points) < 3:
            raise ValueError(f"a path needs at least 3 points (N, 2), got {self.points.shape}")
        self.a = self.points
        self.b = np.roll(self.points, -1, axis=0)
        self.d = self.b - self.a
        self.seg_len = np.linalg.norm(self.d, axis=1)
        self.seg_len2 = np.maximum(self.seg_len**2, 1e-12)
        self.cum = np.concatenate([[0.0], np.cumsum(self.seg_len)])  # arc length at vertex i (cum[N] = L)
        self.length = float(self.cum[-1])

    @property
    def n(self) -> int:
        return len(self.points)

    def _project(self, xy: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = np.asarray(xy, dtype=np.float64)
        t = np.clip(((p - self.a[idx]) * self.d[idx]).sum(1) / self.seg_len2[idx], 0.0, 1.0)
        foot = self.a[idx] + t[:, None] * self.d[idx]
        return t, np.linalg.norm(p - foot, axis=1), foot

    def distance(self, xy: np.ndarray) -> float:
        """Distance from ``xy`` to the whole (closed) polyline."""
        _, dist, _ = self._project(xy, np.arange(self.n))
        return float(dist.min())

    def project(self, xy: np.ndarray, first: int = 0, count: int | None = None) -> tuple[float, int, float]:
        """Nearest point of segments ``first .. first+count-1`` (no wrap past the last): returns
        ``(arc length s, segment index, distance)``."""
        last = self.n if count is None else min(self.n, first + count)
        idx = np.arange(max(0, first), last)
        t, dist, _ = self._project(xy, idx)
        k = int(np.argmin(dist))
        seg = int(idx[k])
        return float(self.cum[seg] + t[k] * self.seg_len[seg]), seg, float(dist[k])

    def point_at(self, s: float) -> np.ndarray:
        """The point at arc length ``s`` (wrapping around the loop)."""
        s = float(s) % self.length
        seg = int(np.searchsorted(self.cum, s, side="right") - 1)
        seg = min(max(seg, 0), self.n - 1)
        t = (s - self.cum[seg]) / max(self.seg_len[seg], 1e-12)
        return self.a[seg] + t * self.d[seg]

    def next_index(self, s: float) -> int:
        """Index of the first waypoint strictly after arc length ``s`` (``n`` wraps to 0)."""
        return int(np.searchsorted(self.cum, s, side="right"))

    @classmethod
    def figure_eight(cls, shape: str, size: float, origin: np.ndarray, start_angle: float, mirror: bool = False,
                     spacing: float = 0.5) -> "RibbonPath":
        """A figure-eight starting at ``origin`` with its start tangent pointing at ``start_angle``."""
        pts = lemniscate(shape, size)
        if mirror:
            pts[:, 1] *= -1
        pts = resample_closed(pts, spacing)
        tangent = pts[1] - pts[0]
        rot = start_angle - math.atan2(tangent[1], tangent[0])
        c, s = math.cos(rot), math.sin(rot)
        pts = pts @ np.array([[c, s], [-s, c]]) + np.asarray(origin, dtype=np.float64)
        return cls(pts)


class RibbonEnv(LatentTaskEnv):
    """Walk once around a random figure-eight path; see the module docstring."""

    task_name = "ribbon"

    def __init__(self, character: str = "chimanoid", checkpoint: Any = None, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        lookahead = int(load_task_config("ribbon", character, kwargs)["lookahead"])
        if lookahead < 1:
            raise ValueError(f"lookahead must be >= 1, got {lookahead}")
        self.task_obs_dim = 2 * lookahead
        super().__init__(character=character, checkpoint=checkpoint, render_mode=render_mode, **kwargs)
        c = self.config
        self.lookahead = lookahead
        shapes = [c["shapes"]] if isinstance(c["shapes"], str) else list(c["shapes"])
        for s in shapes:
            if s not in SHAPES:
                raise ValueError(f"unknown ribbon shape {s!r} (valid: {', '.join(SHAPES)})")
        self.shapes = shapes
        self.path: RibbonPath | None = None
        self.progress = 0.0
        self.segment = 0

    # ------------------------------------------------------------------ path
    def make_path(self, shape: str | None = None, size: float | None = None, orientation: float | None = None,
                  mirror: bool | None = None) -> RibbonPath:
        c, rng = self.config, self.np_random
        shape = shape or self.shapes[int(rng.integers(len(self.shapes)))]
        size = float(size if size is not None else rng.uniform(*c["size"]))
        orientation = float(orientation if orientation is not None else rng.uniform(*c["orientation"]))
        mirror = bool(mirror if mirror is not None else (c["mirror"] and rng.random() < 0.5))
        self.path_params = {"shape": shape, "size": size, "orientation": orientation, "mirror": mirror}
        return RibbonPath.figure_eight(shape, size, self.root_xy, self.yaw + orientation, mirror,
                                       float(c["waypoint_spacing"]))

    def targets(self) -> np.ndarray:
        """The next ``lookahead`` waypoints (world xy) after the current progress."""
        k = self.path.next_index(self.progress)
        return self.path.points[(k + np.arange(self.lookahead)) % self.path.n]

    def _update_progress(self) -> float:
        """Advance the progress with the root's projection onto the segments ahead; returns Δs."""
        s, seg, _ = self.path.project(self.root_xy, self.segment, int(self.config["search_window"]))
        ds = 0.0
        if s > self.progress:
            ds = s - self.progress
            self.progress, self.segment = s, seg
        if self.path.length - self.progress < float(self.config["finish_tolerance"]):
            ds += self.path.length - self.progress
            self.progress, self.segment = self.path.length, self.path.n - 1
        return ds

    # ------------------------------------------------------------------ hooks
    def _task_reset(self, options: Mapping[str, Any]) -> dict[str, Any]:
        """``options`` may fix the path: ``path`` (an (N, 2) array of world waypoints) or any of
        ``shape``, ``size``, ``orientation``, ``mirror``."""
        if options.get("path") is not None:
            self.path = RibbonPath(np.asarray(options["path"], dtype=np.float64))
            self.path_params = {"shape": "custom"}
        else:
            self.path = self.make_path(options.get("shape"), options.get("size"), options.get("orientation"),
                                       options.get("mirror"))
        self.progress, self.segment = 0.0, 0
        self._dev_sum, self._dev_n = 0.0, 0
        self._update_progress()
        dev = self.path.distance(self.root_xy)
        return self._task_info(dev, float(np.hypot(*(self.targets()[0] - self.root_xy))))

    def _task_obs(self) -> np.ndarray:
        return self.to_heading_frame(self.targets()).reshape(-1).astype(np.float32)

    def _task_step(self) -> tuple[float, bool, dict[str, Any]]:
        c = self.config
        ds = self._update_progress()
        complete = self.progress >= self.path.length
        dist = float(np.hypot(*(self.targets()[0] - self.root_xy)))
        dev = self.path.distance(self.root_xy)
        reward = (float(c["progress_weight"]) * ds - float(c["distance_weight"]) * dist
                  - float(c["deviation_weight"]) * dev + float(c["alive_bonus"]))
        if complete:
            reward += float(c["lap_bonus"])
        self._dev_sum += dev
        self._dev_n += 1
        return reward, complete, self._task_info(dev, dist)

    def _task_info(self, dev: float, dist: float) -> dict[str, Any]:
        return {"lateral_deviation": dev, "mean_deviation": self._dev_sum / max(self._dev_n, 1) if self._dev_n else dev,
                "lap_fraction": self.progress / self.path.length, "progress": self.progress,
                "path_length": self.path.length, "lap_complete": self.progress >= self.path.length,
                "next_target": self.targets()[0].copy(), "target_distance": dist}

    def render_markers(self) -> list[dict[str, Any]]:
        marks = [sphere_marker(p, 0.04, (0.2, 0.5, 1.0, 0.6)) for p in self.path.points]
        marks += [sphere_marker(p, 0.12 - 0.02 * i, (1.0, 0.3, 0.1, 0.8)) for i, p in enumerate(self.targets())]
        return marks


def main(argv=None):
    from tasks.cli import main as _main

    return _main("ribbon", argv)


if __name__ == "__main__":
    from tasks.cli import run_cli

    run_cli("ribbon")
