"""Parameter sensitivity (Eq. 4.25) of the bent-arm model, against the thesis's Sec. 4.5.2."""

from __future__ import annotations

import json

import numpy as np
import pytest

import reference_equations as ref
from helpers import ROOT, run_cli
from hav_sim.frequency import sensitivity
from hav_sim.model import params

FREQS = np.geomspace(2.5, 1000.0, 200)
# The nominal set of the thesis's sensitivity analysis: the combined fit before it
# (the parameters of its Fig. 4.5).
NOMINAL = ROOT / "models_mjcf" / "bent_arm" / "params" / "table_4_4_combined_before.toml"


@pytest.fixture(scope="module")
def sens():
    return sensitivity.log_sensitivity("bent_arm", params.load(NOMINAL), FREQS)


def test_eq_4_25_matches_independent_equations(sens):
    """S for every parameter on the masses' responses equals the hand-written Eq. 4.15 solved twice."""
    p = params.load(NOMINAL).si()
    base = ref.bent_arm_outputs(p, freqs_hz=FREQS)["X"]
    for symbol in ("k_w", "c_e", "m_ua", "K_b"):
        q = dict(p)
        q[symbol] *= 1.2
        changed = ref.bent_arm_outputs(q, freqs_hz=FREQS)["X"]
        want = np.real((changed - base) / base) / 0.2
        for i, coord in enumerate(("finger_z", "palm_z", "forearm_z", "upper_arm_z")):
            np.testing.assert_allclose(sens[symbol][coord], want[:, i], rtol=1e-6, atol=1e-9, err_msg=symbol)


def test_insensitive_parameters_match_the_thesis(sens):
    """Thesis: m_tf, c_3, C_e, C_s, k_3 and K_s have negligible influence. All six are found;
    m_tp and K_e join them: the tissue masses ride on the handle and leave Eq. 4.15
    (the thesis fixed m_tp with an equality constraint too), and K_e, which the thesis
    finds negligible for the DPMI, moves the upper-arm translation by < 1 % at 20 %."""
    found = set(sensitivity.summary(sens, FREQS)["insensitive"])
    thesis = {"m_tf", "c_3", "C_e", "C_s", "k_3", "K_s"}
    assert thesis <= found
    assert found - thesis == {"m_tp", "K_e"}


def test_table_4_2_style_summary(sens):
    s = sensitivity.summary(sens, FREQS)
    # Driving-point parameters barely move the transmissibilities (thesis: m_f, m_tp, c_1, k_1).
    for symbol in ("m_tp",):
        assert symbol in s["insensitive_transmissibility"]
    # The wrist stiffness matters for the transmissibilities in the 10-50 Hz band.
    assert [10.0, 50.0] in s["significant"]["k_w"]["elbow1_z"]


def test_sensitivity_cli():
    res = run_cli("sensitivity", "bent_arm", "--stage", "before_sensitivity", "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert {"insensitive", "ranking", "significant", "eigen_sensitivity", "variation_effects"} <= set(doc)
    assert set(doc["variation_effects"]["k_2"]) == {"-20%", "-15%", "-10%", "-5%", "+5%", "+10%", "+15%", "+20%"}
    res = run_cli("sensitivity", "bent_arm", "--step", "2")
    assert res.returncode == 2 and "--step" in res.stderr


def test_models_without_the_thesis_masses_are_judged_on_their_own_coordinates():
    """ISO 10068 (1998): Eq. 4.25 on its DPMI equals the hand-written DPMI solved twice, and the
    summary judges its own coordinates (it has no fingers-to-upper-arm chain, no transmissibility)."""
    ps = params.load(ROOT / "models_mjcf" / "iso10068" / "params" / "iso10068_1998.toml")
    freqs = np.geomspace(10.0, 1000.0, 40)
    sens = sensitivity.log_sensitivity("iso10068", ps, freqs)
    base = ref.iso10068_dpmi(ref.ISO10068, freqs)
    for symbol in ("k_2", "c_3", "m_1"):
        changed = ref.iso10068_dpmi({**ref.ISO10068, symbol: 1.2 * ref.ISO10068[symbol]}, freqs)
        np.testing.assert_allclose(sens[symbol]["dpmi"], np.real((changed - base) / base) / 0.2, atol=1e-9)
    doc = sensitivity.summary(sens, freqs)
    assert doc["mass_responses"] and not set(doc["mass_responses"]) & set(sensitivity.MASS_RESPONSES)
    assert doc["insensitive_transmissibility"] is None and "dpmi" not in doc["mass_responses"]
    assert {k for k, _ in doc["ranking"]} == set(ps.values)
