"""Muscle length ranges by sampling random joint configurations, cached on disk.

MuJoCo's own length-range computation simulates every muscle (slow, may not converge).  Here a
tendon-only model of the character is posed at ``N_SAMPLES`` random joint configurations (uniform
within the joint ranges, a quarter of the coordinates snapped to a limit so the extremes are
reached) and only kinematics + tendon lengths are evaluated; the min / max per muscle, widened by
``MARGIN`` of the range on each side, is the length range.

The result is cached as JSON in ``$FREEMUSCO_CACHE_DIR`` (default ``~/.cache/freemusco``), keyed
by the spec's content hash, the builder version and the sampling settings, and written
atomically (temporary file + ``os.replace``).  An unwritable cache directory only costs a warning.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import warnings
from pathlib import Path

import mujoco
import numpy as np

from .mjcf import BUILDER_VERSION, spec_to_mjcf
from .spec import CharacterSpec, mirror_name

__all__ = ["get_lengthranges", "sample_lengthranges", "cache_dir", "cache_path", "N_SAMPLES", "MARGIN"]

N_SAMPLES = 4000
MARGIN = 0.01
LR_VERSION = "2"


def cache_dir() -> Path:
    env = os.environ.get("FREEMUSCO_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "freemusco"


def _key(spec: CharacterSpec, n_samples: int) -> str:
    s = f"{spec.content_hash}|builder={BUILDER_VERSION}|lr={LR_VERSION}|n={n_samples}|margin={MARGIN}"
    return hashlib.sha256(s.encode()).hexdigest()


def cache_path(spec: CharacterSpec, n_samples: int = N_SAMPLES) -> Path:
    return cache_dir() / f"lengthrange-{spec.name}-{_key(spec, n_samples)[:24]}.json"


def sample_lengthranges(spec: CharacterSpec, n_samples: int = N_SAMPLES, seed: int = 0) -> dict[str, tuple[float, float]]:
    """Sample tendon lengths over random joint configurations (no caching)."""
    model = mujoco.MjModel.from_xml_string(spec_to_mjcf(spec))  # tendons only
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    hinge = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    adr = model.jnt_qposadr[hinge]
    lo, hi = model.jnt_range[hinge, 0], model.jnt_range[hinge, 1]
    u = rng.random((n_samples, len(hinge)))
    snap = rng.random((n_samples, len(hinge))) < 0.25
    u = np.where(snap, np.round(u), u)
    q = lo + u * (hi - lo)
    # the rest pose and the zero pose are always included
    base = spec.rest_qpos(model)
    lengths = np.empty((n_samples + 2, model.ntendon))
    for i in range(n_samples + 2):
        data.qpos[:] = base
        if i < n_samples:
            data.qpos[adr] = q[i]
        elif i == n_samples + 1:
            data.qpos[adr] = np.clip(0.0, lo, hi)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_tendon(model, data)
        lengths[i] = data.ten_length
    lmin, lmax = lengths.min(0), lengths.max(0)
    pad = MARGIN * (lmax - lmin) + 1e-6
    out = {}
    for m in spec.muscles:
        t = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, m.name)
        out[m.name] = (float(lmin[t] - pad[t]), float(lmax[t] + pad[t]))
    # mirrored twins get the union of both sides' ranges, so the two sides stay identical
    for n in list(out):
        tw = mirror_name(n)
        if tw != n and tw in out:
            lo_, hi_ = min(out[n][0], out[tw][0]), max(out[n][1], out[tw][1])
            out[n] = out[tw] = (lo_, hi_)
    return out


def get_lengthranges(spec: CharacterSpec, n_samples: int = N_SAMPLES) -> dict[str, tuple[float, float]]:
    """Length ranges for every muscle of ``spec``, from the cache or sampled and cached."""
    path = cache_path(spec, n_samples)
    names = spec.muscle_names
    try:
        data = json.loads(path.read_text())
        lr = {k: (float(v[0]), float(v[1])) for k, v in data["muscles"].items()}
        if data.get("content_hash") == spec.content_hash and set(lr) == set(names) and all(
                lo < hi for lo, hi in lr.values()):
            return lr
    except (OSError, ValueError, KeyError, TypeError):
        pass
    lr = sample_lengthranges(spec, n_samples)
    payload = {
        "name": spec.name,
        "content_hash": spec.content_hash,
        "builder_version": BUILDER_VERSION,
        "n_samples": n_samples,
        "muscles": {k: list(v) for k, v in lr.items()},
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as f:
                json.dump(payload, f, indent=1)
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
    except OSError as e:
        warnings.warn(f"could not write length-range cache {path}: {e}")
    return lr
