"""The live window: MuJoCo's passive viewer on a :class:`PlaySession`, stepped in real time
(:func:`run_window`).

Keys arrive as GLFW key codes on the viewer's thread; they are queued and applied on this thread
between control steps. The viewer also binds most letters to its own switches (Q camera, U
actuators, V tendons, R reflection, ...): its visual and render flags are put back every frame,
so those shortcuts do nothing here and the letters are the playground's.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Callable, Sequence

import mujoco
import mujoco.viewer

from latent_controller.playground.keys import glfw_key_name
from latent_controller.playground.script import KeyEvent, ScriptPlayer
from latent_controller.playground.session import PlaySession

MAX_LAG_S = 0.25  # further behind real time than this: drop the backlog instead of racing to catch up
TEXT_EVERY_S = 0.2  # set_texts waits for the viewer's next frame: refresh the status line this often
CHAR_PX = 7.5  # width of a character of the status line at mjFONTSCALE_150 (measured), for wrapping


def _track_root(cam: mujoco.MjvCamera, body: int) -> None:
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = body
    cam.distance = 4.0
    cam.elevation = -12.0
    cam.azimuth = 150.0  # front three-quarter view of a character facing +x


def wrap_status(text: str, max_chars: int, separator: str = "  |  ") -> str:
    """``text`` broken into lines of at most ``max_chars`` (where it can be) at ``separator``."""
    lines: list[str] = []
    for part in text.split(separator):
        if lines and len(lines[-1]) + len(separator) + len(part) <= max_chars:
            lines[-1] += separator + part
        else:
            lines.append(part)
    return "\n".join(lines)


def _status(viewer: mujoco.viewer.Handle, session: PlaySession) -> str:
    rect = viewer.viewport
    width = rect.width if rect is not None else 0
    return wrap_status(session.status_line(), max(40, int(width / CHAR_PX)) if width > 0 else 10_000)


def run_window(session: PlaySession, seconds: float | None = None, show_ui: bool = False,
               events: Sequence[KeyEvent] = (), on_open: Callable[[], None] | None = None) -> dict:
    """Open the viewer and play until its window is closed (or ``seconds`` of wall time pass).
    ``events`` are scripted keys, pressed at their time since the window opened, beside the
    keyboard's; ``on_open`` runs once the window shows the character."""
    keys: queue.SimpleQueue[str] = queue.SimpleQueue()

    def on_key(code: int) -> None:
        name = glfw_key_name(code)
        if name is not None:
            keys.put(name)

    u = session.u
    before = set(threading.enumerate())
    viewer = mujoco.viewer.launch_passive(u.model, u.data, key_callback=on_key,
                                          show_left_ui=show_ui, show_right_ui=show_ui)
    steps = 0
    script = ScriptPlayer(list(events))
    try:
        with viewer.lock():
            _track_root(viewer.cam, 1)  # body 1: the root of the character
        viewer.sync()
        opt_flags = viewer.opt.flags.copy()
        scene_flags = viewer.user_scn.flags.copy()
        font, grid = mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT
        viewer.set_texts((font, grid, _status(viewer, session), ""))
        text_t = time.perf_counter()
        if on_open is not None:
            on_open()
        start = next_t = time.perf_counter()
        while viewer.is_running() and (seconds is None or time.perf_counter() - start < seconds):
            for ev in script.due(time.perf_counter() - start):
                session.press(ev.key)
            while not keys.empty():
                session.press(keys.get())
            steps += session.tick()
            with viewer.lock():
                viewer.opt.flags[:] = opt_flags  # undo the viewer's own letter shortcuts
                viewer.user_scn.flags[:] = scene_flags  # (user_scn flags are copied to the scene on sync)
            viewer.sync()
            if time.perf_counter() - text_t >= TEXT_EVERY_S:
                viewer.set_texts((font, grid, _status(viewer, session), ""))
                text_t = time.perf_counter()
            next_t += session.dt
            wait = next_t - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            elif wait < -MAX_LAG_S:
                next_t = time.perf_counter()
        wall = time.perf_counter() - start
    finally:
        viewer.close()
        # the viewer thread frees its GL context on the way out: exiting before it is done can crash
        for t in set(threading.enumerate()) - before:
            t.join(timeout=5.0)
    return {"steps": steps, "seconds": wall, "falls": session.falls,
            "real_time_factor": steps * session.dt / wall if wall > 0 else 0.0}
