"""A ``with`` block that closes what it opened: the one context protocol of the io classes."""

from __future__ import annotations

__all__ = ["Closing"]


class Closing:
    """Mixin: ``with obj:`` yields ``obj`` and calls ``obj.close()`` however the block ends.

    A subclass defines ``close()``; one that must know the exception overrides ``__exit__``.
    """

    def __enter__(self):
        """Enter the context.

        Returns
        -------
        object
            The object itself.
        """
        return self

    def __exit__(self, exc_type, exc, tb):
        """Close, whatever ends the block.

        Parameters
        ----------
        exc_type : type or None
            The exception's type, if one leaves the ``with`` block.
        exc : BaseException or None
            The exception.
        tb : traceback or None
            Its traceback.

        Returns
        -------
        bool
            False: an exception is never swallowed.
        """
        self.close()
        return False
