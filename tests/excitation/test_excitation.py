"""Excitation library: exact motion, exact levels, spectra, records, and bad input."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import soundfile
from numpy.testing import assert_allclose
from nptdms import ChannelObject, TdmsWriter
from scipy.stats import kurtosis

from hav_sim import excitation as ex
from hav_sim.excitation import phasors, signals
from hav_sim.spectral import weighting
from hav_sim.errors import HavSimError

EPS = np.finfo(float).eps

# two-tone record: whole numbers of cycles in 2 s, so the mean removal changes nothing
FS, N_REC = 2000.0, 4000
TONES = ((3.0, 40.0, 0.3), (1.5, 155.5, -1.1))  # peak m/s^2, Hz, phase of a cosine


def two_tone(t):
    return sum(amp * np.cos(2 * np.pi * f * t + ph) for amp, f, ph in TONES)


def examples() -> dict[str, tuple[ex.Excitation, float]]:
    """One small excitation per kind, with a grid step h for finite differences."""
    t = np.arange(N_REC) / FS
    return {
        "random": (ex.random(0.2, (2.5, 2500.0), seed=3, a_hw=5.25), 0.2 / 100_000),
        "psd_table": (ex.psd_table(0.2, [[10.0, 0.5], [100.0, 2.0], [1000.0, 0.1]], seed=4), 0.2 / 50_000),
        "multisine": (ex.multisine(0.4, (2.5, 1000.0), a_rms=10.0), 0.4 / 100_000),
        "sine": (ex.sine(1.0, 79.577, amplitude=2.0), 1e-6),
        "sweep": (ex.sweep(0.5, (20.0, 500.0), a_rms=3.0), 0.5 / 100_000),
        "record": (ex.from_samples(two_tone(t), FS), (N_REC / FS) / 200_000),
    }


# --------------------------------------------------------------------------- motion


@pytest.mark.parametrize("kind", ["random", "psd_table", "multisine", "sine", "sweep", "record"])
def test_velocity_and_acceleration_are_the_derivatives(kind):
    """Central differences of z and v match v and a within the h^2/6 |x'''| bound."""
    exc, h = examples()[kind]
    assert exc.kind == kind
    z, v, a = exc.motion_on_grid(h, 4001, offset=0.0123)
    amp, w = np.abs(exc.phasors), 2 * np.pi * exc.frequencies_hz
    # |z'''| = |a'| <= sum |X| w and |v'''| = |a''| <= sum |X| w^2; plus rounding of z/h, v/h
    tol_v = h**2 / 6 * np.sum(amp * w) + 8 * EPS * np.sum(amp / w**2) / h
    tol_a = h**2 / 6 * np.sum(amp * w**2) + 8 * EPS * np.sum(amp / w) / h
    dz = (z[2:] - z[:-2]) / (2 * h)
    dv = (v[2:] - v[:-2]) / (2 * h)
    assert np.max(np.abs(dz - v[1:-1])) <= tol_v
    assert np.max(np.abs(dv - a[1:-1])) <= tol_a
    # the bounds discriminate: they are far below the signals they check
    assert tol_v < 0.01 * np.max(np.abs(v)) and tol_a < 0.05 * np.max(np.abs(a))


def test_fft_path_equals_direct_summation():
    exc = ex.multisine(0.4, (10.0, 100.0), a_rms=1.0, phases="random", seed=7)
    assert exc.frequencies_hz.size <= phasors.DIRECT_MAX_COMPONENTS
    direct = dataclasses.replace(exc, period_s=None)
    dt, n, offset = 1 / 4000, 3000, 0.0123  # 1600 samples per period: tiling is exercised
    for fast, slow in zip(exc.motion_on_grid(dt, n, offset), direct.motion_on_grid(dt, n, offset)):
        assert_allclose(fast, slow, rtol=0, atol=1e-10 * np.max(np.abs(slow)))


def test_offset_is_a_time_shift():
    exc = ex.multisine(0.4, (2.5, 500.0), a_rms=1.0)
    dt = 0.4 / 4000
    _, _, a_shifted = exc.motion_on_grid(dt, 100, offset=37 * dt + 5 * 0.4)  # whole periods drop out
    _, _, a = exc.motion_on_grid(dt, 137)
    assert_allclose(a_shifted, a[37:], atol=1e-12 * np.max(np.abs(a)))


def test_long_grids_tile_the_period():
    exc = ex.random(0.1, (10.0, 1000.0), seed=1, a_rms=1.0)
    z, v, a = exc.motion_on_grid(1e-4, 2500)
    assert_allclose(a[1000:2000], a[:1000], rtol=0, atol=1e-13)
    assert_allclose(z[2000:], z[:500], rtol=0, atol=1e-13)


def test_sine_is_documented_steady_state():
    f, amp = 79.577, 2.0
    exc = ex.sine(1.0, f, amplitude=amp)
    assert exc.period_s is None
    dt, n = 1 / 9000, 9000
    z, v, a = exc.motion_on_grid(dt, n)
    t, w = np.arange(n) * dt, 2 * np.pi * f
    assert_allclose(a, amp * np.sin(w * t), rtol=0, atol=1e-12)
    assert_allclose(v, -amp / w * np.cos(w * t), rtol=0, atol=1e-15)
    assert_allclose(z, -a / w**2, rtol=0, atol=1e-17)


# --------------------------------------------------------------------------- levels


@pytest.mark.parametrize(
    "make, name, value",
    [
        (lambda: ex.random(2.0, seed=1, a_hw=5.25), "a_hw", 5.25),
        (lambda: ex.random(2.0, (5.0, 400.0), seed=1, a_rms=12.5), "a_rms", 12.5),
        (lambda: ex.random(2.0, seed=2, psd=[[10, 1.0], [100, 0.1]], a_hw=2.0), "a_hw", 2.0),
        (lambda: ex.psd_table(2.0, [[25, 0.1], [1250, 0.5]], seed=1, a_rms=4.0), "a_rms", 4.0),
        (lambda: ex.multisine(0.8, a_hw=3.0), "a_hw", 3.0),
        (lambda: ex.multisine(0.4, phases="random", seed=5, a_rms=7.0), "a_rms", 7.0),
        (lambda: ex.sine(1.0, 500.0, a_rms=3.0), "a_rms", 3.0),
        (lambda: ex.sine(1.0, 500.0, a_hw=3.0), "a_hw", 3.0),
        (lambda: ex.sweep(1.0, (10.0, 1000.0), a_hw=2.5), "a_hw", 2.5),
        (lambda: ex.sweep(1.0, (10.0, 1000.0), a_rms=2.5), "a_rms", 2.5),
    ],
)
def test_targets_are_met_exactly(make, name, value):
    exc = make()
    assert getattr(exc, name) == pytest.approx(value, rel=1e-12)
    f, g = exc.psd()
    df = 1 / (exc.period_s or exc.duration_s)
    assert np.sum(np.abs(weighting.w_h(f)) ** 2 * g) * df == pytest.approx(exc.a_hw**2, rel=1e-12)
    assert np.sum(g) * df == pytest.approx(exc.a_rms**2, rel=1e-12)


def test_sine_levels():
    exc = ex.sine(1.0, 100.0, amplitude=4.0)
    assert exc.a_rms == pytest.approx(4.0 / np.sqrt(2), rel=1e-14)
    assert exc.a_hw == pytest.approx(abs(weighting.w_h(100.0)) * 4.0 / np.sqrt(2), rel=1e-14)


def test_constant_psd_excitation_of_the_thesis():
    """Ch. 5 constant PSD: a_hw = 5.25 flat over 2.5-2500 Hz is G = 1.118 (m/s^2)^2/Hz, a_rms = 52.9.

    a_hw is met exactly, so the W_h-weighted mean of G is 1.118 in every realization. The
    plain mean of G (and a_rms) of one realization scatters: the lines are complex Gaussian
    and W_h puts a_hw on the few low lines (about 50 effective lines per second of
    duration: +-1.4 % at 50 s). Averaged over 40 realizations of 200 s the scatter is
    sigma = 0.16 %, so the ensemble mean is held to 0.5 % (3 sigma).
    """
    g_ref = weighting.flat_psd_for_a_hw(5.25, 2.5, 2500.0)
    assert g_ref == pytest.approx(1.118, abs=1e-3)
    rms_ref = np.sqrt(g_ref * (2500 - 2.5))
    assert rms_ref == pytest.approx(52.9, rel=5e-3)
    n_seeds, duration = 40, 200.0
    means, rms = [], []
    for seed in range(n_seeds):
        exc = ex.random(duration, (2.5, 2500.0), seed=seed, a_hw=5.25)
        f, g = exc.psd()
        if seed == 0:  # the same lines in every realization
            w2 = np.abs(weighting.w_h(f)) ** 2
        assert np.sum(w2 * g) / np.sum(w2) == pytest.approx(g_ref, rel=1e-4)  # grid sum vs integral
        means.append(g.mean())
        rms.append(exc.a_rms)
    assert f[0] == pytest.approx(2.5) and f[-1] == pytest.approx(2500.0)
    sigma = np.sqrt((np.sum(w2**2) / np.sum(w2) ** 2 + 1 / f.size) / n_seeds)
    assert sigma < 0.5e-2 / 3
    assert np.mean(means) == pytest.approx(g_ref, rel=5e-3)
    assert np.mean(rms) == pytest.approx(rms_ref, rel=5e-3)


def test_psd_table_keeps_absolute_levels_and_interpolates_log_log():
    table = [[10.0, 1.0], [100.0, 0.01]]  # slope -2 in log-log
    exc = ex.psd_table(200.0, table, seed=11)
    f, g = exc.psd()
    assert f[0] == pytest.approx(10.0) and f[-1] == pytest.approx(100.0)
    expected = (f / 10.0) ** -2.0
    # chi-square with 2 dof per line: the mean ratio over 18 000 lines is 1 within 4 / sqrt(K)
    assert np.mean(g / expected) == pytest.approx(1.0, abs=4 / np.sqrt(f.size))
    assert_allclose(
        signals._loglog(np.array(table), np.array([5.0, 10.0, 31.6227766, 100.0, 200.0])),
        [0.0, 1.0, 0.1, 0.01, 0.0],
        rtol=1e-8,
    )


# --------------------------------------------------------------------------- random


def test_seed_reproducibility():
    a = ex.random(1.0, seed=42, a_hw=5.25)
    b = ex.random(1.0, seed=42, a_hw=5.25)
    c = ex.random(1.0, seed=43, a_hw=5.25)
    assert np.array_equal(a.phasors, b.phasors) and np.array_equal(a.frequencies_hz, b.frequencies_hz)
    assert not np.allclose(a.phasors, c.phasors)
    assert a.description["seed"] == 42


def test_random_is_gaussian():
    exc = ex.random(20.0, (2.5, 2500.0), seed=5, a_hw=5.25)
    _, _, a = exc.motion_on_grid(1e-4, 200_000)
    assert kurtosis(a, fisher=False) == pytest.approx(3.0, abs=0.1)
    assert np.std(a) == pytest.approx(exc.a_rms, rel=1e-12)  # one whole period, zero mean
    assert abs(np.mean(a)) < 1e-12 * exc.a_rms


# --------------------------------------------------------------------------- multisine


def test_multisine_is_leakage_free_and_flat():
    exc = ex.multisine(0.8, (10.0, 500.0), resolution_hz=2.5, a_rms=1.0)
    n = 4000  # one period of 0.4 s
    _, _, a = exc.motion_on_grid(0.4 / n, n)
    spectrum = np.abs(np.fft.rfft(a)) ** 2
    f = np.arange(spectrum.size) * 2.5
    in_band = (f >= 10.0) & (f <= 500.0)
    assert np.sum(spectrum[~in_band]) <= 1e-10 * np.sum(spectrum)
    assert_allclose(spectrum[in_band], spectrum[in_band].mean(), rtol=1e-10)
    assert exc.period_s == pytest.approx(0.4) and exc.duration_s == 0.8


def test_schroeder_crest_factor():
    exc = ex.multisine(0.4, (2.5, 1000.0), a_rms=1.0)
    _, _, a = exc.motion_on_grid(0.4 / 8000, 8000)
    crest = np.max(np.abs(a)) / np.sqrt(np.mean(a**2))
    assert crest < 2.0
    random_phases = ex.multisine(0.4, (2.5, 1000.0), a_rms=1.0, phases="random", seed=1)
    _, _, a_rand = random_phases.motion_on_grid(0.4 / 8000, 8000)
    assert crest < np.max(np.abs(a_rand))  # a_rms = 1: the random-phase peak is the crest factor


# --------------------------------------------------------------------------- sweep


def test_sweep_frequency_rises_and_target_is_met():
    f1, f2, duration = 20.0, 500.0, 2.0
    exc = ex.sweep(duration, (f1, f2), a_rms=1.0)
    assert exc.a_rms == pytest.approx(1.0, rel=1e-12)
    dt = 1e-4
    _, _, a = exc.motion_on_grid(dt, round(duration / dt))
    t = np.arange(a.size) * dt
    rate = duration / np.log(f2 / f1)

    def crossings(lo, hi):
        seg = a[(t >= lo) & (t < hi)]
        return np.count_nonzero(np.diff(np.signbit(seg)))

    def expected(lo, hi):  # two zero crossings per cycle of the sweep's phase
        return 2 * f1 * rate * (np.exp(hi / rate) - np.exp(lo / rate))

    first, last = (0.05, 0.2), (1.8, 1.95)  # tenths, less the 0.05 s fades
    assert abs(crossings(*first) - expected(*first)) <= 2
    assert abs(crossings(*last) - expected(*last)) <= 2
    assert crossings(*last) > 10 * crossings(*first)
    assert exc.frequencies_hz.max() <= 0.45 * 8 * f2


# --------------------------------------------------------------------------- records


def _record_grid_check(exc):
    """Resampled onto 4.8 kHz (another grid) the record is the two-tone, ends aside."""
    assert exc.kind == "record" and exc.period_s == pytest.approx(N_REC / FS)
    dt = 1 / 4800
    n = round(exc.period_s / dt)
    z, v, a = exc.motion_on_grid(dt, n, offset=0.0)
    t = np.arange(n) * dt
    middle = (t > 0.1) & (t < exc.period_s - 0.1)
    scale = sum(amp for amp, _, _ in TONES)
    assert np.max(np.abs(a - two_tone(t))[middle]) <= 1e-6 * scale


def _two_tone_samples():
    t = np.arange(N_REC) / FS
    return t, two_tone(t)


def test_csv_record(tmp_path):
    t, x = _two_tone_samples()
    path = tmp_path / "handle.csv"
    rows = "\n".join(f"{ti:.17g},{0.5 * xi:.17g},{xi:.17g}" for ti, xi in zip(t, x))
    path.write_text("time_s,other,accel_m_s2\n" + rows + "\n")
    exc = ex.from_record(path, channel="accel_m_s2")
    _record_grid_check(exc)
    assert exc.description["channel"] == "accel_m_s2"
    assert ex.from_record(str(path)).description["channel"] == "other"  # default: second column
    scaled = ex.from_record(path, channel="accel_m_s2", scale=2.0, a_hw=1.5)
    assert scaled.a_hw == pytest.approx(1.5, rel=1e-12)


def test_wav_record(tmp_path):
    _, x = _two_tone_samples()
    path = tmp_path / "handle.wav"
    soundfile.write(path, np.column_stack([0.1 * x, x]), int(FS), subtype="DOUBLE")
    _record_grid_check(ex.from_record(path, channel=1))
    _record_grid_check(ex.from_record(path, channel=0, scale=10.0))


def test_tdms_record(tmp_path):
    _, x = _two_tone_samples()
    path = tmp_path / "handle.tdms"
    with TdmsWriter(path) as writer:
        writer.write_segment(
            [
                ChannelObject("shaker", "accel", x, properties={"wf_increment": 1 / FS}),
                ChannelObject("shaker", "force", 2 * x, properties={"wf_increment": 1 / FS}),
            ]
        )
    _record_grid_check(ex.from_record(path, channel="shaker/accel"))
    _record_grid_check(ex.from_record(path, channel="shaker/accel", sample_rate_hz=FS))


def test_from_samples_band_limits():
    """Band-limiting keeps the in-band lines as they are and removes the others."""
    _, x = _two_tone_samples()
    full = ex.from_samples(x, FS)
    exc = ex.from_samples(x, FS, band_hz=(100.0, 200.0))
    in_band = (full.frequencies_hz >= 100.0) & (full.frequencies_hz <= 200.0)
    assert_allclose(exc.frequencies_hz, full.frequencies_hz[in_band], rtol=1e-15)
    assert_allclose(exc.phasors, full.phasors[in_band], rtol=1e-15)
    _, _, a = exc.motion_on_grid(1 / 4000, 8000)
    t = np.arange(8000) / 4000
    middle = (t > 0.1) & (t < 1.9)
    amp, f, ph = TONES[1]
    # a brick-wall band rings from the tapered ends: 1e-3, not the 1e-6 of the full band
    assert_allclose(a[middle], amp * np.cos(2 * np.pi * f * t[middle] + ph), atol=1e-3 * amp)


# --------------------------------------------------------------------------- config, summary


def test_from_config_builds_each_type(tmp_path):
    _, x = _two_tone_samples()
    path = tmp_path / "rec.wav"
    soundfile.write(path, x, int(FS), subtype="DOUBLE")
    cfgs = [
        {"type": "random", "band_hz": [2.5, 2500.0], "a_hw": 5.25},
        {"type": "random", "psd": [[10, 1], [100, 1]], "a_rms": 2.0, "seed": 9},
        {"type": "psd_table", "table": [[25, 0.1], [1250, 0.5]]},
        {"type": "multisine", "band_hz": [5, 500], "resolution_hz": 5, "phases": "random", "a_rms": 1},
        {"type": "sine", "frequency_hz": 80, "amplitude": 3.0},
        {"type": "sweep", "band_hz": [10, 1000], "a_hw": 2.0, "fade_s": 0.1, "sample_rate_hz": 10000},
        {"type": "record", "path": str(path), "scale": 1.0, "band_hz": [5, 900]},
    ]
    for cfg in cfgs:
        exc = ex.from_config(cfg, 2.0, seed=1)
        assert exc.kind == cfg["type"]
        json.dumps(exc.summary())
    a = ex.from_config(cfgs[0], 2.0, seed=1)
    assert np.array_equal(a.phasors, ex.random(2.0, seed=1, a_hw=5.25).phasors)
    assert ex.from_config(cfgs[1], 2.0, seed=1).description["seed"] == 9


def test_summary_and_scaled():
    exc = ex.multisine(0.4, (2.5, 1000.0), a_hw=2.0)
    s = exc.summary()
    assert set(s) >= {"kind", "a_rms_m_s2", "a_hw_m_s2", "band_hz", "duration_s"}
    assert s["a_hw_m_s2"] == pytest.approx(2.0, rel=1e-12) and s["band_hz"] == [2.5, 1000.0]
    json.dumps(s)
    double = exc.scaled(2.0)
    assert double.a_hw == pytest.approx(4.0, rel=1e-12) and exc.a_hw == pytest.approx(2.0, rel=1e-12)
    assert double.description["scale_factor"] == 2.0
    with pytest.raises(ValueError, match="read-only"):
        exc.phasors[0] = 0  # read-only: an Excitation is a value


# --------------------------------------------------------------------------- bad input


def _bad_csv(tmp_path, text, name="bad.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _uniform_rows(n=20):
    return "".join(f"{i / 1000:.17g},{np.sin(i):.17g}\n" for i in range(n))


def _jittered_rows(n=20):
    return "".join(f"{(i + 0.1 * (i == 5)) / 1000:.17g},{np.sin(i):.17g}\n" for i in range(n))


BAD = {
    "duration_s": lambda p: ex.random(-1.0, seed=1, a_hw=1.0),
    "band_hz": lambda p: ex.random(1.0, (100.0, 10.0), seed=1, a_hw=1.0),
    "band_hz ": lambda p: ex.random(1.0, (10.2, 10.8), seed=1, a_hw=1.0),  # no line on a 1 Hz grid
    "seed": lambda p: ex.random(1.0, seed=-3, a_hw=1.0),
    "a_hw/a_rms": lambda p: ex.random(1.0, seed=1, a_hw=1.0, a_rms=2.0),
    "a_hw/a_rms ": lambda p: ex.random(1.0, seed=1),
    "a_hw": lambda p: ex.random(1.0, seed=1, a_hw=-5.0),
    "a_rms": lambda p: ex.multisine(0.4, a_rms=True),
    "psd": lambda p: ex.random(1.0, seed=1, a_hw=1.0, psd=[[10, 1]]),
    "psd ": lambda p: ex.random(1.0, (2.5, 5.0), seed=1, a_hw=1.0, psd=[[10, 1], [20, 1]]),
    "table": lambda p: ex.psd_table(1.0, [[100, 1], [10, 1]], seed=1),
    "duration_s ": lambda p: ex.multisine(0.5, a_rms=1.0),  # 1.25 periods
    "phases": lambda p: ex.multisine(0.4, a_rms=1.0, phases="crest"),
    "seed ": lambda p: ex.multisine(0.4, a_rms=1.0, phases="random"),
    "resolution_hz": lambda p: ex.multisine(0.4, a_rms=1.0, resolution_hz=0),
    "frequency_hz": lambda p: ex.sine(1.0, float("nan"), amplitude=1.0),
    "amplitude/a_rms/a_hw": lambda p: ex.sine(1.0, 10.0),
    "fade_s": lambda p: ex.sweep(1.0, (10, 100), a_rms=1.0, fade_s=0.6),
    "sample_rate_hz": lambda p: ex.sweep(1.0, (10, 1000), a_rms=1.0, sample_rate_hz=1500),
    "samples": lambda p: ex.from_samples(np.zeros(10), 1000.0),
    "samples ": lambda p: ex.from_samples(["a"] * 20, 1000.0),
    "taper_s": lambda p: ex.from_samples(np.arange(20.0), 1000.0, taper_s=1.0),
    "kind": lambda p: ex.from_samples(np.arange(20.0), 1000.0, kind="noise"),
    "dt": lambda p: ex.multisine(0.4, a_rms=1.0).motion_on_grid(0.4 / 500, 10),  # 1 kHz band, 625 Hz Nyquist
    "dt ": lambda p: ex.random(1.0, seed=1, a_rms=1.0).motion_on_grid(1.0 / 9999.5, 10),  # not integer, K > 64
    "n": lambda p: ex.sine(1.0, 10.0, amplitude=1.0).motion_on_grid(1e-3, 0),
    "offset": lambda p: ex.sine(1.0, 10.0, amplitude=1.0).motion_on_grid(1e-3, 5, offset=float("inf")),
    "factor": lambda p: ex.sine(1.0, 10.0, amplitude=1.0).scaled("2"),
    "path": lambda p: ex.from_record(p / "missing.csv"),
    "path ": lambda p: ex.from_record(_bad_csv(p, "x", "rec.mat")),
    "path  ": lambda p: ex.from_record(_bad_csv(p, "time_s,a\n0,1\n0.001,2\n")),  # too short
    "path   ": lambda p: ex.from_record(_bad_csv(p, "time_s,a\n" + _uniform_rows() + "0.021,oops\n")),
    "path    ": lambda p: ex.from_record(_bad_csv(p, "time_s,a\n" + _jittered_rows())),
    "path     ": lambda p: ex.from_record(_bad_csv(p, _uniform_rows())),  # no header
    "path      ": lambda p: ex.from_record(_bad_csv(p, "not a wav", "bad.wav")),
    "path       ": lambda p: ex.from_record(_bad_csv(p, "not a tdms", "bad.tdms")),
    "channel": lambda p: ex.from_record(_bad_csv(p, "time_s,a\n" + _uniform_rows()), channel="b"),
    "scale": lambda p: ex.from_record(_bad_csv(p, "time_s,a\n" + _uniform_rows()), scale=0),
    "excitation.type": lambda p: ex.from_config({"type": "noise"}, 1.0, 1),
    "excitation.type ": lambda p: ex.from_config({"type": ["random"]}, 1.0, 1),
    "duration_s  ": lambda p: ex.from_config({"type": "sine", "frequency_hz": 10, "amplitude": 1}, 0, 1),
    "excitation.amplitude": lambda p: ex.from_config({"type": "random", "a_hw": 1, "amplitude": 2}, 1.0, 1),
    "excitation.frequency_hz": lambda p: ex.from_config({"type": "sine", "amplitude": 1}, 1.0, 1),
    "excitation.band_hz": lambda p: ex.from_config({"type": "random", "band_hz": "wide", "a_hw": 1}, 1.0, 1),
    "excitation.band_hz ": lambda p: ex.from_config({"type": "random", "band_hz": [1, 2, 3], "a_hw": 1}, 1.0, 1),
    "excitation.a_hw": lambda p: ex.from_config({"type": "random", "a_hw": "5.25"}, 1.0, 1),
    "excitation.phases": lambda p: ex.from_config({"type": "multisine", "a_rms": 1, "phases": 3}, 0.4, 1),
    "excitation.table": lambda p: ex.from_config({"type": "psd_table", "table": [[1, 2, 3]]}, 1.0, 1),
    "excitation.path": lambda p: ex.from_config({"type": "record", "path": 5}, 1.0, 1),
    "excitation.path ": lambda p: ex.from_config(
        {"type": "record", "path": str(_bad_csv(p, "time_s,a\n" + _uniform_rows()))}, 1.0, 1
    ),  # too short a record
    "excitation.channel": lambda p: ex.from_config(
        {"type": "record", "path": str(_bad_csv(p, "time_s,a\n" + _uniform_rows())), "channel": 1}, 0.01, 1
    ),
    "excitation.seed": lambda p: ex.from_config({"type": "random", "a_hw": 1, "seed": 1.5}, 1.0, 1),
}


@pytest.mark.parametrize("field", list(BAD))
def test_bad_input_is_one_line_naming_the_field(field, tmp_path):
    with pytest.raises(HavSimError) as info:
        BAD[field](tmp_path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(field.strip() + ":"), msg
    assert "allowed" in msg, msg


def test_tdms_channel_errors(tmp_path):
    _, x = _two_tone_samples()
    path = tmp_path / "two.tdms"
    with TdmsWriter(path) as writer:
        writer.write_segment([ChannelObject("g", "a", x), ChannelObject("g", "b", x)])
    for kwargs, field in [
        ({}, "channel"),
        ({"channel": "g/c"}, "channel"),
        ({"channel": "g/a"}, "sample_rate_hz"),
        ({"channel": "g/a", "sample_rate_hz": -1.0}, "sample_rate_hz"),
    ]:
        with pytest.raises(HavSimError, match=f"^{field}:") as info:
            ex.from_record(path, **kwargs)
        assert "\n" not in str(info.value)
    assert ex.from_record(path, channel="g/a", sample_rate_hz=FS).period_s == pytest.approx(N_REC / FS)


def test_wav_channel_errors(tmp_path):
    path = tmp_path / "stereo.wav"
    soundfile.write(path, np.zeros((100, 2)), 1000, subtype="DOUBLE")
    for kwargs, field in [
        ({}, "channel"),
        ({"channel": 2}, "channel"),
        ({"channel": 0, "sample_rate_hz": 999.0}, "sample_rate_hz"),
    ]:
        with pytest.raises(HavSimError, match=f"^{field}:"):
            ex.from_record(path, **kwargs)
    with pytest.raises(HavSimError, match="^a_rms:"):  # all zeros: nothing to scale
        ex.from_record(path, channel=0, a_rms=1.0)
