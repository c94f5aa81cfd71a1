"""Virtual shaker runs: the time-domain simulation against the frequency-domain core.

The logged time series of a multisine run, read back from the MCAP file, give FRFs that
must equal the linearized compiled model's (the same physics, solved two ways):
DPMI and transmissibilities within 0.1 % / 0.1 deg up to 500 Hz and 0.1 % at 1 kHz,
at the "auto" timestep (1e-4 s for the handle-driven bent arm: RK4 with the compensated
first-order force hold errs by ~6.7 (f h)^4, 6.7e-4 at 1 kHz). A leakage-free multisine with the
transient left to decay gives exact
spectral lines, so there is no estimator bias to allow for.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hav_sim import excitation, scenario
from hav_sim.engine import simulate
from hav_sim.frequency import biodynamics
from hav_sim.io import mcap_log
from hav_sim.runner import pipeline

ROOT = Path(__file__).resolve().parents[2]
RES_HZ = 2.5  # multisine line spacing: one period is 0.4 s
SETTLE_S = 2.0  # slowest bent-arm mode decays as exp(-10.6 t): 1e-9 after 2 s


def _multisine_scenario(tmp_path, model_table: str, band, res, duration, extra_model="") -> scenario.Scenario:
    text = f"""
name = "multisine_test"
[model]
{model_table}
{extra_model}
[excitation]
type = "multisine"
band_hz = [{band[0]}, {band[1]}]
resolution_hz = {res}
a_rms = 20.0
[simulation]
duration_s = {duration}
seed = 3
[log]
precision = "float64"
"""
    path = tmp_path / "multisine.toml"
    path.write_text(text)
    return scenario.load(path)


def _spectrum(x: np.ndarray, fs: float, period: float, freqs: np.ndarray) -> np.ndarray:
    """Complex amplitude of the last full period at the given line frequencies."""
    n = int(round(period * fs))
    X = np.fft.rfft(x[-n:])
    return X[np.rint(freqs * period).astype(int)]


@pytest.fixture(scope="module")
def bent_multisine(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ms")
    scn = _multisine_scenario(
        tmp, 'hand_arm = "bent_arm"\ndrive = "handle"', (2.5, 1000.0), RES_HZ, SETTLE_S + 1 / RES_HZ
    )
    out = tmp / "run.mcap"
    pipeline.run_scenario(scn, out)
    return scn, mcap_log.read_log(out), pipeline.build(scn)


def test_handle_driven_frf_matches_frequency_domain(bent_multisine):
    scn, log, prep = bent_multisine
    fs = scn.simulation.output_rate_hz
    f = prep.excitation.frequencies_hz
    ch = log.channels
    A = _spectrum(ch["drive_acc_z"], fs, 1 / RES_HZ, f)
    V = A / (2j * np.pi * f)
    got = {
        "dpmi": _spectrum(ch["driving_point_force_z"], fs, 1 / RES_HZ, f) / V,
        "dpmi_fingers": _spectrum(ch["fingers_force_z"], fs, 1 / RES_HZ, f) / V,
        "dpmi_palm": _spectrum(ch["palm_force_z"], fs, 1 / RES_HZ, f) / V,
    }
    for out in ("wrist", "elbow1", "elbow2", "shoulder"):
        got[f"{out}_z"] = _spectrum(ch[f"{out}_acc_z"], fs, 1 / RES_HZ, f) / A
    r = biodynamics.respond(prep.assembly, f)
    want = {
        "dpmi": biodynamics.dpmi(prep.assembly, r),
        "dpmi_fingers": biodynamics.dpmi(prep.assembly, r, "fingers"),
        "dpmi_palm": biodynamics.dpmi(prep.assembly, r, "palm"),
        **biodynamics.transmissibility(prep.assembly, r),
    }
    low, high = f <= 500.0, f > 500.0
    for key, w in want.items():
        ratio = got[key] / w
        mag = np.abs(np.abs(ratio) - 1.0)
        phase = np.abs(np.degrees(np.angle(ratio)))
        assert mag[low].max() < 1e-3, f"{key}: magnitude error {mag[low].max():.2e} below 500 Hz"
        assert phase[low].max() < 0.1, f"{key}: phase error {phase[low].max():.3f} deg below 500 Hz"
        # the "auto" timestep's target (simulate.ACCURACY_TOL up to ACCURACY_HZ) holds to 1 kHz too
        assert mag[high].max() < simulate.ACCURACY_TOL, f"{key}: magnitude error {mag[high].max():.2e} up to 1 kHz"


def test_auto_timestep_per_drive(bent_multisine, tmp_path):
    """ "auto" picks the step per drive: the handle-driven bent arm (fastest mode 153 Hz) steps
    at the output period, set by RK4's forcing error at 1 kHz, and the accuracy test above
    ran at it; on the fixture the 3 kHz handle mode sets a step of 1/8 of it."""
    scn, log, prep = bent_multisine
    period = 1.0 / scn.simulation.output_rate_hz
    assert scn.simulation.timestep_s == "auto"
    assert prep.driven.timestep == pytest.approx(period, rel=1e-12)
    assert float(log.metadata["hav_sim.run"]["timestep_s"]) == prep.driven.timestep
    assert "forcing limit" in log.metadata["hav_sim.run"]["timestep_rule"]
    fixture = pipeline.build(
        _multisine_scenario(tmp_path, 'hand_arm = "iso10068"\ndrive = "fixture"', (5.0, 1500.0), 5.0, 0.8)
    )
    h = fixture.driven.timestep
    assert h == pytest.approx(period / 8, rel=1e-12) and "modes limit" in fixture.timestep_rule
    assert h < 0.25 * simulate.stability_limit(fixture.driven)


def test_driven_point_follows_prescription(bent_multisine):
    """The logged handle acceleration equals the multisine evaluated independently (sum of cosines)."""
    scn, log, prep = bent_multisine
    t = log.time_s["drive_acc_z"]
    exc = prep.excitation
    analytic = np.real(np.exp(2j * np.pi * np.outer(t, exc.frequencies_hz)) @ exc.phasors)
    for name in ("drive_acc_z", "grip_acc_z"):
        err = np.sqrt(np.mean((log.channels[name] - analytic) ** 2)) / np.sqrt(np.mean(analytic**2))
        assert err < 1e-6, f"{name}: relative rms error {err:.2e}"


def test_fixture_driven_handle_resonance(tmp_path):
    """The 1305 Hz handle mode in the base-to-cap transmissibility, ISO model on the handle."""
    res = 5.0
    scn = _multisine_scenario(tmp_path, 'hand_arm = "iso10068"\ndrive = "fixture"', (5.0, 1500.0), res, 0.6 + 1 / res)
    out = tmp_path / "fix.mcap"
    pipeline.run_scenario(scn, out)
    log, prep = mcap_log.read_log(out), pipeline.build(scn)
    fs, f = scn.simulation.output_rate_hz, prep.excitation.frequencies_hz
    got = _spectrum(log.channels["cap_acc_z"], fs, 1 / res, f) / _spectrum(log.channels["drive_acc_z"], fs, 1 / res, f)
    r = biodynamics.respond(prep.assembly, f)
    want = biodynamics.grip_motion(prep.assembly, r) / r.q[:, r.lin.driven]
    # Acceptance: within 0.5 % up to 1.5 kHz, as a complex ratio (magnitude and phase).
    err = np.abs(got / want - 1.0)
    assert err.max() < 5e-3, f"max complex error {err.max():.2e} at {f[np.argmax(err)]} Hz"
    peak = f[np.argmax(np.abs(got))]
    assert 1200.0 < peak < 1400.0, f"resonance at {peak} Hz"


def test_energy_ledger_closes_on_random_run(tmp_path):
    scn = scenario.load(ROOT / "scenarios" / "shaker_bent_arm.toml")
    scn = scn.with_overrides(duration_s=10.0)
    prep = pipeline.build(scn)
    last = None
    for block in simulate.run(prep.driven, prep.excitation, 10.0, scn.simulation.output_rate_hz, 0.5):
        last = block.data["/hav/energy"][-1]
    power_in, dissipation, stored, energy_in, residual = last
    assert energy_in > 0
    assert abs(residual) < 5e-3 * energy_in, f"ledger residual {residual / energy_in:.2e} of the input"


def test_equalized_drive_meets_target_at_cap():
    scn = scenario.parse("""
[model]
hand_arm = "iso10068"
drive = "fixture"
equalize = true
[excitation]
type = "multisine"
band_hz = [10.0, 2000.0]
resolution_hz = 10.0
a_rms = 10.0
[simulation]
duration_s = 0.1
""")
    prep = pipeline.build(scn)
    target = excitation.from_config(dict(scn.excitation), 0.1, 0)
    r = biodynamics.respond(prep.assembly, prep.excitation.frequencies_hz)
    at_cap = prep.excitation.phasors * biodynamics.grip_motion(prep.assembly, r)
    np.testing.assert_allclose(at_cap, target.phasors, rtol=1e-10)
