"""make_collector: the config picks the collector; Ray stays optional (never imported unless asked for)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from latent_controller.collector import VectorEnvCollector
from latent_controller.collector_factory import make_collector
from latent_controller.config import ConfigError, load_config

ROOT = Path(__file__).resolve().parents[1]


def test_local_collector_from_the_config():
    cfg = load_config(None, {"collection.num_envs": 2, "seed": 5})
    col = make_collector(cfg)
    try:
        assert isinstance(col, VectorEnvCollector) and col.num_envs == 2
        assert col.rng.bit_generator.state == np.random.default_rng(5).bit_generator.state
    finally:
        col.close()


def test_collector_keys_are_checked():
    with pytest.raises(ConfigError, match="collection.collector .* 'spark'"):
        load_config(None, {"collection.collector": "spark"})
    with pytest.raises(ConfigError, match="collection.overlap .* 'yes'"):
        load_config(None, {"collection.overlap": "yes"})
    cfg = load_config(None, {"collection.collector": "ray"})
    with pytest.raises(ValueError, match="needs the controller"):
        make_collector(cfg)


def test_ray_missing_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails as if it were not installed
    monkeypatch.delitem(sys.modules, "latent_controller.ray_collector", raising=False)
    cfg = load_config(None, {"collection.collector": "ray"})
    with pytest.raises(ImportError, match=r"pip install -e '\.\[ray\]'"):
        make_collector(cfg, controller=object())


def test_default_modules_do_not_import_ray():
    code = ("import sys, latent_controller.train, latent_controller.trainer, latent_controller.collector_factory, "
            "latent_controller.evaluate, tasks.cli; print(sorted(m for m in sys.modules if m.split('.')[0] == 'ray'))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
