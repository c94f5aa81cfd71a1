"""Command-line interface: ``hav-sim <command>``, one private module per family of commands.

- ``_models``: a hand-arm model in the frequency domain (``modes``, ``frf``, ``validate``,
  ``sensitivity``, ``fit``, ``handle``);
- ``_runs``: time-domain runs and their logs (``run``, ``analyze``, ``vpa``, ``exposure``);
- ``_tools``: tools (``fit-tool``, ``tool-spectrum``);
- ``_studies``: many runs (``sweep``);
- ``_entry``: the parser and :func:`main`; ``_parser``, ``_output`` and ``_signals`` hold
  what the families share.

The JSON printed with ``--json`` is a stable contract (docs/reference/cli.md).
Errors from bad input print one line, ``hav-sim: error: ...``, and exit with status 2.
"""

from __future__ import annotations

from hav_sim.cli._entry import build_parser, main

__all__ = ["build_parser", "main"]
