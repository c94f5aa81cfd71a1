"""The API notebook (docs/tutorials/notebook.ipynb) runs, and uses every public API name.

The "cells as doctests" route, without Jupyter: the notebook is parsed with :mod:`json`
and its code cells run in order in one namespace, in a scratch folder. The names it must
use are taken from ``hav_sim.__all__``, so a name added to the API later fails this test
until a cell uses it as ``hs.<name>``.

To add a cell: append ``("code", "...")`` (or ``("markdown", "...")``) to ``CELLS`` in
``tools/make_notebook.py`` and run ``python tools/make_notebook.py``; the notebook is never
edited by hand (:func:`test_the_notebook_is_what_the_script_writes` holds that). Keep a
cell to a second or so: 2 s runs, narrow bands, one start for a fit.
"""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import hav_sim as hs

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "docs" / "tutorials" / "notebook.ipynb"


def _cells(kind: str = "code") -> list[str]:
    doc = json.loads(NOTEBOOK.read_text())
    assert doc["nbformat"] == 4 and doc["nbformat_minor"] >= 5
    cells = doc["cells"]
    assert all(c["cell_type"] in ("code", "markdown") and isinstance(c["id"], str) for c in cells)
    for c in cells:
        if c["cell_type"] == "code":  # stored without outputs: the file stays what the script writes
            assert c["outputs"] == [] and c["execution_count"] is None
    return ["".join(c["source"]) for c in cells if c["cell_type"] == kind]


def unused_names(sources: list[str], names: list[str]) -> list[str]:
    """The names that no source uses as ``hs.<name>`` (a whole word: ``hs.run`` is not ``hs.run_x``)."""
    return [n for n in names if not any(re.search(rf"\bhs\.{re.escape(n)}(?!\w)", s) for s in sources)]


def test_the_notebook_uses_every_api_name():
    assert not unused_names(_cells(), list(hs.__all__))


def test_the_name_check_sees_a_missing_name():
    assert unused_names(["hs.run(x)", "hs.runner", "hs.Model"], ["run", "Model", "read_log", "runner"]) == ["read_log"]
    assert unused_names(["hs.run_all()"], ["run"]) == ["run"]


def test_the_notebook_is_what_the_script_writes():
    spec = importlib.util.spec_from_file_location("make_notebook", ROOT / "tools" / "make_notebook.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert NOTEBOOK.read_text() == script.text(), "run: python tools/make_notebook.py"


def test_the_notebook_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the cells write logs/ where they run
    namespace: dict = {"__name__": "__notebook__"}
    for i, source in enumerate(_cells()):
        try:
            exec(compile(source, f"{NOTEBOOK.name}, code cell {i + 1}", "exec"), namespace)
        except Exception as error:  # say which cell, with its first line
            raise AssertionError(f"code cell {i + 1} ({source.splitlines()[0]!r}) raised {error!r}") from error
    assert (tmp_path / "logs" / "notebook.mcap").is_file()
    assert namespace["ss"].outputs[0] == "driving_point_force"
