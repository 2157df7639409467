"""Headless playback: a timed key script played offscreen into an MP4, with the status line drawn
on every frame (:func:`record`)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from latent_controller.playground.script import KeyEvent, ScriptPlayer
from latent_controller.playground.session import PlaySession


SEPARATOR = "  |  "  # where a status line too long for the frame is wrapped


def draw_status(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` with ``text`` on a dark band along its bottom edge, wrapped at ``SEPARATOR`` to
    the frame's width (Pillow: MuJoCo's offscreen renderer has no text overlay)."""
    from PIL import Image, ImageDraw, ImageFont

    img = Image.fromarray(np.ascontiguousarray(frame))
    draw = ImageDraw.Draw(img, "RGBA")
    try:
        font = ImageFont.load_default(size=max(9, img.height // 36))
    except TypeError:  # Pillow < 10.1: one bitmap size
        font = ImageFont.load_default()
    lines: list[str] = []
    for part in text.split(SEPARATOR):
        joined = lines[-1] + SEPARATOR + part if lines else part
        if lines and draw.textlength(joined, font=font) <= img.width - 12:
            lines[-1] = joined
        else:
            lines.append(part)
    top, bottom = draw.textbbox((0, 0), "Ag", font=font)[1::2]
    step = bottom - top + 4
    y0 = img.height - step * len(lines) - 4
    draw.rectangle((0, y0, img.width, img.height), fill=(0, 0, 0, 160))
    for i, line in enumerate(lines):
        draw.text((6, y0 + 4 + i * step - top), line, font=font, fill=(255, 255, 255, 255))
    return np.asarray(img)


def record(session: PlaySession, events: list[KeyEvent], seconds: float, out: str | os.PathLike) -> dict:
    """Play ``events`` for ``seconds`` of playback time into the MP4 ``out``; one frame per control
    step. Keys due at a frame's time are pressed before its step; a paused session keeps
    recording the same picture (playback time runs on, the simulation does not)."""
    from latent_controller.evaluation.video import mp4_writer

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    player = ScriptPlayer(events)
    n = max(1, int(round(seconds / session.dt)))
    fps = int(round(1.0 / session.dt))
    with mp4_writer(out, fps) as writer:
        for k in range(n):
            for ev in player.due(k * session.dt):
                session.press(ev.key)
            session.tick()
            writer.append_data(draw_status(session.render(), session.status_line()))
    if player.remaining:
        print(f"{player.remaining} key(s) of the script come after --seconds {seconds:g} and were not played",
              file=sys.stderr)
    return {"video": str(out), "frames": n, "fps": fps, "falls": session.falls, "keys": len(events) - player.remaining,
            "status": session.status_line()}
