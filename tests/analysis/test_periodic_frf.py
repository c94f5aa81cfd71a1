"""Leakage-free FRFs from periodic runs: whole-period DFTs at the excitation lines.

The README default scenario (bent arm, handle-driven, Gaussian random 2.5-2500 Hz that
repeats with the analysis window as its period) is run shortened to 4 s with its 2 s
settle time, so that the window is one 2 s period (lines every 0.5 Hz), and logged as
the scenario logs it (float64): the estimate must then equal the frequency-domain core at every excitation line
from 2.5 Hz to 1 kHz within 0.1 % (what is left is RK4's error at the auto step,
6.7 (f h)^4 = 6.7e-4 at 1 kHz). With the scenario's own float32 samples, the smallest
transmissibilities (1e-5 near 1 kHz) carry the samples' rounding; see the README.
"""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from helpers import ROOT
from hav_sim import analysis, cli, scenario
from hav_sim.analysis import report
from hav_sim.frequency import biodynamics
from hav_sim.runner import pipeline
from hav_sim.spectral import metrics
from hav_sim.errors import HavSimError

DEFAULT = ROOT / "scenarios" / "shaker_bent_arm.toml"
TOL = 1e-3  # acceptance: 0.1 % at every excitation line, 2.5 Hz - 1 kHz


@pytest.fixture(scope="module")
def periodic_run(tmp_path_factory):
    """The default scenario, 4 s with its 2 s settle, as it logs; `hav-sim analyze --json` of it."""
    tmp = tmp_path_factory.mktemp("periodic")
    scn = scenario.load(DEFAULT).with_overrides(duration_s=4.0)
    assert scn.log.precision == "float64"
    out = tmp / "run.mcap"
    pipeline.run_scenario(scn, out)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(["analyze", str(out), "--json", "--no-model"]) == 0
    return scn, out, json.loads(buf.getvalue())


def _complex(curve: dict) -> np.ndarray:
    return np.asarray(curve["magnitude"]) * np.exp(1j * np.radians(curve["phase_deg"]))


def test_periodic_frfs_equal_the_model_at_every_line(periodic_run):
    """Acceptance: DPMI (total, fingers, palm) and every transmissibility within 0.1 % at every line."""
    scn, _, doc = periodic_run
    frf = doc["frf"]
    assert frf["estimator"]["method"] == "periodic"
    assert frf["estimator"]["period_s"] == pytest.approx(2.0) and frf["estimator"]["periods"] == 1
    f = np.asarray(frf["frequency_hz"])
    np.testing.assert_allclose(f, np.arange(5, 2001) * 0.5)  # every line k / 2 s from 2.5 Hz to 1 kHz
    asm = pipeline.analysis_assembly(scn)
    r = biodynamics.respond(asm, f)
    want = {"dpmi": biodynamics.dpmi(asm, r), **{f"dpmi_{c}": biodynamics.dpmi(asm, r, c) for c in ("fingers", "palm")}}
    got = {k: _complex(frf[k]) for k in want}
    model_t = biodynamics.transmissibility(asm, r)
    assert set(frf["transmissibility"]) == set(model_t) == {"wrist_z", "elbow1_z", "elbow2_z", "shoulder_z"}
    want.update(model_t)
    got.update({k: _complex(v) for k, v in frf["transmissibility"].items()})
    for key, w in want.items():
        err = np.abs(got[key] / w - 1.0)
        assert err.max() < TOL, f"{key}: {err.max():.2e} at {f[np.argmax(err)]:g} Hz"
    assert "coherence" not in frf["dpmi"]  # one period: a single DFT holds no scatter estimate


def test_welch_remains_for_non_periodic_windows(periodic_run, tmp_path):
    """A window of no whole periods (a truncated log) gets Welch H1 with coherence; forcing periodic is refused."""
    _, out, _ = periodic_run
    cut = tmp_path / "cut.mcap"
    data = out.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.8)])
    with pytest.warns(UserWarning, match="complete chunk"):
        r = analysis.analyze(cut, resolution_hz=2.0, model=False)
    assert r["frf"]["estimator"]["method"] == "welch" and "coherence" in r["frf"]["dpmi"]
    with pytest.warns(UserWarning), pytest.raises(HavSimError, match="--estimator periodic: the log does not"):
        analysis.analyze(cut, resolution_hz=2.0, model=False, estimator="periodic")
    # Welch on the periodic log itself is what the estimator replaces: biased where lines are dense.
    welch = analysis.analyze(out, model=False, estimator="welch")
    assert welch["frf"]["estimator"]["method"] == "welch" and "coherence" in welch["frf"]["dpmi"]
    md = report.report_markdown(welch, tmp_path)
    assert "| FRF estimator | welch: H1 with coherence, Welch: Hann segments of 1 s, 50 % overlap |" in md


def test_report_and_summary_say_which_estimator(periodic_run, tmp_path):
    _, out, doc = periodic_run
    assert doc["frf"]["estimator"]["description"].startswith("whole-period DFTs at the excitation lines")
    result = analysis.analyze(out, model=False)
    md = report.report_markdown(result, tmp_path)
    assert "| FRF estimator | periodic: whole-period DFTs at the excitation lines (no window, no leakage) |" in md
    assert report.summary(result)["frf"]["estimator"]["method"] == "periodic"  # summary.json
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(["analyze", str(out), "--no-model"]) == 0
    assert "FRFs: periodic, whole-period DFTs" in buf.getvalue()


def test_excitation_period_needs_whole_periods():
    run = {"excitation": json.dumps({"period_s": 8.0})}
    assert analysis.excitation_period(run, 80000, 10000.0) == (80000, 1)
    assert analysis.excitation_period(run, 160000, 10000.0) == (80000, 2)
    assert analysis.excitation_period(run, 79999, 10000.0) is None  # a truncated window
    assert analysis.excitation_period({"excitation": json.dumps({"period_s": None})}, 80000, 1e4) is None  # sine
    assert analysis.excitation_period({"excitation": json.dumps({"kind": "tool"})}, 80000, 1e4) is None
    with pytest.raises(HavSimError, match=r"--estimator: got 'h2' \(allowed: auto, periodic, welch\)"):
        analysis.analyze("no-such-log.mcap", estimator="h2")  # refused before the log is read


def test_periodic_h1_averages_periods_into_a_coherence():
    """Several periods: H1 over the periods is exact for a noise-free output, and the coherence
    falls below 1 by the noise the periods disagree by."""
    fs, p, k = 1000.0, 400, 5
    rng = np.random.default_rng(4)
    lines = np.arange(4, 150)
    X = rng.normal(size=lines.size) + 1j * rng.normal(size=lines.size)
    H = 1.0 / (1.0 + 1j * lines / 40.0)
    t = np.arange(p * k) / fs
    e = np.exp(2j * np.pi * np.outer(t, lines * fs / p))
    x, y = (e @ X).real, (e @ (H * X)).real
    f, est, coh = metrics.periodic_h1(x, y[:, None], fs, p)
    np.testing.assert_allclose(f, lines * fs / p)
    np.testing.assert_allclose(est[:, 0], H, rtol=1e-10)
    assert coh.min() > 1 - 1e-12
    _, _, noisy = metrics.periodic_h1(x, (y + 0.05 * rng.normal(size=y.size))[:, None], fs, p)
    assert 0.5 < noisy.min() < 0.999
    with pytest.raises(HavSimError, match="not a whole number"):
        metrics.periodic_h1(x[:-1], y[:-1, None], fs, p)
