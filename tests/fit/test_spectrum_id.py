"""Identified chipping-hammer handle spectra against Adewusi (2009) Tables 5.1 and 5.6.

The acceptance of issue 13's spectrum work, for all four measured conditions:

- a_rms and a_hw within 3 % of Table 5.1;
- every substructure carrying >= 5 % of the total VPA within 15 % of Table 5.6;
- the total within 5 %;

each in the frequency domain (the shipped spectrum and the preset excitation built from it,
through the compiled bent-arm model) and in the time domain (the virtual shaker stepping the
preset through the engine; one excitation period in periodic steady state, so the mean
damper power over it is exact). The smaller shares' residuals are reported, not bounded.
"""

from __future__ import annotations

import doctest
import json
import math
import tomllib
from fnmatch import fnmatch

import numpy as np
import pytest

from helpers import ROOT
from hav_sim import cli, scenario
from hav_sim.engine import simulate
from hav_sim.excitation import percussion
from hav_sim.fit import spectrum_id
from hav_sim.frequency import vpa
from hav_sim.model import assembly
from hav_sim.runner import pipeline
from hav_sim.spectral import weighting
from hav_sim.errors import HavSimError

CONDITIONS = spectrum_id.CONDITIONS
PRESET = {condition: name for name, condition in percussion.PRESET_CONDITIONS.items()}
# One excitation period holding whole blow pairs and whole output periods: 16 pairs at
# 30.5 Hz sampled at 12.2 kHz, 21 pairs at 43.75 Hz at 10 kHz.
WINDOW = {"low": (64 / 61, 12200.0), "high": (0.96, 10000.0)}
SETTLE_S = 0.5  # the slowest mode (3.7 Hz, zeta 0.42) decays by e^-5 over it


def _one_line(excinfo) -> str:
    msg = str(excinfo.value)
    assert msg and "\n" not in msg
    return msg


def _meets_the_tables(condition: str, a_rms: float, a_hw: float, vpa_mw: dict[str, float]) -> dict[str, float]:
    """Assert the acceptance bands; return every substructure's residual (for the report)."""
    t = spectrum_id.TARGETS[condition]
    assert a_rms == pytest.approx(t.a_rms, rel=0.03), condition
    assert a_hw == pytest.approx(t.a_hw, rel=0.03), condition
    total = sum(t.vpa_mw.values())
    residuals = {name: vpa_mw[name] / want - 1 for name, want in t.vpa_mw.items()}
    for name, want in t.vpa_mw.items():
        if want >= 0.05 * total:
            assert abs(residuals[name]) <= 0.15, (condition, name, residuals[name])
    got_total = sum(vpa_mw[name] for name in t.vpa_mw)
    assert got_total == pytest.approx(total, rel=0.05), condition
    assert got_total == pytest.approx(spectrum_id.TABLE_5_6_TOTAL_MW[condition], rel=0.05), condition
    return residuals


@pytest.fixture(scope="module")
def arm():
    return assembly.handle_driven("bent_arm")


@pytest.fixture(scope="module")
def spectra():
    return {c: spectrum_id.load_identified(c) for c in CONDITIONS}


@pytest.fixture(scope="module")
def presets():
    """The presets over the scenario files' 8 s period, seed 1."""
    return {c: percussion.chipping_hammer_preset(PRESET[c], 8.0, 1) for c in CONDITIONS}


# --------------------------------------------------------------------------- frequency domain


@pytest.mark.parametrize("condition", CONDITIONS)
def test_shipped_spectrum_meets_the_tables(arm, spectra, condition):
    """The stored spectrum's VPA, recomputed here through the compiled model (not read from the file)."""
    s = spectra[condition]
    got = s.vpa_in(arm)
    _meets_the_tables(condition, s.a_rms, s.a_hw, got)
    # the file's record agrees with the recomputation
    for name, value in s.vpa_mw.items():
        assert got[name] == pytest.approx(value, rel=1e-9), name


@pytest.mark.parametrize("condition", CONDITIONS)
def test_preset_excitation_meets_the_tables(arm, spectra, presets, condition):
    """The preset's own lines, line by line (Eq. 5.1), carry the identified spectrum."""
    exc, s = presets[condition], spectra[condition]
    assert exc.kind == "chipping_hammer" and exc.description["spectrum"] == "identified"
    got = {
        k: 1e3 * v
        for k, v in vpa.by_substructure(arm, vpa.line_power(arm, exc.frequencies_hz, exc.phasors, 2.5, 1e3)).items()
    }
    _meets_the_tables(condition, exc.a_rms, exc.a_hw, got)
    assert exc.a_rms == pytest.approx(s.a_rms, rel=1e-9)  # the band powers are spread exactly
    assert exc.a_hw == pytest.approx(s.a_hw, rel=1e-3)  # the floor sampled at 1/8 Hz instead of integrated
    for name in ("fingers", "palm", "wrist", "elbow", "total"):
        assert got[name] == pytest.approx(s.vpa_mw[name], rel=2e-3), name


# --------------------------------------------------------------------------- time domain


def _time_domain(condition: str):
    """Step the scenario's preset through the engine over one steady-state period: a_rms,
    a_hw of the prescribed handle motion and the mean damper power per substructure (mW)."""
    period, rate = WINDOW[condition.split("_")[0]]
    path = ROOT / "scenarios" / f"chipping_hammer_{condition}.toml"
    scn = scenario.load(path).with_overrides(duration_s=SETTLE_S + period, settle_s=SETTLE_S, output_rate_hz=rate)
    prep = pipeline.build(scn)
    names = [c.name for c in simulate.channel_groups(prep.driven)["/hav/damper"]]
    blocks = list(simulate.run(prep.driven, prep.excitation, scn.simulation.duration_s, rate, 0.5))
    damper = np.concatenate([b.data["/hav/damper"] for b in blocks])
    acc = np.concatenate([b.data["/hav/drive"][:, 2] for b in blocks])
    n = round(period * rate)
    power = {t: float(damper[-n:, names.index(f"{t}_power")].mean()) for t in vpa.damper_names(prep.assembly)}
    return prep, acc[-n:], {k: 1e3 * v for k, v in vpa.by_substructure(prep.assembly, power).items()}


@pytest.fixture(scope="module")
def time_runs():
    return {c: _time_domain(c) for c in CONDITIONS}


@pytest.mark.parametrize("condition", CONDITIONS)
def test_time_domain_meets_the_tables(time_runs, condition):
    prep, acc, got = time_runs[condition]
    exc = prep.excitation
    # the logged handle acceleration is the excitation (its levels from the samples, independently)
    assert math.sqrt(np.mean(acc**2)) == pytest.approx(exc.a_rms, rel=1e-6)
    _meets_the_tables(condition, exc.a_rms, exc.a_hw, got)
    # time and frequency domain on the same excitation: the project's 1e-5 agreement holds
    asm = prep.assembly
    freq = vpa.by_substructure(asm, vpa.line_power(asm, exc.frequencies_hz, exc.phasors, 0.1, 1e4))
    for name in ("fingers", "palm", "wrist", "elbow", "shoulder", "total"):
        assert got[name] == pytest.approx(1e3 * freq[name], rel=1e-5), name


# --------------------------------------------------------------------------- the fit


@pytest.fixture(scope="module")
def plain(arm):
    """Plain NNLS (no prior) for high speed, 78 N."""
    return percussion.identify_hammer(spectrum_id.TARGETS["high_speed_78N"], arm, prior="none")


def test_shipped_files_regenerate(arm, spectra, plain):
    """identify_hammer reproduces a shipped file; without the prior the fit is as good (5 points)."""
    condition = "high_speed_78N"
    s = percussion.identify_hammer(spectrum_id.TARGETS[condition], arm)
    ref = spectra[condition]
    np.testing.assert_allclose(s.coefficients, ref.coefficients, rtol=1e-6, atol=1e-9 * ref.coefficients.max())
    assert plain.method["prior"] == "none" and int(np.count_nonzero(plain.coefficients)) <= 9  # a vertex
    for name, r in s.residuals().items():
        assert abs(r["residual"] - plain.residuals()[name]["residual"]) < 0.05, name
    assert ref.provenance["command"].startswith("hav-sim tool-spectrum all") and ref.provenance["date"]


def test_consistent_targets_are_met_exactly(arm):
    """Targets computed from a known non-negative spectrum (the pulse train, evaluated line by
    line through vpa.line_power, not through the fit's matrices) are recovered to 1e-3."""
    exc = percussion.chipping_hammer(8.0, blow_rate_hz=30.5, a_rms=20.0, a_hw=4.0, seed=3, pulse_ms=2.0)
    inside = (exc.frequencies_hz >= 2.5) & (exc.frequencies_hz < 1e3)  # the identification band, [2.5, 1000)
    f, x = exc.frequencies_hz[inside], exc.phasors[inside]
    per = vpa.by_substructure(arm, vpa.line_power(arm, f, x, 2.5, 1e3))
    a_rms, a_hw = weighting.a_hw_of_lines(f, x)
    t = spectrum_id.Targets("known", 30.5, a_rms, a_hw, {k: 1e3 * v for k, v in per.items() if k != "total"})
    s = spectrum_id.identify(t, arm)
    for name, r in s.residuals().items():
        assert abs(r["residual"]) < 1e-3, (name, r)


def test_weights_steer_the_fit(arm, plain):
    t = spectrum_id.TARGETS["high_speed_78N"]
    base = plain.residuals()["palm"]["residual"]
    steered = spectrum_id.identify(t, arm, weights={"palm": 5.0}).residuals()["palm"]["residual"]
    assert abs(steered) < abs(base)


@pytest.mark.parametrize("module", [spectrum_id, percussion])
def test_doctests(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted >= 4


# --------------------------------------------------------------------------- the spectrum object


def test_views_integrate_to_the_levels(spectra):
    s = spectra["low_speed_78N"]
    f, g = s.narrowband(0.5)
    assert float(np.sum(g) * 0.5) == pytest.approx(s.a_rms**2, rel=1e-9)
    bands = s.third_octave_rms()
    assert float(np.sum(bands["rms_m_s2"] ** 2)) == pytest.approx(s.a_rms**2, rel=1e-9)
    iso = s.third_octave_rms([6.3, 8.0, 10.0, 1000.0, 1250.0])
    assert iso["nominal_hz"].tolist() == [6.3, 8.0, 10.0, 1000.0, 1250.0]
    assert iso["rms_m_s2"][-1] == 0.0  # 1250 Hz lies above the identified band
    assert s.freqs_hz.size == s.psd.size


def test_impact_character(presets, spectra):
    """Pulses at the blows: the largest |a| of most blow intervals lies near the blow, and a
    different seed is a different realization of the same spectrum."""
    exc = presets["high_speed_78N"]
    n_blows, per = exc.description["n_blows"], 400  # samples per blow period: 17.5 kHz
    a = exc.motion_on_grid(8.0 / (n_blows * per), n_blows * per)[2]
    # intervals centred on the blows: the peak's offset from the blow, in blow periods
    offsets = np.argmax(np.abs(np.roll(a, per // 2).reshape(n_blows, per)), axis=1) / per - 0.5
    assert np.mean(np.abs(offsets) < 0.1) > 0.9
    other = percussion.chipping_hammer_preset("high_78N", 8.0, 2)
    np.testing.assert_allclose(np.abs(other.phasors), np.abs(exc.phasors), rtol=1e-12)
    assert not np.allclose(other.phasors, exc.phasors)


def test_short_run_moves_narrow_bands_to_free_lines(spectra):
    exc = percussion.identified_hammer(spectra["high_speed_78N"], 0.2, 1)
    assert exc.description["floor_bands_moved"] >= 1
    assert exc.a_rms == pytest.approx(spectra["high_speed_78N"].a_rms, rel=1e-9)


# --------------------------------------------------------------------------- command line and files


def test_cli_json_plot_and_file(tmp_path, capsys):
    out, fig = tmp_path / "s.toml", tmp_path / "s.svg"
    argv = ["tool-spectrum", "low_speed_118N", "--json", "-o", str(out), "--plot", str(fig)]
    assert cli.main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["residuals"]) >= {"fingers", "shoulder", "trunk", "total", "a_rms", "a_hw"}
    assert doc["residuals"]["shoulder"]["share"] < 0.05  # a small share: reported with its residual
    assert fig.stat().st_size > 10_000 and b"<svg" in fig.read_bytes()[:500]
    again = spectrum_id.load(out)
    np.testing.assert_allclose(
        again.coefficients, spectrum_id.load_identified("low_speed_118N").coefficients, rtol=1e-6
    )
    assert cli.main(argv) == 2 and "exists; use --force" in capsys.readouterr().err


def test_targets_file_and_text_report(tmp_path, capsys):
    path = tmp_path / "t.toml"
    path.write_text(
        '[targets]\nname = "mine"\nblow_rate_hz = 30.5\na_rms = 20.0\na_hw = 4.0\n[targets.vpa_mw]\nwrist = 150.0\n'
    )
    assert cli.main(["tool-spectrum", "--targets", str(path), "--prior", "none"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("mine: blow rate 30.5 Hz") and "prior none" in text
    wrist = next(line for line in text.splitlines() if line.startswith("wrist"))
    assert wrist.split()[1:3] == ["150", "150"] and "(share < 5 %)" not in wrist
    inline = ["--blow-rate", "30.5", "--a-rms", "20", "--a-hw", "4", "--vpa", "wrist=150", "--prior", "none"]
    assert cli.main(["tool-spectrum", *inline, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["condition"] == "command_line" and doc["residuals"]["wrist"]["identified"] == pytest.approx(
        150.0, rel=1e-3
    )
    report = spectrum_id.text(spectrum_id.load_identified("low_speed_118N"))
    assert "shoulder" in report and "(share < 5 %)" in report


def test_spectra_ship_in_the_wheel():
    globs = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    for c in CONDITIONS:
        rel = f"chipping_hammer/spectra/{c}.toml"
        assert (ROOT / "models_mjcf" / rel).is_file()
        assert any(fnmatch(rel, g) for g in globs["hav_sim.models_mjcf"]), rel


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "changes, start",
    [
        ({"a_rms": -1.0}, "a_rms:"),
        ({"a_hw": float("nan")}, "a_hw:"),
        ({"a_hw": 30.0}, "a_hw:"),
        ({"blow_rate_hz": float("inf")}, "blow_rate_hz:"),
        ({"vpa_mw": {"wrist": -5.0}}, "vpa_mw.wrist:"),
        ({"vpa_mw": {"wrist": float("inf")}}, "vpa_mw.wrist:"),
        ({"vpa_mw": {}}, "vpa_mw:"),
    ],
)
def test_bad_targets(arm, changes, start):
    t = spectrum_id.Targets(**{**spectrum_id.TARGETS["low_speed_78N"].__dict__, **changes})
    with pytest.raises(HavSimError) as e:
        spectrum_id.identify(t, arm)
    assert _one_line(e).startswith(start)


def test_bad_input_one_line(arm, tmp_path, capsys):
    with pytest.raises(HavSimError) as e:
        spectrum_id.load_identified("medium_speed_90N")
    assert all(c in _one_line(e) for c in CONDITIONS)
    iso = assembly.handle_driven("iso10068")
    with pytest.raises(HavSimError) as e:
        spectrum_id.identify(spectrum_id.TARGETS["low_speed_78N"], iso)
    assert _one_line(e).startswith("vpa_mw.fingers: iso10068 has no substructure 'fingers' (allowed: skin, hand, arm)")
    with pytest.raises(HavSimError) as e:
        percussion.chipping_hammer_preset("low_78N", 8.0, 1, ringing=[(1400.0, 0.04, 1.0)])
    assert _one_line(e).startswith("ringing:")
    with pytest.raises(HavSimError) as e:
        percussion.from_config({"type": "chipping_hammer", "preset": "low_78N", "spectrum": "measured"}, 8.0, 1)
    assert _one_line(e).startswith("excitation.spectrum:")
    bad = tmp_path / "bad.toml"
    bad.write_text("[targets]\nblow_rate_hz = 30.5\na_rms = -20.0\na_hw = 4.0\n[targets.vpa_mw]\nwrist = 150.0\n")
    for argv, needle in (
        (["tool-spectrum", "medium"], "condition: got 'medium'"),
        (["tool-spectrum", "--targets", str(bad)], "targets.a_rms: got -20.0"),
        (
            ["tool-spectrum", "--blow-rate", "30.5", "--a-rms", "inf", "--a-hw", "4", "--vpa", "wrist=1"],
            "--a-rms: got 'inf'",
        ),
        (["tool-spectrum", "low_speed_78N", "--a-rms", "20"], "condition: give one of"),
        (["tool-spectrum", "low_speed_78N", "--model", "iso10068"], "has no substructure 'fingers'"),
        (["tool-spectrum", "low_speed_78N", "--weights", "elbow=-1"], "weights.elbow:"),
        (["tool-spectrum", "low_speed_78N", "--regularization", "nan"], "regularization:"),
    ):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("hav-sim: error: ") and needle in err and err.count("\n") == 1, err
