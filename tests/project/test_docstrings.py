"""Every public function says what its arguments are: numpydoc ``Parameters`` that match the signature.

In the style of python-control's docstring test: walk the public surface of the package (every public
module's ``__all__``, or its public names where it has none), parse each docstring with numpydoc, and
compare the documented parameter names with the signature. Two rules:

- at least ``MIN_COVERAGE`` of the public functions and methods with arguments document every argument
  and nothing else (the acceptance of issue #25);
- no docstring anywhere documents a parameter that the signature does not have (docs kept honest).

A function counts once, under the package it is defined in, however many facades re-export it; a name
re-exported from a private module (``io/_reader.py`` behind ``io/mcap_log.py``) counts as public.
``pytest -s tests/project/test_docstrings.py`` prints the coverage per package.
"""

from __future__ import annotations

import importlib
import inspect
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from numpydoc import docscrape  # the test extra has it

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "hav_sim"
#: The share of public functions with arguments whose ``Parameters`` match the signature (issue #25).
MIN_COVERAGE = 0.90


@dataclass
class Entry:
    """One public function or method, with what its docstring gets wrong."""

    name: str  # dotted, e.g. hav_sim.io.mcap_log.read_log or hav_sim.io.channels.Channel.sample
    package: str  # the room it is defined in: io, spectral, ... or the top-level module's name
    problems: list[str] = field(default_factory=list)
    extra: list[str] = field(default_factory=list)  # documented names the signature lacks


def _public_modules() -> list[str]:
    """Dotted names of the package's public modules: none with a ``_``-named part but ``__init__``."""
    names = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts[-1] == "__main__" or any(p.startswith("_") for p in parts):
            continue
        names.append(".".join(parts))
    return names


def _public_names(module) -> list[str]:
    return list(getattr(module, "__all__", None) or [n for n in vars(module) if not n.startswith("_")])


def _own(obj) -> bool:
    """Whether the object is defined in hav_sim (not numpy's, not the standard library's)."""
    return (getattr(obj, "__module__", None) or "").split(".")[0] == "hav_sim"


def _package(module_name: str) -> str:
    parts = module_name.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _callables():
    """(dotted name, function, is_method) for every public function and method, each object once."""
    seen = set()
    for module_name in _public_modules():
        module = importlib.import_module(module_name)
        for name in _public_names(module):
            obj = getattr(module, name, None)
            if obj is None or not _own(obj) or id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isfunction(obj):
                yield f"{obj.__module__}.{obj.__qualname__}", obj, False
            elif inspect.isclass(obj):
                for attr, raw in vars(obj).items():
                    if attr.startswith("_") or id(raw) in seen:
                        continue
                    seen.add(id(raw))
                    if isinstance(raw, staticmethod):
                        yield f"{obj.__module__}.{obj.__qualname__}.{attr}", raw.__func__, False
                    elif isinstance(raw, classmethod):
                        yield f"{obj.__module__}.{obj.__qualname__}.{attr}", raw.__func__, True
                    elif inspect.isfunction(raw):
                        yield f"{obj.__module__}.{obj.__qualname__}.{attr}", raw, True


def _signature_names(func, is_method: bool) -> list[str]:
    """Parameter names as numpydoc writes them: ``x``, ``*args``, ``**kwargs``; without self/cls."""
    params = list(inspect.signature(func).parameters.values())
    if is_method and params:
        params = params[1:]
    stars = {inspect.Parameter.VAR_POSITIONAL: "*", inspect.Parameter.VAR_KEYWORD: "**"}
    return [stars.get(p.kind, "") + p.name for p in params]


def _documented_names(doc) -> list[str]:
    """Names in the Parameters and Other Parameters sections; ``x, y : float`` documents both."""
    names = []
    for section in ("Parameters", "Other Parameters"):
        for param in doc[section]:
            names += [n.strip().replace("\\", "") for n in param.name.split(",") if n.strip()]
    return names


def _check(name: str, func, is_method: bool) -> Entry | None:
    """What the function's docstring gets wrong; None for a function without arguments."""
    wanted = _signature_names(func, is_method)
    if not wanted:
        return None
    entry = Entry(name, _package(func.__module__))
    text = inspect.getdoc(func)
    if not text:
        entry.problems.append("no docstring")
        return entry
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpydoc warns of sections it does not know
            doc = docscrape.NumpyDocString(text)
    except Exception as exc:  # noqa: BLE001 - a docstring numpydoc cannot read is reported, not fatal
        entry.problems.append(f"numpydoc cannot parse it: {exc}")
        return entry
    documented = _documented_names(doc)
    if not documented:
        entry.problems.append("no Parameters section")
        return entry
    bare = {n.lstrip("*"): n for n in wanted}
    entry.extra = [n for n in documented if n.lstrip("*") not in bare]
    missing = [n for n in wanted if n.lstrip("*") not in {d.lstrip("*") for d in documented}]
    if missing:
        entry.problems.append(f"undocumented: {', '.join(missing)}")
    if entry.extra:
        entry.problems.append(f"documented but not in the signature: {', '.join(entry.extra)}")
    return entry


@pytest.fixture(scope="module")
def entries() -> list[Entry]:
    found = [_check(name, func, is_method) for name, func, is_method in _callables()]
    return [e for e in found if e is not None]


def _report(entries: list[Entry]) -> str:
    """Coverage per package, then the offenders."""
    lines = [f"{'package':<12} {'ok':>5} {'of':>5} {'share':>7}"]
    for package in sorted({e.package for e in entries}) + [None]:
        some = [e for e in entries if package is None or e.package == package]
        ok = sum(not e.problems for e in some)
        lines.append(f"{package or 'all':<12} {ok:>5} {len(some):>5} {ok / max(len(some), 1):>7.1%}")
    lines += [f"  {e.name}: {'; '.join(e.problems)}" for e in entries if e.problems]
    return "\n".join(lines)


def test_the_walk_finds_the_public_surface(entries):
    names = {e.name for e in entries}
    # a facade's re-export, a method of a public class, and a top-level module's function are all seen
    assert len(entries) > 100
    assert any(n.startswith("hav_sim.api.") for n in names)
    assert any(n.count(".") >= 3 and n.split(".")[-2][:1].isupper() for n in names)


def test_parameters_sections_cover_the_public_functions(entries):
    report = _report(entries)
    print(report)
    ok = sum(not e.problems for e in entries)
    assert ok / len(entries) >= MIN_COVERAGE, report


def test_no_docstring_documents_a_parameter_the_signature_lacks(entries):
    wrong = [f"{e.name}: {', '.join(e.extra)}" for e in entries if e.extra]
    assert wrong == [], "\n".join(wrong)


def test_the_checker_sees_missing_and_extra_names():
    def f(a, b, *args, c=1, **kwargs):
        """Sum.

        Parameters
        ----------
        a, b : float
            Terms.
        \\*args : float
            More terms.
        d : int
            Not an argument.
        """

    entry = _check("f", f, is_method=False)
    assert entry.extra == ["d"]
    assert entry.problems == ["undocumented: c, **kwargs", "documented but not in the signature: d"]
    assert _check("g", lambda: None, is_method=False) is None
