"""Lean installs: the core runs without the extras; each optional library's use says which extra it needs.

A missing library is simulated by ``sys.modules[name] = None``, which makes ``import name``
raise ImportError as an install without it would.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from helpers import run_cli

from hav_sim import excitation as ex
from hav_sim.errors import HavSimError
from hav_sim.fit import identify

ROOT = Path(__file__).resolve().parents[2]
#: The optional libraries' import names, the packages that provide them and their extra,
#: written out here rather than taken from hav_sim.validate.OPTIONAL_MODULES.
OPTIONAL = {
    "soundfile": ("soundfile", "io"),
    "nptdms": ("npTDMS", "io"),
    "pyuff": ("pyuff", "io"),
    "dask": ("dask[distributed]", "dask"),
    "distributed": ("dask[distributed]", "dask"),
    "pandas": ("pandas", "data"),
    "xarray": ("xarray", "data"),
    "control": ("control", "control"),
}


def _missing(monkeypatch, *names: str) -> None:
    for name in names:
        monkeypatch.setitem(sys.modules, name, None)


def _expected(what: str, module: str) -> str:
    package, extra = OPTIONAL[module]
    return f"{what} needs the optional package {package}: pip install 'hav-sim[{extra}]'"


def _file(tmp_path: Path, name: str) -> Path:
    path = tmp_path / name
    path.write_bytes(b"never read: the reader's import fails first")
    return path


def test_pyproject_keeps_the_optional_libraries_out_of_the_core():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]

    def names(requirements):
        return {r.split("[")[0].split(">")[0].split("=")[0].split("<")[0].strip().lower() for r in requirements}

    extras = project["optional-dependencies"]
    packages = {package.split("[")[0].lower() for package, _ in OPTIONAL.values()}
    assert not packages & names(project["dependencies"])
    for package, extra in OPTIONAL.values():
        assert package.split("[")[0].lower() in names(extras[extra]), (package, extra)
    assert {"hav-sim[all]"} <= set(extras["test"])
    # [all] names every extra that brings an optional library
    (everything,) = (r for r in extras["all"] if r.startswith("hav-sim["))
    assert {extra for _, extra in OPTIONAL.values()} <= set(everything[len("hav-sim[") : -1].split(","))


@pytest.mark.parametrize("suffix, module", [(".tdms", "nptdms"), (".wav", "soundfile")])
def test_a_record_without_its_reader_names_the_extra(monkeypatch, tmp_path, suffix, module):
    path = _file(tmp_path, "rec" + suffix)
    _missing(monkeypatch, module)
    for read, field in [
        (lambda: ex.from_record(path, channel=0 if suffix == ".wav" else "g/a"), "path"),
        (lambda: ex.record_channels(path), "path"),
        (lambda: ex.from_config({"type": "record", "path": str(path)}, 1.0, 1), "excitation.path"),
    ]:
        with pytest.raises(HavSimError) as info:
            read()
        assert str(info.value) == _expected(f"{field}: reading rec{suffix}", module)


def test_uff_targets_without_pyuff_name_the_extra(monkeypatch, tmp_path):
    path = _file(tmp_path, "measured.uff")
    _missing(monkeypatch, "pyuff")
    with pytest.raises(HavSimError) as info:
        identify.read_targets(path)
    assert str(info.value) == _expected("targets measured.uff: reading UFF", "pyuff")
    done = run_cli("fit", str(path), "--model", "bent_arm")
    assert done.returncode == 2 and done.stderr.strip().splitlines() == [
        "hav-sim: error: " + _expected("targets measured.uff: reading UFF", "pyuff")
    ], done.stderr


@pytest.mark.parametrize(
    "flags, what", [(["--executor", "dask"], "--executor dask"), (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler")]
)
def test_a_dask_sweep_without_dask_names_the_extra(monkeypatch, tmp_path, flags, what):
    _missing(monkeypatch, "distributed", "dask")
    out = tmp_path / "sweep"
    done = run_cli("sweep", "scenarios/sweep_tool_design.toml", "-o", str(out), *flags)
    assert done.returncode == 2 and done.stderr.strip().splitlines() == [
        "hav-sim: error: " + _expected(what, "distributed")
    ], done.stderr
    assert not out.exists()  # refused before the folder is made


@pytest.fixture(scope="module")
def tables():
    """A model's FRFs, modes, matrices and state space: what the [data] and [control] extras convert."""
    import hav_sim as hs

    arm = hs.load_model("iso10068")
    return {"Result": arm.frf([10.0, 100.0]), "Modes": arm.modes(), "Matrices": arm.matrices()}, arm


@pytest.mark.parametrize("method, module", [("to_dataframe", "pandas"), ("to_xarray", "xarray")])
def test_tables_without_pandas_or_xarray_name_the_extra(monkeypatch, tables, method, module):
    results, _ = tables
    _missing(monkeypatch, module)
    for kind, result in results.items():
        with pytest.raises(HavSimError) as info:
            getattr(result, method)()
        assert str(info.value) == _expected(f"{kind}.{method}()", module)


def test_state_space_without_control_names_the_extra(monkeypatch, tables):
    _, arm = tables
    ss = arm.to_state_space()  # the matrices need numpy only
    _missing(monkeypatch, "control")
    with pytest.raises(HavSimError) as info:
        ss.to_control()
    assert str(info.value) == _expected("StateSpace.to_control()", "control")


def _module_level_imports(tree: ast.AST):
    """Import statements that run when the module is imported: outside every function."""
    todo = list(ast.iter_child_nodes(tree))
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            continue
        if isinstance(node, ast.Import):
            yield node.lineno, [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, [node.module]
        todo.extend(ast.iter_child_nodes(node))


def test_no_optional_library_is_imported_at_module_level():
    found = []
    for path in sorted((ROOT / "hav_sim").rglob("*.py")):
        for line, modules in _module_level_imports(ast.parse(path.read_text())):
            found += [f"{path.relative_to(ROOT)}:{line} {m}" for m in modules if m.split(".")[0] in OPTIONAL]
    assert not found, found


def test_the_checker_sees_a_module_level_import():
    code = "import os\ntry:\n    import soundfile\nexcept ImportError:\n    pass\ndef f():\n    import pyuff\n"
    assert [m for _, m in _module_level_imports(ast.parse(code))] in ([["os"], ["soundfile"]], [["soundfile"], ["os"]])


def test_the_shaker_runs_with_every_optional_library_missing(tmp_path):
    """A fresh interpreter without the extras imports every module and runs the shaker quick start."""
    code = f"""
import importlib, pkgutil, sys
sys.modules.update(dict.fromkeys({sorted(OPTIONAL)!r}))
import hav_sim
for info in pkgutil.walk_packages(hav_sim.__path__, "hav_sim."):
    if info.name != "hav_sim.__main__":  # it runs the command line
        importlib.import_module(info.name)
from hav_sim import cli
sys.exit(cli.main(["run", "shaker_bent_arm", "--duration", "0.5", "--settle", "0.25", "-o", "run.mcap",
                   "--no-progress"]))
"""
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "a_hw = 5.25 m/s^2" in done.stdout and (tmp_path / "run.mcap").is_file()
