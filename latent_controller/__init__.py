"""Latent controller for FreeMusco: a ControlVAE-style prior/posterior/decoder trained by
back-propagation through a learned world model (see ``docs/design.md``)."""

from __future__ import annotations

from pathlib import Path

from latent_controller.controller import LatentController

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"


def pretrained_path(name: str) -> Path:
    """Where the shipped controller of character ``name`` lives (it may not exist)."""
    return PRETRAINED_DIR / f"{name}.pt"


def load_pretrained(name: str, map_location: str = "cpu") -> LatentController:
    """The shipped controller ``latent_controller/pretrained/<name>.pt``.

    A missing file raises ``FileNotFoundError`` naming the path and the command that trains one.
    """
    path = pretrained_path(name)
    if not path.is_file():
        raise FileNotFoundError(
            f"no pretrained controller for '{name}' at {path}; train one with "
            f"`python -m latent_controller.train --config configs/latent/{name}.yaml --out runs/{name}` "
            f"then `python -m latent_controller.export runs/{name} {path}` (or pass a checkpoint path explicitly)"
        )
    return LatentController.load(path, map_location=map_location)


def load_controller(character: str | None, checkpoint: str | Path | None) -> tuple[LatentController, str]:
    """The controller a command line was pointed at: ``checkpoint`` when given, else the shipped
    one of ``character``; with a label for reports (the path, or ``pretrained:<character>``)."""
    if checkpoint:
        return LatentController.load(checkpoint), str(checkpoint)
    if not character:
        raise ValueError("give a character or a checkpoint")
    return load_pretrained(character), f"pretrained:{character}"


__all__ = ["LatentController", "load_controller", "load_pretrained", "pretrained_path", "PRETRAINED_DIR"]
