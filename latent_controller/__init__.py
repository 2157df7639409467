"""Latent controller for FreeMusco: a ControlVAE-style prior/posterior/decoder trained by
back-propagation through a learned world model (see ``docs/design.md``)."""

from latent_controller.controller import LatentController

__all__ = ["LatentController"]
