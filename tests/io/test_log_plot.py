"""The plottable topics of a log, its time order, its size and what the analysis reads from it.

References: the filter's closed-form frequency response and its design limits (passband
ripple and stopband gain 1e-4), a one-shot convolution, the previous log layout rebuilt
from the same run, and the analysis of that previous-layout log.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from hav_sim import analysis, scenario
from hav_sim.io import _mcap_writer, _plot
from hav_sim.io.mcap_log import Channel, Group, LogWriter, read_log
from hav_sim.runner import pipeline

RATE_HZ = 10_000.0
LIMIT = 10 ** (-_plot.STOPBAND_ATTENUATION_DB / 20)  # 1e-4: the design's ripple and stopband gain


def _blockwise(x: np.ndarray, factor: int, sizes) -> tuple[np.ndarray, np.ndarray]:
    """Feed ``x`` (nch, n) through a Decimator in blocks of the given sizes (cycled)."""
    dec = _plot.Decimator(factor, x.shape[0])
    js, ys, start, k = [], [], 0, 0
    while start < x.shape[1]:
        n = sizes[k % len(sizes)]
        j, y = dec.push(x[:, start : start + n])
        js.append(j)
        ys.append(y)
        start, k = start + n, k + 1
    j, y = dec.finish()
    return np.concatenate(js + [j]), np.concatenate(ys + [y], axis=1)


def _amplitude(y: np.ndarray, t: np.ndarray, f: float) -> float:
    """Least-squares amplitude of a sine of frequency ``f`` in ``y(t)`` (with its phase free)."""
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)])
    coef = np.linalg.lstsq(basis, y, rcond=None)[0]
    return float(np.hypot(*coef))


@pytest.mark.parametrize("factor", [10, 20])
def test_filter_response_meets_its_design(factor):
    plot_hz = RATE_HZ / factor
    taps = _plot.design(factor)
    m = (taps.size - 1) // 2
    passband = np.array([0.02, 0.15, 0.3, 0.399]) * plot_hz
    # From just above the new Nyquist frequency (at it, a sine sampled on the plot grid has
    # no sine component to measure) to well above it.
    stopband = np.array([0.503, 0.57, 0.83, 1.37, 3.1]) * plot_hz
    freqs = np.concatenate([passband, stopband])
    n = 3 * taps.size + 4000
    t = np.arange(n) / RATE_HZ
    x = np.sin(2 * np.pi * freqs[:, None] * t + 0.3)
    j, y = _blockwise(x, factor, [997, 5000, 13, 2500])
    steady = (j * factor >= m) & (j * factor + m < n)  # windows that see no zero padding
    tj = j[steady] * factor / RATE_HZ
    measured = np.array([_amplitude(row[steady], tj, f) for row, f in zip(y, freqs)])
    # Closed form: a centred symmetric FIR has the real response sum_k h_k cos(w (k - M)).
    closed = np.abs([np.sum(taps * np.cos(2 * np.pi * f / RATE_HZ * (np.arange(taps.size) - m))) for f in freqs])
    np.testing.assert_allclose(measured, closed, rtol=0, atol=1e-9)
    assert np.all(np.abs(measured[: passband.size] - 1) <= LIMIT), measured[: passband.size]
    assert np.all(measured[passband.size :] <= LIMIT), measured[passband.size :]


def test_blockwise_filtering_equals_one_shot():
    rng = np.random.default_rng(7)
    factor, n = 20, 23_456
    x = rng.standard_normal((3, n)) * np.array([[1.0], [1e-3], [50.0]])
    taps = _plot.design(factor)
    m = (taps.size - 1) // 2
    one_shot = np.array([np.convolve(row, taps)[m : m + n][::factor] for row in x])
    j, y = _blockwise(x, factor, [5000, 1, 700, 31, 4096])
    assert np.array_equal(j, np.arange(one_shot.shape[1]))
    np.testing.assert_allclose(y, one_shot, rtol=0, atol=1e-12 * np.abs(x).max())


def _small_log(path):
    """A 1.2 s log: two groups (float64 and a float32 channel), plot topics, poses and events."""
    groups = [
        Group("/hav/acceleration", (Channel("grip_acc_z", "m/s^2"), Channel("wrist_acc_z", "m/s^2"))),
        Group("/hav/energy", (Channel("power_in_w", "W"),)),
    ]
    t = np.arange(12_000) / RATE_HZ
    x = np.column_stack([np.sin(2 * np.pi * 30 * t), 1e-3 * np.cos(2 * np.pi * 7 * t), t])
    with LogWriter(
        path,
        groups,
        sample_rate_hz=RATE_HZ,
        precision="float64",
        metadata={},
        frames=["grip"],
        layout="shuffled",
        channel_precision={"power_in_w": "float32"},
        mantissa_bits=36,
        plot_rate_hz=500.0,
        compression="zstd",
    ) as w:
        for start in range(0, t.size, 5000):
            sl = slice(start, start + 5000)
            w.write_block(t[start], {"/hav/acceleration": x[sl, :2], "/hav/energy": x[sl, 2:]})
            tp = t[sl][::200]
            w.write_poses(tp, np.zeros((tp.size, 1, 3)), np.tile([1.0, 0, 0, 0], (tp.size, 1, 1)))
            w.write_event("/hav/blows", {"title": "hav_sim.Blow", "type": "object"}, t[start] + 0.01, {"n": start})
    return x


def test_messages_in_time_order_and_values(tmp_path):
    path = tmp_path / "small.mcap"
    x = _small_log(path)
    with open(path, "rb") as f:
        times = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert len(times) > 100 and all(a <= b for a, b in zip(times, times[1:]))
    log = read_log(path)
    # The analysed channel: float64 to 36 mantissa bits; the float32 one exactly float32.
    np.testing.assert_allclose(log.channels["grip_acc_z"], x[:, 0], rtol=2.0**-37, atol=0)
    assert np.array_equal(log.channels["power_in_w"], x[:, 2].astype(np.float32))
    doctor = shutil.which("pymcap-cli", path=str(Path(sys.executable).parent))
    if doctor:  # the MCAP doctor, when installed: no NON_MONOTONIC_LOG_TIME findings
        out = subprocess.run([doctor, "doctor", str(path)], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and "NON_MONOTONIC" not in out.stdout + out.stderr, out.stdout


def _run(tmp_path, name, old_layout, monkeypatch):
    """The default scenario for 2 s (1 s settle), in the current or the previous log layout."""
    if old_layout:

        def previous(path, groups, **kw):
            # What hav-sim wrote before layout 2: packed float64, lz4, an unfiltered preview
            # of every 10th sample of four groups, no plot topics.
            kw.update(layout="block", channel_precision=None, mantissa_bits=None, plot_rate_hz=None)
            kw.update(compression="lz4", preview_decimation=10)
            shown = [g for g in groups if g.topic in pipeline.PREVIEW_TOPICS]
            kw["preview"] = [(g.topic, c.name) for g in shown for c in g.channels]
            return LogWriter(path, groups, **kw)

        monkeypatch.setattr(pipeline, "LogWriter", previous)
    scn = scenario.load("scenarios/shaker_bent_arm.toml").with_overrides(duration_s=2.0, settle_s=1.0)
    # zstd: what layout 2 is measured with (docs/explanation/mcap-schema.md, "Size and precision").
    scn = dataclasses.replace(scn, log=dataclasses.replace(scn.log, compression="zstd"))
    out = tmp_path / f"{name}.mcap"
    pipeline.run_scenario(scn, out)
    monkeypatch.undo()
    return out


@pytest.fixture(scope="module")
def both_layouts(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    tmp = tmp_path_factory.mktemp("layouts")
    try:
        return _run(tmp, "new", False, mp), _run(tmp, "old", True, mp)
    finally:
        mp.undo()


def test_default_log_at_most_half_the_previous_layout(both_layouts):
    new, old = both_layouts
    samples = read_log(new, channels=["drive_acc_z"]).channels["drive_acc_z"].size
    n_channels = len(read_log(new).channels)
    size_new, size_old = new.stat().st_size, old.stat().st_size
    assert size_new <= 0.5 * size_old, (size_new, size_old)
    # The previous layout costs about 8.5 bytes per sample and channel (float64 under lz4,
    # plus the preview); the current one at most half of that, attachments included.
    assert size_new / (samples * n_channels) <= 0.5 * size_old / (samples * n_channels)
    assert size_new / (samples * n_channels) <= 4.3


def _printed(result: dict) -> list[str]:
    """The figures ``hav-sim analyze`` prints: levels and the VPA table, at their printed digits."""
    rows = [f"{result['a_rms']:.3g}", f"{result['a_hw']:.3g}", f"{result['vpa_dpmi_mw']:.3f}"]
    for table in ("vpa_time_mw", "vpa_frequency_mw", "vpa_time_uncertainty_mw"):
        rows += [f"{k} {v:.3f}" for k, v in sorted((result.get(table) or {}).items()) if isinstance(v, float)]
    return rows


def test_analysis_unchanged_by_the_layout(both_layouts):
    new, old = both_layouts
    a, b = analysis.analyze(new), analysis.analyze(old)
    assert _printed(a) == _printed(b) and len(_printed(a)) > 2
    for key, est in a["frf"]["transmissibility"].items():
        ref = b["frf"]["transmissibility"][key]
        # 36 mantissa bits: relative 7e-12 per sample; the weakest lines (1e-5 of the handle) move <= 1e-5.
        np.testing.assert_allclose(est["magnitude"], ref["magnitude"], rtol=1e-5)


def test_a_cut_layout_2_log_reads_up_to_its_last_whole_chunk(tmp_path, monkeypatch):
    monkeypatch.setattr(_mcap_writer, "CHUNK_SIZE", 30_000)  # many chunks in a small log
    whole = tmp_path / "whole.mcap"
    x = _small_log(whole)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole.read_bytes()[: int(whole.stat().st_size * 0.6)])
    with pytest.warns(UserWarning, match="truncated or damaged"):
        log = read_log(cut)
    n = log.channels["grip_acc_z"].size
    assert not log.complete and 0 < n < x.shape[0] and n % 5000 == 0
    np.testing.assert_array_equal(log.channels["grip_acc_z"], read_log(whole).channels["grip_acc_z"][:n])
