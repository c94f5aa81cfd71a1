"""Chipping-hammer and Table 5.7 tool excitations: exact levels, spectral shape, periodicity, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import ROOT
from hav_sim.excitation import percussion as pc
from hav_sim import scenario
from hav_sim.engine import simulate
from hav_sim.runner import pipeline
from hav_sim.errors import HavSimError
from hav_sim.excitation import KINDS, Excitation
from hav_sim.spectral.weighting import w_h

T = 4.0  # s: the line spacing is 0.25 Hz
HAMMERS = list(pc.CHIPPING_HAMMER_PRESETS)
TOOLS = list(pc.TOOL_PRESETS)


def _levels(exc: Excitation) -> tuple[float, float]:
    """a_rms and a_hw recomputed here from the phasors, not via the Excitation's properties."""
    p = np.abs(exc.phasors) ** 2 / 2.0
    return float(np.sqrt(p.sum())), float(np.sqrt((np.abs(w_h(exc.frequencies_hz)) ** 2 * p).sum()))


def _line(exc: Excitation, f_hz: float) -> float:
    """Amplitude of the line nearest to f_hz."""
    return float(np.abs(exc.phasors[np.argmin(np.abs(exc.frequencies_hz - f_hz))]))


def _peak_below(exc: Excitation, f_hz: float) -> float:
    sel = exc.frequencies_hz < f_hz
    return float(exc.frequencies_hz[sel][np.argmax(np.abs(exc.phasors[sel]))])


def _one_line_error(excinfo) -> str:
    msg = str(excinfo.value)
    assert "\n" not in msg and msg
    return msg


@pytest.fixture(scope="module")
def hammers() -> dict[str, Excitation]:
    return {name: pc.chipping_hammer_preset(name, T, seed=7, spectrum="pulse") for name in HAMMERS}


@pytest.fixture(scope="module")
def tools() -> dict[str, Excitation]:
    return {name: pc.tool_preset(name, T, seed=7) for name in TOOLS}


# --------------------------------------------------------------------------- presets


def test_presets_are_the_thesis_tables():
    expected = {
        "low_78N": (30.5, 78, 23.49, 4.55),
        "low_118N": (30.5, 118, 21.37, 3.80),
        "high_78N": (43.75, 78, 41.33, 8.84),
        "high_118N": (43.75, 118, 37.69, 6.53),
    }
    for name, (rate, push, rms, hw) in expected.items():
        p = pc.CHIPPING_HAMMER_PRESETS[name]
        assert (p.blow_rate_hz, p.push_n, p.a_rms, p.a_hw) == (rate, push, rms, hw)
        assert p.source == "Adewusi 2009, Table 5.1"
    tools = {
        "impact_wrench": (43.75, 4.71, 59.42),
        "zip_gun": (78.13, 8.68, 39.91),
        "sander": (68.16, 1.31, 47.71),
        "die_grinder": (264.8, 1.85, 55.64),
        "air_ratchet": (72.16, 2.19, 22.71),
    }
    assert set(pc.TOOL_PRESETS) == set(tools)
    for name, (f, hw, rms) in tools.items():
        p = pc.TOOL_PRESETS[name]
        assert (p.operating_hz, p.a_hw, p.a_rms) == (f, hw, rms)
        assert p.source == "Adewusi 2009, Table 5.7"


@pytest.mark.parametrize("name", HAMMERS)
def test_hammer_meets_both_targets_exactly(hammers, name):
    exc, p = hammers[name], pc.CHIPPING_HAMMER_PRESETS[name]
    assert exc.kind in KINDS
    a_rms, a_hw = _levels(exc)
    assert a_rms == pytest.approx(p.a_rms, rel=1e-6) and a_hw == pytest.approx(p.a_hw, rel=1e-6)
    assert exc.a_rms == pytest.approx(p.a_rms, rel=1e-9) and exc.a_hw == pytest.approx(p.a_hw, rel=1e-9)


@pytest.mark.parametrize("name", TOOLS)
def test_tool_meets_both_targets_exactly(tools, name):
    exc, p = tools[name], pc.TOOL_PRESETS[name]
    assert exc.kind in KINDS
    a_rms, a_hw = _levels(exc)
    assert a_rms == pytest.approx(p.a_rms, rel=1e-6) and a_hw == pytest.approx(p.a_hw, rel=1e-6)
    assert exc.a_rms == pytest.approx(p.a_rms, rel=1e-9) and exc.a_hw == pytest.approx(p.a_hw, rel=1e-9)


@pytest.mark.parametrize("name", HAMMERS)
def test_hammer_spectrum_peaks_at_the_blow_rate(hammers, name):
    exc, p = hammers[name], pc.CHIPPING_HAMMER_PRESETS[name]
    fb = exc.description["blow_rate_hz"]
    assert abs(fb - p.blow_rate_hz) <= 1.0 / T
    assert abs(_peak_below(exc, 200.0) - p.blow_rate_hz) <= 1.0 / T
    # harmonics: the blow train's 2nd and 3rd are well above the noise floor
    assert _line(exc, 2 * fb) > 0.1 * _line(exc, fb)
    assert _line(exc, 3 * fb) > 0.1 * _line(exc, fb)
    # the high part carries the pulse and ringing: content near the 1400 Hz mode
    f = exc.frequencies_hz
    near_mode = np.abs(exc.phasors[(f > 1200) & (f < 1600)])
    assert near_mode.max() > 0.01 * _line(exc, fb)


def test_hammer_subharmonic_from_alternating_blows(hammers):
    # 122 blows in 4 s at 30.5 Hz: an even count, so the alternation is exact and the
    # half-rate line sits on the grid
    exc = hammers["low_78N"]
    fb = exc.description["blow_rate_hz"]
    assert exc.description["n_blows"] == 122
    sub = _line(exc, fb / 2)
    f, x = exc.frequencies_hz, np.abs(exc.phasors)
    around = x[(f > 0.3 * fb) & (f < 0.7 * fb) & (np.abs(f - fb / 2) > 0.1)]
    assert sub > 0.01 * _line(exc, fb) and sub > 10 * np.median(around)
    no_sub = pc.chipping_hammer(T, blow_rate_hz=30.5, a_rms=23.49, a_hw=4.55, seed=7, subharmonic=0.0)
    assert _line(no_sub, fb / 2) < 0.1 * sub


def test_hammer_without_jitter_is_a_strict_blow_train():
    """No jitter and no alternation: the power sits on the blow harmonics. What is left
    off them is the sampling of off-grid blow instants at 20 kHz (aliases of the
    half-sine's corners, mostly near the 9 kHz cut): about 1e-4 in all, 1e-5 below 2 kHz."""
    exc = pc.chipping_hammer(T, blow_rate_hz=30.5, a_rms=23.49, a_hw=4.55, seed=1, jitter=0.0, subharmonic=0.0)
    k = np.round(exc.frequencies_hz * T).astype(int)
    p = np.abs(exc.phasors) ** 2
    off = k % 122 != 0
    assert p[off].sum() < 1e-3 * p.sum()
    assert p[off & (exc.frequencies_hz < 2000.0)].sum() < 1e-4 * p.sum()
    jittered = pc.chipping_hammer(T, blow_rate_hz=30.5, a_rms=23.49, a_hw=4.55, seed=1, subharmonic=0.0)
    q = np.abs(jittered.phasors) ** 2
    assert q[off].sum() > 10 * p[off].sum()  # the jitter is what spreads it


@pytest.mark.parametrize("name", HAMMERS)
def test_hammer_has_little_content_below_10_hz(hammers, name):
    """The thesis measured 0.004-0.03 m/s^2 in 2.5-10 Hz. The recoil cancels each blow's impulse
    and first moment, so jitter leaves about that much (bound with margin for seeds)."""
    exc = hammers[name]
    f = exc.frequencies_hz
    band = (f >= 2.5) & (f <= 10.0)
    rms = float(np.sqrt(np.sum(np.abs(exc.phasors[band]) ** 2) / 2))
    assert 0.001 < rms < 0.045


@pytest.mark.parametrize("name", TOOLS)
def test_tool_spectrum_peaks_at_the_operating_frequency(tools, name):
    exc, p = tools[name], pc.TOOL_PRESETS[name]
    fo = exc.description["operating_hz"]
    assert abs(fo - p.operating_hz) <= 1.0 / T
    # the die grinder runs at 264.8 Hz, above 200 Hz: search up to 1.5 x its frequency
    assert abs(_peak_below(exc, max(200.0, 1.5 * p.operating_hz)) - p.operating_hz) <= 1.0 / T
    assert _line(exc, 2 * fo) > 0.1 * _line(exc, fo)


@pytest.mark.parametrize("name", TOOLS)
def test_tool_broadband_is_flat_over_its_band(tools, name):
    exc, p = tools[name], pc.TOOL_PRESETS[name]
    f, x = exc.frequencies_hz, np.abs(exc.phasors)
    tonal = np.isin(np.round(f * T), np.round(exc.description["operating_hz"] * T) * np.arange(1, 7))
    broad = x[~tonal]
    assert np.ptp(broad) <= 1e-12 * broad.max()
    assert f[~tonal].min() >= p.broadband[0] - 1 / T and f[~tonal].max() <= p.broadband[1] + 1 / T


# --------------------------------------------------------------------------- description, seeds, period


@pytest.mark.parametrize("name", HAMMERS)
def test_hammer_description(hammers, name):
    d = json.loads(json.dumps(hammers[name].description))
    p = pc.CHIPPING_HAMMER_PRESETS[name]
    assert d["kind"] == "chipping_hammer" and d["preset"] == name and d["source"] == "Adewusi 2009, Table 5.1"
    assert d["target"] == {"a_rms_m_s2": p.a_rms, "a_hw_m_s2": p.a_hw}
    assert d["seed"] == 7 and d["blow_rate_nominal_hz"] == p.blow_rate_hz
    assert d["blow_rate_hz"] == d["n_blows"] / T


@pytest.mark.parametrize("name", TOOLS)
def test_tool_description(tools, name):
    d = json.loads(json.dumps(tools[name].description))
    p = pc.TOOL_PRESETS[name]
    assert d["kind"] == "tool" and d["preset"] == name and d["source"] == "Adewusi 2009, Table 5.7"
    assert d["target"] == {"a_rms_m_s2": p.a_rms, "a_hw_m_s2": p.a_hw}
    assert d["seed"] == 7 and d["operating_nominal_hz"] == p.operating_hz
    assert d["broadband_hz"] == list(p.broadband)


@pytest.mark.parametrize(
    "make",
    [
        lambda seed: pc.chipping_hammer_preset("high_78N", 2.0, seed),
        lambda seed: pc.tool_preset("sander", 2.0, seed),
    ],
    ids=["hammer", "tool"],
)
def test_seeded_reproducibility(make):
    a, b, c = make(3), make(3), make(4)
    np.testing.assert_array_equal(a.frequencies_hz, b.frequencies_hz)
    np.testing.assert_array_equal(a.phasors, b.phasors)
    assert a.description == b.description
    assert not np.allclose(a.phasors, c.phasors)
    # a different seed is a different realization at the same levels
    assert c.a_rms == pytest.approx(a.a_rms, rel=1e-12) and c.a_hw == pytest.approx(a.a_hw, rel=1e-12)


@pytest.mark.parametrize(
    "exc",
    [
        pc.chipping_hammer_preset("low_118N", 1.0, 5),
        pc.chipping_hammer_preset("high_118N", 1.0, 5, spectrum="pulse", sample_rate_hz=10_000.0),
        pc.tool_preset("die_grinder", 1.0, 5),
    ],
    ids=["hammer", "hammer_10k", "tool"],
)
def test_periodic_over_the_duration(exc):
    T1 = exc.duration_s
    assert exc.period_s == T1
    bins = exc.frequencies_hz * T1
    np.testing.assert_allclose(bins, np.round(bins), atol=1e-9)  # lines k / duration
    assert exc.frequencies_hz.min() > 0  # no DC
    n = 20_000
    z, v, a = exc.motion_on_grid(T1 / n, 2 * n)
    for x in (z, v, a):
        np.testing.assert_allclose(x[n:], x[:n], rtol=0, atol=1e-12 * np.abs(x).max())
    # independently of motion_on_grid: the plain sum of sinusoids at t and t + T
    t = np.array([0.0123, 0.3, 0.777])
    w = 2j * np.pi * exc.frequencies_hz

    def acc(tt):
        return (np.exp(np.outer(tt, w)) @ exc.phasors).real

    np.testing.assert_allclose(acc(t + T1), acc(t), rtol=0, atol=1e-9 * np.abs(exc.phasors).sum())


def test_odd_blow_count_still_periodic():
    # 43.75 Hz over 4 s: 175 blows, an odd count; the alternation slips once per period
    exc = pc.chipping_hammer_preset("high_78N", T, 1, spectrum="pulse")
    assert exc.description["n_blows"] == 175
    bins = exc.frequencies_hz * T
    np.testing.assert_allclose(bins, np.round(bins), atol=1e-9)


def test_blow_count_rescales_the_period():
    exc = pc.chipping_hammer(1.0, blow_rate_hz=30.4, a_rms=20.0, a_hw=4.0, seed=0)
    assert exc.description["n_blows"] == 30 and exc.description["blow_rate_hz"] == 30.0
    assert abs(_peak_below(exc, 200.0) - 30.0) < 1e-9


# --------------------------------------------------------------------------- the simulator


def test_plugs_into_the_simulator():
    """A hammer drives the README scenario's bent arm unchanged (synthesized at the 10 kHz
    output rate so that every line lies below the output grid's Nyquist frequency)."""
    scn = scenario.load(ROOT / "scenarios" / "shaker_bent_arm.toml").with_overrides(duration_s=0.2, settle_s=0.0)
    prep = pipeline.build(scn)
    rate = scn.simulation.output_rate_hz
    exc = pc.chipping_hammer_preset("low_78N", 0.2, 1, spectrum="pulse", sample_rate_hz=rate)
    blocks = list(simulate.run(prep.driven, exc, 0.2, rate, 0.1))
    acc = np.concatenate([b.data["/hav/drive"][:, 2] for b in blocks])
    expected = exc.motion_on_grid(1.0 / rate, acc.size)[2]
    np.testing.assert_allclose(acc, expected, rtol=0, atol=1e-9 * np.abs(expected).max())


# --------------------------------------------------------------------------- speed helper


def test_blow_rate_from_speed():
    assert round(pc.blow_rate_from_speed(1300), 2) == 21.67
    assert pc.blow_rate_from_speed(2600) == pytest.approx(43.333333333)
    for bad in (1299, 2601, 0, -1500, float("nan"), "fast", True, None):
        with pytest.raises(HavSimError) as e:
            pc.blow_rate_from_speed(bad)
        msg = _one_line_error(e)
        assert msg.startswith("blows_per_min:") and "1300" in msg and "2600" in msg


# --------------------------------------------------------------------------- unreachable targets and bad input


@pytest.mark.parametrize("a_rms, a_hw", [(10.0, 9.0), (40.0, 0.05)])
def test_hammer_unreachable_targets(a_rms, a_hw):
    with pytest.raises(HavSimError) as e:
        pc.chipping_hammer(T, blow_rate_hz=30.5, a_rms=a_rms, a_hw=a_hw, seed=0)
    msg = _one_line_error(e)
    assert msg.startswith("chipping_hammer: a_rms/a_hw = ") and "cannot be reached with this pulse shape" in msg
    assert "would need negative power" in msg


def test_tool_unreachable_targets_say_which_part():
    # the impact wrench's a_hw/a_rms is below a flat 10-2500 Hz band's: the tones would need negative power
    p = pc.TOOL_PRESETS["impact_wrench"]
    with pytest.raises(HavSimError) as e:
        pc.tool_spectrum(T, operating_hz=p.operating_hz, a_hw=p.a_hw, a_rms=p.a_rms, seed=0)
    msg = _one_line_error(e)
    assert msg.startswith("tool: ") and "the tonal lines (6 x 43.75 Hz) would need negative power" in msg
    # the zip gun's exceeds even |W_h| at its fundamental: the broadband would need negative power
    p = pc.TOOL_PRESETS["zip_gun"]
    with pytest.raises(HavSimError) as e:
        pc.tool_spectrum(T, operating_hz=p.operating_hz, a_hw=p.a_hw, a_rms=p.a_rms, seed=0)
    assert "the broadband part (10-2500 Hz) would need negative power" in _one_line_error(e)


HAMMER_OK = dict(blow_rate_hz=30.5, a_rms=23.49, a_hw=4.55, seed=0)


@pytest.mark.parametrize(
    "field, changes",
    [
        ("duration_s", {"duration_s": 0.04}),
        ("duration_s", {"duration_s": -1.0}),
        ("blow_rate_hz", {"blow_rate_hz": 0.0}),
        ("a_rms", {"a_rms": -1.0}),
        ("a_hw", {"a_hw": "4"}),
        ("seed", {"seed": -1}),
        ("jitter", {"jitter": 0.5}),
        ("subharmonic", {"subharmonic": 1.0}),
        ("pulse_ms", {"pulse_ms": 20.0}),
        ("pulse_ms", {"pulse_ms": 0.1}),
        ("ringing", {"ringing": [(1400.0, 1.5, 1.0)]}),
        ("ringing", {"ringing": [(1400.0, 0.04)]}),
        ("ringing", {"ringing": "1400"}),
        ("sample_rate_hz", {"sample_rate_hz": 500.0}),
    ],
)
def test_hammer_bad_input(field, changes):
    kwargs = {"duration_s": 1.0, **HAMMER_OK, **changes}
    with pytest.raises(HavSimError) as e:
        pc.chipping_hammer(kwargs.pop("duration_s"), **kwargs)
    msg = _one_line_error(e)
    assert msg.startswith(f"{field}:") and "allowed" in msg


@pytest.mark.parametrize(
    "field, changes",
    [
        ("operating_hz", {"operating_hz": 0.01}),
        ("harmonics", {"harmonics": 0}),
        ("broadband", {"broadband": (2500.0, 10.0)}),
        ("broadband", {"broadband": (100.05, 100.2)}),
        ("a_rms", {"a_rms": float("inf")}),
    ],
)
def test_tool_bad_input(field, changes):
    kwargs = {"operating_hz": 72.16, "a_hw": 2.19, "a_rms": 22.71, "seed": 0, **changes}
    with pytest.raises(HavSimError) as e:
        pc.tool_spectrum(T, **kwargs)
    msg = _one_line_error(e)
    assert msg.startswith(f"{field}:") and "allowed" in msg


def test_unknown_preset_lists_them():
    with pytest.raises(HavSimError) as e:
        pc.chipping_hammer_preset("medium", T, 0)
    assert all(name in _one_line_error(e) for name in HAMMERS)
    with pytest.raises(HavSimError) as e:
        pc.tool_preset("jackhammer", T, 0)
    assert all(name in _one_line_error(e) for name in TOOLS)


# --------------------------------------------------------------------------- from_config


def test_from_config_presets_and_explicit():
    a = pc.from_config({"type": "chipping_hammer", "preset": "low_78N"}, 2.0, 3)
    b = pc.chipping_hammer_preset("low_78N", 2.0, 3)
    np.testing.assert_array_equal(a.phasors, b.phasors)
    c = pc.from_config({"type": "chipping_hammer", "preset": "low_78N", "seed": 9, "jitter": 0.0}, 2.0, 3)
    assert c.description["seed"] == 9 and c.description["jitter"] == 0.0
    d = pc.from_config({"type": "chipping_hammer", "blows_per_min": 1830, "a_rms": 23.49, "a_hw": 4.55}, 2.0, 3)
    assert d.description["blow_rate_nominal_hz"] == pytest.approx(30.5) and d.description["preset"] is None
    assert d.a_hw == pytest.approx(4.55, rel=1e-9)
    e = pc.from_config(
        {
            "type": "chipping_hammer",
            "blow_rate_hz": 30.5,
            "a_rms": 23.49,
            "a_hw": 4.55,
            "ringing": [[1400, 0.04, 1], [3100, 0.03, 0.5]],
            "pulse_ms": 0.6,
        },
        2.0,
        3,
    )
    pulse = pc.chipping_hammer_preset("low_78N", 2.0, 3, spectrum="pulse")
    np.testing.assert_allclose(e.phasors, pulse.phasors, rtol=1e-12, atol=1e-12)
    f = pc.from_config({"type": "chipping_hammer", "preset": "low_78N", "spectrum": "pulse"}, 2.0, 3)
    np.testing.assert_array_equal(f.phasors, pulse.phasors)
    t = pc.from_config({"type": "tool", "preset": "sander"}, 2.0, 3)
    np.testing.assert_array_equal(t.phasors, pc.tool_preset("sander", 2.0, 3).phasors)
    u = pc.from_config(
        {"type": "tool", "operating_hz": 72.16, "a_hw": 2.19, "a_rms": 22.71, "harmonics": 4, "broadband": [10, 2500]},
        2.0,
        3,
    )
    assert u.a_rms == pytest.approx(22.71, rel=1e-9) and u.description["harmonics"] == 4


@pytest.mark.parametrize(
    "cfg, start, needles",
    [
        (
            {"type": "chipping_hammer", "preset": "low_78N", "band_hz": [1, 2]},
            "excitation.band_hz: unknown key for type 'chipping_hammer'",
            ["allowed: type, preset"],
        ),
        (
            {"type": "tool", "preset": "sander", "jitter": 0.1},
            "excitation.jitter: unknown key for type 'tool'",
            ["operating_hz"],
        ),
        ({"type": "chipping_hammer", "preset": "medium"}, "excitation.preset:", HAMMERS),
        ({"type": "tool", "preset": "jackhammer"}, "excitation.preset:", TOOLS),
        (
            {"type": "chipping_hammer", "preset": "low_78N", "a_rms": 20.0},
            "excitation.a_rms: given together with preset",
            [],
        ),
        ({"type": "chipping_hammer", "a_rms": 20.0, "a_hw": 4.0}, "excitation.blow_rate_hz: give exactly one", []),
        (
            {"type": "chipping_hammer", "blow_rate_hz": 30.5, "blows_per_min": 1830, "a_rms": 20.0, "a_hw": 4.0},
            "excitation.blow_rate_hz: give exactly one",
            [],
        ),
        ({"type": "chipping_hammer", "blow_rate_hz": 30.5, "a_rms": 20.0}, "excitation.a_hw: required", HAMMERS),
        ({"type": "tool", "operating_hz": 70.0, "a_rms": 20.0}, "excitation.a_hw: required", TOOLS),
        (
            {"type": "chipping_hammer", "blows_per_min": 3000, "a_rms": 20.0, "a_hw": 4.0},
            "excitation.blows_per_min:",
            ["1300", "2600"],
        ),
        ({"type": "chipping_hammer", "preset": "low_78N", "jitter": -0.1}, "excitation.jitter:", []),
        (
            {"type": "chipping_hammer", "blow_rate_hz": 30.5, "a_rms": 10.0, "a_hw": 9.0},
            "excitation.chipping_hammer: a_rms/a_hw",
            ["cannot be reached"],
        ),
        ({"type": "sine", "frequency_hz": 10.0}, "excitation.type:", ["chipping_hammer", "tool"]),
        ({"preset": "low_78N"}, "excitation.type:", []),
    ],
)
def test_from_config_is_strict(cfg, start, needles):
    with pytest.raises(HavSimError) as e:
        pc.from_config(cfg, 2.0, 0)
    msg = _one_line_error(e)
    assert msg.startswith(start), msg
    assert all(n in msg for n in needles), msg
