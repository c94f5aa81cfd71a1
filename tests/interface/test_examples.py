"""The shipped scenarios by name: ``hav-sim run NAME``, ``hav-sim examples [--copy DIR]``, ``hs.run(NAME)``."""

from __future__ import annotations

import json
import tomllib

import pytest

import hav_sim as hs
from helpers import ROOT, run_cli
from hav_sim import scenario
from hav_sim.scenario import shipped


def test_the_shipped_scenarios_are_the_checkouts():
    # an editable install has no package copy: the checkout's folder is the one
    assert shipped.folder() == ROOT / "scenarios"
    assert shipped.names() == sorted(p.stem for p in (ROOT / "scenarios").glob("*.toml"))


def test_pyproject_ships_the_scenarios():
    setup = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert setup["package-dir"]["hav_sim.scenarios"] == "scenarios"
    assert "hav_sim.scenarios" in setup["packages"] and setup["package-data"]["hav_sim.scenarios"] == ["*.toml"]


def test_a_name_resolves_to_the_shipped_file(tmp_path, monkeypatch):
    assert shipped.resolve("shaker_bent_arm") == ROOT / "scenarios" / "shaker_bent_arm.toml"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "shaker_bent_arm").write_text("# a file of that name here wins")
    assert shipped.resolve("shaker_bent_arm").name == "shaker_bent_arm"
    assert str(shipped.resolve("mine.toml")) == "mine.toml"  # a .toml path is a path: loading says it is missing
    with pytest.raises(hs.HavSimError, match="shipped: .*shaker_bent_arm") as exc:
        shipped.resolve("shaker_bnt_arm")
    assert "\n" not in str(exc.value)


def test_run_by_name(tmp_path):
    res = run_cli("run", "shaker_bent_arm", "--duration", "0.5", "--settle", "0.25", "-o", str(tmp_path / "r.mcap"))
    assert res.returncode == 0, res.stderr
    # the scenario scales its flat PSD to a_hw = 5.25 m/s^2 (its header)
    assert "a_hw = 5.25 m/s^2" in res.stdout
    bad = run_cli("run", "shaker_bnt_arm")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "shaker_bent_arm" in bad.stderr


def test_api_run_by_name(tmp_path):
    log = hs.run("shaker_bent_arm", tmp_path / "r.mcap", duration_s=0.5, settle_s=0.25)
    meta = hs.read_log(log).metadata["hav_sim.run"]
    assert meta["scenario_name"] == "shaker_bent_arm" and meta["scenario_path"] == str(shipped.find("shaker_bent_arm"))


def test_examples_lists_every_shipped_scenario():
    res = run_cli("examples")
    assert res.returncode == 0
    for name in shipped.names():
        assert name in res.stdout
    assert "Bent arm, handle-driven, flat PSD" in res.stdout  # shaker_bent_arm's description
    doc = json.loads(run_cli("examples", "--json").stdout)
    assert [s["name"] for s in doc["scenarios"]] == shipped.names()


def test_examples_copy_and_overwrite(tmp_path):
    target = tmp_path / "mine"
    res = run_cli("examples", "--copy", str(target))
    assert res.returncode == 0, res.stderr
    assert sorted(p.stem for p in target.glob("*.toml")) == shipped.names()
    (target / "shaker_bent_arm.toml").write_text("# edited")
    again = run_cli("examples", "--copy", str(target))
    assert again.returncode == 2 and "--force" in again.stderr
    assert (target / "shaker_bent_arm.toml").read_text() == "# edited"  # nothing overwritten
    assert run_cli("examples", "--copy", str(target), "--force").returncode == 0
    assert (target / "shaker_bent_arm.toml").read_bytes() == (ROOT / "scenarios" / "shaker_bent_arm.toml").read_bytes()
    assert run_cli("examples", "--force").returncode == 2


@pytest.mark.filterwarnings("ignore:push_n")  # the tool's pushes lie beyond Table 4.12: extrapolated, as said
def test_copied_scenarios_still_find_their_files(tmp_path):
    # a sweep names its base scenario beside it; a tool scenario its parameter file by name
    shipped.copy(tmp_path)
    assert shipped.referenced_files(ROOT / "scenarios" / "sweep_tool_design.toml") == [
        ROOT / "scenarios" / "chipping_hammer_coupled_low_speed_78N.toml"
    ]
    from hav_sim.studies import sweep

    base, _, cases = sweep.load(tmp_path / "sweep_tool_design.toml")
    assert base == (tmp_path / "chipping_hammer_coupled_low_speed_78N.toml").resolve() and len(cases) == 16
    scn = scenario.load(tmp_path / "chipping_hammer_coupled_low_speed_78N.toml")
    assert scn.tool is not None
