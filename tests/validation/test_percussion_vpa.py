"""Chipping-hammer presets on the bent-arm model: the Table 5.6 trends, for both spectra.

Adewusi (2009) Ch. 5 applies the measured BOSCH 11313 EVS handle spectra to the
bent-arm model (30 N / 50 N parameters): the wrist takes the largest share, the total
VPA rises with speed, and at the same speed the 118 N conditions absorb less than the
78 N ones. Both preset spectra keep these trends: the identified spectra (whose values
``tests/fit/test_spectrum_id.py`` holds to Table 5.6) and the parametric pulse train, which
matches only a_rms and a_hw (README table, ``tools/reproduce_table_5_6.py``).
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import ROOT
from hav_sim import analysis, scenario
from hav_sim.excitation import percussion
from hav_sim.frequency import vpa
from hav_sim.model import assembly
from hav_sim.runner import pipeline


@pytest.fixture(scope="module", params=percussion.SPECTRA)
def results(request):
    asm = assembly.handle_driven("bent_arm")
    out = {}
    for name in ("low_78N", "low_118N", "high_78N", "high_118N"):
        exc = percussion.chipping_hammer_preset(name, 8.0, 1, spectrum=request.param)
        assert exc.a_rms == pytest.approx(percussion.CHIPPING_HAMMER_PRESETS[name].a_rms, rel=0.02)
        assert exc.a_hw == pytest.approx(percussion.CHIPPING_HAMMER_PRESETS[name].a_hw, rel=0.02)
        out[name] = vpa.by_substructure(asm, vpa.line_power(asm, exc.frequencies_hz, exc.phasors, 2.5, 1000.0))
    return out


def test_wrist_takes_the_largest_share(results):
    for name, r in results.items():
        parts = {k: v for k, v in r.items() if k != "total"}
        assert max(parts, key=parts.get) == "wrist", name


def test_total_rises_with_speed_and_falls_with_push(results):
    assert results["high_78N"]["total"] > results["low_78N"]["total"]
    assert results["high_118N"]["total"] > results["low_118N"]["total"]
    assert results["low_118N"]["total"] < results["low_78N"]["total"]
    assert results["high_118N"]["total"] < results["high_78N"]["total"]


def test_scenario_runs_in_time_domain(tmp_path):
    """The preset scenario through the simulator and ``analyze``: same VPA as the line evaluation.

    A 1 s period holds 15 blow pairs, so the blow rate becomes 30 Hz and the lines move
    with it (1.6 %); the levels stay those of the identified spectrum within 2 %.
    """
    scn = scenario.load(ROOT / "scenarios" / "chipping_hammer_low_speed_78N.toml").with_overrides(duration_s=3.0)
    out = tmp_path / "ch.mcap"
    summary = pipeline.run_scenario(scn, out)
    assert summary.a_hw == pytest.approx(4.55, rel=0.02) and summary.a_rms == pytest.approx(23.49, rel=0.02)
    r = analysis.analyze(out)
    assert abs(r["difference_pct"]["total"]) < 0.5
    # The identified spectrum's lines sit on multiples of half the blow rate, the strongest
    # below 200 Hz on a blow harmonic (4 x 30 Hz: the content the fingers' share needs).
    f = np.asarray(r["excitation_psd"]["frequency_hz"])
    psd = np.asarray(r["excitation_psd"]["psd"])
    low = f < 200
    assert f[low][np.argmax(psd[low])] == pytest.approx(120.0, abs=1.0)
