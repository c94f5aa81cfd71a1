"""Post-processing of run logs: VPA in both domains, FRF estimates, ISO 5349-1, bad logs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import ROOT, run_cli
from hav_sim import analysis, scenario
from hav_sim.runner import pipeline
from hav_sim.spectral import weighting

DEFAULT = ROOT / "scenarios" / "shaker_bent_arm.toml"


@pytest.fixture(scope="module")
def default_compare():
    """`hav-sim vpa --compare` on the README default scenario: 10 s, 2 s settle, 8 s window."""
    res = run_cli("vpa", str(DEFAULT), "--compare", "--json")
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def test_random_time_vs_frequency_vpa(default_compare):
    """Acceptance: Gaussian random, within 2 % in total and 5 % per substructure."""
    doc = default_compare
    assert set(doc["time_mw"]) == {"fingers", "palm", "hand_back", "wrist", "elbow", "shoulder", "trunk", "total"}
    for key, pct in doc["difference_pct"].items():
        assert abs(pct) < (2.0 if key == "total" else 5.0), (key, pct)
    # The window is one period of the excitation in steady state, so the two domains
    # meet far inside the acceptance band; a regression would show here first.
    assert abs(doc["difference_pct"]["total"]) < 0.01
    assert doc["a_hw"] == pytest.approx(5.25, rel=1e-6)


def test_random_vpa_is_consistent_with_thesis_level(default_compare):
    """The realized total lies within 3 sigma (ensemble) of the flat-PSD value (816 mW)."""
    doc = default_compare
    from hav_sim.frequency import vpa
    from hav_sim.model import assembly

    asm = assembly.handle_driven("bent_arm")
    G = weighting.flat_psd_for_a_hw(5.25, 2.5, 2500.0)
    expected = (
        1e3 * vpa.by_substructure(asm, vpa.absorbed_power(asm, vpa.flat_psd(G, 2.5, 2500.0), 2.5, 1000.0))["total"]
    )
    assert abs(doc["time_mw"]["total"] - expected) < 3 * doc["time_uncertainty_mw"]["total"]


def test_multisine_time_vs_frequency_vpa(tmp_path):
    """Acceptance: multisine, within 0.5 % in total and 1 % per substructure."""
    path = tmp_path / "ms.toml"
    path.write_text(
        DEFAULT.read_text()
        .replace('type = "random"', 'type = "multisine"\nresolution_hz = 2.5')
        .replace("duration_s = 10.0", "duration_s = 2.4")
    )
    out = tmp_path / "ms.mcap"
    pipeline.run_scenario(scenario.load(path), out)
    r = analysis.analyze(out, resolution_hz=2.5)  # the window is one 0.4 s period
    for key, pct in r["difference_pct"].items():
        assert abs(pct) < (0.5 if key == "total" else 1.0), (key, pct)
    assert r["vpa_time_uncertainty_mw"]["total"] is None  # deterministic excitation: not estimable (issue #24)


SDOF = """<mujoco model="sdof"><compiler angle="radian" inertiafromgeom="false"/><option gravity="0 0 0"/>
<worldbody><body name="grip"><joint name="grip_z" type="slide" axis="1 0 0"/>
  <body name="pad"><inertial pos="0 0 0" mass="0.001" diaginertia="1e-9 1e-9 1e-9"/><site name="pad"/></body></body>
<body name="mass"><joint name="mass_z" type="slide" axis="1 0 0"/>
  <inertial pos="0 0 0" mass="2" diaginertia="1 1 1"/></body>
</worldbody>
<tendon><fixed name="link" stiffness="8000" damping="40" springlength="0">
  <joint joint="mass_z" coef="1"/><joint joint="grip_z" coef="-1"/></fixed></tendon>
<custom><numeric name="hav:axis:z" data="1 0 0"/><numeric name="hav:axis:y" data="0 0 -1"/>
<text name="hav:contact:hand" data="pad link"/><text name="hav:substructure:link" data="link"/></custom></mujoco>"""


def _sdof_exact(level, f1, f2, m=2.0, k=8000.0, c=40.0):
    """Band integral of c |dv/a|^2 G for a mass on (k, c) to the handle, written by hand."""
    f = np.geomspace(f1, f2, 400001)
    w = 2 * np.pi * f
    s = w**2 * m / (k - w**2 * m + 1j * w * c)  # relative displacement per unit handle displacement
    return float(np.trapezoid(c * np.abs(s) ** 2 * level / w**2, f))


@pytest.mark.parametrize("kind", ["random", "multisine"])
def test_single_dof_closed_form_time_domain(tmp_path, kind):
    """Band-limited white handle acceleration of one-sided PSD G on a 1-DOF model: the
    time-domain VPA equals the exact band integral (-> m G / 4 for an infinite band).
    Random: within 3 sigma of the ensemble (sigma from the line powers, stated by the
    analysis). Flat-amplitude multisine (PSD exactly G on its lines): within 0.5 %,
    the line sum vs the integral."""
    (tmp_path / "sdof.xml").write_text(SDOF)
    f1, f2, a_rms = 5.0, 400.0, 10.0
    level = a_rms**2 / (f2 - f1)
    exc = (
        f'type = "random"\nband_hz = [{f1}, {f2}]\na_rms = {a_rms}'
        if kind == "random"
        else f'type = "multisine"\nband_hz = [{f1}, {f2}]\nresolution_hz = 0.25\na_rms = {a_rms}'
    )
    (tmp_path / "sdof.toml").write_text(f"""
[model]
hand_arm = "sdof.xml"
[excitation]
{exc}
[simulation]
duration_s = {22.0 if kind == "random" else 6.0}
settle_s = 2.0
timestep_s = 1e-4
""")
    out = tmp_path / "sdof.mcap"
    pipeline.run_scenario(scenario.load(tmp_path / "sdof.toml"), out)
    r = analysis.analyze(out, band_hz=(f1, f2), resolution_hz=0.5)
    exact = 1e3 * _sdof_exact(level, f1, f2)
    got = r["vpa_time_mw"]["link"]
    assert got == pytest.approx(r["vpa_frequency_mw"]["link"], rel=1e-4)
    if kind == "random":
        sigma = r["vpa_time_uncertainty_mw"]["link"]
        assert 0 < sigma < 0.2 * exact
        assert abs(got - exact) < 3 * sigma
    else:
        assert got == pytest.approx(exact, rel=5e-3)


def test_frf_estimates_match_model(tmp_path_factory):
    out = tmp_path_factory.mktemp("frf") / "a.mcap"
    pipeline.run_scenario(scenario.load(DEFAULT), out)
    # Welch H1 with Hann segments smooths the response over about two bins, so the
    # estimate follows the model to a few per cent at 0.5 Hz resolution (8 s window). The
    # window is one period, so "auto" would take the periodic estimator (tests/analysis/test_periodic_frf.py).
    r = analysis.analyze(out, resolution_hz=0.5, estimator="welch")
    f = np.asarray(r["frf"]["frequency_hz"])
    sel = (f >= 10) & (f <= 500)
    for key in ("dpmi", "dpmi_fingers", "dpmi_palm"):
        est = np.asarray(r["frf"][key]["magnitude"])[sel]
        mod = np.asarray(r["frf_model"][key]["magnitude"])[sel]
        np.testing.assert_allclose(est, mod, rtol=0.03, err_msg=key)
        assert np.asarray(r["frf"][key]["coherence"])[sel].min() > 0.99
    for key, val in r["frf_model"]["transmissibility"].items():
        np.testing.assert_allclose(
            np.asarray(r["frf"]["transmissibility"][key]["magnitude"])[sel],
            np.asarray(val["magnitude"])[sel],
            rtol=0.03,
            err_msg=key,
        )
    # Eq. 1.3 from the DPMI (line by line) = the power the dampers take (energy balance).
    assert r["vpa_dpmi_mw"] == pytest.approx(r["vpa_time_mw"]["total"], rel=1e-4)


@pytest.fixture(scope="module")
def fixture_run(tmp_path_factory):
    """The ISO 10068 hand on the shaker fixture, 3 s with a 1 s settle (a 2 s window)."""
    out = tmp_path_factory.mktemp("fixture") / "hand.mcap"
    loaded = scenario.load(ROOT / "scenarios" / "shaker_iso10068_handle.toml")
    pipeline.run_scenario(loaded.with_overrides(duration_s=3.0, settle_s=1.0), out)
    return out


def test_handle_inertia_cancellation_fails_near_resonance(fixture_run):
    """Ch. 2: mass cancellation restores the hand's DPMI at low frequency but fails near
    the handle resonance, and 'b' and 'h' references disagree above a few hundred Hz."""
    out = fixture_run
    h = analysis.analyze(out, location="h", cancel_mass_kg=0.72, resolution_hz=2.0)
    b = analysis.analyze(out, location="b", cancel_mass_kg=0.72, resolution_hz=2.0)
    f = np.asarray(h["frf"]["frequency_hz"])
    model = np.asarray(h["frf_model"]["dpmi"]["magnitude"])
    ratio_h = np.asarray(h["frf"]["dpmi"]["magnitude"]) / model
    ratio_b = np.asarray(b["frf"]["dpmi"]["magnitude"]) / model
    low = (f > 30) & (f < 150)
    assert np.all(np.abs(ratio_h[low] - 1) < 0.03)
    near = (f > 550) & (f < 700)
    assert np.abs(ratio_h[near] - 1).max() > 0.15
    above = f > 400
    assert np.abs(ratio_b[above] - 1).max() > 0.5


def test_iso_5349_2_examples():
    assert weighting.daily_exposure([(7.4, 2.5)]) == pytest.approx(4.1, abs=0.05)
    assert weighting.daily_exposure([(4.6, 2.0), (6.0, 1.0), (3.6, 2.0)]) == pytest.approx(3.61, abs=0.005)
    assert weighting.vibration_total_value(3.0, 4.0, 12.0) == pytest.approx(13.0)
    assert "limit" in weighting.eu_verdict(5.0) and "action" in weighting.eu_verdict(2.5)
    assert weighting.eu_verdict(2.49).startswith("below")
    res = run_cli("exposure", "4.6:2", "6.0:1", "3.6:2", "--json")
    assert json.loads(res.stdout)["a8_m_s2"] == pytest.approx(3.61, abs=0.005)


def test_bad_logs(tmp_path):
    not_mcap = tmp_path / "junk.mcap"
    not_mcap.write_bytes(b"this is not an mcap file at all")
    for args, words in (
        (["analyze", str(not_mcap)], ["MCAP"]),
        (["analyze", str(tmp_path / "none.mcap")], ["none.mcap"]),
        (["exposure", "4.6"], ["AHV:HOURS"]),
    ):
        res = run_cli(*args)
        assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
        for w in words:
            assert w in res.stderr, res.stderr


@pytest.fixture(scope="module")
def short_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("short") / "short.mcap"
    pipeline.run_scenario(scenario.load(DEFAULT).with_overrides(duration_s=3.0, settle_s=1.0), out)
    return out


def test_band_outside_logged_range(short_log):
    res = run_cli("analyze", str(short_log), "--band", "10", "9000")
    assert res.returncode == 2 and "--band" in res.stderr and "5000" in res.stderr


def test_truncated_log_is_analysed_with_warning(short_log, tmp_path):
    cut = tmp_path / "cut.mcap"
    data = short_log.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.7)])
    with pytest.warns(UserWarning, match="complete chunk"):
        r = analysis.analyze(cut, resolution_hz=2.0)
    assert not r["complete"] and any("incomplete" in w for w in r["warnings"])
    assert r["window_s"][1] < 3.0


def test_log_without_needed_channels(short_log, tmp_path):
    """A log whose writer had no damper channels cannot give a VPA: one-line error."""
    from hav_sim.io import mcap_log

    log = mcap_log.read_log(short_log)
    groups = [
        mcap_log.Group(
            "/hav/drive",
            tuple(
                mcap_log.Channel(n, log.units[n]) for n in ("drive_disp_z", "drive_vel_z", "drive_acc_z", "grip_vel_z")
            ),
        )
    ]
    out = tmp_path / "partial.mcap"
    with mcap_log.LogWriter(out, groups, sample_rate_hz=log.sample_rate_hz, metadata=log.metadata["hav_sim.run"]) as w:
        w.write_block(0.0, {"/hav/drive": np.column_stack([log.channels[g.name] for g in groups[0].channels])})
    res = run_cli("analyze", str(out))
    assert res.returncode == 2 and "missing" in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_bare_handle_run_cancels_handle_inertia(tmp_path, fixture_run):
    """A bare-handle run (hand_arm = "none") cancels the handle frequency by frequency."""
    bare = tmp_path / "bare.toml"
    bare.write_text((ROOT / "scenarios" / "shaker_bare_handle.toml").read_text())
    pipeline.run_scenario(scenario.load(bare).with_overrides(duration_s=3.0, settle_s=1.0), tmp_path / "bare.mcap")
    r = analysis.analyze(fixture_run, location="h", bare_path=tmp_path / "bare.mcap", resolution_hz=2.0)
    f = np.asarray(r["frf"]["frequency_hz"])
    ratio = np.asarray(r["frf"]["dpmi"]["magnitude"]) / np.asarray(r["frf_model"]["dpmi"]["magnitude"])
    assert np.all(np.abs(ratio[(f > 30) & (f < 200)] - 1) < 0.03)
    assert np.abs(ratio[f > 500] - 1).max() > 0.1  # fails near and above the resonance (Ch. 2)
