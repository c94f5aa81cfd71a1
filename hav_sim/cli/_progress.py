"""Progress on the terminal: a bar on stderr for the commands that take more than a few seconds.

The work reports through :mod:`hav_sim.progress`; a command shows it with :func:`shown`,
which draws a :class:`hav_sim.progress.Bar` only when stderr is a terminal and neither
``--json`` nor ``--no-progress`` is given. Piped, redirected or in JSON mode, nothing is
drawn: stdout and stderr carry what they would without a bar.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

from hav_sim import progress


def add_progress_option(p) -> None:
    """``--no-progress``: the one spelling of "no progress bar" (docs/explanation/cli-grammar.md)."""
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (none is drawn with --json or when stderr is not a terminal)",
    )


def _terminal(stream) -> bool:
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except ValueError:  # a closed stream
        return False


@contextlib.contextmanager
def shown(args, **options) -> Iterator[progress.Bar | None]:
    """Draw the progress of the work inside on stderr, when it is a terminal and the options allow.

    Parameters
    ----------
    args : argparse.Namespace
        The command's arguments: ``json`` and ``no_progress`` turn the bar off.
    **options
        Passed to :class:`hav_sim.progress.Bar` (``bar_format``, ``leave``).

    Yields
    ------
    hav_sim.progress.Bar or None
        The bar (for :meth:`~hav_sim.progress.Bar.write`), or None when none is drawn.
    """
    if getattr(args, "json", False) or getattr(args, "no_progress", False) or not _terminal(sys.stderr):
        yield None
        return
    bar = progress.Bar(file=sys.stderr, **options)
    try:
        with progress.reporting(bar):
            yield bar
    finally:
        bar.close()


def log_line(bar: progress.Bar | None, line: str) -> None:
    """A line on stderr, above the bar if one is drawn."""
    if bar is not None:
        bar.write(line)
    else:
        print(line, file=sys.stderr, flush=True)
