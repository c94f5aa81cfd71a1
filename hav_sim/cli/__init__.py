"""Command-line interface: ``hav-sim <command>``, one private module per family of commands.

- ``_models``: a hand-arm model in the frequency domain (``modes``, ``frf``, ``validate``,
  ``sensitivity``, ``fit``, ``handle``);
- ``_runs``: time-domain runs and their logs (``run``, ``analyze``, ``vpa``, ``exposure``);
- ``_tools``: tools (``fit-tool``, ``tool-spectrum``);
- ``_studies``: many runs (``sweep``);
- ``_entry``: the parser and :func:`main`; ``_parser``, ``_output`` and ``_signals`` hold
  what the families share.

One grammar (docs/explanation/cli-grammar.md; ``tests/interface/test_cli_grammar.py`` holds it):

- frequency band: ``--band F1 F2`` (was ``--fmin``/``--fmax``);
- parameter file: ``--params FILE``; the tool parameters ``fit-tool`` fits: ``--free SYM,...``
  (was ``--params SYM,...``);
- fit basis: ``--basis`` (was ``--fit``, and ``--variant`` in ``fit``);
- JSON output: ``--json``, on every command; output path: ``-o``/``--output``; overwrite:
  ``--force``; seed: ``--seed``; simulated and settle time: ``--duration``, ``--settle``;
  no progress bar: ``--no-progress`` (a bar is drawn on stderr only when it is a terminal,
  never with ``--json``; ``_progress``).

Each command's help ends with examples; an old spelling prints
``hav-sim: warning: --OLD is deprecated; use --NEW`` once and works as the new one.
The JSON printed with ``--json`` is a stable contract (docs/reference/cli.md).
Errors from bad input print one line, ``hav-sim: error: ...``, and exit with status 2.
"""

from __future__ import annotations

from hav_sim.cli._entry import build_parser, main

__all__ = ["build_parser", "main"]
