"""A built wheel, installed into a fresh venv outside the checkout, runs from another folder.

This is the user's path (``pip install`` of a wheel), which an editable install in the
checkout cannot show: the models must travel inside the wheel. The wheel goes in without
extras, the lean install: the shaker and the free-running tool must run on the core
dependencies, and a Dask sweep or a TDMS record must say in one line which extra it needs.
It builds and installs the core dependency set, so it runs only when ``HAV_SIM_WHEEL_TEST=1``
(``.ci/run`` sets it as its own step). uv installs the wheel: the same wheel and pins as
pip, in a fraction of the time (pip spends most of a minute unpacking the dependencies).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(
    os.environ.get("HAV_SIM_WHEEL_TEST") != "1", reason="wheel install check: set HAV_SIM_WHEEL_TEST=1 (.ci/run does)"
)


def _run(cmd: list[str], cwd: Path, env: dict) -> str:
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{' '.join(map(str, cmd))} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def _clean_env() -> dict:
    # nothing may point back at the checkout: no model override, no import path
    env = {k: v for k, v in os.environ.items() if k not in ("HAV_SIM_MODELS", "PYTHONPATH", "VIRTUAL_ENV")}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


@pytest.fixture(scope="module")
def installed():
    """(venv bin folder, work folder, env) of a wheel installed outside the checkout."""
    tmp = Path(tempfile.mkdtemp(prefix="hav-sim-wheel-"))
    assert ROOT not in tmp.parents
    env = _clean_env()
    start = time.monotonic()
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(tmp / "dist"), str(ROOT)], tmp, env)
    (wheel,) = (tmp / "dist").glob("hav_sim-*.whl")
    _run([sys.executable, "-m", "venv", "--without-pip", str(tmp / "venv")], tmp, env)
    bin_ = tmp / "venv" / "bin"
    uv = Path(sys.executable).with_name("uv")
    _run(
        [
            str(uv),
            "pip",
            "install",
            "-q",
            "--python",
            str(bin_ / "python"),
            "-c",
            str(ROOT / "requirements" / "lock.txt"),
            str(wheel),  # no extras: hav_sim[...] would bring Dask and the file readers
        ],
        tmp,
        env,
    )
    work = tmp / "work"
    work.mkdir()
    shutil.copy(ROOT / "scenarios" / "shaker_bent_arm.toml", work)
    shutil.copy(ROOT / "scenarios" / "sweep_tool_design.toml", work)
    print(f"wheel built and installed in {time.monotonic() - start:.0f} s")
    yield bin_, work, env
    shutil.rmtree(tmp, ignore_errors=True)


def test_models_come_from_the_installed_package(installed):
    bin_, work, env = installed
    code = "from hav_sim.model import registry; print(registry.models_dir())"
    where = _run([str(bin_ / "python"), "-c", code], work, env)
    folder = Path(where.strip())
    assert bin_.parent in folder.parents and folder.name == "models_mjcf"
    assert (folder / "bent_arm" / "bent_arm.xml").is_file()


def test_modes_match_the_checkout(installed):
    from hav_sim import api

    bin_, work, env = installed
    doc = json.loads(_run([str(bin_ / "hav-sim"), "modes", "bent_arm", "--json"], work, env))
    got = [m["natural_hz"] for m in doc["modes"]]
    want = [m.natural_hz for m in api.load_model("bent_arm").modes()]
    assert got == pytest.approx(want, rel=1e-9)


def test_run_and_analyze_from_another_folder(installed):
    bin_, work, env = installed
    out = _run(
        [
            str(bin_ / "hav-sim"),
            "run",
            "shaker_bent_arm.toml",
            "--duration",
            "2",
            "--settle",
            "1",
            "-o",
            "run.mcap",
            "--no-progress",
        ],
        work,
        env,
    )
    assert "wrote" in out and (work / "run.mcap").is_file()
    summary = json.loads(_run([str(bin_ / "hav-sim"), "analyze", "run.mcap", "--json"], work, env))
    # the scenario sets a_hw = 5.25 m/s^2 over 2.5-2500 Hz; the 2.5-1000 Hz analysis band
    # holds nearly all of the W_h-weighted energy
    assert summary["a_hw"] == pytest.approx(5.25, rel=0.05)
    assert summary["vpa_time_mw"]["total"] > 0


def test_shipped_examples_from_another_folder(installed):
    """The quick start after ``pip install``: list the shipped scenarios, run one by name."""
    bin_, work, env = installed
    listed = _run([str(bin_ / "hav-sim"), "examples"], work, env)
    assert "shaker_bent_arm" in listed and "Bent arm, handle-driven" in listed
    folder = json.loads(_run([str(bin_ / "hav-sim"), "examples", "--json"], work, env))["folder"]
    assert bin_.parent in Path(folder).parents  # the installed package's copy, not the checkout's
    out = _run(
        [str(bin_ / "hav-sim"), "run", "shaker_bent_arm", "--duration", "2", "--settle", "1", "-o", "named.mcap"],
        work,
        env,
    )
    assert "a_hw = 5.25 m/s^2" in out and (work / "named.mcap").is_file()
    _run([str(bin_ / "hav-sim"), "examples", "--copy", "mine"], work, env)
    assert (work / "mine" / "sweep_tool_design.toml").is_file()


def test_gloves_and_populations_from_the_installed_package(installed):
    """The shipped gloves travel in the wheel; a population runs on the core alone."""
    bin_, work, env = installed
    gloves = json.loads(_run([str(bin_ / "hav-sim"), "glove", "--list", "--json"], work, env))
    names = {g["name"] for g in gloves["gloves"]}
    assert {"work_thin", "gel_av", "air_av"} <= names
    pop = json.loads(_run([str(bin_ / "hav-sim"), "population", "bent_arm", "--n", "200", "--json"], work, env))
    assert pop["n"] == 200


def test_api_lists_its_names(installed):
    bin_, work, env = installed
    count = _run([str(bin_ / "python"), "-c", "import hav_sim as hs; print(len(dir(hs)))"], work, env)
    assert int(count) >= 10


def _fails(cmd: list[str], cwd: Path, env: dict) -> str:
    """The one stderr line of a command that must fail with a usage error (status 2)."""
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 2, f"{' '.join(map(str, cmd))}: status {done.returncode}\n{done.stdout}\n{done.stderr}"
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    return lines[0]


def test_the_install_has_no_extras(installed):
    bin_, work, env = installed
    optional = ("dask", "distributed", "soundfile", "nptdms", "pyuff", "pandas", "xarray", "control", "foxglove")
    code = f"import importlib.util as u; print([m for m in {optional!r} if u.find_spec(m)])"
    assert _run([str(bin_ / "python"), "-c", code], work, env).strip() == "[]"


def test_the_tool_quick_start_runs_without_extras(installed):
    """The free-running chipping hammer (numba kernel, compiled here in a fresh cache)."""
    bin_, work, env = installed
    scenario = "chipping_hammer_coupled_high_speed_78N"
    cmd = [str(bin_ / "hav-sim"), "run", scenario, "--duration", "0.4", "--settle", "0.2", "-o", "tool.mcap"]
    out = _run(cmd + ["--no-progress"], work, {**env, "HAV_SIM_CACHE": str(work / "cache")})
    assert "blows:" in out and (work / "tool.mcap").is_file()


def test_missing_extras_are_one_line_naming_them(installed):
    bin_, work, env = installed
    line = _fails(
        [str(bin_ / "hav-sim"), "sweep", "sweep_tool_design.toml", "-o", "sw", "--executor", "dask"], work, env
    )
    assert line == (
        "hav-sim: error: --executor dask needs the optional package dask[distributed]: pip install 'hav-sim[dask]'"
    )
    assert not (work / "sw").exists()
    (work / "rec.tdms").write_bytes(b"not read: the reader is missing")
    code = "from hav_sim import excitation; excitation.from_record('rec.tdms')"
    done = subprocess.run([str(bin_ / "python"), "-c", code], cwd=work, env=env, capture_output=True, text=True)
    assert done.returncode == 1
    assert done.stderr.strip().splitlines()[-1] == (
        "hav_sim.errors.HavSimError: "
        "path: reading rec.tdms needs the optional package npTDMS: pip install 'hav-sim[io]'"
    )
