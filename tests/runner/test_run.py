"""End-to-end virtual shaker runs: the README default, MCAP validity, bad input, interrupts."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import ROOT, run_cli
from hav_sim import scenario
from hav_sim.engine import simulate
from hav_sim.errors import HavSimWarning
from hav_sim.io import mcap_log
from hav_sim.runner import pipeline

DEFAULT = ROOT / "scenarios" / "shaker_bent_arm.toml"
DOCTOR = Path(sys.executable).with_name("pymcap-cli")


def _doctor(path: Path) -> None:
    res = subprocess.run([str(DOCTOR), "doctor", str(path)], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """The README default scenario, shortened to 1 s, through the CLI."""
    out = tmp_path_factory.mktemp("run") / "default.mcap"
    res = run_cli("run", str(DEFAULT), "-o", str(out), "--duration", "1", "--settle", "0", "--no-progress")
    assert res.returncode == 0, res.stderr
    return out, res


def test_default_scenario_cli_output(default_run):
    out, res = default_run
    assert f"wrote {out}" in res.stdout
    assert "a_hw = 5.25 m/s^2" in res.stdout and "a_rms =" in res.stdout


def test_default_scenario_passes_doctor(default_run):
    _doctor(default_run[0])


def test_default_scenario_reads_back_bit_exact(default_run):
    out, _ = default_run
    log = mcap_log.read_log(out)
    assert log.complete and not log.warnings
    scn = scenario.load(DEFAULT).with_overrides(duration_s=1.0, settle_s=0.0)
    prep = pipeline.build(scn)
    groups = simulate.channel_groups(prep.driven)
    blocks = list(simulate.run(prep.driven, prep.excitation, 1.0, scn.simulation.output_rate_hz, scn.log.block_s))
    for topic, chans in groups.items():
        data = np.vstack([b.data[topic] for b in blocks])
        for j, ch in enumerate(chans):
            stored = pipeline.as_logged(ch.name, data[:, j], scn.log.precision)  # as the scenario logs them
            np.testing.assert_array_equal(log.channels[ch.name], stored, err_msg=ch.name)
            assert log.units[ch.name] == ch.unit


def test_log_carries_run_configuration(default_run):
    log = mcap_log.read_log(default_run[0])
    run = log.metadata["hav_sim.run"]
    for key in ("scenario_toml", "parameters", "versions", "seed", "integrator", "timestep_s", "excitation"):
        assert key in run, key
    assert "table_4_4_combined_after.toml" in run["parameters"]
    # timestep_s = "auto": the handle-driven bent arm steps at the output period, set by RK4's forcing error
    assert run["integrator"] == "RK4" and float(run["timestep_s"]) == pytest.approx(1e-4, rel=1e-12)
    assert "forcing limit" in run["timestep_rule"]
    assert "model.xml" in log.attachments and b"<mujoco" in log.attachments["model.xml"]
    assert log.metadata["hav_sim.status"]["complete"] == "true"


def test_reproducible_with_seed(tmp_path):
    scn = scenario.load(DEFAULT).with_overrides(duration_s=0.2, settle_s=0.0)
    a = pipeline.build(scn).excitation
    b = pipeline.build(scn).excitation
    c = pipeline.build(scn.with_overrides(seed=2)).excitation
    np.testing.assert_array_equal(a.phasors, b.phasors)
    assert not np.allclose(a.phasors, c.phasors)


def test_never_overwrites_without_force(default_run, tmp_path):
    out = tmp_path / "x.mcap"
    out.write_bytes(b"precious")
    res = run_cli("run", str(DEFAULT), "-o", str(out), "--duration", "0.1", "--settle", "0", "--no-progress")
    assert res.returncode == 2 and "--force" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert out.read_bytes() == b"precious"
    res = run_cli("run", str(DEFAULT), "-o", str(out), "--duration", "0.1", "--settle", "0", "--no-progress", "--force")
    assert res.returncode == 0, res.stderr


def test_default_output_path(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "hav_sim", "run", str(DEFAULT), "--duration", "0.05", "--settle", "0", "--no-progress"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    files = list((tmp_path / "logs").glob("shaker_bent_arm-*Z.mcap"))
    assert len(files) == 1


def test_interrupted_run_leaves_valid_incomplete_log(tmp_path):
    scn = scenario.load(DEFAULT).with_overrides(duration_s=1.0, settle_s=0.0)
    out = tmp_path / "cut.mcap"

    def stop(t):
        if t >= 0.3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        pipeline.run_scenario(scn, out, progress=stop)
    log = mcap_log.read_log(out)
    assert not log.complete
    assert log.metadata["hav_sim.status"]["complete"] == "false"
    # Interrupted after the first block that reached 0.3 s: that block is in the file.
    written = int(np.ceil(0.3 / scn.log.block_s) * scn.log.block_s * scn.simulation.output_rate_hz)
    assert log.channels["drive_acc_z"].size == written
    _doctor(out)


def test_diverging_simulation_is_stopped_and_marked(tmp_path):
    """A user model with a negative spring grows without bound: a one-line error, an incomplete log."""
    src = (ROOT / "models_mjcf" / "iso10068" / "iso10068.xml").read_text()
    model = tmp_path / "unstable.xml"
    # The model declares the negative spring: undeclared, it is refused before the run.
    model.write_text(
        src.replace('stiffness="2495"', 'stiffness="-20000"').replace(
            "<custom>", '<custom>\n    <text name="hav:negative" data="arm_earth"/>', 1
        )
    )
    scn_path = tmp_path / "unstable.toml"
    scn_path.write_text(f"""
[model]
hand_arm = "{model}"
[excitation]
type = "sine"
frequency_hz = 50.0
amplitude = 1.0
[simulation]
duration_s = 5.0
""")
    out = tmp_path / "unstable.mcap"
    res = run_cli("run", str(scn_path), "-o", str(out), "--no-progress")
    assert res.returncode == 2
    line = res.stderr.strip().splitlines()
    assert len(line) == 1 and "diverged" in line[0] and "marked incomplete" in line[0], res.stderr
    log = mcap_log.read_log(out)
    assert not log.complete and "diverged" in log.metadata["hav_sim.status"]["reason"]


def _timestep(text: str, value: str) -> str:
    """The scenario text with its timestep_s line replaced."""
    return re.sub(r"^timestep_s = .*$", f"timestep_s = {value}", text, flags=re.M)


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda s: s.replace("[simulation]", "[simulation]\nspeed = 2"), ["simulation.speed", "unknown key"]),
        (lambda s: s.replace("duration_s = 10.0", "duration_s = -1.0"), ["simulation.duration_s", "> 0"]),
        (lambda s: s.replace("duration_s = 10.0", 'duration_s = "long"'), ["simulation.duration_s", "expected float"]),
        (
            lambda s: (
                _timestep(s, "5e-3")
                .replace("output_rate_hz = 10000.0", "output_rate_hz = 200.0")
                .replace("band_hz = [2.5, 2500.0]", "band_hz = [2.5, 50.0]")
            ),
            ["timestep_s", "stability limit"],
        ),
        (lambda s: s.replace("band_hz = [2.5, 2500.0]", "band_hz = [2.5, 8000.0]"), ["excitation.band_hz", "Nyquist"]),
        (lambda s: s.replace('hand_arm = "bent_arm"', 'hand_arm = "gorilla"'), ["model.hand_arm", "bent_arm"]),
        (lambda s: s.replace('drive = "handle"', 'drive = "magic"'), ["model.drive", "fixture"]),
        (lambda s: s.replace('hand_arm = "bent_arm"', 'hand_arm = "none"'), ["model.hand_arm", "fixture"]),
        (lambda s: s.replace('integrator = "RK4"', 'integrator = "RK45"'), ["simulation.integrator", "RK4"]),
        (
            lambda s: _timestep(s, "1e-5").replace("output_rate_hz = 10000.0", "output_rate_hz = 3000.0"),
            ["output_rate_hz", "whole number"],
        ),
        (lambda s: _timestep(s, '"fast"'), ["simulation.timestep_s", "auto"]),
        (lambda s: s.replace("a_hw = 5.25", "a_hw = -5.25"), ["a_hw"]),
        (lambda s: s.replace('type = "random"', 'type = "noise"'), ["excitation.type"]),
        (lambda s: s.replace("grip_n = 30.0", "grip_n = -20.0"), ["model.grip_n", ">= 0"]),
        (lambda s: s.replace("[model]", "[model\n"), ["invalid TOML"]),
    ],
)
def test_scenario_errors(tmp_path, edit, words):
    path = tmp_path / "bad.toml"
    path.write_text(edit(DEFAULT.read_text()))
    res = run_cli("run", str(path), "-o", str(tmp_path / "bad.mcap"), "--no-progress")
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    for w in words:
        assert w in lines[0], lines[0]
    assert not (tmp_path / "bad.mcap").exists()


def test_missing_scenario_file():
    res = run_cli("run", "nope.toml")
    assert res.returncode == 2 and "does not exist" in res.stderr


def test_an_old_preview_rate_is_said_to_be_unused():
    """``log.preview_rate_hz`` (logs before layout 2) still loads, with one warning that it does nothing."""
    text = DEFAULT.read_text().replace("[log]", "[log]\npreview_rate_hz = 1000.0")
    with pytest.warns(HavSimWarning, match=r"log\.preview_rate_hz is no longer used.*plot_rate_hz"):
        scn = scenario.parse(text)
    assert scn.log.plot_rate_hz is None  # the plot topics keep their own default


def test_the_reader_of_an_old_scenario_is_not_told_to_edit_it(tmp_path):
    """The warning is for whoever runs the scenario; analysing its log says nothing of it."""
    text = DEFAULT.read_text().replace("[log]", "[log]\npreview_rate_hz = 1000.0")
    (tmp_path / "old.toml").write_text(text)
    log = tmp_path / "old.mcap"
    ran = run_cli("run", str(tmp_path / "old.toml"), "--duration", "1", "--settle", "0.5", "-o", str(log))
    assert ran.returncode == 0 and "preview_rate_hz is no longer used" in ran.stderr, ran.stderr
    read = run_cli("analyze", str(log), "--json")
    assert read.returncode == 0 and "preview_rate_hz" not in read.stderr, read.stderr
