"""Command line: the live playground, a character and its controller under your keys.

    python -m latent_controller.play --character humanoid            # a window, in real time
    python -m latent_controller.play --checkpoint runs/humanoid/best.pt
    python -m latent_controller.play --character humanoid --record out.mp4 --script keys.yaml --seconds 10

Without ``--checkpoint`` the shipped controller of the character is used
(``latent_controller.load_pretrained``). No controller walks yet: the shipped ``humanoid.pt``
stands (9/10 episodes the full 10 s from reset) and stands still whatever speed is asked; a fall
resets the character.

Keys: R reset, SPACE pause, Q / Z / E low / medium / high speed (the same key again: stand),
LEFT / RIGHT turn the travel direction, O / L energy down / up, B rest posture, N a recorded goal
posture, V posterior <-> prior latent, U muscles coloured by activation. The status line shows the
goal and the measured speed, energy and foot contacts.

``--record`` plays headless (offscreen) into an MP4 for ``--seconds`` (default 10), pressing the
keys of ``--script``: a YAML list of ``{t: seconds, key: NAME}``, NAME a letter, SPACE, LEFT or
RIGHT (example: ``configs/play/demo_keys.yaml``). Without ``--record`` a ``--script`` is played in
the window, and ``--seconds`` closes it after that long.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any, Sequence

from latent_controller.file_checks import BadFileError, cli_main
from latent_controller.playground.script import KeyEvent, load_key_script


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m latent_controller.play", description=__doc__.split("\n\n")[0],
                                epilog="Keys: " + __doc__.split("Keys: ")[1].split("\n\n")[0].replace("\n", " "))
    p.add_argument("--character", default=None, help="character name (configs/characters); default: the checkpoint's")
    p.add_argument("--checkpoint", default=None, metavar="PATH",
                   help="LatentController .pt (default: the shipped one of --character)")
    p.add_argument("--record", default=None, metavar="OUT.mp4", help="play headless into this MP4 instead of a window")
    p.add_argument("--script", default=None, metavar="KEYS.yaml",
                   help="timed keys: a YAML list of {t: seconds, key: NAME}")
    p.add_argument("--seconds", type=float, default=None,
                   help="length of a recording (default 10) / of the window session (default: until closed)")
    p.add_argument("--seed", type=int, default=0, help="reset noise, prior latent samples, recorded-posture draws")
    p.add_argument("--width", type=int, default=640, help="recording width")
    p.add_argument("--height", type=int, default=480, help="recording height")
    p.add_argument("--show-ui", action="store_true",
                   help="show the viewer's side panels (their letter shortcuts stay off)")
    return p


def load_controller(character: str | None, checkpoint: str | None) -> Any:
    """The controller of ``checkpoint``, else the shipped one of ``character``. A file that is not
    a controller raises ``BadFileError`` (``LatentController.load``); a character without a
    shipped controller is one line on stderr and exit status 2."""
    from latent_controller import LatentController, load_pretrained

    if checkpoint:
        return LatentController.load(checkpoint)
    try:
        return load_pretrained(str(character))
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        raise SystemExit(2) from None


@cli_main
def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.character and not args.checkpoint:
        parser.error("give --character NAME or --checkpoint PATH")
    if args.seconds is not None and not args.seconds > 0:
        parser.error(f"--seconds must be > 0, got {args.seconds}")
    if args.width < 16 or args.height < 16:
        parser.error("--width and --height must be >= 16")
    events: list[KeyEvent] = load_key_script(args.script) if args.script else []  # before the slow part
    if args.record:
        os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen, before mujoco makes a GL context
    from latent_controller.threads import limit_threads

    limit_threads(1)  # the controller's numpy fast path (see latent_controller.controller)
    ctrl = load_controller(args.character, args.checkpoint)
    if args.character and args.character != ctrl.character:
        raise BadFileError(args.checkpoint, f"a controller of character '{ctrl.character}', not of '{args.character}'")
    if not args.record and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        parser.error("no display for a window (DISPLAY is not set): add --record OUT.mp4 to play headless, "
                     "or run it under xvfb-run")
    from latent_controller.playground.session import PlaySession

    session = PlaySession(ctrl, character=args.character, seed=args.seed,
                          render_size=(args.width, args.height) if args.record else None)
    try:
        if args.record:
            from latent_controller.playground.record import record

            out = record(session, events, args.seconds or 10.0, args.record)
            print(f"wrote {out['video']} ({out['frames']} frames at {out['fps']} fps; {out['keys']} keys, "
                  f"{out['falls']} falls)")
            return out
        from latent_controller.playground.window import run_window

        out = run_window(session, seconds=args.seconds, show_ui=args.show_ui, events=events,
                         on_open=lambda: print("playground: window open", flush=True))
        print(f"played {out['steps']} steps in {out['seconds']:.1f} s "
              f"({out['real_time_factor']:.2f}x real time; {out['falls']} falls)")
        return out
    finally:
        session.close()


if __name__ == "__main__":
    main()
