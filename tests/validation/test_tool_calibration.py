"""The calibrated chipping hammer (params/sds_max_calibrated.toml) against Adewusi (2009) Table 5.1.

One short coupled run per Table 5.1 condition, shared by the tests (0.15 s settle, then
the whole crank turns of 0.3 s: the blows repeat from the first turns on, and a_hw, a_rms
and the blow energy come out within 0.2 % of the fit's 1 s windows after 0.5 s, which
test_runs_repeat_the_calibrations_record checks). The bent arm holds the tool in its state at
each push, as in the calibration. References: Table 5.1 (a_rms, a_hw; the 78 N values were
fitted, the 118 N ones were not), the SDS-max blow-energy class (3-12 J), the impact-speed
window (6-13 m/s), one blow per crank turn, and the calibration's own record of its runs.
"""

from __future__ import annotations

import pytest

from hav_sim.model import params, registry
from hav_sim.studies import tool_fit

CALIBRATED = registry.model_file("chipping_hammer").parent / "params" / "sds_max_calibrated.toml"
CONDITIONS = ("low_speed_78N", "high_speed_78N", "low_speed_118N", "high_speed_118N")
SETTLE_S, WINDOW_S = 0.15, 0.3
#: The mechanism checks run the set with one thing changed over 0.2 s: their figures agree with
#: the 0.3 s ones to the printed digits, and their thresholds sit far from them.
VARIANT_WINDOW_S = 0.2
#: Shortfalls measured (README "Percussion tools: calibration"): each test below states an
#: acceptance criterion of issue #13; those the physically bounded model does not meet are
#: strict xfails with the figures, so a model that meets them makes them fail until the
#: marker goes.
SHORTFALL = pytest.mark.xfail(strict=True, reason="not met with physically bounded parameters; see README")


@pytest.fixture(scope="module")
def runs():
    spec = tool_fit.load_spec()
    return {
        c: tool_fit.run_condition(spec.conditions[c], CALIBRATED, None, spec.hand_arm, SETTLE_S, WINDOW_S)
        for c in CONDITIONS
    }


@pytest.fixture(scope="module")
def measured():
    return {c: tool_fit.target(c) for c in CONDITIONS}


def _error(runs, measured, c, key):
    return getattr(runs[c], key) / getattr(measured[c], key) - 1.0


def test_runs_repeat_the_calibrations_record(runs):
    """The short runs here give what the fit recorded for its (longer) runs, within 1 %."""
    cal = params.load(CALIBRATED).source["calibration"]
    for c, rec in {**cal["calibration"], **cal["predictions"]}.items():
        assert runs[c].a_hw == pytest.approx(rec["a_hw_m_s2"], rel=0.01), c
        assert runs[c].a_rms == pytest.approx(rec["a_rms_m_s2"], rel=0.01), c
        assert runs[c].stats["energy_j_mean"] == pytest.approx(rec["blow_energy_j"], rel=0.01), c


def test_one_blow_per_turn_in_the_blow_energy_class(runs):
    for c, run in runs.items():
        s = run.stats
        assert s["blows_per_revolution"] == pytest.approx(1.0, abs=0.01), c  # one blow per crank turn
        assert s["interval_s_cv"] < 0.05, c
        assert 3.0 <= s["energy_j_mean"] <= 12.0, c  # 3.08-6.43 J
        assert not any("idle port" in w or "retainer" in w for w in run.warnings), c


def test_impact_speed(runs):
    for c, run in runs.items():
        assert 6.0 <= run.stats["impact_velocity_m_s_mean"] <= 13.0, c  # 8.7-12.7 m/s


@pytest.mark.parametrize("c", ["low_speed_78N", "high_speed_78N"])
def test_fitted_a_hw(runs, measured, c):
    assert abs(_error(runs, measured, c, "a_hw")) <= 0.10  # +7.9 % (low), -4.9 % (high)


#: The a_rms pair the fit trades: the low speed's lies in bands the model cannot fill (its 5th
#: blow harmonic and the 800-1000 Hz bands, README "What limits it"), and the two speeds'
#: a_rms rise and fall together on the housing mode.
@pytest.mark.parametrize(
    "c",
    [
        pytest.param("low_speed_78N", marks=SHORTFALL),  # -18 %: 19.3 for 23.5 m/s^2
        pytest.param("high_speed_78N", marks=SHORTFALL),  # +13.5 %: 46.9 for 41.3 m/s^2
    ],
)
def test_fitted_a_rms(runs, measured, c):
    assert abs(_error(runs, measured, c, "a_rms")) <= 0.10


@pytest.mark.parametrize("c", ["low_speed_118N", "high_speed_118N"])
def test_predicted_a_rms(runs, measured, c):
    assert abs(_error(runs, measured, c, "a_rms")) <= 0.20  # -14 % (low), +9.2 % (high)


@pytest.mark.parametrize("c", ["low_speed_118N", "high_speed_118N"])
def test_predicted_a_hw(runs, measured, c):
    assert abs(_error(runs, measured, c, "a_hw")) <= 0.20  # +9.2 % (low), +11.7 % (high)


@pytest.mark.parametrize("speed", ["low", "high"])
def test_push_lowers_a_hw_by_ten_percent(runs, speed):
    """The ring's damping and the seal's friction (README, "What the push does")."""
    # 15.4 % (low), 13.2 % (high); Table 5.1: 16 % and 26 %
    assert runs[f"{speed}_speed_118N"].a_hw <= 0.90 * runs[f"{speed}_speed_78N"].a_hw


def test_speed_raises_a_hw_as_measured(runs):
    assert runs["high_speed_78N"].a_hw / runs["low_speed_78N"].a_hw >= 1.6  # 1.71 (Table 5.1: 1.94)


def _variant(replaced: dict, conditions: tuple) -> dict:
    spec = tool_fit.load_spec()
    return {
        c: tool_fit.run_condition(spec.conditions[c], CALIBRATED, replaced, spec.hand_arm, SETTLE_S, VARIANT_WINDOW_S)
        for c in conditions
    }


def _drop(r: dict, speed: str = "low") -> float:
    return 1.0 - r[f"{speed}_speed_118N"].a_hw / r[f"{speed}_speed_78N"].a_hw


def test_the_push_effect_is_the_rings_damping_and_the_seals_friction(runs):
    """The calibrated set loses its low-speed push drop without either mechanism the README names.

    With the estimate's resilient ring (restitution 0.3), the drop falls from 15.4 % to 4.2 %.
    Without the striker seal's friction, the low-speed blows grow 20 % from 78 to 118 N (3.55 to
    4.27 J, against 3.08 to 3.15 J with it) and a_hw rises (-1.7 %).
    """
    low = ("low_speed_78N", "low_speed_118N")
    resilient = _variant({"e_buffer": "0.3 1"}, low)
    assert _drop(resilient) < 0.06
    free = _variant({"F_seal": "0 N"}, low)
    assert _drop(free) < 0.03
    energy = [free[c].stats["energy_j_mean"] for c in low]
    assert energy[1] > 1.10 * energy[0]
    assert runs["low_speed_118N"].stats["energy_j_mean"] < 1.05 * runs["low_speed_78N"].stats["energy_j_mean"]


def test_the_speed_ratio_is_the_friction(runs):
    """Without its seal and guide friction the calibrated set's speed ratio falls from 1.71 to 1.37."""
    free = _variant({"F_seal": "0 N", "F_guide": "0 N"}, ("low_speed_78N", "high_speed_78N"))
    assert free["high_speed_78N"].a_hw / free["low_speed_78N"].a_hw < 1.5
    assert free["low_speed_78N"].a_hw > 1.2 * runs["low_speed_78N"].a_hw  # 6.46 against 4.92 m/s^2
