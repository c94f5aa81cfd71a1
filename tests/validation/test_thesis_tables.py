"""Reproduction of the dissertation's own result tables, with stated tolerances.

The tolerances are those the printed, rounded parameters allow (models_mjcf/README.md):
* Table 2.6 f_L: +-2 % — the thesis reads f_L off plotted APMS curves.
* Table 3.3 damped frequencies and damping ratios: +-1 % — printed to 3-4 digits.
* Tables 4.5 / 4.8 natural frequencies: +-4 % — the rounded parameters reproduce the
  upper-arm rotation mode (69.06 Hz) only to 3.7 % and the 88.28 Hz extended-arm mode
  to 3.5 %; all others agree within 2.7 %.
* k_h, c_h: +-2 % of 52120 kN/m and 105.09 Ns/m — the thesis rounds f_n and the masses.
"""

from __future__ import annotations

import numpy as np
import pytest

import reference_equations as ref
from hav_sim.model import assembly, linear, modal
from hav_sim.frequency.fixture import handle_document


@pytest.mark.parametrize("fn, fl", sorted(ref.TABLE_2_6_F_L.items()))
def test_table_2_6_limiting_frequency(fn, fl):
    doc = handle_document(fn)
    assert doc["fl_base_hz"] == pytest.approx(fl[0], rel=0.02)
    assert doc["fl_handle_hz"] == pytest.approx(fl[1], rel=0.02)


def test_handle_link_parameters():
    doc = handle_document()
    assert doc["k_h"] == pytest.approx(52120e3, rel=0.02)
    assert doc["c_h"] == pytest.approx(105.09, rel=0.02)
    assert doc["fn_hz"] == pytest.approx(1305.0, rel=1e-9)  # Eq. 2.7 inverts exactly
    assert doc["second_mode_hz"] == pytest.approx(3190.0, rel=0.005)  # the corrected Eq. 2.7 puts it near 3190 Hz


def _damped(lin):
    ms = [m for m in modal.modes(lin) if m.damped_hz is not None]
    return sorted(((m.damped_hz, m.damping_ratio) for m in ms), reverse=True)


def test_table_3_3_iso10068():
    asm = assembly.handle_driven("iso10068")
    two = _damped(linear.linearize(asm.model, asm.driven))
    three = _damped(linear.linearize(asm.model, None))
    for got, key in ((two, "2dof_motion_excited"), (three, "3dof_force_excited")):
        want = ref.TABLE_3_3[key]
        assert len(got) == 2
        for (fd, z), fd_want, z_want in zip(got, want["fd_hz"], want["zeta"]):
            assert fd == pytest.approx(fd_want, rel=0.01), key
            assert z == pytest.approx(z_want, rel=0.01), key


@pytest.mark.parametrize(
    "model, table", [("bent_arm", ref.TABLE_4_5_NATURAL_AFTER_HZ), ("extended_arm", ref.TABLE_4_8_NATURAL_HZ)]
)
def test_tables_4_5_and_4_8_natural_frequencies(model, table):
    asm = assembly.handle_driven(model)
    got = [m.natural_hz for m in modal.modes(linear.linearize(asm.model, asm.driven))]
    np.testing.assert_allclose(sorted(got, reverse=True), sorted(table, reverse=True), rtol=0.04)


def test_modes_match_independent_eigen_solution():
    """Natural frequencies equal the reference (M, K) eigenvalues to 1e-9; damped ones to 1e-9."""
    for model, mck, p in (
        ("bent_arm", ref.bent_arm_mck, ref.TABLE_4_4_AFTER),
        ("extended_arm", ref.extended_arm_mck, ref.TABLE_4_7_COMBINED),
    ):
        asm = assembly.handle_driven(model)
        ms = modal.modes(linear.linearize(asm.model, asm.driven))
        M, C, K = mck(p)
        fn, _ = ref.undamped_modes(M, K)
        np.testing.assert_allclose([m.natural_hz for m in ms], fn, rtol=1e-9)
        fd, zeta = ref.damped_modes(M, C, K)
        got = sorted((m.damped_hz, m.damping_ratio) for m in ms if m.damped_hz is not None)
        np.testing.assert_allclose([g[0] for g in got], sorted(fd), rtol=1e-9)
        np.testing.assert_allclose([g[1] for g in got], [z for _, z in sorted(zip(fd, zeta))], rtol=1e-9)


def test_printed_sign_changes_fifth_mode():
    """The energy-consistent elbow term is the one that gives Table 4.5's 10.03 Hz."""
    asm = assembly.handle_driven("bent_arm")
    fifth = sorted(m.natural_hz for m in modal.modes(linear.linearize(asm.model, asm.driven)))[1]
    M, _, K = ref.bent_arm_mck_printed(ref.TABLE_4_4_AFTER)
    printed = sorted(ref.undamped_modes(M, K)[0])[1]
    assert abs(fifth - 10.03) < 0.02
    assert abs(printed - 10.03) > 0.08


def test_mode_dominant_dofs_follow_table_4_6():
    """Table 4.6: 153.9 Hz fingers, 63.9 Hz palm, 18.4 Hz forearm, 4.2 Hz trunk."""
    asm = assembly.handle_driven("bent_arm")
    ms = modal.modes(linear.linearize(asm.model, asm.driven))
    dom = {round(m.natural_hz): m.dominant_dof for m in ms}
    assert dom[153] == "finger_z" and dom[64] == "palm_z" and dom[18] == "forearm_z" and dom[4] == "trunk_pitch"
