"""The codebase keeps itself tidy: module layers, shipped models, self-contained docs."""

from __future__ import annotations

import ast
import doctest
import functools
import importlib
import importlib.util
import re
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hav_sim.model import annotations, params, registry

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "hav_sim"
#: Doctests a module must keep (at least), so that examples are not dropped unnoticed.
MIN_DOCTESTS = {
    "hav_sim.api": 15,
    "hav_sim.analysis.report": 3,
    "hav_sim.model.params": 10,
    "hav_sim.fit.iso10068": 10,
    "hav_sim.spectral.metrics": 2,
    "hav_sim.analysis.results": 2,
    "hav_sim.fit.spectrum_id": 4,
    "hav_sim.excitation.percussion": 4,
    "hav_sim.studies.tool_fit": 8,
}


def _layers() -> dict[str, int]:
    """Room (a subpackage, or a module at the top) -> layer number, from pyproject.toml."""
    table = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["hav_sim"]["layers"]
    return {room: number for number, rooms in enumerate(table) for room in rooms}


def _modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the package (``__init__`` as the package)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _room(dotted: str) -> str:
    """The layer room of a dotted module name: its subpackage, or itself at the top."""
    return dotted.split(".")[1] if dotted.count(".") else "__init__"


def _imports(path: Path, known: dict[str, Path] | None = None) -> set[str]:
    """Dotted hav_sim modules a file imports, at module level or inside functions."""
    known = _modules() if known is None else known
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "hav_sim":
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                found.add(sub if sub in known else node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("hav_sim."))
    return found


@functools.lru_cache(maxsize=1)  # parsed once for the whole module: ~1 s a parse
def _graph() -> dict[str, set[str]]:
    known = _modules()
    return {name: _imports(path, known) - {name} for name, path in known.items()}


def test_every_room_has_a_layer():
    layers = _layers()
    rooms = {_room(m) for m in _graph()} - {"__init__", "__main__"}
    assert sorted(rooms - set(layers)) == []
    assert sorted(set(layers) - rooms) == []


def test_the_package_shows_its_rooms():
    top = sorted(p.stem for p in PACKAGE.glob("*.py"))
    subpackages = sorted(p.parent.name for p in PACKAGE.glob("*/__init__.py"))
    assert len(top) <= 8, top
    assert len(subpackages) >= 6, subpackages
    for name in subpackages:
        module = importlib.import_module(f"hav_sim.{name}")
        assert module.__doc__, name
        assert module.__all__, name
        missing = [
            n
            for n in module.__all__
            if not hasattr(module, n) and importlib.util.find_spec(f"{module.__name__}.{n}") is None
        ]
        assert missing == [], name


def test_pyproject_ships_every_subpackage():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in PACKAGE.rglob("__init__.py")}
    assert found <= listed, sorted(found - listed)


@pytest.mark.parametrize("module", sorted(m for m in _graph() if _room(m) not in ("__init__", "__main__")))
def test_imports_go_down_the_layers(module):
    layers = _layers()
    mine = layers[_room(module)]
    upward = {dep: _room(dep) for dep in _graph()[module] if _room(dep) in layers and layers[_room(dep)] > mine}
    assert upward == {}, f"{module} (layer {mine}) imports from higher layers: {upward}"


def test_no_import_cycles():
    # the package root loads the API lazily, on first use (hav_sim.__getattr__)
    graph = {m: {d for d in deps if d in _graph() and d != "hav_sim"} for m, deps in _graph().items() if m != "hav_sim"}
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for dep in sorted(graph.get(node, ())):
            # a package's __init__ re-exporting its own module is not a cycle
            if dep == node.rsplit(".", 1)[0] and dep in graph and node in graph[dep]:
                continue
            assert state.get(dep) != 1, "import cycle: " + " -> ".join(path + [node, dep])
            if dep not in state:
                visit(dep, path + [node])
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node, [])


def test_no_private_names_imported_across_packages():
    """A private module may serve its own package (scipy's ``_modules``); no other."""
    offenders = []
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.ImportFrom) and (node.module or "").startswith("hav_sim")):
                continue
            for a in node.names:
                target = f"{node.module}.{a.name}"
                private = [part for part in target.split(".")[1:] if part.startswith("_") and part != "__version__"]
                if private and _room(target) != _room(name):
                    offenders.append(f"{name}: {target}")
    assert offenders == []


def test_layer_checker_sees_an_upward_import(tmp_path):
    # the checker itself must be able to fail: a base-layer file importing the CLI
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from hav_sim import cli\n    from hav_sim.runner.pipeline import run_scenario\n")
    assert _imports(bad) == {"hav_sim.cli", "hav_sim.runner.pipeline"}
    assert _layers()[_room("hav_sim.cli")] > _layers()[_room("hav_sim.io.outputs")]


@pytest.mark.parametrize("module", sorted(m for m in _modules() if not m.endswith("__main__")))
def test_doctests(module):
    """Every module's examples run (the docs' examples are these)."""
    result = doctest.testmod(
        importlib.import_module(module), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    )
    assert result.failed == 0
    assert result.attempted >= MIN_DOCTESTS.get(module, 0)


# --------------------------------------------------------------------------- models


def _model_folders() -> list[Path]:
    return sorted(p for p in registry.models_dir().iterdir() if (p / f"{p.name}.xml").is_file())


def test_models_folder_resolution(monkeypatch, tmp_path):
    """$HAV_SIM_MODELS, then the installed package's data, then the checkout."""
    monkeypatch.setenv("HAV_SIM_MODELS", str(tmp_path / "mine"))
    assert registry.models_dir() == tmp_path / "mine"
    monkeypatch.delenv("HAV_SIM_MODELS")
    assert registry.models_dir() == ROOT / "models_mjcf"  # an editable install has no package copy
    (tmp_path / "models_mjcf").mkdir()
    monkeypatch.setattr(registry.resources, "files", lambda package: tmp_path)
    assert registry.models_dir() == tmp_path / "models_mjcf"


def test_every_shipped_model_has_a_folder():
    names = {p.name for p in _model_folders()}
    assert set(registry.HAND_ARM_MODELS + registry.HOLDER_MODELS + registry.TOOL_MODELS) == names


@pytest.mark.parametrize("folder", _model_folders(), ids=lambda p: p.name)
def test_model_compiles_and_steps_without_warnings(folder):
    model = mujoco.MjModel.from_xml_path(str(folder / f"{folder.name}.xml"))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    data.qvel[:] = 1e-3 * rng.standard_normal(model.nv)  # a small disturbance, so the dynamics do work
    for _ in range(2000):
        mujoco.mj_step(model, data)
    raised = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}
    assert raised == {}
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))


@pytest.mark.parametrize("folder", _model_folders(), ids=lambda p: p.name)
def test_model_has_the_parameter_files_its_annotations_need(folder):
    xml = folder / f"{folder.name}.xml"
    ann = annotations.parse(mujoco.MjSpec.from_file(str(xml)))
    sets = params.available(registry.params_dir(xml))
    if not ann.params:
        assert sets == [], f"{folder.name}: parameter files for a model whose annotations name no parameter"
        return
    assert sets, f"{folder.name}: its annotations name parameters, but params/ holds no file"
    assert params.select(registry.params_dir(xml), folder.name) is not None
    for ps in sets:
        spec = mujoco.MjSpec.from_file(str(xml))
        applied = params.apply(spec, ps, ann)  # raises when the file lacks a symbol or has the wrong unit
        assert set(applied) == set(ann.params), ps.path.name
        spec.compile()


# --------------------------------------------------------------------------- docs


def test_docs_point_nowhere_outside_the_repository():
    # the names are split so that this file itself passes a plain grep for them
    notes = ("MODEL" + "_NOTES", "ENGINEERING" + "_NOTES")
    pattern = re.compile("|".join(notes) + r"|shared[/]reference|\.\./shared")
    roots = [ROOT / "hav_sim", ROOT / "models_mjcf", ROOT / "tools", ROOT / "tests", ROOT / "docs", ROOT / "README.md"]
    hits = []
    for root in roots:
        for path in [root] if root.is_file() else sorted(root.rglob("*")):
            if path.is_file() and path.suffix in (".py", ".md", ".xml", ".toml", ".txt") and path != Path(__file__):
                hits += [
                    f"{path.relative_to(ROOT)}:{i}"
                    for i, line in enumerate(path.read_text().splitlines(), 1)
                    if pattern.search(line)
                ]
    assert hits == []
