"""hav-sim fit-tool: its spec and bad input, residuals and band levels against independent
references, and the shipped calibrated parameter file's provenance. (The calibrated tool's
runs against Table 5.1 are in tests/validation/test_tool_calibration.py.)"""

from __future__ import annotations

import doctest
import math
import re

import numpy as np
import pytest

from hav_sim import cli
from hav_sim.model import params, registry
from hav_sim.spectral import metrics, weighting
from hav_sim.studies import tool_fit
from hav_sim.errors import HavSimError

PARAMS = registry.model_file("chipping_hammer").parent / "params"
CALIBRATED = PARAMS / "sds_max_calibrated.toml"


def test_doctests():
    result = doctest.testmod(tool_fit, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted >= 8


def test_spec_as_shipped():
    spec = tool_fit.load_spec()
    assert spec.calibrate == ("low_speed_78N", "high_speed_78N")
    assert set(spec.predict) == {"low_speed_118N", "high_speed_118N"}
    # the 118 N conditions are predictions only
    assert not set(spec.calibrate) & set(spec.predict)
    assert all(spec.conditions[c].push_n == 78.0 for c in spec.calibrate)
    assert set(spec.start_point) == set(spec.subset)
    for name in spec.subset:
        b, start = spec.bounds[name], spec.start_values[name]
        assert 0 < b.lower <= start <= b.upper and b.why
        assert params.parse_quantity(name, spec.start_point[name].text).value == pytest.approx(start, rel=1e-12)
    # a parameter the spec gives no start value starts from the start file
    given = tool_fit.files.read_toml(tool_fit.spec_file(), "spec")[0]["optimizer"]["start_values"]
    for name in set(spec.subset) - set(given):
        assert spec.start_values[name] == spec.start.values[name].value
    # another subset starts from the start file
    assert tool_fit.load_spec(subset="L_charge").start_values["L_charge"] == spec.start.values["L_charge"].value
    # every parameter the spec bounds is one the tool model has
    doc = tool_fit.files.read_toml(tool_fit.spec_file(), "spec")[0]
    assert set(doc["bounds"]) <= set(tool_fit.tool_symbols())


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"subset": "k_spring"}, r"--params: 'k_spring' is not a parameter of the tool model \(allowed: m_housing, "),
        ({"subset": "k_impact"}, r"--params: 'k_impact' has no bounds; add \[bounds.k_impact\]"),
        ({"subset": "L_charge,L_charge"}, "is named twice"),
        ({"subset": " , "}, r"--params: got \[\] .allowed: a non-empty list"),
        (
            {"subset": "L_charge", "bounds": {"L_charge": ("30 mm", "34 mm")}},
            r"bounds.L_charge: the start value 29 mm lies outside \[30 mm, 34 mm\]",
        ),
        (
            {"subset": "L_charge", "bounds": {"L_charge": ("20 mm", "25 mm")}},
            r"bounds.L_charge: the start value 29 mm lies outside",
        ),
        ({"subset": "L_charge", "bounds": {"L_charge": ("34 mm", "24 mm")}}, "lower 34 mm must be below upper 24 mm"),
        ({"subset": "L_charge", "bounds": {"L_charge": ("29 mm", "29 mm")}}, "lower 29 mm must be below upper"),
        ({"subset": "L_charge", "bounds": {"L_charge": ("nan mm", "34 mm")}}, "lower: value must be finite"),
        ({"subset": "L_charge", "bounds": {"L_charge": ("24 mm", "inf mm")}}, "upper: value must be finite"),
        (
            {"subset": "L_charge", "bounds": {"L_charge": ("1 kg", "34 mm")}},
            "'1 kg' is a mass; the parameter is a length",
        ),
        ({"subset": "L_charge", "bounds": {"L_charge": ("-1 mm", "34 mm")}}, "lower: got '-1 mm' .allowed: a positive"),
        ({"subset": "L_charge", "max_evaluations": 0}, "--max-evaluations: got 0"),
    ],
)
def test_bad_calibration_input_is_one_line(kwargs, message):
    with pytest.raises(HavSimError, match=message) as err:
        tool_fit.load_spec(**kwargs)
    assert "\n" not in str(err.value)


def _start_of(text: str, line: str) -> str:
    """The spec with its start value of m_handle replaced by ``line``."""
    out, n = re.subn(r'^m_handle = "[^"]*"$', line, text, flags=re.M)
    assert n == 1
    return out


def test_bad_spec_files(tmp_path):
    good = tool_fit.spec_file().read_text()
    cases = {
        "unknown section": (good + "\n[extra]\nx = 1\n", r"unknown section\(s\) \['extra'\]"),
        "unknown weight": (good.replace("a_hw = 2.0", "a_hw = 2.0\nvpa = 1.0"), "weights.vpa is not a weight"),
        "unknown condition": (
            good.replace('calibrate = ["low_speed_78N"', 'calibrate = ["low_speed_80N"'),
            "targets.calibrate: 'low_speed_80N' is not allowed",
        ),
        "bad band": (good.replace("[20.0, 1000.0]", "[1000.0, 20.0]"), "targets.spectrum_band_hz"),
        "bad push": (good.replace("push_n = 118.0", "push_n = -118.0", 1), r"conditions.low_speed_118N.push_n"),
        "start of an unfitted parameter": (
            _start_of(good, 'm_handle = "1.8 kg"\nk_impact = "6e7 N/m"'),
            r"optimizer.start_values.k_impact: not a fitted parameter \(allowed: L_charge, ",
        ),
        "start of the wrong kind": (
            _start_of(good, 'm_handle = "1.8 mm"'),
            "'1.8 mm' is a length; the parameter is a mass",
        ),
        "negative start": (
            _start_of(good, 'm_handle = "-1 kg"'),
            r"bounds.m_handle: the start value -1 kg lies outside",
        ),
        "start outside its bounds": (
            _start_of(good, 'm_handle = "3 kg"'),
            r"bounds.m_handle: the start value 3 kg lies outside \[0.35 kg, 2.5 kg\]",
        ),
    }
    for name, (textual, message) in cases.items():
        path = tmp_path / f"{name.replace(' ', '_')}.toml"
        path.write_text(textual.replace('start = "params/sds_max.toml"', f'start = "{PARAMS / "sds_max.toml"}"'))
        with pytest.raises(HavSimError, match=message):
            tool_fit.load_spec(path)


def test_cli_errors_are_one_line(capsys):
    assert cli.main(["fit-tool", "--free", "k_spring"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'k_spring' is not a parameter of the tool model" in err
    assert cli.main(["fit-tool", "--free", "L_charge", "--bound", "L_charge=30 mm,34 mm"]) == 2
    assert "lies outside [30 mm, 34 mm]" in capsys.readouterr().err
    assert cli.main(["fit-tool", "--bound", "L_charge=30 mm"]) == 2
    assert "--bound: got 'L_charge=30 mm'" in capsys.readouterr().err


def _run(a_rms, a_hw, bands, **stats):
    cond = tool_fit.Condition("test", 1830.0, 78.0)
    base = {"energy_j_mean": 5.0, "impact_velocity_m_s_mean": 9.0, "blows_per_revolution": 1.0}
    centres = metrics.third_octave_centers(10.0, 1000.0)
    return tool_fit.ConditionRun(cond, a_rms, a_rms, a_hw, centres, np.asarray(bands, float), {**base, **stats})


def test_residuals_are_weighted_log_ratios():
    centres = metrics.third_octave_centers(10.0, 1000.0)
    target_bands = np.linspace(1.0, 5.0, centres.size)
    t = tool_fit.Target("test", 20.0, 5.0, centres, target_bands)
    weights = {"a_rms": 1.0, "a_hw": 2.0, "spectrum": 0.25}
    run = _run(22.0, 4.0, 2.0 * target_bands)
    r = tool_fit.residuals(run, t, weights, (20.0, 1000.0))
    inside = (centres >= 20.0) & (centres <= 1000.0)
    n = int(inside.sum())
    assert r.size == 2 + n + 3
    assert r[0] == pytest.approx(math.log(1.1)) and r[1] == pytest.approx(2.0 * math.log(0.8))
    floor = 0.05 * 20.0
    expect = math.sqrt(0.25 / n) * np.log((2.0 * target_bands[inside] + floor) / (target_bands[inside] + floor))
    np.testing.assert_allclose(r[2 : 2 + n], expect, rtol=1e-12)
    assert np.all(r[2 + n :] == 0.0)  # inside the physical window: no penalty
    e = tool_fit.errors(run, t, (20.0, 1000.0))
    assert e["a_rms"] == pytest.approx(0.1) and e["a_hw"] == pytest.approx(-0.2)


def test_physical_window_penalties():
    assert np.all(tool_fit.penalties(_run(1, 1, [])) == 0.0)
    # the energy and speed windows sit 1 % inside the ranges (3-12 J, 6-13 m/s)
    weak = tool_fit.penalties(_run(1, 1, [], energy_j_mean=1.5))
    assert weak[0] == pytest.approx(tool_fit.PENALTY_WEIGHT * math.log(3.03 / 1.5)) and weak[1:].sum() == 0
    assert tool_fit.penalties(_run(1, 1, [], energy_j_mean=3.02))[0] > 0
    assert tool_fit.penalties(_run(1, 1, [], energy_j_mean=3.04))[0] == 0
    fast = tool_fit.penalties(_run(1, 1, [], impact_velocity_m_s_mean=14.3))
    assert fast[1] == pytest.approx(tool_fit.PENALTY_WEIGHT * math.log(14.3 / 12.87))
    double = tool_fit.penalties(_run(1, 1, [], blows_per_revolution=2.0))
    assert double[2] == pytest.approx(tool_fit.PENALTY_WEIGHT * math.log(2.0 / 1.01))
    failed = tool_fit.ConditionRun(tool_fit.Condition("x", 1830.0, 78.0), failed="the air cushion collapsed")
    t = tool_fit.Target("x", 20.0, 5.0, metrics.third_octave_centers(10.0, 1000.0), np.ones(21))
    assert np.all(tool_fit.residuals(failed, t, {"a_rms": 1, "a_hw": 1, "spectrum": 1}, (20, 1000)) == 3.0)
    assert not tool_fit.in_window(failed)


def test_tool_mass_window():
    """The estimate's bodies (README: 4.9 + 0.35 + 0.05 + 0.105 + 0.55 kg) and the window 5.5-7.1 kg."""
    estimate = params.load(PARAMS / "sds_max.toml")
    assert tool_fit.tool_mass_kg(estimate, {}) == pytest.approx(5.955, abs=1e-12)
    assert tool_fit.mass_penalty(estimate, {}) == 0.0
    heavy = {"m_housing": 4.5, "m_handle": 2.4}  # 4.5 + 2.4 + 0.05 + 0.105 + 0.55 = 7.605 kg
    assert tool_fit.mass_penalty(estimate, heavy) == pytest.approx(tool_fit.PENALTY_WEIGHT * math.log(7.605 / 7.1))


def test_handle_bands_of_known_lines():
    """Two lines of known amplitude: band levels, the 2.5-1000 Hz a_rms, and a_hw from |W_h| at the lines
    (hav_sim.spectral.weighting.w_h, itself checked against ISO 5349-1's 0.2020 at 79.577 Hz)."""
    fs, n = 10_000.0, 10_000
    t = np.arange(n) / fs
    acc = 3.0 * np.sin(2 * np.pi * 80.0 * t) + 4.0 * np.cos(2 * np.pi * 2000.0 * t)
    centres = metrics.third_octave_centers(10.0, 1000.0)
    a_rms, a_rms_full, a_hw, bands = tool_fit.handle_bands(acc, fs, centres)
    assert a_rms == pytest.approx(3.0 / math.sqrt(2), rel=1e-9)  # the 2 kHz line is outside 2.5-1000 Hz
    assert a_rms_full == pytest.approx(5.0 / math.sqrt(2), rel=1e-9)
    band80 = int(np.argmin(abs(centres - 79.43)))
    assert bands[band80] == pytest.approx(3.0 / math.sqrt(2), rel=1e-9)
    assert np.delete(bands, band80).max() < 1e-9
    w80, w2k = np.abs(weighting.w_h(np.array([80.0, 2000.0])))
    assert a_hw == pytest.approx(math.hypot(w80 * 3.0, w2k * 4.0) / math.sqrt(2), rel=1e-9)


def test_shipped_calibrated_file_and_its_provenance():
    ps = params.load(CALIBRATED)
    cal = ps.source["calibration"]
    spec = tool_fit.load_spec()
    assert cal["subset"] == list(spec.subset)
    assert cal["command"].startswith("hav-sim fit-tool")
    assert {"status", "message", "evaluations", "usable", "cost"} <= set(cal["optimizer"])
    assert set(cal["calibration"]) == set(spec.calibrate) and set(cal["predictions"]) == set(spec.predict)
    start = params.load(PARAMS / "sds_max.toml")
    for name in spec.subset:
        value = ps.values[name].value
        assert spec.bounds[name].lower <= value <= spec.bounds[name].upper
        assert params.parse_quantity(name, cal["fitted_values"][name]).value == pytest.approx(value, rel=1e-7)
        assert cal["start_values"][name] == spec.start_point[name].text
    # what was not fitted is the engineering estimate's
    for name in set(start.values) - set(spec.subset):
        assert ps.values[name].value == start.values[name].value, name
    # the residuals it records are those of its targets (Table 5.1)
    for c, f in cal["calibration"].items():
        t = tool_fit.target(c)
        assert f["a_hw_target_m_s2"] == pytest.approx(t.a_hw) and f["a_rms_target_m_s2"] == pytest.approx(t.a_rms)
        assert f["a_hw_error"] == pytest.approx(f["a_hw_m_s2"] / t.a_hw - 1.0)


def test_report_of_a_fit_states_values_mass_and_stop_reason():
    """text() and summary() of a result built from known runs (no simulation)."""
    spec = tool_fit.load_spec(subset="m_handle,k_mount")
    values = {"m_handle": 1.0, "k_mount": 1e6}
    targets = {c: tool_fit.target(c) for c in spec.calibrate}
    stats = {"energy_j_mean": 5.0, "impact_velocity_m_s_mean": 9.0, "blows_per_revolution": 1.0}
    runs = {
        c: tool_fit.ConditionRun(
            spec.conditions[c], 20.0, 20.0, 5.0, t.centres_hz, np.ones(t.centres_hz.size), dict(stats)
        )
        for c, t in targets.items()
    }
    result = tool_fit.ToolFitResult(
        spec=spec,
        values=values,
        start=dict(spec.start_values),
        parameter_set=params.with_values(spec.start, tool_fit.value_texts(spec.start, values), "fit-tool"),
        cost=0.5,
        start_cost=1.0,
        status=-1,
        message="trial budget of 2 reached",
        evaluations=2,
        failures=0,
        usable=False,
        runs=runs,
        targets=targets,
    )
    doc = tool_fit.summary(result)
    # the estimate's bodies weigh 5.955 kg; a 1.0 kg held body for the 0.35 kg handle: 6.605 kg
    assert doc["tool_mass_kg"] == pytest.approx({"start": 5.955, "fitted": 6.605}, abs=1e-12)
    assert doc["start_values"] == {"m_handle": "0.35 kg", "k_mount": "1e7 N/m"}
    text = tool_fit.text(result)
    assert "tool mass: 5.955 -> 6.605 kg (window 5.5-7.1 kg)" in text
    assert "trial budget of 2 reached" in text and "usable: no" in text
    t = tool_fit.target("low_speed_78N")
    assert doc["calibration"]["low_speed_78N"]["a_hw_error"] == pytest.approx(5.0 / t.a_hw - 1.0)
