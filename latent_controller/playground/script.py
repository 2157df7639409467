"""Timed key scripts: a YAML list of ``{t: seconds, key: NAME}`` (see :mod:`.keys` for the names).

    - {t: 0.5, key: Z}      # medium speed at 0.5 s
    - {t: 2.0, key: LEFT}   # turn left
    - {t: 3.0, key: SPACE}  # pause

A mistake (not a list, an entry that is not a ``{t, key}`` mapping, an unknown key, a negative or
non-numeric time, bad YAML) raises :class:`KeyScriptError` naming the file and the line. Entries
may come in any order; they are played by time (ties in file order).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import yaml

from latent_controller.file_checks import BadFileError, check_file
from latent_controller.playground.keys import KEY_NAMES


class KeyScriptError(BadFileError):
    """A key script that cannot be played: ``"<file>:<line>: <problem>"`` (a ``BadFileError``, so
    command lines print it as one line and exit with status 2)."""


@dataclass(frozen=True)
class KeyEvent:
    """One scripted key press at ``t`` seconds of playback (``line``: where the script says so)."""

    t: float
    key: str
    line: int = 0


def parse_key_script(text: str, source: str = "<script>") -> list[KeyEvent]:
    """The events of a key script's YAML ``text``, sorted by time; ``source`` names it in errors."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"{source}:{mark.line + 1}" if mark is not None else source
        raise KeyScriptError(where, f"not valid YAML ({getattr(e, 'problem', None) or e})") from None
    if root is None:
        return []  # an empty file: nothing to press
    if not isinstance(data, list) or not isinstance(root, yaml.SequenceNode):
        raise KeyScriptError(f"{source}:{root.start_mark.line + 1}", "a key script is a YAML list of "
                             f"{{t: seconds, key: NAME}}, got {type(data).__name__}")
    events = []
    for node, item in zip(root.value, data):
        where = f"{source}:{node.start_mark.line + 1}"
        if not isinstance(item, dict) or set(item) != {"t", "key"}:
            raise KeyScriptError(where, f"each entry must be {{t: seconds, key: NAME}}, got {item!r}")
        t, key = item["t"], item["key"]
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            raise KeyScriptError(where, f"t must be a number of seconds, got {t!r}")
        if t < 0:
            raise KeyScriptError(where, f"t must be >= 0 seconds, got {t}")
        if not isinstance(key, str) or key.upper() not in KEY_NAMES:
            raise KeyScriptError(where, f"unknown key {key!r} (keys: {', '.join(KEY_NAMES)})")
        events.append(KeyEvent(float(t), key.upper(), node.start_mark.line + 1))
    return sorted(events, key=lambda e: e.t)  # stable: ties keep the file order


def load_key_script(path: str | os.PathLike) -> list[KeyEvent]:
    """:func:`parse_key_script` of a file; a missing, empty or unreadable file raises a
    ``BadFileError`` (``file_checks.check_file``), a file that is not text a :class:`KeyScriptError`."""
    p = check_file(path, "key script")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise KeyScriptError(str(path), f"cannot be read as a key script ({e})") from None
    return parse_key_script(text, str(path))


class ScriptPlayer:
    """Hands out the events due by a playback time, each once."""

    def __init__(self, events: list[KeyEvent]) -> None:
        self.events = list(events)
        self._next = 0

    def due(self, t: float) -> list[KeyEvent]:
        """Events with time <= ``t`` not handed out yet."""
        start = self._next
        while self._next < len(self.events) and self.events[self._next].t <= t + 1e-9:
            self._next += 1
        return self.events[start:self._next]

    @property
    def remaining(self) -> int:
        return len(self.events) - self._next


