"""Reading the files a user hands over (controllers, checkpoints, resumable copies, policy zips,
VecNormalize pickles) so that a wrong one fails with one clear line, never a reader's traceback.

:class:`BadFileError` (a ``ValueError``) reads ``"<path>: <what the file is>, not a <what was
expected>"``, e.g. ``"notes.txt: a text file, not a controller checkpoint"`` or ``"copy.pt: a
truncated zip archive (its end is missing: an incomplete copy?), not a usable training checkpoint"``.
A missing file raises :class:`MissingFileError`, which is also a ``FileNotFoundError``.

* :func:`check_file` -- exists, is a file, is readable, is not empty;
* :func:`check_torch_file` / :func:`read_torch_file` -- a torch save (checked without unpickling /
  loaded with ``torch.load(weights_only=True)`` on the CPU), after telling a text file, a plain
  pickle, a truncated zip or another program's zip apart;
* :func:`check_zip` / :func:`read_pickle` -- the same checks for a zip archive of known members
  (a Stable-Baselines3 model) and for a pickle of a known class (VecNormalize statistics);
* :func:`about_file` -- a ``with`` block in which a ``ValueError`` / ``KeyError`` about a file's
  content (another format version, another character, a missing key) becomes a ``BadFileError``;
* :func:`cli_main` -- decorates a command line's ``main``: a ``BadFileError`` prints one line on
  stderr and exits with status 2, without a traceback.

Files are only ever opened for reading.
"""

from __future__ import annotations

import functools
import os
import pickle
import sys
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")  # a local file header; the end record of an empty zip
# torch.save's legacy (pre-zip) format starts with a pickled magic number
_TORCH_LEGACY_MAGIC = b"\x80\x02\x8a\x0a" + (0x1950A86A20F9469CFC6C).to_bytes(10, "little")
_SNIFF_BYTES = 4096


def _one_line(text: str, limit: int = 300) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 1] + "…"


class BadFileError(ValueError):
    """A file handed over is not what it should be; ``str()`` is one line naming the file and the
    problem (``path`` and ``problem`` hold the two parts)."""

    def __init__(self, path: str | os.PathLike, problem: str) -> None:
        self.path = str(path)
        self.problem = _one_line(problem)
        super().__init__(f"{self.path}: {self.problem}")


class MissingFileError(BadFileError, FileNotFoundError):
    """A :class:`BadFileError` for a path where no file is (also a ``FileNotFoundError``)."""


def check_file(path: str | os.PathLike, what: str) -> Path:
    """``path`` as a ``Path`` when it names a readable, non-empty file, else :class:`BadFileError`."""
    p = Path(os.path.expanduser(str(path)))
    if not p.exists():
        raise MissingFileError(p, f"no such file (expected a {what})")
    if p.is_dir():
        raise BadFileError(p, f"a folder, not a {what}")
    try:
        with open(p, "rb") as f:  # read-only: nothing given is ever changed
            empty = not f.read(1)
    except OSError as e:
        raise BadFileError(p, f"cannot be read ({e.strerror or e}), so it is not a {what} this can load") from None
    if empty:
        raise BadFileError(p, f"an empty file (0 bytes), not a {what}")
    return p


def _head(p: Path) -> bytes:
    with open(p, "rb") as f:
        return f.read(_SNIFF_BYTES)


def _looks_like_text(head: bytes) -> bool:
    if b"\x00" in head:
        return False
    printable = sum(b >= 0x20 or b in b"\t\n\r\f" for b in head)  # UTF-8 bytes are >= 0x80
    return printable >= 0.95 * len(head)


def _kind(head: bytes) -> str:
    """What the first bytes say a file is: zip, torch-legacy, pickle, text or binary."""
    if head.startswith(_ZIP_MAGIC) or (len(head) < 4 and _ZIP_MAGIC[0].startswith(head)):
        return "zip"  # (a zip cut short inside its first header is a truncated zip too)
    if head.startswith(_TORCH_LEGACY_MAGIC):
        return "torch-legacy"
    if len(head) > 1 and head[0] == 0x80 and 2 <= head[1] <= 5:
        return "pickle"  # protocol 2+ pickles start with PROTO <n>
    return "text" if _looks_like_text(head) else "binary"


_KIND_WORDS = {"text": "a text file", "binary": "neither a zip archive nor a pickle",
               "pickle": "a Python pickle", "zip": "a zip archive", "torch-legacy": "a torch file"}


def _zip_words(names: Sequence[str]) -> str:
    """What a zip archive's members say it is."""
    if any(n == "data.pkl" or n.endswith("/data.pkl") for n in names):
        return "a torch file (a controller or training checkpoint?)"
    if "data" in names and any(n.endswith(".pth") for n in names):
        return "a Stable-Baselines3 model zip"
    shown = ", ".join(names[:3]) + (", …" if len(names) > 3 else "")
    return f"a zip archive of other files ({shown or 'none'})"


def _zip_names(p: Path, what: str) -> list[str]:
    try:
        with zipfile.ZipFile(p) as z:
            return z.namelist()
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        with open(p, "rb") as f:
            f.seek(max(0, p.stat().st_size - 65_557))  # the end record sits in the last 64 KiB + 22 bytes
            tail = f.read()
        end = tail.rfind(b"PK\x05\x06")
        has_end = end >= 0 and len(tail) - end >= 22  # the end record is 22 bytes (+ a comment)
        if has_end:
            raise BadFileError(p, f"a damaged zip archive, not a usable {what}") from None
        raise BadFileError(p, f"a truncated zip archive (its end is missing: an incomplete copy?), "
                              f"not a usable {what}") from None


def check_zip(path: str | os.PathLike, what: str, members: Sequence[str]) -> Path:
    """``path`` when it is a complete zip archive holding ``members``, else :class:`BadFileError`
    saying what it is instead (text, pickle, truncated zip, a torch file, ...)."""
    p = check_file(path, what)
    kind = _kind(_head(p))
    if kind != "zip":
        raise BadFileError(p, f"{_KIND_WORDS[kind]}, not a {what}")
    names = _zip_names(p, what)
    if not all(m in names for m in members):
        raise BadFileError(p, f"{_zip_words(names)}, not a {what}")
    return p


def check_torch_file(path: str | os.PathLike, what: str = "controller checkpoint") -> Path:
    """``path`` when it looks like a complete ``torch.save`` file (a torch zip with its end, or
    the legacy format), without unpickling it: a quick check before slow work; else :class:`BadFileError`."""
    p = check_file(path, what)
    kind = _kind(_head(p))
    if kind == "zip":
        names = _zip_names(p, what)
        if not any(n == "data.pkl" or n.endswith("/data.pkl") for n in names):
            raise BadFileError(p, f"{_zip_words(names)}, not a {what}")
    elif kind != "torch-legacy":
        hint = " (a VecNormalize .pkl?)" if kind == "pickle" else ""
        raise BadFileError(p, f"{_KIND_WORDS[kind]}{hint}, not a {what}")
    return p


def read_torch_file(path: str | os.PathLike, what: str = "controller checkpoint") -> Any:
    """What ``torch.save`` wrote to ``path``, loaded on the CPU with ``weights_only=True``; a file
    that is no torch save (or a truncated or damaged one) raises :class:`BadFileError`. Checking
    that the content is the expected checkpoint is the caller's (see :func:`about_file`)."""
    import torch

    p = check_torch_file(path, what)
    try:
        return torch.load(p, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        if "weights only" in str(e).lower() or "weights_only" in str(e):
            raise BadFileError(p, f"a torch file holding Python objects other than tensors and plain values "
                                  f"(not loaded: that could run code), not a {what}") from None
        raise BadFileError(p, f"a truncated or damaged torch file ({_one_line(e, 120)}), not a usable {what}") from None
    except (EOFError, RuntimeError, OSError, ValueError, KeyError, IndexError, TypeError, AttributeError) as e:
        # torch's readers fail with any of these on damaged bytes
        raise BadFileError(p, f"a truncated or damaged torch file ({type(e).__name__}: {_one_line(e, 120)}), "
                              f"not a usable {what}") from None


def read_pickle(path: str | os.PathLike, what: str, cls: type | tuple[type, ...]) -> Any:
    """The object pickled in ``path`` when it is a ``cls``, else :class:`BadFileError`. Like any
    pickle (and SB3's own ``VecNormalize.load``) this may run code: only for files one trusts."""
    p = check_file(path, what)
    kind = _kind(_head(p))
    if kind == "zip":
        raise BadFileError(p, f"{_zip_words(_zip_names(p, what))}, not a {what}")
    if kind != "pickle":
        raise BadFileError(p, f"{_KIND_WORDS[kind]}, not a {what}")
    try:
        with open(p, "rb") as f:
            obj = pickle.load(f)
    except (EOFError, pickle.UnpicklingError) as e:
        raise BadFileError(p, f"a truncated or damaged pickle ({_one_line(e, 120)}), not a usable {what}") from None
    except Exception as e:  # a pickle of classes this Python lacks (AttributeError, ImportError, ...)
        raise BadFileError(p, f"a pickle this Python cannot read ({type(e).__name__}: {_one_line(e, 120)}), "
                              f"not a {what}") from None
    if not isinstance(obj, cls):
        raise BadFileError(p, f"a pickle of a {type(obj).__name__}, not a {what}")
    return obj


@contextmanager
def about_file(path: str | os.PathLike, what: str) -> Iterator[None]:
    """Inside the block, a ``ValueError`` (another format version, another character, ...) or a
    ``KeyError`` (a missing entry) about the content of ``path`` becomes a :class:`BadFileError`
    naming the file; one that already is a ``BadFileError`` passes unchanged."""
    try:
        yield
    except BadFileError:
        raise
    except KeyError as e:
        raise BadFileError(path, f"not a complete {what} (no entry {e})") from None
    except ValueError as e:
        raise BadFileError(path, str(e)) from None


def cli_main(main: F) -> F:
    """Decorate a command line's ``main``: a :class:`BadFileError` prints ``error: <message>`` (one
    line) on stderr and raises ``SystemExit(2)``, without a traceback."""

    @functools.wraps(main)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return main(*args, **kwargs)
        except BadFileError as e:
            print(f"error: {e}", file=sys.stderr, flush=True)
            raise SystemExit(2) from None

    return wrapper  # type: ignore[return-value]


__all__ = ["BadFileError", "MissingFileError", "about_file", "check_file", "check_torch_file", "check_zip",
           "cli_main", "read_pickle", "read_torch_file"]
