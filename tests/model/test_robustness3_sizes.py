"""Robustness, round 3 (issue 24): sizes, forces, models and tool parameters.

Each test fails on the commit before the fixes (e7857b8): hand forces overflowed or gave
NaN damping ratios, the tri-axial and tool paths allocated gigabytes before any size check,
tool parameters had no physical range, and model and parameter files of the wrong kind
were accepted or blamed on something else. No test allocates what it checks: the one that
runs the command line does so under a memory limit.
"""

from __future__ import annotations

import re
import resource
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import hav_sim as hs
from hav_sim import cli, scenario, validate
from hav_sim.engine import simulate
from hav_sim.excitation import triaxial
from hav_sim.model import assembly, params, registry
from hav_sim.runner import pipeline
from hav_sim.errors import HavSimError, HavSimWarning

ROOT = Path(__file__).resolve().parents[2]
HAMMER = (ROOT / "scenarios" / "chipping_hammer_coupled_high_speed_78N.toml").read_text()
TOOL_PARAMS = ROOT / "models_mjcf" / "chipping_hammer" / "params"


def _cli(capsys, *argv: str) -> tuple[int, str]:
    rc = cli.main(list(argv))
    return rc, capsys.readouterr().err.strip()


@pytest.mark.parametrize(
    "argv, field",
    [
        (("frf", "bent_arm", "--grip", "1e6"), "--grip"),
        (("frf", "bent_arm", "--push", "1e308"), "--push"),
        (("validate", "bent_arm", "--grip", "1e5"), "--grip"),
        (("modes", "bent_arm", "--grip", "1e4", "--push", "1e4"), "--grip"),
    ],
)
def test_hand_forces_beyond_the_physical_range_are_one_line_errors(capsys, argv, field):
    rc, err = _cli(capsys, *argv)
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"hav-sim: error: {field}: got ") and "allowed: 0 to" in err


def test_hand_forces_are_bounded_on_every_path():
    top_grip, top_push = validate.MAX_GRIP_N, validate.MAX_PUSH_N
    assert 400.0 <= top_grip <= 1000.0 and 150.0 <= top_push <= 1000.0  # physiology, not a number picked for a test
    with pytest.raises(HavSimError, match=r"^grip_n: got 1e\+308 \(allowed: 0 to 600 N"):
        params.at_force("bent_arm", 1e308)
    with pytest.raises(HavSimError, match=r"^push_n: got 1e\+308"):
        hs.load_model("bent_arm", push_n=1e308)
    # A tool's feed force (the operating point of a free-running tool), through the API.
    with pytest.raises(HavSimError, match=r"^tool.push_n: got 1e\+308 \(allowed: 0 to 500 N"):
        simulate.ToolPoint(2600.0, 1e308)
    text = HAMMER.replace('drive = "tool"', 'drive = "tool"\ngrip_n = 1e308')
    with pytest.raises(HavSimError, match=r"grip_n: got 1e\+308"):
        pipeline.build(scenario.parse(text))


def test_an_extrapolated_set_that_is_not_stable_is_refused():
    # Within the force range, but extrapolated so far that a stiffness is ~1e-16 of its
    # reference: the model has a root on the imaginary axis (NaN damping ratios before).
    # The check sits where a set meets its model (assembly), so every path that builds one runs it.
    with pytest.warns(HavSimWarning, match="outside the tabulated span"):
        ps = params.at_force("extended_arm", 600.0, 500.0)
    for build in (
        lambda: assembly.handle_driven("extended_arm", ps),
        lambda: assembly.fixture_driven("extended_arm", ps),
        lambda: assembly.triaxial_driven({"x": "iso10068", "y": "iso10068", "z": "extended_arm"}, {"z": ps}),
    ):
        with pytest.raises(
            HavSimError, match=r"^grip_n, push_n: 600 N, 500 N gives an extrapolated extended_arm .*not stable"
        ):
            build()
    with pytest.warns(HavSimWarning):
        ps = params.at_force("bent_arm", 200.0, 100.0)  # extrapolated, stable: accepted with its warning
    assert all(np.isfinite(v) and v > 0 for v in ps.si().values())
    assembly.handle_driven("bent_arm", ps)


def _limited():
    resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))


def test_a_triaxial_run_is_sized_before_anything_is_allocated(tmp_path):
    (tmp_path / "tri.toml").write_text(
        'name = "tri"\n[model]\naxes = {x = "iso10068_2012_x", y = "iso10068_2012_y", '
        'z = {model = "bent_arm", grip_n = 500.0}}\n'
        + "".join(f'[excitation.{a}]\ntype = "random"\nband_hz = [2.5, 2500.0]\na_hw = 3.0\n' for a in "xyz")
        + "[simulation]\nduration_s = 3.0\nsettle_s = 2.0\n"
    )
    out = tmp_path / "tri.mcap"
    # From the checkout's root, so that `-m hav_sim` is this tree's; limited, so that a run
    # that would allocate fails at once instead of taking the machine's memory.
    res = subprocess.run(
        [sys.executable, "-m", "hav_sim", "run", str(tmp_path / "tri.toml"), "-o", str(out)],
        capture_output=True, text=True, timeout=60, preexec_fn=_limited, cwd=ROOT,
    )  # fmt: skip
    err = [line for line in res.stderr.splitlines() if "error" in line]
    assert res.returncode == 2 and len(err) == 1, res.stderr[-2000:]
    assert "simulation.timestep_s = auto" in err[0] and "grip 500 N" in err[0] and "GiB" in err[0]
    assert not list(tmp_path.glob("*.mcap")), "refused before the log was opened"


@pytest.mark.parametrize(
    "line, symbol",
    [('F_seal = "1e6 N"', "F_seal"), ('m_striker = "1e-6 kg"', "m_striker"), ('k_mount = "1e12 N/m"', "k_mount")],
)
def test_tool_parameters_have_a_physical_range(tmp_path, line, symbol):
    with pytest.raises(HavSimError, match=rf"^tool.{symbol}: .* is outside its physical range \(allowed: "):
        scenario.parse(HAMMER.replace("push_n = 78.0", f"push_n = 78.0\n{line}"))
    path = tmp_path / "bad.toml"
    path.write_text(f'[selection]\nmodel = "chipping_hammer"\ninherits = "{TOOL_PARAMS / "sds_max.toml"}"\n'
                    f"[parameters]\n{line}\n")  # fmt: skip
    with pytest.raises(HavSimError, match=rf"^bad.toml: parameters.{symbol}: .* outside its physical range"):
        params.load(path)


def test_the_tool_ranges_hold_every_shipped_set_and_the_calibration_bounds():
    for file in sorted(TOOL_PARAMS.glob("*.toml")):
        ps = params.load(file)
        assert set(ps.values) <= set(validate.TOOL_RANGES), file.name
    spec = tomllib.loads((ROOT / "models_mjcf" / "chipping_hammer" / "fit_tool.toml").read_text())
    for symbol, b in spec["bounds"].items():
        lo, hi, _ = validate.TOOL_RANGES[symbol]
        for text in (b["lower"], b["upper"]):
            assert lo <= params.parse_quantity(symbol, text).value <= hi, (symbol, text)


@pytest.mark.filterwarnings("ignore:push_n 78 N is outside")
def test_a_tool_auto_step_is_bounded_naming_its_parameter(monkeypatch):
    short = HAMMER.replace("duration_s = 10.0", "duration_s = 0.5").replace("settle_s = 2.0", "settle_s = 0.25")
    scn = scenario.parse(short)
    monkeypatch.setattr(validate._sizes, "MAX_MEMORY_BYTES", 2**20)  # as if the step were 100 times smaller
    with pytest.raises(
        HavSimError, match=r"^simulation.timestep_s = auto, .*striker_chisel stiffness .*k_impact = 6e\+07"
    ):
        pipeline.build(scn)


def test_a_text_file_given_as_a_model_is_said_not_to_be_mjcf(capsys, tmp_path):
    (tmp_path / "notes.xml").write_text("grip 40 N, push 50 N\n")
    (tmp_path / "other.xml").write_text("<robot/>\n")
    rc, err = _cli(capsys, "frf", str(tmp_path / "notes.xml"), "--grip", "40")
    assert rc == 2 and "model notes.xml: not an MJCF file" in err and "params" not in err, err
    with pytest.raises(HavSimError, match=r"other.xml: not an MJCF file \(its root element is <robot>"):
        registry.model_file(tmp_path / "other.xml")


def test_a_parameter_file_for_another_model_is_refused_naming_both(capsys, tmp_path):
    iso = ROOT / "models_mjcf" / "iso10068" / "params" / "iso10068_1998.toml"
    rc, err = _cli(capsys, "modes", "bent_arm", "--params", str(iso))
    assert rc == 2 and "the file is for model iso10068, not bent_arm" in err, err
    # Same symbols, another model named: no longer silently applied.
    text = (ROOT / "models_mjcf" / "bent_arm" / "params" / "table_4_4_dpmi.toml").read_text()
    (tmp_path / "renamed.toml").write_text(text.replace('model = "bent_arm"', 'model = "extended_arm"'))
    with pytest.raises(HavSimError, match=r"^renamed.toml: selection.model is 'extended_arm': .* not bent_arm"):
        hs.load_model("bent_arm", parameters=str(tmp_path / "renamed.toml"))


def test_a_triaxial_record_with_one_channel_on_several_axes_is_refused(tmp_path):
    t = np.arange(2048) / 1e4
    rows = ["time_s,a0,a1,a2"] + [f"{ti:.10g},{np.sin(300 * ti)},{np.cos(700 * ti)},0.5" for ti in t]
    (tmp_path / "tri.csv").write_text("\n".join(rows) + "\n")
    cfg = {"type": "record", "path": "tri.csv", "channels": ["a0", "a0", "a0"]}
    with pytest.raises(HavSimError, match=r"^excitation.channels: 'a0' is given for axes x, y, z \(allowed: three"):
        triaxial.from_config(cfg, 0.2, 0, tmp_path)


def test_a_site_and_a_tendon_of_one_name_are_refused(tmp_path):
    """Channels are named after sites and tendons: two things of one name would log as one.

    It was ``internal error: ValueError: repeated name 'vel:wrist' in sensor``.
    """
    import shutil

    folder = tmp_path / "bent_arm"
    shutil.copytree(registry.model_file("bent_arm").parent, folder)
    xml = folder / "bent_arm.xml"
    xml.write_text(re.sub(r"\bfinger_pad\b", "wrist", xml.read_text()))
    text = (ROOT / "scenarios" / "shaker_bent_arm.toml").read_text()
    text = text.replace('hand_arm = "bent_arm"', f'hand_arm = "{xml}"')
    scn = scenario.parse(text).with_overrides(duration_s=0.2, settle_s=0.0)
    with pytest.raises(HavSimError, match=r"^model: 'wrist' names both a site and a tendon"):
        pipeline.build(scn)
