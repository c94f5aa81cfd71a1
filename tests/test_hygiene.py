"""The codebase keeps itself tidy: module layers, shipped models, self-contained docs."""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

import hav_sim
from hav_sim import conventions, models, params

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "hav_sim"


def _layers() -> dict[str, int]:
    """Module -> layer number, as the package docstring lists them."""
    out = {}
    for number, modules in re.findall(r"^(\d+)\. [a-z ]+: (.+)$", hav_sim.__doc__, re.MULTILINE):
        for name in modules.split(","):
            out[name.strip()] = int(number)
    return out


def _imports(path: Path) -> set[str]:
    """hav_sim modules a file imports, at module level or inside functions."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "hav_sim":
            if node.module == "hav_sim":
                found.update(a.name for a in node.names if (PACKAGE / f"{a.name}.py").is_file())
            else:
                found.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            found.update(a.name.split(".")[1] for a in node.names if a.name.startswith("hav_sim."))
    return found


@functools.lru_cache(maxsize=1)  # parsed once for the whole module: ~1 s a parse
def _graph() -> dict[str, set[str]]:
    skip = {"__init__", "__main__"}
    return {p.stem: _imports(p) - {p.stem} for p in sorted(PACKAGE.glob("*.py")) if p.stem not in skip}


def test_every_module_has_a_documented_layer():
    layers = _layers()
    assert len(layers) > 20
    assert sorted(set(_graph()) - set(layers)) == []
    assert sorted(set(layers) - set(_graph())) == []


@pytest.mark.parametrize("module", sorted(_graph()))
def test_imports_go_down_the_layers(module):
    layers = _layers()
    upward = {dep: layers[dep] for dep in _graph()[module] if layers[dep] > layers[module]}
    assert upward == {}, f"{module} (layer {layers[module]}) imports from higher layers: {upward}"


def test_no_import_cycles():
    graph = _graph()
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for dep in sorted(graph.get(node, ())):
            assert state.get(dep) != 1, "import cycle: " + " -> ".join(path + [node, dep])
            if dep not in state:
                visit(dep, path + [node])
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node, [])


def test_no_private_names_imported_across_modules():
    offenders = []
    for path in PACKAGE.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("hav_sim"):
                # a private module (scipy's `_modules` under public functions) may be imported
                # by its public neighbours; a private name inside a module may not
                offenders += [
                    f"{path.name}: {a.name}"
                    for a in node.names
                    if a.name.startswith("_")
                    and a.name != "__version__"
                    and not (node.module == "hav_sim" and (PACKAGE / f"{a.name}.py").exists())
                ]
    assert offenders == []


def test_layer_checker_sees_an_upward_import(tmp_path):
    # the checker itself must be able to fail: a base-layer file importing the CLI
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from hav_sim import cli\n    from hav_sim.pipeline import run_scenario\n")
    assert _imports(bad) == {"cli", "pipeline"}


# --------------------------------------------------------------------------- models


def _model_folders() -> list[Path]:
    return sorted(p for p in models.models_dir().iterdir() if (p / f"{p.name}.xml").is_file())


def test_models_folder_resolution(monkeypatch, tmp_path):
    """$HAV_SIM_MODELS, then the installed package's data, then the checkout."""
    monkeypatch.setenv("HAV_SIM_MODELS", str(tmp_path / "mine"))
    assert models.models_dir() == tmp_path / "mine"
    monkeypatch.delenv("HAV_SIM_MODELS")
    assert models.models_dir() == ROOT / "models_mjcf"  # an editable install has no package copy
    (tmp_path / "models_mjcf").mkdir()
    monkeypatch.setattr(models.resources, "files", lambda package: tmp_path)
    assert models.models_dir() == tmp_path / "models_mjcf"


def test_every_shipped_model_has_a_folder():
    names = {p.name for p in _model_folders()}
    assert set(models.HAND_ARM_MODELS + models.HOLDER_MODELS + models.TOOL_MODELS) == names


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
    ann = conventions.parse(mujoco.MjSpec.from_file(str(xml)))
    sets = params.available(models.params_dir(xml))
    if not ann.params:
        assert sets == [], f"{folder.name}: parameter files for a model whose annotations name no parameter"
        return
    assert sets, f"{folder.name}: its annotations name parameters, but params/ holds no file"
    assert params.select(models.params_dir(xml), folder.name) is not None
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
    roots = [ROOT / "hav_sim", ROOT / "models_mjcf", ROOT / "tools", ROOT / "tests", ROOT / "README.md"]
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
