"""Regression tests of issue 16, "Robustness": one test (or more) per defect class.

Each test states the class it covers; each failed on the code before the fix.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import ROOT, run_cli
from hav_sim import analysis, cli, excitation, scenario
from hav_sim.analysis import results
from hav_sim.cli import _output as cli_output
from hav_sim.engine import simulate
from hav_sim.io import mcap_log, outputs
from hav_sim.model import assembly, params, registry
from hav_sim.runner import pipeline
from hav_sim.studies import sweep
from hav_sim.errors import HavSimError
from hav_sim.frequency.biodynamics import frf_document
from hav_sim.io.mcap_log import Channel, Group, LogWriter, read_log

BASE = (ROOT / "scenarios" / "shaker_bent_arm.toml").read_text()
SHORT = BASE.replace("duration_s = 10.0", "duration_s = 1.5").replace("settle_s = 2.0", "settle_s = 0.5")


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    """Run the CLI in this process (fast); return status, stdout and stderr."""
    rc = cli.main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def _one_line_error(err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hav-sim: error:"), err
    for w in words:
        assert w in lines[0], (w, lines[0])


def _doctor_ok(path: Path) -> None:
    res = subprocess.run([sys.executable, "-m", "pymcap_cli", "doctor", str(path)], capture_output=True, text=True)
    if res.returncode != 0 and "No module named" in res.stderr:
        exe = Path(sys.executable).parent / "pymcap-cli"
        res = subprocess.run([str(exe), "doctor", str(path)], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.fixture(scope="module")
def short_log(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("robust")
    (tmp / "s.toml").write_text(SHORT)
    out = tmp / "run.mcap"
    pipeline.run_scenario(scenario.load(tmp / "s.toml"), out)
    return out


# ---------------------------------------------------------------- class 1: sweep case identity

SWEEP = f"""
scenario = "{ROOT / "scenarios" / "shaker_bent_arm.toml"}"
[grid]
"excitation.a_hw" = [2.5, 5.0]
"simulation.duration_s" = [1.5]
"simulation.settle_s" = [0.5]
"""


def test_changed_sweep_rerun_into_same_folder_never_returns_stale_rows(tmp_path):
    """Class 1: a changed grid rerun into D is refused, or with force reruns only the changed case."""
    import csv

    (tmp_path / "s.toml").write_text(SWEEP)
    out = tmp_path / "D"
    sweep.run(tmp_path / "s.toml", out)
    kept = (out / "case_0001.json").stat().st_mtime_ns
    (tmp_path / "s.toml").write_text(SWEEP.replace("[2.5, 5.0]", "[3.0, 5.0]"))
    with pytest.raises(HavSimError, match=r"sweep -o: .* different sweep \(in case_0000\).*--force"):
        sweep.run(tmp_path / "s.toml", out)
    table = sweep.run(tmp_path / "s.toml", out, force=True)
    with open(table) as f:
        rows = list(csv.DictReader(f))
    assert [r["excitation.a_hw"] for r in rows] == ["3.0", "5.0"]
    assert float(rows[0]["a_hw"]) == pytest.approx(3.0, rel=1e-6)
    assert (out / "case_0001.json").stat().st_mtime_ns == kept  # unchanged case not redone
    base, base_doc, _ = sweep.load(tmp_path / "s.toml")
    case = {"excitation.a_hw": 3.0, "simulation.duration_s": 1.5, "simulation.settle_s": 0.5}
    scn = sweep.scenario_for(base, base_doc, case, "case_0000")
    assert rows[0]["case_id"] == sweep.case_identity(base_doc, case, sweep.resolved_parameters(scn))


def test_stale_row_is_left_out_of_the_table(tmp_path):
    """Class 1: write_table lists only rows stored with this sweep's identity."""
    (tmp_path / "case_0000.json").write_text(json.dumps({"case": "case_0000", "case_id": "other", "a_hw": 1.0}))
    (tmp_path / "case_0001.json").write_text(json.dumps({"case": "case_0001", "case_id": "mine", "a_hw": 2.0}))
    text = sweep.write_table(tmp_path, ["mine-0", "mine"]).read_text()
    assert "case_0001" in text and "case_0000" not in text


# ---------------------------------------------------------------- classes 2 and 3: NaN, Inf, strict JSON


@pytest.mark.parametrize(
    "task, field",
    [("nan:1", "a_hv"), ("inf:1", "a_hv"), ("4.6:1e308", "hours"), ("4.6:nan", "hours"), ("2:-1", "hours")],
)
def test_exposure_rejects_non_finite_and_absurd(capsys, task, field):
    """Class 2: no 'A(8) = nan' verdict; a one-line error naming the field."""
    rc, out, err = _cli(capsys, "exposure", "3:2", task, "--json")
    assert rc == 2 and out == ""
    _one_line_error(err, field, "allowed")


def test_exposure_hours_add_up_to_at_most_a_day(capsys):
    rc, _, err = _cli(capsys, "exposure", "3:20", "4:10")
    assert rc == 2
    _one_line_error(err, "24 h")


def test_json_output_is_strict(capsys):
    """Class 2: --json never prints NaN or Infinity; they become null, with a warning."""
    cli_output._print_json({"a": float("nan"), "b": [1.0, float("inf")], "c": {"d": -float("inf")}})
    out, err = capsys.readouterr()
    assert json.loads(out) == {"a": None, "b": [1.0, None], "c": {"d": None}}
    assert "NaN" not in out and "Infinity" not in out
    assert err.startswith("hav-sim: warning: 3 values") and "a, b[1], c.d" in err


def test_log_with_nan_samples_is_refused(tmp_path, monkeypatch, capsys):
    """Class 3: NaN samples in /hav/acceleration are a one-line error, not a NaN a_hw."""
    real_run = simulate.run

    def damaged(*args, **kwargs):
        for i, block in enumerate(real_run(*args, **kwargs)):
            if i == 1:
                block.data["/hav/acceleration"][:10] = np.nan
            yield block

    monkeypatch.setattr(simulate, "run", damaged)
    (tmp_path / "s.toml").write_text(SHORT)
    pipeline.run_scenario(scenario.load(tmp_path / "s.toml"), tmp_path / "nan.mcap")
    with pytest.raises(HavSimError, match=r"NaN or infinite samples .*first at t = 0\.5 s"):
        analysis.analyze(tmp_path / "nan.mcap")
    rc, out, err = _cli(capsys, "analyze", str(tmp_path / "nan.mcap"), "--json")
    assert rc == 2 and out == ""
    _one_line_error(err, "NaN")


# ---------------------------------------------------------------- class 4: resource bounds


@pytest.mark.parametrize(
    "edit, field",
    [
        (("duration_s = 10.0", "duration_s = 1e9"), "simulation.duration_s"),
        (('timestep_s = "auto"', "timestep_s = 1e-12"), "simulation.timestep_s"),
        (("output_rate_hz = 10000.0", "output_rate_hz = 1e9"), "simulation.output_rate_hz"),
        (("duration_s = 10.0", "duration_s = 3000.0\noutput_rate_hz = 900000.0"), "simulation"),
        (('timestep_s = "auto"', "timestep_s = 1e-6"), None),  # 1e7 steps: within bounds
    ],
)
def test_resource_bounds_fail_fast_before_allocating(edit, field):
    """Class 4: each request for terabytes is refused by the validator, in well under 1 s."""
    text = BASE.replace(*edit)
    if "3000.0" in edit[1]:
        text = text.replace("output_rate_hz = 10000.0\n", "")
    t0 = time.perf_counter()
    if field is None:
        scenario.parse(text)
        return
    with pytest.raises(HavSimError, match=field):
        scenario.parse(text)
    assert time.perf_counter() - t0 < 1.0


def test_auto_step_of_a_stiff_model_is_bounded_before_allocating():
    """Class 4: a 1e20 N/m stiffness gives a ~1e-13 s auto step; the drive grid is refused, not allocated."""
    exc = excitation.random(8.0, (2.5, 2500.0), seed=1, a_hw=5.25)
    t0 = time.perf_counter()
    with pytest.raises(HavSimError, match="simulation.timestep_s: .* steps .*GiB"):
        exc.motion_on_grid(6e-13, int(1e13))
    assert time.perf_counter() - t0 < 1.0


def test_frf_points_and_dev_zero_are_bounded(capsys, tmp_path):
    """Class 4: frf --points 1e8 and `run /dev/zero` fail at once."""
    t0 = time.perf_counter()
    rc, _, err = _cli(capsys, "frf", "bent_arm", "--points", "100000000")
    assert rc == 2
    _one_line_error(err, "--points", "100000")
    rc, _, err = _cli(capsys, "run", "/dev/zero", "-o", str(tmp_path / "z.mcap"))
    assert rc == 2
    _one_line_error(err, "/dev/zero", "MiB")
    assert time.perf_counter() - t0 < 1.0


# ---------------------------------------------------------------- classes 5 and 8: locks, atomic outputs


GROUPS = [Group("/hav/force", (Channel("grip_force", "N"),))]


def _log(path, force=False):
    return LogWriter(path, GROUPS, sample_rate_hz=1000.0, metadata={}, force=force)


def test_second_writer_of_one_output_is_refused(tmp_path):
    """Class 5: while one run writes a path, another --force run fails with one line."""
    path = tmp_path / "a.mcap"
    first = _log(path, force=True)
    first.write_block(0.0, {"/hav/force": np.ones((100, 1))})
    with pytest.raises(HavSimError, match="being written by another hav-sim process"):
        _log(path, force=True)
    first.close()
    _doctor_ok(path)
    assert read_log(path).complete
    assert not list(tmp_path.glob(".*"))  # no lock or temporary file left behind


def test_concurrent_force_runs_to_one_path(tmp_path):
    """Class 5: the CLI refuses a --force run onto an output another process is writing."""
    path = tmp_path / "a.mcap"
    (tmp_path / "s.toml").write_text(SHORT)
    with outputs.OutputLock(path):
        res = run_cli("run", str(tmp_path / "s.toml"), "-o", str(path), "--force", "--no-progress")
    assert res.returncode == 2 and not path.exists()
    _one_line_error(res.stderr, "being written by another hav-sim process")


def test_force_run_that_fails_keeps_the_good_log(tmp_path):
    """Class 8: --force writes beside the old log; an incomplete new one never replaces it."""
    path = tmp_path / "a.mcap"
    with _log(path) as w:
        w.write_block(0.0, {"/hav/force": np.ones((1000, 1))})
    good = path.read_bytes()
    w = _log(path, force=True)
    w.write_block(0.0, {"/hav/force": np.zeros((10, 1))})
    assert path.read_bytes() == good  # nothing destroyed before the new log is complete
    w.close(complete=False, reason="diverged")
    assert path.read_bytes() == good
    partial = mcap_log.partial_path(path)
    assert w.path == partial and not read_log(partial).complete
    with _log(path, force=True) as w:
        w.write_block(0.0, {"/hav/force": np.full((5, 1), 2.0)})
    assert read_log(path).channels["grip_force"].tolist() == [2.0] * 5


def test_analyze_report_needs_force_to_overwrite(tmp_path, short_log, capsys):
    """Class 8: analyze --report DIR refuses to overwrite report.md without --force, before analysing."""
    rep = tmp_path / "rep"
    rep.mkdir()
    (rep / "report.md").write_text("mine")
    t0 = time.perf_counter()
    rc, _, err = _cli(capsys, "analyze", str(short_log), "--report", str(rep), "--no-model")
    assert rc == 2 and time.perf_counter() - t0 < 1.0
    _one_line_error(err, "--report", "report.md", "--force")
    assert (rep / "report.md").read_text() == "mine"
    rc, out, err = _cli(capsys, "analyze", str(short_log), "--report", str(rep), "--no-model", "--force")
    assert rc == 0, err
    assert (rep / "report.md").read_text() != "mine" and (rep / "summary.json").exists()
    assert not [p for p in rep.iterdir() if p.name.startswith(".")]


def test_fit_outputs_are_checked_before_the_fit(tmp_path, capsys):
    """Classes 8, 13 and 17: fit -o EXISTING, --report FILE or --report DIR refuse at once."""
    (tmp_path / "p.toml").write_text("x")
    (tmp_path / "f").write_text("x")
    rep = tmp_path / "rep"
    rep.mkdir()
    (rep / "report.md").write_text("x")
    for extra, words in (
        (["-o", str(tmp_path / "p.toml")], ("exists", "--force")),
        (["--report", str(tmp_path / "f")], ("is a file",)),
        (["--report", str(rep)], ("report.md", "--force")),
    ):
        rc, _, err = _cli(capsys, "fit", str(tmp_path / "missing.csv"), *extra)
        assert rc == 2
        _one_line_error(err, *words)


# ---------------------------------------------------------------- class 6: SIGTERM and SIGHUP


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_signal_leaves_a_doctor_clean_incomplete_log(tmp_path, sig):
    """Class 6: kill -TERM / -HUP mid-run: footer written, hav_sim.status complete = false."""
    (tmp_path / "s.toml").write_text(BASE.replace("duration_s = 10.0", "duration_s = 60.0"))
    path = tmp_path / "t.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "hav_sim", "run", str(tmp_path / "s.toml"), "-o", str(path), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    deadline = time.time() + 60
    while (not path.exists() or path.stat().st_size < 200_000) and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    assert f"stopped by {signal.Signals(sig).name}" in err and "marked incomplete" in err
    _doctor_ok(path)
    log = read_log(path)
    assert not log.complete and signal.Signals(sig).name in log.metadata["hav_sim.status"]["reason"]


# ---------------------------------------------------------------- class 7: names


@pytest.mark.parametrize("name", ["/elsewhere/abs", "../../x", "", "a\x01b", ".hidden", "a b"])
def test_scenario_name_cannot_leave_logs(name):
    """Class 7: the name becomes a file name in logs/, so it has no separators or dot-dot."""
    text = BASE.replace('name = "shaker_bent_arm"', f"name = {json.dumps(name)}")
    with pytest.raises(HavSimError, match="scenario.name: got"):
        scenario.parse(text)


def test_default_name_from_an_odd_file_name_is_safe(tmp_path):
    path = tmp_path / "my run (2).toml"
    path.write_text(BASE.replace('name = "shaker_bent_arm"\n', ""))
    scn = scenario.load(path)
    assert scn.name == "my_run__2_" and pipeline.default_output(scn).parent == Path("logs")


@pytest.mark.parametrize("name", ["", "a\nb"])
def test_empty_or_control_character_output_names(capsys, name):
    """Class 17: empty or control-character file names are refused."""
    rc, _, err = _cli(capsys, "run", str(ROOT / "scenarios" / "shaker_bent_arm.toml"), "-o", name)
    assert rc == 2
    _one_line_error(err, "control characters")


# ---------------------------------------------------------------- class 9: absurd models


@pytest.mark.parametrize("fn", ["1e-3", "inf", "1e12"])
def test_absurd_handle_natural_frequency_is_refused(fn):
    """Class 9: handle_fn_hz = 1e-3 ran with a 12484 % energy residual; inf died in LinAlgError."""
    text = (ROOT / "scenarios" / "shaker_bare_handle.toml").read_text()
    text = (
        text.replace("[model]\n", f"[model]\nhandle_fn_hz = {fn}\n")
        if "handle_fn_hz" not in text
        else "\n".join(
            f"handle_fn_hz = {fn}" if line.startswith("handle_fn_hz") else line for line in text.splitlines()
        )
    )
    with pytest.raises(HavSimError, match="model.handle_fn_hz"):
        scenario.parse(text, ROOT / "scenarios" / "x.toml")


def test_run_with_a_broken_energy_ledger_is_not_reported_as_success(tmp_path, monkeypatch, capsys):
    """Class 9: 'energy ledger residual: +12484 %' came with exit status 0."""

    def fake(scn, out, force=False, progress=None):
        return pipeline.RunSummary(Path(out), True, 1.0, 1.0, 1.5, 0.1, 124.84)

    monkeypatch.setattr(pipeline, "run_scenario", fake)
    (tmp_path / "s.toml").write_text(SHORT)
    rc, out, err = _cli(capsys, "run", str(tmp_path / "s.toml"), "-o", str(tmp_path / "r.mcap"), "--no-progress")
    assert rc == 3 and "+12484.000 %" in out
    assert err.startswith("hav-sim: warning: the energy ledger residual +1.25e+04 % exceeds 5 %")


# ---------------------------------------------------------------- class 10: seeds


def test_seed_in_one_place():
    """Class 10: --seed against [excitation] seed is an error; an excitation seed is the recorded seed."""
    text = BASE.replace("\na_hw = 5.25\n", "\na_hw = 5.25\nseed = 7\n").replace("seed = 1\n", "")
    scn = scenario.parse(text)
    assert scn.simulation.seed == 7  # the metadata's "seed" is the seed the data used
    with pytest.raises(HavSimError, match="--seed: the scenario fixes excitation.seed = 7"):
        scn.with_overrides(seed=2)
    assert scn.with_overrides(seed=7).simulation.seed == 7
    with pytest.raises(HavSimError, match="excitation.seed: 7 conflicts with simulation.seed = 1"):
        scenario.parse(BASE.replace("\na_hw = 5.25\n", "\na_hw = 5.25\nseed = 7\n"))


def test_sweep_over_simulation_seed_with_a_fixed_excitation_seed_is_refused(tmp_path):
    """Class 10: such a sweep made identical cases."""
    (tmp_path / "base.toml").write_text(
        BASE.replace("\na_hw = 5.25\n", "\na_hw = 5.25\nseed = 7\n").replace("seed = 1\n", "")
    )
    (tmp_path / "s.toml").write_text('scenario = "base.toml"\n[grid]\n"simulation.seed" = [1, 2]\n')
    with pytest.raises(HavSimError, match="sweep case_0000 .*excitation.seed"):
        sweep.load(tmp_path / "s.toml")


# ---------------------------------------------------------------- class 11: sweep validation


def test_sweep_validates_every_case_before_running_any(tmp_path):
    """Class 11: case 1's a_hw = -1 is found before case 0 runs, and the error names case_0001."""
    (tmp_path / "s.toml").write_text(SWEEP.replace("[2.5, 5.0]", "[2.5, -1.0]"))
    with pytest.raises(HavSimError, match=r"sweep case_0001.*excitation.a_hw: got -1.0"):
        sweep.run(tmp_path / "s.toml", tmp_path / "out")
    assert not (tmp_path / "out" / "case_0000.json").exists()


# ---------------------------------------------------------------- class 12: user MJCF values

BENT_XML = (ROOT / "models_mjcf" / "bent_arm" / "bent_arm.xml").read_text()


@pytest.mark.parametrize(
    "edit, words",
    [
        (
            (
                'name="finger_pad" class="arm_spring" stiffness="94714"',
                'name="finger_pad" class="arm_spring" stiffness="-94714"',
            ),
            "tendon 'finger_pad' stiffness = -94714",
        ),
        (('stiffness="94714" damping="103.14"', 'stiffness="94714" damping="-103.14"'), "tendon 'finger_pad' damping"),
        (
            ('<joint name="grip_z" class="arm_slide"/>', '<joint name="grip_z" type="hinge" axis="0 1 0"/>'),
            "must be a slide joint",
        ),
        (
            (
                '<body name="grip" pos="0.36 -0.19 1.215">',
                '<body name="carrier" pos="0.36 -0.19 1.215">'
                '<joint name="carrier_z" type="slide" axis="1 0 0"/>'
                '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
                '<body name="grip">',
            ),
            "must not be inside a moving body ('carrier' has joints)",
        ),
    ],
)
def test_user_mjcf_values_are_checked_for_every_command(tmp_path, capsys, edit, words):
    """Class 12: a negative tendon stiffness or a hinge grip_z gave modes with zeta < 0 or NaN."""
    assert edit[0] in BENT_XML
    text = BENT_XML.replace(*edit)
    if "carrier" in edit[1]:  # close the carrier body after the grip's
        i = text.index('<body name="grip">')
        j = text.index("</body>", text.index('<body name="palm_tissue"', i)) + len("</body>")
        j = text.index("</body>", j) + len("</body>")
        text = text[:j] + "</body>" + text[j:]
    (tmp_path / "m.xml").write_text(text)
    for command in ("modes", "frf"):
        rc, out, err = _cli(capsys, command, str(tmp_path / "m.xml"), "--json")
        assert rc == 2 and out == ""
        _one_line_error(err, words)


# ---------------------------------------------------------------- class 13: internal errors


def test_user_mjcf_without_annotations_is_one_line_error(tmp_path, capsys):
    """Class 13: a user MJCF without hav: annotations died with KeyError 'z' in run."""
    import re

    (tmp_path / "m.xml").write_text(re.sub(r"<custom>.*?</custom>", "", BENT_XML, flags=re.S))
    text = SHORT.replace('hand_arm = "bent_arm"', f'hand_arm = "{tmp_path / "m.xml"}"')
    text = "\n".join(line for line in text.splitlines() if not line.startswith(("fit =", "grip_n =", "push_n =")))
    (tmp_path / "s.toml").write_text(text)
    rc, _, err = _cli(capsys, "run", str(tmp_path / "s.toml"), "-o", str(tmp_path / "r.mcap"), "--no-progress")
    assert rc == 2
    _one_line_error(err, "hav:axis:z")


def test_non_utf8_files_are_one_line_errors(tmp_path, capsys):
    """Class 13: non-UTF-8 scenario, parameter and target files raised UnicodeDecodeError."""
    bad = 'name = "caf\xe9"\n'.encode("latin-1")
    for what, args in (
        ("scenario", ["run", "s.toml"]),
        ("parameter file", ["modes", "bent_arm", "--params", "s.toml"]),
        ("targets", ["fit", "s.csv"]),
    ):
        (tmp_path / args[-1]).write_bytes(bad)
        args = [str(tmp_path / a) if a.startswith("s.") else a for a in args]
        rc, _, err = _cli(capsys, *args)
        assert rc == 2, err
        _one_line_error(err, what, "UTF-8")


def test_source_as_a_string_and_bad_selection_words(tmp_path):
    """Classes 13 and 16: [source] as a string; default = "no"; an unknown stage."""
    base = '[selection]\nmodel = "bent_arm"\n[parameters]\nm_f = "0.1 kg"\n'
    for text, words in (
        ('source = "Table 4.4"\n' + base, "source: got 'Table 4.4'"),
        (base.replace('model = "bent_arm"', 'model = "bent_arm"\ndefault = "no"'), "selection.default: got 'no'"),
        (base.replace('model = "bent_arm"', 'model = "bent_arm"\nstage = "during"'), "selection.stage: got 'during'"),
    ):
        (tmp_path / "p.toml").write_text(text)
        with pytest.raises(HavSimError, match=words):
            params.load(tmp_path / "p.toml")


def test_bad_json_in_log_metadata_is_one_line_error():
    """Class 13: analysis read metadata JSON with json.loads and died with JSONDecodeError."""
    with pytest.raises(HavSimError, match="log metadata: substructures"):
        results._meta_json({"substructures": "{not json"}, "substructures", "{}")
    with pytest.raises(HavSimError, match="log metadata: settle_s"):
        results._meta_float({"settle_s": "soon"}, "settle_s", "0")


def test_negative_target_magnitude_is_one_line_error(tmp_path, capsys):
    """Class 13: a negative magnitude raised ValueError in the log of the fit."""
    rows = ["frequency_hz,dpmi_magnitude"] + [f"{f},{-1.0 if f == 20 else 10.0}" for f in (10, 20, 30, 40)]
    (tmp_path / "t.csv").write_text("\n".join(rows) + "\n")
    rc, _, err = _cli(capsys, "fit", str(tmp_path / "t.csv"))
    assert rc == 2
    _one_line_error(err, "dpmi_magnitude", "> 0")


def test_report_naming_an_existing_file_fails_before_the_analysis(tmp_path, short_log, capsys):
    """Class 13: --report FILE raised FileExistsError after the whole analysis."""
    (tmp_path / "f").write_text("x")
    t0 = time.perf_counter()
    rc, _, err = _cli(capsys, "analyze", str(short_log), "--report", str(tmp_path / "f"))
    assert rc == 2 and time.perf_counter() - t0 < 1.0
    _one_line_error(err, "--report", "is a file")


# ---------------------------------------------------------------- class 14: metadata against data


def test_metadata_that_does_not_match_the_attached_model_is_flagged(tmp_path, monkeypatch, short_log):
    """Class 14: a scenario text edited to extended_arm gave a frequency-domain VPA of another model."""
    assert "vpa_frequency_mw" in analysis.analyze(short_log)
    real = pipeline._metadata

    def edited(prep):
        meta = real(prep)
        meta["scenario_toml"] = meta["scenario_toml"].replace('hand_arm = "bent_arm"', 'hand_arm = "extended_arm"')
        return meta

    monkeypatch.setattr(pipeline, "_metadata", edited)
    (tmp_path / "s.toml").write_text(SHORT)
    pipeline.run_scenario(scenario.load(tmp_path / "s.toml"), tmp_path / "edited.mcap")
    r = analysis.analyze(tmp_path / "edited.mcap")
    assert "vpa_frequency_mw" not in r and "vpa_time_mw" in r
    assert any("does not describe the model that made its data" in w for w in r["warnings"])


def test_time_and_frequency_vpa_that_disagree_are_flagged(tmp_path, monkeypatch, short_log):
    """Class 9: an absurd run's VPA domains differed by 58 % and were reported without a word.

    Here the log's damper coefficients claim twice the model's: the time-domain VPA doubles,
    the model's frequency-domain VPA does not, and the analysis must say so.
    """
    r = analysis.analyze(short_log)
    assert abs(r["difference_pct"]["total"]) < 1.0 and not any("domain VPA differ" in w for w in r["warnings"])
    real = pipeline._metadata

    def doubled(prep):
        meta = real(prep)
        meta["dampers"] = json.dumps({k: 2.0 * v for k, v in json.loads(meta["dampers"]).items()})
        return meta

    monkeypatch.setattr(pipeline, "_metadata", doubled)
    (tmp_path / "s.toml").write_text(SHORT)
    pipeline.run_scenario(scenario.load(tmp_path / "s.toml"), tmp_path / "doubled.mcap")
    r = analysis.analyze(tmp_path / "doubled.mcap")
    assert r["difference_pct"]["total"] == pytest.approx(100.0, rel=0.01)
    assert any("time- and frequency-domain VPA differ by +100.0 %" in w for w in r["warnings"])


# ---------------------------------------------------------------- class 15: misleading messages


def test_nan_settle_names_settle_s():
    """Class 15: settle_s = nan passed and the error named duration_s."""
    with pytest.raises(HavSimError, match=r"simulation.settle_s: got nan \(allowed: a finite number\)"):
        scenario.parse(BASE.replace("settle_s = 2.0", "settle_s = nan"))


@pytest.mark.parametrize(
    "edit, words",
    [
        (("a_hw = 5.25", "a_hw = 1e300"), "excitation.a_hw: got 1e+300"),
        (
            (
                'type = "random"\nband_hz = [2.5, 2500.0]\na_hw = 5.25',
                'type = "multisine"\nband_hz = [2.5, 1000.0]\nresolution_hz = 3e-9\na_hw = 5.25',
            ),
            "simulation.duration_s - settle_s = 1 s does not suit the excitation",
        ),
    ],
)
def test_excitation_messages_name_the_right_key(tmp_path, capsys, edit, words):
    """Class 15: a_hw = 1e300 said 'reduce simulation.timestep_s'; resolution_hz named excitation.duration_s."""
    assert edit[0] in SHORT
    (tmp_path / "s.toml").write_text(SHORT.replace(*edit))
    rc, _, err = _cli(capsys, "run", str(tmp_path / "s.toml"), "-o", str(tmp_path / "r.mcap"), "--no-progress")
    assert rc == 2 and "excitation.duration_s" not in err and "timestep" not in err
    _one_line_error(err, words)
    assert not (tmp_path / "r.mcap").exists()


def test_mujoco_mass_error_names_the_body(tmp_path, capsys):
    """Class 15: MuJoCo's 'mass and inertia of moving bodies' error named no body."""
    old = '<inertial pos="0 0 0" mass="0.11" diaginertia="1e-5 1e-5 1e-5"/>'
    assert old in BENT_XML
    (tmp_path / "m.xml").write_text(BENT_XML.replace(old, '<inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>'))
    rc, _, err = _cli(capsys, "modes", str(tmp_path / "m.xml"))
    assert rc == 2
    _one_line_error(err, "mass and inertia", "finger_bone")


def test_reversed_band_says_so(short_log, capsys):
    """Class 15: --band 500 100 said 'outside the logged range'."""
    rc, _, err = _cli(capsys, "analyze", str(short_log), "--band", "500", "100")
    assert rc == 2
    _one_line_error(err, "--band: got 500 100", "F1 < F2")


def test_short_window_coarsens_the_default_resolution_with_a_warning(tmp_path):
    """Class 15: a 0.5 s window was refused because of a --resolution the user never gave."""
    (tmp_path / "s.toml").write_text(SHORT.replace("duration_s = 1.5", "duration_s = 1.0"))
    pipeline.run_scenario(scenario.load(tmp_path / "s.toml"), tmp_path / "r.mcap")
    r = analysis.analyze(tmp_path / "r.mcap", model=False)
    assert r["resolution_hz"] == 2.0 and any("resolution of 2 Hz" in w for w in r["warnings"])
    with pytest.raises(HavSimError, match="--resolution: 1 Hz needs 10000 samples"):
        analysis.analyze(tmp_path / "r.mcap", resolution_hz=1.0, model=False)


def test_cut_log_channels_share_one_extent(tmp_path, short_log):
    """A log cut mid-chunk ends its topics at different times; all channels are cut to the common part."""
    data = short_log.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) * 2 // 3])
    with pytest.warns(UserWarning, match="truncated"):
        log = read_log(tmp_path / "cut.mcap")
    assert len({v.size for v in log.channels.values()}) == 1


# ---------------------------------------------------------------- class 16: options ignored or misread


@pytest.mark.parametrize(
    "args, words",
    [
        (["analyze", "LOG", "--cancel-mass", "-1"], ("--cancel-mass", "positive")),
        (["handle", "--fn", "1e12"], ("--fn", "100000")),
    ],
)
def test_options_out_of_range_are_refused(capsys, short_log, args, words):
    rc, _, err = _cli(capsys, *[str(short_log) if a == "LOG" else a for a in args])
    assert rc == 2
    _one_line_error(err, *words)


def test_fit_weights_and_fixed_must_name_something(tmp_path):
    """Class 16: fit --weights banana=1 and --fixed zz_9 were accepted and ignored."""
    from hav_sim.fit import identify

    start = params.select(registry.params_dir(registry.model_file("bent_arm")), "bent_arm")
    doc = frf_document(assembly.handle_driven("bent_arm", start), np.geomspace(5, 500, 8))
    rows = ["frequency_hz,dpmi_magnitude"] + [f"{f},{m}" for f, m in zip(doc["frequency_hz"], doc["dpmi"]["magnitude"])]
    (tmp_path / "t.csv").write_text("\n".join(rows) + "\n")
    targets = identify.read_targets(tmp_path / "t.csv")
    with pytest.raises(HavSimError, match="--weights: 'banana' is not a response"):
        identify.fit("bent_arm", targets, start, weights={"banana": 1.0}, starts=1, max_nfev=1)
    with pytest.raises(HavSimError, match="--fixed: 'zz_9' is not a parameter"):
        identify.fit("bent_arm", targets, start, fixed=("zz_9",), starts=1, max_nfev=1)


def test_infinite_pose_amplification_is_refused():
    """Class 16: pose_amplification = inf wrote NaN into every /tf message."""
    with pytest.raises(HavSimError, match="log.pose_amplification"):
        scenario.parse(BASE.replace("pose_amplification = 1000.0", "pose_amplification = inf"))


# ---------------------------------------------------------------- class 17: hygiene


def test_no_python_or_mujoco_warning_text_on_stderr(tmp_path, short_log):
    """Class 17: warnings are one 'hav-sim: warning:' line each; MUJOCO_LOG.TXT is not written."""
    data = short_log.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) * 95 // 100])  # the last chunk cut
    res = subprocess.run(
        [sys.executable, "-m", "hav_sim", "analyze", str(tmp_path / "cut.mcap"), "--no-model", "--json"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    lines = res.stderr.strip().splitlines()
    assert lines and all(line.startswith("hav-sim: warning:") for line in lines), res.stderr
    assert "UserWarning" not in res.stderr and "warnings.warn" not in res.stderr
    # A MuJoCo warning (a singular mass matrix here) goes through Python's warnings.
    code = (
        "import mujoco, warnings\nfrom hav_sim.model import annotations\n"
        'm = mujoco.MjModel.from_xml_string(\'<mujoco><option timestep="1e300"/><worldbody><body>'
        '<joint type="slide"/><geom size=".1" mass="1"/></body></worldbody></mujoco>\')\n'
        "d = mujoco.MjData(m); d.qacc_warmstart[:] = 1e300; d.qvel[:] = 1e300\n"
        "with warnings.catch_warnings(record=True) as w:\n    warnings.simplefilter('always')\n"
        "    [mujoco.mj_step(m, d) for _ in range(3)]\nprint(len(w), w[0].message if w else '')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith(tuple("123456789")) and "MuJoCo:" in res.stdout, res.stdout + res.stderr
    assert "WARNING" not in res.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
