"""The one exception type users see.

Every error that bad input can cause is raised as :class:`HavSimError` with a
one-line message naming the offending field and what is allowed. The CLI prints
that line and exits with status 2; it never shows a traceback for these.
"""


class HavSimError(Exception):
    """Bad input or an impossible request, with a one-line explanation."""
