"""ISO 5349-1 W_h weighting, exact analogue form (|W_h| = 0.2020 at 79.577 Hz)."""

import numpy as np
import pytest

import reference_equations as ref
from hav_sim.spectral import weighting


def test_check_value():
    assert abs(weighting.w_h(79.577)) == pytest.approx(0.2020, abs=5e-5)


def test_matches_independent_form():
    f = np.geomspace(0.5, 5000, 200)
    np.testing.assert_allclose(weighting.w_h(f), ref.iso5349_wh(f), rtol=1e-12)


def test_flat_psd_level_for_constant_psd_excitation():
    """Ch. 5 constant PSD: a_hw = 5.25 m/s^2 flat over 2.5-2500 Hz is G ~ 1.118 (m/s^2)^2/Hz."""
    G = weighting.flat_psd_for_a_hw(5.25, 2.5, 2500.0)
    assert G == pytest.approx(1.118, abs=1e-3)
    f = np.geomspace(2.5, 2500, 100001)
    assert weighting.a_hw_of_psd(f, np.full(f.size, G)) == pytest.approx(5.25, rel=1e-6)
