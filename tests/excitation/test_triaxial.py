"""Tri-axial handle: one handle driven along x_h, y_h and z_h at once, one hand-arm model per axis.

The references are independent of the code under test: the frequency-domain core on the
same compiled model (and each axis model compiled alone), the ISO 5349-1 weighting applied
in the test to the raw logged accelerations, the logged dissipation of every damper, and
the prescribed displacements for the 3-D poses Foxglove shows.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

import reference_equations as ref
from hav_sim import analysis, scenario
from hav_sim.engine import simulate
from hav_sim.excitation import triaxial
from hav_sim.frequency import biodynamics
from hav_sim.io import mcap_log
from hav_sim.model import assembly, linear
from hav_sim.runner import pipeline
from hav_sim.errors import HavSimError

RES_HZ = 2.5  # line spacing of the x and z multisines: one period is 0.4 s
SETTLE_S = 1.2  # the slowest mode (bent arm, 4.1 Hz, decay rate 10.6 /s) has decayed to 3e-6
AXIS_MODELS = {"x": "iso10068", "y": "iso10068", "z": "bent_arm"}

#: The acceptance case, shipped as a scenario (tools/triaxial_acceptance.py runs it too).
MULTISINE = (Path(__file__).resolve().parents[2] / "scenarios" / "triaxial_multisine.toml").read_text()


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One tri-axial multisine run, read back from its MCAP file, and its analysis."""
    scn = scenario.parse(MULTISINE)
    assert (scn.simulation.settle_s, scn.simulation.duration_s) == (SETTLE_S, SETTLE_S + 1 / RES_HZ)
    out = tmp_path_factory.mktemp("tri") / "run.mcap"
    summary = pipeline.run_scenario(scn, out)
    return scn, pipeline.build(scn), mcap_log.read_log(out), analysis.analyze(out), summary, out


def _lines(x: np.ndarray, n: int, freqs: np.ndarray, fs: float = 1e4) -> np.ndarray:
    """Complex amplitudes of the last n samples (whole periods) at the given line frequencies."""
    return np.fft.rfft(x[-n:])[np.rint(freqs * n / fs).astype(int)]


def test_each_axis_dpmi_matches_the_frequency_domain_core(run):
    """Acceptance: each axis's DPMI within 0.1 % (and 0.1 deg) of the linear core's up to 500 Hz."""
    scn, prep, log, result, _, _ = run
    n = int(round(scn.simulation.output_rate_hz / RES_HZ))
    for a in "xyz":
        f = prep.excitation.axes[a].frequencies_hz
        V = _lines(log.channels[f"drive_acc_{a}"], n, f) / (2j * np.pi * f)
        got = _lines(log.channels[f"driving_point_force_{a}"], n, f) / V
        want = biodynamics.dpmi(prep.assembly, biodynamics.respond(prep.assembly, f, f"grip_{a}"))
        low = f <= 500.0
        ratio = got[low] / want[low]
        assert np.abs(np.abs(ratio) - 1).max() < 1e-3, a
        assert np.abs(np.degrees(np.angle(ratio))).max() < 0.1, a
        # what `analyze` reports line by line is the same estimate, and so is its (periodic) H1
        lines = result["axes"][a]["dpmi_lines"]
        np.testing.assert_allclose(lines["frequency_hz"], f)
        np.testing.assert_allclose(lines["magnitude"], np.abs(got), rtol=1e-9)
        frf = result["axes"][a]["frf"]
        assert frf["estimator"]["method"] == "periodic"
        h1 = np.array(frf["dpmi"]["magnitude"]) * np.exp(1j * np.radians(frf["dpmi"]["phase_deg"]))
        np.testing.assert_allclose(frf["frequency_hz"], f)
        assert np.abs(h1[low] / want[low] - 1).max() < 1e-3, a


def test_each_axis_is_its_model_alone():
    """The tri-axial composition changes nothing on any axis: each axis's DPMI and transmissibilities
    equal those of its model compiled alone: z_h models turned onto x_h and y_h (hinges and y_h
    outputs included), and the ISO 10068:2012 per-axis models, each on its own axis."""
    f = np.geomspace(2.5, 1000.0, 25)
    for axes in ({"x": "bent_arm", "y": "iso10068", "z": "extended_arm"}, {a: f"iso10068_2012_{a}" for a in "xyz"}):
        _same_as_alone(assembly.triaxial_driven(axes), axes, f)


def _same_as_alone(asm, axes, f) -> None:
    for a, name in axes.items():
        alone = assembly.handle_driven(name)
        r1, r3 = biodynamics.respond(alone, f), biodynamics.respond(asm, f, f"grip_{a}")
        np.testing.assert_allclose(biodynamics.dpmi(asm, r3), biodynamics.dpmi(alone, r1), rtol=1e-10)
        turned = assembly.axis_map(alone.annotations.drive, a)  # where the model's own axes go
        composed = biodynamics.transmissibility(asm, r3)
        for key, t in biodynamics.transmissibility(alone, r1).items():
            site, own = key.rsplit("_", 1)
            np.testing.assert_allclose(composed[f"{a}_{site}_{turned[own]}"], t, rtol=1e-9, atol=1e-12)
        # the other axes' models stay at rest when only this axis moves
        other = [i for i, n in enumerate(r3.lin.dof_names) if n[:2] not in (f"{a}_",) and i not in r3.lin.drives]
        assert np.abs(r3.q[:, other]).max() < 1e-12


def test_a_hv_is_the_vector_sum_of_the_weighted_axes(run):
    """Acceptance: a_hv = sqrt(sum a_hw^2), with W_h applied in the test to the raw logged accelerations
    (the tests' own implementation of the ISO 5349-1 filters, ``reference_equations.iso5349_wh``)."""
    scn, prep, log, result, summary, _ = run
    n = int(round(scn.simulation.output_rate_hz / RES_HZ))
    a_hw = {}
    for a in "xyz":
        spectrum = np.fft.rfft(log.channels[f"grip_acc_{a}"][-n:]) * 2.0 / n
        f = np.fft.rfftfreq(n, 1.0 / scn.simulation.output_rate_hz)
        a_hw[a] = np.sqrt(np.sum(np.abs(ref.iso5349_wh(f[1:]) * spectrum[1:]) ** 2) / 2.0)
        assert result["a_hw"][a] == pytest.approx(a_hw[a], rel=1e-6)
    independent = np.sqrt(sum(v**2 for v in a_hw.values()))
    assert result["a_hv"] == pytest.approx(independent, rel=1e-6)
    assert summary.a_hw == pytest.approx(independent, rel=1e-6)  # the run's printed a_hv: the prescription
    a8 = analysis.analyze(run[5], exposure_hours=2.0, model=False)["exposure"]["a8_m_s2"]
    assert a8 == pytest.approx(independent * np.sqrt(2.0 / 8.0), rel=1e-6)


def test_total_vpa_is_the_sum_of_the_axes(run):
    """Acceptance: the total VPA is the sum of the axes'; it equals the mean logged dissipation of
    every damper, and each axis's time-domain VPA its frequency-domain value."""
    scn, prep, log, result, _, _ = run
    per_axis = {a: result["axes"][a]["vpa_time_mw"]["total"] for a in "xyz"}
    assert result["vpa_time_mw"]["total"] == pytest.approx(sum(per_axis.values()), rel=1e-12)
    for a in "xyz":
        subs = {k: v for k, v in result["axes"][a]["vpa_time_mw"].items() if k != "total"}
        assert per_axis[a] == pytest.approx(sum(subs.values()), rel=1e-12)
        assert result["axes"][a]["vpa_frequency_mw"]["total"] == pytest.approx(per_axis[a], rel=1e-4)
    window = log.time_s["dissipation_w"] >= SETTLE_S - 1e-9
    logged = 1e3 * float(np.mean(log.channels["dissipation_w"][window]))
    assert result["vpa_time_mw"]["total"] == pytest.approx(logged, rel=1e-6)


def test_foxglove_poses_move_the_handle_in_three_dimensions(run):
    """/tf carries the handle's 3-D motion: rest position + amplification x sum of the logged
    displacements along the three axes' world directions."""
    scn, prep, log, _, _, path = run
    with open(path, "rb") as fh:
        frames = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=[mcap_log.TF_TOPIC])]
    grip = [next(t for t in f["transforms"] if t["child_frame_id"] == "grip") for f in frames]
    t = np.array([g["timestamp"]["sec"] + 1e-9 * g["timestamp"]["nsec"] for g in grip])
    pos = np.array([[g["translation"][k] for k in "xyz"] for g in grip])
    idx = np.rint(t * scn.simulation.output_rate_hz).astype(int)
    rest = pos[0] - scn.log.pose_amplification * sum(
        log.channels[f"drive_disp_{a}"][0] * prep.assembly.annotations.axes[a] for a in "xyz"
    )
    want = rest + scn.log.pose_amplification * sum(
        np.outer(log.channels[f"drive_disp_{a}"][idx], prep.assembly.annotations.axes[a]) for a in "xyz"
    )
    np.testing.assert_allclose(pos, want, atol=1e-9)
    assert np.all(np.ptp(pos, axis=0) > 1e-4)  # it moves along every world direction


def test_channels_carry_si_units_and_their_axis(run):
    _, _, log, _, _, path = run
    for a in "xyz":
        assert log.units[f"drive_disp_{a}"] == "m" and log.units[f"drive_vel_{a}"] == "m/s"
        assert log.units[f"drive_acc_{a}"] == log.units[f"grip_acc_{a}"] == "m/s^2"
        assert log.units[f"driving_point_force_{a}"] == "N"
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    meta = {c.topic: c.metadata for c in summary.channels.values()}
    force = json.loads(meta["/hav/force"]["descriptions"])
    assert force["driving_point_force_x"].endswith("along x_h") and force["z_fingers_force_z"].endswith("along z_h")
    axes = json.loads(log.metadata["hav_sim.run"]["axes"])
    assert {a: axes[a]["model"] for a in "xyz"} == AXIS_MODELS and axes["x"]["direction"] == [0.0, -1.0, 0.0]


def test_engine_drives_a_coupled_three_axis_handle():
    """Room for coupled models: a handle whose slides are coupled through one 2-D mass (a spring
    across x_h and z_h) is stepped by the same engine, and each line of the response is the
    superposition of the linear core's per-drive columns."""
    xml = """<mujoco><compiler angle="radian"/><option gravity="0 0 0"/><worldbody>
      <body name="grip"><joint name="grip_x" type="slide" axis="0 -1 0"/><joint name="grip_y" type="slide"
        axis="0 0 -1"/><joint name="grip_z" type="slide" axis="1 0 0"/>
        <body name="skin"><inertial pos="0 0 0" mass="0.02" diaginertia="1e-7 1e-7 1e-7"/>
        <site name="skin"/></body></body>
      <body name="arm" pos="-0.1 0 0"><joint name="arm_x" type="slide" axis="0 -1 0"/>
        <joint name="arm_z" type="slide" axis="1 0 0"/><inertial pos="0 0 0" mass="1.5" diaginertia="1e-3 1e-3 1e-3"/>
        <site name="arm"/></body></worldbody>
      <tendon><fixed name="kx" stiffness="4e4" damping="60"><joint joint="arm_x" coef="1"/>
        <joint joint="grip_x" coef="-1"/></fixed>
      <fixed name="kz" stiffness="9e4" damping="90"><joint joint="arm_z" coef="1"/><joint joint="grip_z" coef="-1"/>
      </fixed><fixed name="kxz" stiffness="2e4" damping="30"><joint joint="arm_x" coef="1"/>
        <joint joint="grip_z" coef="-0.5"/><joint joint="grip_y" coef="0.3"/></fixed></tendon>
      <custom><numeric name="hav:axis:x" data="0 -1 0"/><numeric name="hav:axis:y" data="0 0 -1"/>
        <numeric name="hav:axis:z" data="1 0 0"/><text name="hav:output:arm_x" data="arm x"/>
        <text name="hav:output:arm_z" data="arm z"/></custom></mujoco>"""
    import mujoco

    from hav_sim import excitation
    from hav_sim.model import annotations

    spec = mujoco.MjSpec.from_string(xml)
    driven = ("grip_x", "grip_y", "grip_z")
    asm = assembly.Assembly("coupled", spec.compile(), spec, annotations.parse(spec), driven)
    period = 0.2
    exc = triaxial.TriaxialExcitation(
        {a: excitation.multisine(period, (5.0 * (i + 1), 600.0), resolution_hz=5.0 * (i + 1), a_rms=5.0 + i)
         for i, a in enumerate("xyz")}
    )  # fmt: skip
    dm = simulate.prepare(asm, "RK4", 1e-4)
    blocks = list(simulate.run(dm, exc, 1.0 + period, 1e4, 0.1))
    acc = np.concatenate([b.data["/hav/acceleration"] for b in blocks])
    names = [c.name for c in simulate.channel_groups(dm)["/hav/acceleration"]]
    n = int(round(period * 1e4))
    f = np.arange(1, 121) / period
    lin = linear.linearize(asm.model, driven)
    q = linear.base_motion_responses(lin, f)  # (nf, nv, 3)
    drive = np.column_stack([np.interp(f, e.frequencies_hz, np.abs(e.phasors), 0, 0) > 0 for e in exc.axes.values()])
    for out in ("arm_x", "arm_z"):
        row = linear.site_jacobian(asm.model, out.split("_")[0], asm.annotations.axes[out[-1]])
        X = np.zeros(f.size, complex)
        for j, e in enumerate(exc.axes.values()):
            k = np.searchsorted(f, e.frequencies_hz)
            X[k] += (q[k, :, j] @ row) * e.phasors  # acceleration per unit drive acceleration
        live = drive.any(axis=1) & (np.abs(X) > 1e-6 * np.abs(X).max())
        got = _lines(acc[:, names.index(f"arm_acc_{out[-1]}")], n, f)[live]
        assert np.abs(got / (X[live] * n / 2) - 1).max() < 1e-3, out
        rest = _lines(acc[:, names.index(f"arm_acc_{out[-1]}")], n, f)[~live]
        assert rest.size == 0 or np.abs(rest).max() < 1e-6 * np.abs(got).max()  # arm_z: z_h lines only


# --------------------------------------------------------------------------- excitation


def test_axis_seeds_are_independent_and_reproducible_and_a_hv_scales_them():
    cfg = {a: {"type": "random", "band_hz": [5.0, 1000.0], "a_hw": 2.0} for a in "xyz"}
    one, two = (triaxial.from_config(cfg, 1.0, seed=4) for _ in range(2))
    for a in "xyz":
        np.testing.assert_array_equal(one.axes[a].phasors, two.axes[a].phasors)
    assert not np.allclose(one.axes["x"].phasors, one.axes["y"].phasors)
    assert one.a_hv == pytest.approx(np.sqrt(3) * 2.0, rel=1e-12)
    scaled = triaxial.from_config({**cfg, "z": {**cfg["z"], "a_hw": 4.0}, "a_hv": 7.0}, 1.0, seed=4)
    assert scaled.a_hv == pytest.approx(7.0, rel=1e-12)
    assert scaled.axes["z"].a_hw / scaled.axes["x"].a_hw == pytest.approx(2.0, rel=1e-12)
    assert scaled.summary()["axes"]["x"]["description"]["seed"] == triaxial.axis_seed(4, "x")


def _record(path: Path, columns: int, n: int = 2048, fs: float = 1e4) -> np.ndarray:
    """A CSV record of smooth accelerations (a few lines well below Nyquist) per column."""
    t = np.arange(n) / fs
    rng = np.random.default_rng(0)
    data = np.column_stack(
        [
            sum(rng.normal() * np.sin(2 * np.pi * f * t + rng.uniform(0, 6)) for f in (55.0, 130.0, 310.0))
            for _ in range(columns)
        ]
    )
    header = "time_s," + ",".join(f"a{i}" for i in range(columns))
    rows = [header] + [",".join([f"{ti:.10g}"] + [f"{v:.17g}" for v in row]) for ti, row in zip(t, data)]
    path.write_text("\n".join(rows) + "\n")
    return data


def test_three_channel_record_drives_each_axis_with_its_column(tmp_path):
    data = _record(tmp_path / "tri.csv", 3)
    exc = triaxial.from_config({"type": "record", "path": "tri.csv", "channels": ["a2", "a0", "a1"]}, 0.2, 0, tmp_path)
    t = np.arange(data.shape[0]) / 1e4
    middle = (t > 0.06) & (t < t[-1] - 0.06)  # outside the 0.05 s end tapers
    for a, column in zip("xyz", (2, 0, 1)):
        _, _, acc = exc.axes[a].motion_on_grid(1e-4, data.shape[0])
        expected = data[:, column] - data[:, column].mean()
        np.testing.assert_allclose(acc[middle], expected[middle], atol=1e-6 * np.abs(expected).max())


# --------------------------------------------------------------------------- bad input


def _one_line_error(text: str, tmp_path: Path | None = None) -> str:
    path = None if tmp_path is None else tmp_path / "s.toml"
    if path is not None:
        path.write_text(text)
    with pytest.raises(HavSimError) as err:
        scn = scenario.load(path) if path is not None else scenario.parse(text)
        pipeline.build(scn)
    message = str(err.value)
    assert "\n" not in message
    return message


def test_missing_axis_model_is_a_one_line_error():
    text = MULTISINE.replace('axes = {x = "iso10068", y = "iso10068", ', 'axes = {x = "iso10068", ')
    assert _one_line_error(text).startswith("model.axes.y: missing (allowed: a hand-arm model for each of x, y, z")
    assert _one_line_error(MULTISINE.replace('x = "iso10068"', 'x = "iso1068"')).startswith("model.axes.x.model:")
    no_table = MULTISINE.split("[excitation.y]")[0] + "[simulation]" + MULTISINE.split("[simulation]")[1]
    assert _one_line_error(no_table).startswith("excitation.y: missing table [excitation.y]")


RECORD = """
[model]
axes = {x = "iso10068", y = "iso10068", z = "bent_arm"}
[excitation]
type = "record"
path = "two.csv"
[simulation]
duration_s = 0.3
settle_s = 0.1
"""


def test_record_with_the_wrong_channel_count_is_a_one_line_error(tmp_path):
    _record(tmp_path / "two.csv", 2)
    message = _one_line_error(RECORD, tmp_path)
    assert message.startswith("excitation.channels: two.csv has 2 acceleration channels (allowed: exactly 3")
    given = _one_line_error(RECORD.replace('"two.csv"', '"two.csv"\nchannels = ["a0", "a1"]'), tmp_path)
    assert given.startswith("excitation.channels: got ['a0', 'a1'] (allowed: exactly 3")


def test_sweep_of_a_triaxial_scenario_is_a_one_line_error(tmp_path):
    from hav_sim.studies import sweep

    (tmp_path / "s.toml").write_text(MULTISINE)
    (tmp_path / "sweep.toml").write_text('scenario = "s.toml"\n[grid]\n"simulation.seed" = [1, 2]\n')
    with pytest.raises(HavSimError, match=r"^sweep case_0000: sweep.scenario: a tri-axial scenario") as err:
        sweep.load(tmp_path / "sweep.toml")
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------- report and docs


def test_report_shows_each_axis_and_a_hv(run, tmp_path):
    from hav_sim.analysis import plots, report

    _, _, _, result, _, _ = run
    text = report.report_markdown(result, tmp_path)
    assert f"| a_hv = √(a_hwx² + a_hwy² + a_hwz²) (ISO 5349-1) | {result['a_hv']:.2f} m/s² |" in text
    for a in "xyz":
        assert f"### {a}_h axis: {AXIS_MODELS[a]}" in text
        view = analysis.axis_result(result, a)
        assert {"dpmi", "transmissibility_log", "vpa_distribution"} <= set(plots.available_figures(view))
    assert report.summary(result)["a_hv"] == result["a_hv"]


def test_doctests():
    import doctest

    from hav_sim.analysis import results

    for module in (triaxial, results, assembly, linear, biodynamics):
        result = doctest.testmod(module)
        assert result.failed == 0 and result.attempted >= 2, module.__name__
