"""The API in a notebook: its names are listed, its results print briefly, warnings point at the caller.

Every wrapper is checked against an independent figure: ISO 5349-1's A(8) formula, the
thesis's insensitive parameters (Sec. 4.5.2), a parameter recovered from responses computed
with it, and the VPA ~ a_hw^2 law of a linear model under one excitation scaled.
"""

from __future__ import annotations

import json
import pickle
import warnings

import numpy as np
import pytest

import hav_sim as hs
from hav_sim.fit.identify import Targets
from hav_sim.model import assembly, params
from helpers import mini_scenario

MAX_REPR = 2000
SUBPACKAGES = "io spectral model scenario frequency fit excitation engine runner analysis studies cli validate".split()
MINI = mini_scenario()


@pytest.fixture(scope="module")
def mini_log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("notebook")
    (folder / "mini.toml").write_text(MINI)
    return hs.run(folder / "mini.toml", folder / "mini.mcap")


@pytest.fixture(scope="module")
def analysis(mini_log):
    return hs.analyze(mini_log, (2.5, 500.0), resolution_hz=4.0)


def test_the_package_lists_its_api():
    names = dir(hs)
    assert len(names) >= 10
    for name in hs.__all__:
        assert name in names
        assert getattr(hs, name) is not None, name
    wanted = {"load_model", "run", "read_log", "analyze", "exposure", "validate_model", "identify"}
    assert wanted | {"sensitivity", "sweep"} <= set(hs.__all__)


def test_no_api_name_is_a_subpackage_name():
    # importing a subpackage sets hav_sim.<name>; an API function of that name would be replaced
    assert set(hs.__all__).isdisjoint(SUBPACKAGES)
    import hav_sim.fit  # noqa: F401
    import hav_sim.validate  # noqa: F401

    assert callable(hs.identify) and callable(hs.validate_model) and callable(hs.run)


def _results(analysis, mini_log):
    arm = hs.load_model("bent_arm")
    return {
        "analyze": analysis,
        "model": arm,
        "matrices": arm.matrices(),
        "modes": arm.modes(),
        "frf": arm.frf(np.geomspace(2.5, 1000.0, 200)),
        "vpa": arm.vpa(1.0),
        "read_log": hs.read_log(mini_log),
        "exposure": hs.exposure([(4.6, 2.0)]),
        "validate_model": hs.validate_model("bent_arm"),
        "frf_curve": analysis["frf"]["dpmi"],
        "state_space": arm.to_state_space(),
    }


def test_every_result_prints_briefly(analysis, mini_log):
    for what, result in _results(analysis, mini_log).items():
        assert len(repr(result)) <= MAX_REPR, (what, len(repr(result)))
        if hasattr(result, "_repr_html_"):
            assert "<table>" in result._repr_html_(), what


def test_a_triaxial_analysis_prints_its_axes(tmp_path):
    # a tri-axial result holds its levels per axis: the headline must show each
    log = hs.run("scenarios/shaker_triaxial.toml", tmp_path / "tri.mcap", duration_s=0.5, settle_s=0.25)
    result = hs.analyze(log, resolution_hz=8.0)
    text = repr(result)
    assert len(text) <= MAX_REPR
    a_hw = result["a_hw"]
    assert f"a_hw = x {a_hw['x']:.4g}, y {a_hw['y']:.4g}, z {a_hw['z']:.4g} m/s^2" in text
    assert "<table>" in result._repr_html_()


def test_analysis_result_stays_a_dict(analysis):
    assert isinstance(analysis, dict)
    text = repr(analysis)
    assert "a_hw = 5 m/s^2" in text and "VPA total, time domain" in text and len(text.splitlines()) <= 20
    assert analysis["frf"]["dpmi"].magnitude.shape == analysis["frf"]["frequency_hz"].shape
    plain = analysis.to_dict()
    assert type(plain) is dict and isinstance(plain["frf"]["dpmi"]["magnitude"], list)
    back = json.loads(json.dumps(plain))
    assert back["a_hw"] == analysis["a_hw"] and back["vpa_time_mw"] == analysis["vpa_time_mw"]
    copy = pickle.loads(pickle.dumps(analysis))
    assert repr(copy) == text and copy.keys() == analysis.keys()


def test_json_of_real_valued_results():
    e = hs.exposure([(4.6, 2.0), (3.0, 4.0)])
    assert json.loads(json.dumps(e)) == e.to_dict()
    v = hs.validate_model("bent_arm")
    assert json.loads(json.dumps(v))["bands_inside"] == v["bands_inside"]


def test_exposure_is_iso_5349_1():
    # A(8) = sqrt(sum a_i^2 T_i / 8 h) (ISO 5349-1, Eqs. 2-3), written out here
    tasks = [(4.6, 2.0), (6.0, 1.0), (3.6, 2.0)]
    want = np.sqrt(sum(a * a * t for a, t in tasks) / 8.0)
    e = hs.exposure(tasks)
    assert e["a8_m_s2"] == pytest.approx(want, rel=1e-12)
    assert round(e["a8_m_s2"], 2) == 3.61  # the ISO 5349-1 style worked figure of the weighting module
    with pytest.raises(hs.HavSimError, match="tasks"):
        hs.exposure([(4.6,)])


def test_sensitivity_finds_the_thesis_insensitive_parameters():
    s = hs.sensitivity("bent_arm", stage="before_sensitivity")
    # thesis Sec. 4.5.2: m_tf, c_3, C_e, C_s, k_3 and K_s; m_tp and K_e join them (see
    # tests/frequency/test_sensitivity.py for why)
    assert set(s["insensitive"]) == {"m_tf", "c_3", "C_e", "C_s", "k_3", "K_s", "m_tp", "K_e"}
    with pytest.raises(hs.HavSimError, match="step"):
        hs.sensitivity("bent_arm", step=1.5)


def test_identify_recovers_a_changed_parameter():
    base = params.at_force("bent_arm", None, None)
    truth = base.si()["k_w"] * 1.3
    changed = params.with_values(base, {"k_w": f"{truth} N/m"}, "test")
    f = np.geomspace(5.0, 500.0, 30)
    r = hs.Model(assembly.handle_driven("bent_arm", changed)).frf(f)
    mag = {"dpmi": np.abs(r["dpmi"])} | {k: np.abs(v) for k, v in r["transmissibility"].items()}
    targets = Targets(f, mag, {"dpmi": np.degrees(np.angle(r["dpmi"]))}, "k_w x 1.3")
    fixed = tuple(s for s in base.values if s != "k_w")
    result = hs.identify(targets, "bent_arm", fixed=fixed, starts=1)
    assert result["values"]["k_w"] == pytest.approx(truth, rel=1e-4)
    assert result["usable"] and len(repr(result)) <= MAX_REPR


def test_sweep_vpa_follows_a_hw_squared(tmp_path):
    # a linear model under one noise realization scaled: VPA ~ a_hw^2 exactly (b = 2)
    (tmp_path / "mini.toml").write_text(MINI)
    (tmp_path / "s.toml").write_text('scenario = "mini.toml"\n[grid]\n"excitation.a_hw" = [2.5, 5.0]\n')
    result = hs.sweep(tmp_path / "s.toml", tmp_path / "out")
    assert len(result["cases"]) == 2
    assert result["summary"]["vpa_vs_ahw"]["b"] == pytest.approx(2.0, abs=1e-3)
    assert len(repr(result)) <= MAX_REPR


def test_warnings_point_at_the_caller():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        hs.load_model("bent_arm", push_n=118)  # beyond Table 4.12's 75 N: extrapolated, with a warning
    assert caught, "expected the extrapolation warning"
    assert {w.filename for w in caught} == {__file__}
