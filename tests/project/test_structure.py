"""The package stays readable: short modules, short functions, no repeated blocks.

Limits of the architecture (README, docs/explanation/architecture.md): no module of
``hav_sim`` over 800 lines, no function over 100 lines, and no run of more than 10
consecutive code lines that stands in two places (one implementation of each thing).
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "hav_sim"
MAX_MODULE_LINES = 800
MAX_FUNCTION_LINES = 100
MAX_SHARED_LINES = 10


def _sources() -> dict[Path, str]:
    return {p: p.read_text() for p in sorted(PACKAGE.rglob("*.py"))}


def _long_functions(text: str, limit: int) -> list[tuple[str, int]]:
    out = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            n = node.end_lineno - node.lineno + 1
            if n > limit:
                out.append((node.name, n))
    return out


def _code_lines(text: str) -> list[tuple[int, str]]:
    """Lines that carry code: not blank, not comments, not docstring text."""
    skip = set()
    for node in ast.walk(ast.parse(text)):
        # a facade's re-exports and its __all__ name the same things by design
        is_all = isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "__all__" for t in node.targets)
        if isinstance(node, (ast.Import, ast.ImportFrom)) or is_all:
            skip.update(range(node.lineno, node.end_lineno + 1))
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr):
            value = body[0].value
            if isinstance(value, ast.Constant) and isinstance(value.value, str):
                skip.update(range(body[0].lineno, body[0].end_lineno + 1))
    out = []
    for number, line in enumerate(text.splitlines(), 1):
        code = line.strip()
        if code and not code.startswith("#") and number not in skip:
            out.append((number, code))
    return out


def _shared_runs(sources: dict[Path, str], length: int) -> list[str]:
    """Places where ``length`` consecutive code lines stand again elsewhere (same file too)."""
    seen: dict[str, tuple[Path, int]] = {}
    found = []
    for path, text in sources.items():
        lines = _code_lines(text)
        for i in range(len(lines) - length + 1):
            window = lines[i : i + length]
            # bracket-only lines repeat by nature; a run must hold real code
            if sum(len(c) > 3 for _, c in window) < length - 2:
                continue
            key = hashlib.sha1("\n".join(c for _, c in window).encode()).hexdigest()
            first = seen.setdefault(key, (path, i))
            if first[0] != path or i - first[1] >= length:
                found.append(f"{path.name}:{window[0][0]} repeats {first[0].name} (code line {first[1] + 1})")
    return found


def test_no_module_over_the_limit():
    long = {str(p.relative_to(PACKAGE.parent)): len(t.splitlines()) for p, t in _sources().items()}
    assert {p: n for p, n in long.items() if n > MAX_MODULE_LINES} == {}


def test_no_function_over_the_limit():
    long = {
        f"{p.relative_to(PACKAGE.parent)}:{name}": n
        for p, t in _sources().items()
        for name, n in _long_functions(t, MAX_FUNCTION_LINES)
    }
    assert long == {}


def test_no_block_stands_in_two_places():
    assert _shared_runs(_sources(), MAX_SHARED_LINES + 1) == []


def test_the_checks_can_fail(tmp_path):
    body = "".join(f"    x{i} = compute_value({i}, other_{i})\n" for i in range(120))
    text = f"def f():\n{body}\n\ndef g():\n{body}"
    assert _long_functions(text, MAX_FUNCTION_LINES) == [("f", 121), ("g", 121)]
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text(text)
    b.write_text(text)
    assert _shared_runs({a: text, b: b.read_text()}, MAX_SHARED_LINES + 1)
