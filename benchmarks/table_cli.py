"""What the comparison-table scripts of benchmarks/ share: their argument parser, the figure's
backend and save, and the print-then-plot ending of main()."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Callable

from latent_controller.evaluation.plots import pyplot  # noqa: F401 (the scripts' figure backend)


def parser(doc: str) -> argparse.ArgumentParser:
    """A parser whose description is the script's first docstring paragraph and epilog the rest."""
    head, _, rest = doc.partition("\n\n")
    return argparse.ArgumentParser(description=head, epilog=rest, formatter_class=argparse.RawDescriptionHelpFormatter)


def save(fig: Any, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    pyplot().close(fig)


def emit(text: str, plot_path: Path | None, draw: Callable[[Path], None]) -> str:
    """Print the table, draw the plot when asked, and return the table (the tests read it)."""
    print(text)
    if plot_path:
        draw(plot_path)
        print(f"wrote {plot_path}")
    return text
