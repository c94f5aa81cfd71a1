"""Progress of long work, reported by the code that does it and shown by whoever listens.

The work -- a run's blocks, an analysis's steps, a report's figures, a sensitivity study's
model evaluations, a fit's starts, a sweep's cases, a tool calibration's trials -- calls
:func:`report` ``(done, total, what)`` once per block, step, evaluation or case, never per
simulation step. It does not know who listens: the listener is set for a piece of work by
:func:`reporting`, in a context variable (so it follows the code, not the call signatures),
and without one a report costs one lookup. A listener is any callable
``progress(done, total, what)``: ``done`` grows to ``total`` (both in the work's own unit:
simulated seconds, evaluations, cases; floats), and ``what`` says in a few words what is
being done. :class:`Bar` is the one listener hav-sim brings: a tqdm bar, which the ``hav-sim``
command shows on a terminal and the API shows for ``progress=True``.

Work made of parts (an analysis and its report; three sensitivity studies) reports each
part's own counts; :func:`parts` maps them into one count, which so rises monotonically from
0 to the sum of the parts' sizes, each part ending where the next begins. A report from
another process (a pool worker forked while a listener was set) is dropped: only the
process that set the listener shows it.

Examples
--------
>>> seen = []
>>> with reporting(lambda done, total, what: seen.append((done, total, what))):
...     report(1, 2, "first half")
...     report(2, 2, "second half")
>>> seen
[(1, 2, 'first half'), (2, 2, 'second half')]
>>> report(1, 2, "nobody listens")  # no listener: nothing happens
>>> seen.clear()
>>> with reporting(lambda *a: seen.append(a)):
...     first, second = parts(1, 3)
...     with first:
...         report(5, 10, "a")  # halfway through the first part (size 1 of 4)
...     with second:
...         report(1, 3, "b")
>>> seen
[(0.5, 4, 'a'), (1, 4, 'a'), (2.0, 4, 'b'), (4, 4, 'b')]
"""

from __future__ import annotations

import contextlib
import contextvars
import inspect
import os
import sys
from collections.abc import Callable, Iterator
from typing import Any

from hav_sim.validate import fail

__all__ = ["Bar", "active", "listener", "part", "parts", "quiet", "report", "reporting"]

#: The listener of the work under way and the process that set it.
_LISTENER: contextvars.ContextVar[tuple[Callable[[float, float, str], None], int] | None] = contextvars.ContextVar(
    "hav_sim_progress", default=None
)
#: What :func:`listener` accepts, in words.
ALLOWED = "None, True (a progress bar) or a function progress(done, total, what)"


def _current() -> Callable[[float, float, str], None] | None:
    entry = _LISTENER.get()
    if entry is None or entry[1] != os.getpid():  # a forked worker does not draw its parent's bar
        return None
    return entry[0]


def active() -> bool:
    """Whether anyone listens, so that work can skip preparing reports nobody reads.

    Returns
    -------
    bool
        True inside :func:`reporting` with a listener, in the process that set it.

    Examples
    --------
    >>> active()
    False
    >>> with reporting(print):
    ...     active()
    True
    """
    return _current() is not None


def report(done: float, total: float, what: str) -> None:
    """Tell the listener, if any, that ``done`` of ``total`` is done, doing ``what``.

    Parameters
    ----------
    done, total : float
        Work done and all of it, in the work's own unit (0 <= done <= total).
    what : str
        What is being done, a few words (``"simulated"``, ``"figure dpmi"``).

    Examples
    --------
    >>> with reporting(print):
    ...     report(3, 4, "cases")
    3 4 cases
    """
    listener = _current()
    if listener is not None:
        listener(done, total, what)


def listener(value: Any, field: str = "progress") -> Callable[[float, float, str], None] | None:
    """A ``progress`` argument as a listener: None or False (none), True (a :class:`Bar`), a function.

    Parameters
    ----------
    value : None, bool or callable
        What the caller gave.
    field : str
        Its name, for the error.

    Returns
    -------
    callable or None
        The listener.

    Raises
    ------
    HavSimError
        For anything else, or a function that cannot be called as ``f(done, total, what)``
        (such as one of the simulated time alone).

    Examples
    --------
    >>> listener(None) is None, listener(False) is None, isinstance(listener(True), Bar)
    (True, True, True)
    >>> listener(lambda t: None)
    Traceback (most recent call last):
    ...
    hav_sim.errors.HavSimError: progress: got <function <lambda> at ...> (allowed: None, True (a progress bar) \
or a function progress(done, total, what))
    """
    if value is None or value is False:
        return None
    if value is True:
        return Bar(notebook=True)
    if not callable(value) or not _takes_three(value):
        raise fail(field, value, ALLOWED)
    return value


def _takes_three(function: Callable) -> bool:
    try:
        inspect.signature(function).bind(0.0, 1.0, "")
    except TypeError:
        return False
    except ValueError:  # no signature to read (some builtins): let the call say
        return True
    return True


@contextlib.contextmanager
def reporting(to: Any, field: str = "progress") -> Iterator[None]:
    """Send the reports of the work inside to ``to``.

    Parameters
    ----------
    to : None, bool or callable
        As :func:`listener` takes it; None or False: the work inside reports to nobody
        (even if an outer ``reporting`` listens). A bar made for True is closed at the end.
    field : str
        The argument's name, for the error.

    Yields
    ------
    None

    Raises
    ------
    HavSimError
        As :func:`listener`.

    Examples
    --------
    >>> with reporting(lambda d, t, w: print(f"{d}/{t} {w}")):
    ...     report(1, 1, "done")
    1/1 done
    """
    made = listener(to, field)
    token = _LISTENER.set((made, os.getpid()) if made is not None else None)
    try:
        yield
    finally:
        _LISTENER.reset(token)
        if to is True:
            made.close()


def quiet() -> contextlib.AbstractContextManager[None]:
    """The work inside reports to nobody: nested work whose counts are not the caller's.

    Returns
    -------
    context manager

    Examples
    --------
    >>> with reporting(print), quiet():
    ...     report(1, 2, "a run inside a fit trial")
    """
    return reporting(None)


class _Part:
    """One part of a job: the reports inside, as the span [start, start + size] of ``total``."""

    def __init__(self, start: float, size: float, total: float):
        self.start, self.size, self.total = start, size, total
        self._outer = None
        self._token = None
        self._done, self._what = start, ""

    def _inner(self, done: float, total: float, what: str) -> None:
        fraction = min(max(done / total, 0.0), 1.0) if total else 1.0
        # monotonic even when the part holds work of several counts (a run, then its analysis)
        self._done = max(self._done, self.start + self.size * fraction)
        self._what = what
        self._outer(self._done, self.total, what)

    def __enter__(self) -> None:
        self._outer = _current()
        if self._outer is not None:
            self._token = _LISTENER.set((self._inner, os.getpid()))

    def __exit__(self, *exc) -> None:
        if self._outer is None:
            return
        _LISTENER.reset(self._token)
        if exc[0] is None:  # finished: the part ends where the next begins
            self._outer(self.start + self.size, self.total, self._what or "done")


def part(start: float, size: float, total: float) -> contextlib.AbstractContextManager[None]:
    """The work inside as the span [start, start + size] of a count to ``total``.

    Its reports, whatever their own total, are mapped into that span (never going back), and
    it reports ``start + size`` when it ends.

    Parameters
    ----------
    start, size, total : float
        Where the part begins, how large it is, and the whole count.

    Returns
    -------
    context manager

    Examples
    --------
    >>> with reporting(print), part(3, 1, 5):
    ...     report(50, 100, "case 4, halfway")
    3.5 5 case 4, halfway
    4 5 case 4, halfway
    """
    return _Part(start, size, total)


def parts(*sizes: float) -> list[contextlib.AbstractContextManager[None]]:
    """One :func:`part` per size, in order: a job of parts as one count from 0 to their sum.

    Parameters
    ----------
    *sizes : float
        Each part's size, in one unit (e.g. its model evaluations, or rough seconds).

    Returns
    -------
    list of context managers
        Enter them in order; the last one ends at the sum of the sizes.

    Examples
    --------
    >>> [(p.start, p.size, p.total) for p in parts(2, 1, 1)]
    [(0, 2, 4), (2, 1, 4), (3, 1, 4)]
    """
    starts = [0]
    for size in sizes:
        starts.append(starts[-1] + size)
    return [_Part(s, size, starts[-1]) for s, size in zip(starts, sizes)]


class Bar:
    """A tqdm progress bar as a listener: ``Bar()(done, total, what)``.

    A new bar starts when the total changes; :meth:`close` ends it.

    Parameters
    ----------
    file : file, optional
        Where to draw (default stderr).
    notebook : bool
        A notebook widget where Jupyter runs (``tqdm.auto``), else text.
    **options
        Passed to ``tqdm`` (``bar_format``, ``leave``, ...).

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> bar = Bar(file=out, ncols=60, mininterval=0)
    >>> bar(1, 4, "figure dpmi")
    >>> bar.close()
    >>> "25%" in out.getvalue() and "figure dpmi" in out.getvalue()
    True
    """

    #: The bar of every command but ``run``: fixed width, then the time, then what is done.
    FORMAT = "{percentage:3.0f}%|{bar:24}| {elapsed}<{remaining} {desc}"

    def __init__(self, file: Any = None, notebook: bool = False, **options: Any):
        self.file, self.notebook = file, notebook
        self.options = {"bar_format": self.FORMAT, "leave": False, "dynamic_ncols": True, **options}
        self._bar = None

    def __call__(self, done: float, total: float, what: str) -> None:
        if self._bar is None or self._bar.total != total:
            self.close()
            if self.notebook:
                from tqdm.auto import tqdm
            else:
                from tqdm import tqdm
            self._bar = tqdm(total=total, desc=what, file=self.file, **self.options)
        elif what != self._bar.desc:
            self._bar.set_description_str(what, refresh=False)
        self._bar.update(done - self._bar.n)

    def write(self, line: str) -> None:
        """Print ``line`` above the bar (a log line while it is drawn).

        Parameters
        ----------
        line : str
            The line, without its newline.
        """
        from tqdm import tqdm

        tqdm.write(line, file=self.file if self.file is not None else sys.stderr)

    def close(self) -> None:
        """End the bar (a new one starts at the next report)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
